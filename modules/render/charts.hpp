// Off-screen line charts with VTK's chart classes (vtkChartXY in a vtkContextView).
#pragma once

#include <string>
#include <vector>

#include <vtkChartXY.h>
#include <vtkSmartPointer.h>

class vtkRenderWindow;

namespace powderbed::render {

struct Series {
  std::string name;
  std::vector<double> x, y;
  bool points_only = false;  // markers without a line (scattered evaluations)
  /// Half-lengths of vertical error bars at each point (empty: none; NaN: none there),
  /// drawn as bars with caps in the series' colour and kept out of the legend.
  std::vector<double> err = {};
};

struct ChartSpec {
  std::string title, x_label, y_label;
  std::vector<Series> series;
  bool points = false;  // markers on the lines (sweeps: one point per case)
};

/// Builds the chart (one line plot per series, legend, axis titles with units).
vtkSmartPointer<vtkChartXY> makeChart(const ChartSpec& spec);
/// Renders a chart off-screen into a PNG (starts Xvfb if there is no display).
void writeChartPng(vtkChartXY* chart, int width, int height, const std::string& png);
/// Saves what a rendered window shows as an RGB PNG; throws naming the file.
void saveWindowPng(vtkRenderWindow* window, const std::string& png);

}  // namespace powderbed::render
