# The voxel bed analyser on OpenVDB grids (TBB-parallel).
add_library(powderbed_bed_analyser voxel_bed.cpp bed_analysis.cpp overlap_contacts.cpp
  bed_analyser_module.cpp)
add_library(powderbed::bed_analyser ALIAS powderbed_bed_analyser)
target_include_directories(powderbed_bed_analyser PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_bed_analyser PUBLIC powderbed::framework OpenVDB::openvdb TBB::tbb
  PRIVATE powderbed_warnings)
target_compile_options(powderbed_bed_analyser PRIVATE -O3)
