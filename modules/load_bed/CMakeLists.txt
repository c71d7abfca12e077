# The load_bed module: a saved bed file onto the graph (bed_io).
add_library(powderbed_load_bed load_bed_module.cpp)
add_library(powderbed::load_bed ALIAS powderbed_load_bed)
target_include_directories(powderbed_load_bed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_load_bed PUBLIC powderbed::framework
  PRIVATE powderbed::bed_io powderbed_warnings)
