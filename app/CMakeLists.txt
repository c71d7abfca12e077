# The application, above modules/ and viewers/ (which know nothing of each other):
# powderbed::modules registers every built-in module and command; the executable hands
# over to the framework CLI.
add_library(powderbed_modules builtin_modules.cpp)
add_library(powderbed::modules ALIAS powderbed_modules)
target_include_directories(powderbed_modules PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_modules
  PUBLIC powderbed::framework
  PRIVATE powderbed::powder_generator powderbed::lattice powderbed::packing_density powderbed::load_particles
          powderbed_warnings)
if(TARGET powderbed::dem)
  target_link_libraries(powderbed_modules PRIVATE powderbed::dem powderbed::bed_io powderbed::load_bed powderbed::spread powderbed::aor)
  target_compile_definitions(powderbed_modules PRIVATE POWDERBED_HAVE_DEM=1)
endif()
if(TARGET powderbed::bed_analyser)
  target_link_libraries(powderbed_modules PRIVATE powderbed::bed_analyser)
  target_compile_definitions(powderbed_modules PRIVATE POWDERBED_HAVE_OPENVDB=1)
endif()
if(TARGET powderbed::export)
  # The bed viewer (viewers/) comes with the renderer.
  target_link_libraries(powderbed_modules PRIVATE powderbed::export powderbed::render powderbed::viewer)
  target_compile_definitions(powderbed_modules PRIVATE POWDERBED_HAVE_EXPORT=1)
endif()

add_executable(powderbed powderbed_main.cpp)
target_link_libraries(powderbed PRIVATE powderbed::modules powderbed_warnings)
set_target_properties(powderbed PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
