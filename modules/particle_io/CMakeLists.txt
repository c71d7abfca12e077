# Particle lists from elsewhere (CSV, LIGGGHTS dump, x y z r text): a library, read by the
# load_particles module and by dem_bench.
add_library(powderbed_particle_io particle_file.cpp)
add_library(powderbed::particle_io ALIAS powderbed_particle_io)
target_include_directories(powderbed_particle_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_particle_io PUBLIC powderbed::framework PRIVATE powderbed_warnings)
