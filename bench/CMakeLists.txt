# Benchmarks print figures; they are not tests and ctest does not run them.
add_executable(dem_bench dem_bench.cpp)
target_link_libraries(dem_bench PRIVATE powderbed::dem_engine powderbed::modules powderbed::particle_io
  powderbed::bed_io OpenMP::OpenMP_CXX
  powderbed_warnings)
target_compile_definitions(dem_bench PRIVATE POWDERBED_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(dem_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

if(TARGET powderbed::render)
  add_executable(render_bench render_bench.cpp)
  target_link_libraries(render_bench PRIVATE powderbed::render powderbed_warnings)
  set_target_properties(render_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

if(TARGET powderbed::bed_analyser)
  add_executable(analyser_bench analyser_bench.cpp)
  target_link_libraries(analyser_bench PRIVATE powderbed::bed_analyser powderbed_warnings)
  set_target_properties(analyser_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

# What two threads can gain on this machine whatever the code (bench/README.md).
add_executable(core_bench core_bench.cpp)
target_link_libraries(core_bench PRIVATE OpenMP::OpenMP_CXX powderbed_warnings)
set_target_properties(core_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
