add_library(powderbed_powder_generator
  powder_generator_module.cpp
  placement.cpp
  shape_library.cpp
  size_distribution.cpp)
add_library(powderbed::powder_generator ALIAS powderbed_powder_generator)
target_include_directories(powderbed_powder_generator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_powder_generator PUBLIC powderbed::framework
  PRIVATE Eigen3::Eigen powderbed_warnings)
target_compile_definitions(powderbed_powder_generator PRIVATE
  POWDERBED_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
