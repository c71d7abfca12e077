# The engine: a library other modules (the spreader, the angle-of-repose test) drive.
add_library(powderbed_dem_engine
  contact_params.cpp
  engine.cpp
  engine_state.cpp
  fibres.cpp
  integrator.cpp
  neighbour_list.cpp
  pair_contacts.cpp
  snapshot.cpp
  settle_rule.cpp
  state_check.cpp
  thread_team.cpp
  time_step_params.cpp
  walls.cpp)
add_library(powderbed::dem_engine ALIAS powderbed_dem_engine)
target_include_directories(powderbed_dem_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_dem_engine PUBLIC powderbed::framework PRIVATE OpenMP::OpenMP_CXX powderbed_warnings)
# -fno-math-errno: sqrt without the errno branch (results are unchanged: no input is negative).
target_compile_options(powderbed_dem_engine PRIVATE -O3 -fno-math-errno)

# The `dem` pipeline module: needs bed files (HDF5) for its snapshots.
if(TARGET powderbed::bed_io)
  # The stepping loop with checkpoints, and the bed handed on, that dem, spread and aor share.
  add_library(powderbed_dem_driver step_driver.cpp kept_bed.cpp)
  add_library(powderbed::dem_driver ALIAS powderbed_dem_driver)
  target_link_libraries(powderbed_dem_driver PUBLIC powderbed::dem_engine PRIVATE powderbed::bed_io powderbed_warnings)
  add_library(powderbed_dem dem_module.cpp)
  add_library(powderbed::dem ALIAS powderbed_dem)
  target_link_libraries(powderbed_dem PUBLIC powderbed::dem_engine PRIVATE powderbed::dem_driver powderbed::bed_io powderbed_warnings)
else()
  message(STATUS "powderbed: module 'dem' is off: it needs bed_io (HDF5)")
endif()
