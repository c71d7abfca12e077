find_package(HDF5 COMPONENTS C)
# The exporter: OpenVDB, HDF5 + XDMF, VTK XML, LIGGGHTS dump, CSV, glTF.
add_library(powderbed_export export.cpp gltf.cpp export_module.cpp)
add_library(powderbed::export ALIAS powderbed_export)
target_include_directories(powderbed_export PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(powderbed_export SYSTEM PRIVATE ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS})
target_compile_definitions(powderbed_export PRIVATE ${HDF5_C_DEFINITIONS} ${HDF5_DEFINITIONS})
target_link_libraries(powderbed_export PUBLIC powderbed::bed_analyser
  PRIVATE ${HDF5_C_LIBRARIES} VTK::IOXML VTK::CommonDataModel VTK::CommonCore powderbed_warnings)
