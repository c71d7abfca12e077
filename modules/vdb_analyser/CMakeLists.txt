# The voxel bed analyser on OpenVDB grids (TBB-parallel).
add_library(powderbed_vdb_analyser voxel_bed.cpp bed_analysis.cpp analyser_module.cpp)
add_library(powderbed::vdb_analyser ALIAS powderbed_vdb_analyser)
target_include_directories(powderbed_vdb_analyser PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_vdb_analyser PUBLIC powderbed::framework OpenVDB::openvdb TBB::tbb
  PRIVATE powderbed_warnings)
target_compile_options(powderbed_vdb_analyser PRIVATE -O3)
