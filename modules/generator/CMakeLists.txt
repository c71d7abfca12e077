add_library(powderbed_generator
  generator_module.cpp
  placement.cpp
  shape_library.cpp
  size_distribution.cpp)
add_library(powderbed::generator ALIAS powderbed_generator)
target_include_directories(powderbed_generator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_generator PUBLIC powderbed::framework
  PRIVATE Eigen3::Eigen powderbed_warnings)
target_compile_definitions(powderbed_generator PRIVATE
  POWDERBED_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
