# The load_particles module: a particle list from elsewhere onto the graph (particle_io).
add_library(powderbed_load_particles load_particles_module.cpp close_pair.cpp)
add_library(powderbed::load_particles ALIAS powderbed_load_particles)
target_include_directories(powderbed_load_particles PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_load_particles PUBLIC powderbed::framework
  PRIVATE powderbed::particle_io powderbed_warnings)
