add_library(powderbed_lattice lattice.cpp)
add_library(powderbed::lattice ALIAS powderbed_lattice)
target_include_directories(powderbed_lattice PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_lattice PUBLIC powderbed::framework PRIVATE powderbed_warnings)
