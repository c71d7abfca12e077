if(TARGET powderbed::bed_io)
  add_library(powderbed_aor aor_module.cpp)
  add_library(powderbed::aor ALIAS powderbed_aor)
  target_include_directories(powderbed_aor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(powderbed_aor PUBLIC powderbed::framework
    PRIVATE powderbed::dem_engine powderbed::dem_driver powderbed::bed_io powderbed::powder_generator powderbed_warnings)
else()
  message(STATUS "powderbed: module 'aor' is off: it needs bed_io (HDF5)")
endif()
