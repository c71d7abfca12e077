# The engine: a library other modules (the spreader, the angle-of-repose test) drive.
add_library(powderbed_dem_engine
  contact_params.cpp
  engine.cpp
  engine_state.cpp
  fibres.cpp
  integrator.cpp
  neighbour_list.cpp
  pair_contacts.cpp
  rolling_bodies.cpp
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

# The pair loop's contact law runs on four contacts at once with AVX, two without
# (hertz_mindlin_batch.hpp). POWDERBED_SIMD: AUTO (AVX where the building machine has it,
# as GROMACS picks its SIMD level), AVX, or OFF (the baseline x86-64, for a binary that must
# run on older CPUs). Only AVX: no FMA (-ffp-contract=off as well), so every choice gives the
# same bits.
set(POWDERBED_SIMD AUTO CACHE STRING "SIMD for the DEM engine: AUTO, AVX or OFF")
set_property(CACHE POWDERBED_SIMD PROPERTY STRINGS AUTO AVX OFF)
set(powderbed_avx OFF)
if(POWDERBED_SIMD STREQUAL "AVX")
  set(powderbed_avx ON)
elseif(POWDERBED_SIMD STREQUAL "AUTO" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64"
       AND NOT CMAKE_CROSSCOMPILING)
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS -mavx)
  check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx\") ? 0 : 1; }"
                        POWDERBED_HOST_HAS_AVX)
  unset(CMAKE_REQUIRED_FLAGS)
  set(powderbed_avx ${POWDERBED_HOST_HAS_AVX})
elseif(NOT POWDERBED_SIMD MATCHES "^(AUTO|OFF)$")
  message(FATAL_ERROR "POWDERBED_SIMD is '${POWDERBED_SIMD}': use AUTO, AVX or OFF")
endif()
if(powderbed_avx)
  # PUBLIC: the modules and tests that include the engine's headers use the same lanes.
  target_compile_options(powderbed_dem_engine PUBLIC -mavx -ffp-contract=off)
  message(STATUS "powderbed: DEM engine with AVX (POWDERBED_SIMD=${POWDERBED_SIMD})")
else()
  message(STATUS "powderbed: DEM engine without AVX (POWDERBED_SIMD=${POWDERBED_SIMD})")
endif()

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
