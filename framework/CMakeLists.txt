# The kernel every module stands on. Its public headers include no VTK, OpenVDB or
# HDF5 (nor yaml-cpp or Boost): those stay in the .cpp files.
add_library(powderbed_framework
  src/bodies.cpp
  src/body_primitives.cpp
  src/calibration_spec.cpp
  src/calibrator.cpp
  src/cli.cpp
  src/config_tree.cpp
  src/core_budget.cpp
  src/expression.cpp
  src/geometry.cpp
  src/interrupt.cpp
  src/json.cpp
  src/log.cpp
  src/mass_properties.cpp
  src/materials.cpp
  src/module.cpp
  src/mpi_sweep.cpp
  src/params.cpp
  src/param_table.cpp
  src/pipeline.cpp
  src/output_file.cpp
  src/product_codecs.cpp
  src/progress.cpp
  src/quantile.cpp
  src/resume_records.cpp
  src/run_status.cpp
  src/runner.cpp
  src/units.cpp
)
add_library(powderbed::framework ALIAS powderbed_framework)
target_include_directories(powderbed_framework PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_framework
  PUBLIC Threads::Threads
  PRIVATE yaml-cpp Boost::program_options Eigen3::Eigen ${POWDERBED_NLOPT} powderbed_warnings)
target_compile_definitions(powderbed_framework PRIVATE POWDERBED_VERSION="${PROJECT_VERSION}")
# The git commit of the sources, refreshed at every build (metrics.json, summary.csv).
set(POWDERBED_COMMIT_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/powderbed_commit.h)
add_custom_target(powderbed_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${POWDERBED_COMMIT_HEADER}
          -P ${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
  BYPRODUCTS ${POWDERBED_COMMIT_HEADER}
  COMMENT "powderbed: git commit")
add_dependencies(powderbed_framework powderbed_git_commit)
target_include_directories(powderbed_framework PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
if(POWDERBED_WITH_MPI)
  target_link_libraries(powderbed_framework PRIVATE MPI::MPI_C)
  target_compile_definitions(powderbed_framework PRIVATE POWDERBED_HAVE_MPI=1)
endif()
