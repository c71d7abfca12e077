if(TARGET powderbed::bed_io)
  add_library(powderbed_spread spread_module.cpp pile_cache.cpp)
  add_library(powderbed::spread ALIAS powderbed_spread)
  target_include_directories(powderbed_spread PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(powderbed_spread PUBLIC powderbed::framework
    PRIVATE powderbed::dem_engine powderbed::dem_driver powderbed::bed_io powderbed_warnings)
else()
  message(STATUS "powderbed: module 'spread' is off: it needs bed_io (HDF5)")
endif()
