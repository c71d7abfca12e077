include(GoogleTest)

# Modules that exist only to exercise the graph, the runner and the CLI.
add_library(powderbed_test_support STATIC support/test_modules.cpp support/test_util.cpp
  support/run_node.cpp)
target_include_directories(powderbed_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(powderbed_test_support PUBLIC powderbed::framework GTest::gtest yaml-cpp
  PRIVATE powderbed_warnings)

# PASSIVE_WAIT: the executable's tests run engines on fixed teams of two threads (the
# bit-for-bit checks across thread counts, which must not fall back to one). libgomp's
# threads spin at a barrier by default, and while other processes hold the cores each
# barrier then waits out a time slice: with two busy processes beside it a 0.2 s test took
# 8.5 s, and a CI run took 561 s and 600 s (timeout) for tests of 9 s. Sleeping at once
# (OMP_WAIT_POLICY=PASSIVE) took 0.8 s there and costs dem_tests 5 % on an idle machine.
# Tests check results, never speed; the engine itself adapts its team (ThreadTeam).
function(powderbed_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "PASSIVE_WAIT" "" "")
  set(env "")
  if(arg_PASSIVE_WAIT)
    set(env ENVIRONMENT OMP_WAIT_POLICY=PASSIVE)
  endif()
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE powderbed_test_support GTest::gtest_main powderbed_warnings)
  # Tests see a module's private headers too (modules/<name>/*.hpp); everything else sees
  # only its public ones (modules/<name>/include/<name>/).
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/modules)
  target_compile_definitions(${name} PRIVATE
    POWDERBED_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    POWDERBED_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${env})
endfunction()

powderbed_add_test(framework_tests
  framework/units_test.cpp
  framework/expression_test.cpp
  framework/config_test.cpp
  framework/params_test.cpp
  framework/param_table_test.cpp
  framework/bodies_test.cpp
  framework/materials_test.cpp
  framework/geometry_test.cpp
  framework/graph_test.cpp
  framework/runner_test.cpp
  framework/cli_test.cpp
  framework/misc_test.cpp
  framework/core_budget_test.cpp
  framework/mass_properties_test.cpp
  framework/output_file_test.cpp
  framework/calibration_test.cpp
)

powderbed_add_test(module_tests
  modules/lattice_packing_test.cpp
)
target_link_libraries(module_tests PRIVATE powderbed::modules powderbed::lattice powderbed::packing_density)
if(TARGET powderbed::bed_io)  # the quickstart's layer, read back
  target_link_libraries(module_tests PRIVATE powderbed::bed_io)
  target_compile_definitions(module_tests PRIVATE POWDERBED_HAVE_BED_IO=1)
endif()

powderbed_add_test(powder_generator_tests modules/powder_generator_test.cpp)

powderbed_add_test(particle_io_tests modules/particle_io_test.cpp)
target_link_libraries(particle_io_tests PRIVATE powderbed::particle_io)
add_dependencies(particle_io_tests powderbed)
target_link_libraries(powder_generator_tests PRIVATE powderbed::modules powderbed::powder_generator powderbed::lattice Eigen3::Eigen)

powderbed_add_test(dem_tests PASSIVE_WAIT
  modules/dem_contact_test.cpp
  modules/dem_engine_test.cpp
  modules/dem_fibre_test.cpp
  modules/dem_restart_test.cpp
  modules/dem_settle_test.cpp
  modules/dem_thread_team_test.cpp
  modules/dem_contact_law_test.cpp
  modules/dem_contact_batch_test.cpp
  modules/dem_bond_batch_test.cpp
  modules/dem_rotation_test.cpp
)
target_link_libraries(dem_tests PRIVATE powderbed::dem_engine powderbed::particle_io)

if(TARGET powderbed::spread)
  powderbed_add_test(spread_tests modules/spread_test.cpp modules/roller_liggghts_test.cpp)
  target_link_libraries(spread_tests PRIVATE powderbed::modules powderbed::powder_generator powderbed::bed_io)
  add_dependencies(spread_tests powderbed)
endif()
if(TARGET powderbed::aor)
  powderbed_add_test(aor_tests modules/aor_test.cpp)
  target_link_libraries(aor_tests PRIVATE powderbed::aor)
  add_dependencies(aor_tests powderbed)
