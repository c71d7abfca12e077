# Off-screen VTK rendering, charts and HTML reports.
add_library(powderbed_render display.cpp bed_view.cpp charts.cpp report.cpp report_html.cpp
  seed_statistics.cpp sweep_series.cpp
  calibration_report.cpp web_view.cpp animation.cpp render_module.cpp)
add_library(powderbed::render ALIAS powderbed_render)
target_include_directories(powderbed_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(powderbed_render
  PUBLIC powderbed::framework VTK::ChartsCore VTK::CommonCore
  PRIVATE powderbed::bed_analyser powderbed::bed_io yaml-cpp
    VTK::CommonDataModel VTK::CommonColor VTK::IOCore VTK::IOImage VTK::FiltersSources VTK::FiltersCore
    VTK::FiltersGeneral VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingFreeType
    VTK::RenderingAnnotation VTK::InteractionStyle VTK::ViewsContext2D
    VTK::RenderingContextOpenGL2 powderbed_warnings)
target_compile_definitions(powderbed_render PRIVATE POWDERBED_VERSION="${PROJECT_VERSION}")
# VTK's object factories (OpenGL2 render windows, FreeType text, context 2D) register
# through module auto-init; without it vtkRenderWindow::New() returns nothing.
vtk_module_autoinit(TARGETS powderbed_render MODULES
  VTK::RenderingOpenGL2 VTK::RenderingFreeType VTK::InteractionStyle
  VTK::RenderingContextOpenGL2)
