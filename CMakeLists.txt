cmake_minimum_required(VERSION 3.25)
# C is enabled because Debian's VTK 9.1 config needs find_package(MPI COMPONENTS C).
project(powderbed VERSION 0.1.0 LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(POWDERBED_BUILD_TESTS "Build the GoogleTest suite" ON)
option(POWDERBED_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)

# Warnings for our own targets only (not for third-party headers).
add_library(powderbed_warnings INTERFACE)
target_compile_options(powderbed_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  $<$<BOOL:${POWDERBED_WARNINGS_AS_ERRORS}>:-Werror>)

find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS program_options)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
# The calibration's optimisers (BOBYQA, COBYLA): Debian's libnlopt-cxx-dev.
find_package(NLopt REQUIRED CONFIG)
# Debian ships two configs of the same name (libnlopt-dev and libnlopt-cxx-dev); nlopt.hpp
# only calls the C API, so either library serves.
if(TARGET NLopt::nlopt_cxx)
  set(POWDERBED_NLOPT NLopt::nlopt_cxx)
else()
  set(POWDERBED_NLOPT NLopt::nlopt)
endif()

# Optional libraries, found here so their imported targets are seen by every folder
# (modules and tests). A module whose library is missing is switched off with a message.
# MPI (Open MPI: libopenmpi-dev): `mpirun -n N powderbed run SWEEP` spreads the cases over
# the ranks. Without it the same binary runs sweeps in one process, as always.
option(POWDERBED_WITH_MPI "Run a sweep's cases over MPI ranks" ON)
if(POWDERBED_WITH_MPI)
  find_package(MPI COMPONENTS C QUIET)
  if(NOT MPI_C_FOUND)
    message(STATUS "powderbed: MPI sweeps are off: no MPI C library (Debian: libopenmpi-dev)")
    set(POWDERBED_WITH_MPI OFF)
  endif()
endif()

option(POWDERBED_WITH_VTK "Build the modules that write VTK files and render (VTK 9)" ON)
if(POWDERBED_WITH_VTK)
  # Debian's VTK 9.1 config needs MPI's C component found first. VTK before OpenVDB:
  # VTK's FindTBB and TBB's own config clash when TBB comes first.
  find_package(MPI COMPONENTS C QUIET)
  find_package(VTK COMPONENTS CommonCore CommonDataModel CommonColor IOXML IOImage
    FiltersSources FiltersCore FiltersGeneral RenderingCore RenderingOpenGL2
    RenderingFreeType RenderingAnnotation InteractionStyle ChartsCore ViewsContext2D
    RenderingContextOpenGL2 QUIET)
  if(NOT VTK_FOUND)
    message(STATUS "powderbed: export is off: VTK 9 not found (Debian: libvtk9-dev)")
    set(POWDERBED_WITH_VTK OFF)
  endif()
endif()

option(POWDERBED_WITH_OPENVDB "Build the voxel bed analyser and the exporter (OpenVDB, TBB)" ON)
if(POWDERBED_WITH_OPENVDB)
  # Debian keeps the OpenVDB find module outside CMake's default path.
  list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
  find_package(OpenVDB QUIET)
  # Debian's FindOpenVDB sets BUILD_SHARED_LIBS; our libraries stay static.
  unset(BUILD_SHARED_LIBS)
  find_package(TBB QUIET)
  if(NOT OpenVDB_FOUND OR NOT TARGET TBB::tbb)
    message(STATUS "powderbed: bed_analyser and export are off: OpenVDB or TBB not found "
                   "(Debian: libopenvdb-dev libtbb-dev libboost-iostreams-dev)")
    set(POWDERBED_WITH_OPENVDB OFF)
  endif()
endif()

add_subdirectory(framework)
add_subdirectory(modules)
add_subdirectory(viewers)
add_subdirectory(app)
add_subdirectory(bench)

option(POWDERBED_FUZZ "Build the libFuzzer targets (clang; fuzz/run.sh)" OFF)
if(POWDERBED_FUZZ)
  add_subdirectory(fuzz)
endif()

if(POWDERBED_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