endif()
if(TARGET powderbed::dem)
  powderbed_add_test(dem_module_tests modules/dem_module_test.cpp modules/calibrate_dem_test.cpp
    modules/kept_bed_test.cpp)
  target_link_libraries(dem_module_tests PRIVATE powderbed::modules powderbed::bed_io powderbed::dem_driver)
  # The bed-file tests edit a file's attributes with HDF5 directly.
  find_package(HDF5 COMPONENTS C REQUIRED)
  target_include_directories(dem_module_tests SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_link_libraries(dem_module_tests PRIVATE ${HDF5_C_LIBRARIES})
  add_dependencies(dem_module_tests powderbed)
endif()
# The real binary, for end-to-end checks of the quickstart pipeline.
add_dependencies(module_tests powderbed)
if(TARGET powderbed::bed_analyser)
  powderbed_add_test(bed_analyser_tests modules/bed_analyser_test.cpp)
  target_link_libraries(bed_analyser_tests PRIVATE powderbed::bed_analyser powderbed::lattice)
  add_dependencies(bed_analyser_tests powderbed)  # an imported list through the real binary
endif()
if(TARGET powderbed::export)
  find_package(HDF5 COMPONENTS C)
  powderbed_add_test(export_tests modules/export_test.cpp)
  target_include_directories(export_tests SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
  target_link_libraries(export_tests PRIVATE powderbed::export ${HDF5_C_LIBRARIES}
    VTK::IOXML VTK::CommonDataModel VTK::CommonCore)
  # libxdmf (Debian: libxdmf-dev) reads the XDMF file back; serial build.
  find_library(POWDERBED_XDMF_LIB Xdmf PATHS /usr/lib/x86_64-linux-gnu/xdmf/serial NO_DEFAULT_PATH)
  find_library(POWDERBED_XDMFCORE_LIB XdmfCore PATHS /usr/lib/x86_64-linux-gnu/xdmf/serial NO_DEFAULT_PATH)
  find_path(POWDERBED_XDMF_INCLUDE XdmfReader.hpp)
  find_package(LibXml2 QUIET)
  if(POWDERBED_XDMF_LIB AND POWDERBED_XDMFCORE_LIB AND POWDERBED_XDMF_INCLUDE AND LibXml2_FOUND)
    target_include_directories(export_tests SYSTEM PRIVATE ${POWDERBED_XDMF_INCLUDE} ${LIBXML2_INCLUDE_DIRS})
    target_link_libraries(export_tests PRIVATE ${POWDERBED_XDMF_LIB} ${POWDERBED_XDMFCORE_LIB})
    target_compile_definitions(export_tests PRIVATE POWDERBED_HAVE_XDMF=1)
  else()
    message(STATUS "powderbed: libxdmf not found (Debian: libxdmf-dev): export_tests will fail its XDMF check")
  endif()
endif()
if(TARGET powderbed::render)
  powderbed_add_test(render_tests modules/render_test.cpp)
  target_link_libraries(render_tests PRIVATE powderbed::render powderbed::bed_io powderbed::modules VTK::IOImage VTK::CommonDataModel)
endif()
if(TARGET powderbed::spread AND TARGET powderbed::dem)
  powderbed_add_test(resume_tests modules/resume_test.cpp)
  target_link_libraries(resume_tests PRIVATE powderbed::modules powderbed::bed_io)
endif()
if(TARGET powderbed::spread)
  add_test(NAME resume_after_kill
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/resume_after_kill.sh $<TARGET_FILE:powderbed> ${PROJECT_SOURCE_DIR})
  set_tests_properties(resume_after_kill PROPERTIES TIMEOUT 300)
  # Needs root to mount a small tmpfs; skipped where it cannot.
  add_test(NAME disk_full
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/disk_full.sh $<TARGET_FILE:powderbed> ${PROJECT_SOURCE_DIR})
  set_tests_properties(disk_full PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
# The MPI sweep, where this build has MPI and mpirun is there (.ci/run installs both).
find_program(POWDERBED_MPIRUN NAMES mpirun mpiexec)
if(POWDERBED_WITH_MPI AND POWDERBED_MPIRUN AND TARGET powderbed::dem)
  add_test(NAME mpi_sweep
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/mpi_sweep.sh ${POWDERBED_MPIRUN} $<TARGET_FILE:powderbed> ${PROJECT_SOURCE_DIR})
  set_tests_properties(mpi_sweep PROPERTIES TIMEOUT 300)
endif()
# docs/examples/read_bed.py (h5py) against a run's metrics; skipped without python3-h5py.
if(TARGET powderbed::dem AND TARGET powderbed::powder_generator)
  add_test(NAME read_bed_python
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/read_bed_python.sh $<TARGET_FILE:powderbed> ${PROJECT_SOURCE_DIR})
  set_tests_properties(read_bed_python PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
# The .glb export against the Khronos glTF validator (npm); skipped without node and npm.
if(TARGET powderbed::export AND TARGET powderbed::dem)
  add_test(NAME gltf_validate
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/gltf_validate.sh $<TARGET_FILE:powderbed> ${PROJECT_SOURCE_DIR})
  set_tests_properties(gltf_validate PROPERTIES TIMEOUT 400 SKIP_RETURN_CODE 77)
endif()
# The reports in a real browser (headless Chromium; scripts/test.sh installs it).
if(TARGET powderbed::spread AND TARGET powderbed::render AND TARGET powderbed::bed_analyser)
  add_test(NAME report_browser
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli/report_browser.sh $<TARGET_FILE:powderbed> ${PROJECT_SOURCE_DIR})
  set_tests_properties(report_browser PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()
if(TARGET powderbed::spread AND TARGET powderbed::aor AND TARGET powderbed::bed_analyser AND TARGET powderbed::render)
  powderbed_add_test(paper_pipeline_tests modules/paper_pipelines_test.cpp)
  target_link_libraries(paper_pipeline_tests PRIVATE powderbed::modules)
endif()
