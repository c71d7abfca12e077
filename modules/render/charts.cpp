#include "charts.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <vtkAxis.h>
#include <vtkBrush.h>
#include <vtkChartLegend.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkDoubleArray.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotLine.h>
#include <vtkPlotPoints.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>

#include "render/display.hpp"

#include "powderbed/output_file.hpp"

namespace powderbed::render {

namespace {
// Tableau-like colours, readable on white.
const unsigned char kColours[][3] = {{31, 119, 180},  {255, 127, 14},  {44, 160, 44},
                                     {214, 39, 40},   {148, 103, 189}, {140, 86, 75},
                                     {227, 119, 194}, {127, 127, 127}};
}  // namespace

vtkSmartPointer<vtkChartXY> makeChart(const ChartSpec& spec) {
  auto chart = vtkSmartPointer<vtkChartXY>::New();
  chart->SetTitle(spec.title);
  chart->GetTitleProperties()->SetFontSize(18);
  chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(spec.x_label);
  chart->GetAxis(vtkAxis::LEFT)->SetTitle(spec.y_label);
  chart->SetShowLegend(spec.series.size() > 1);
  // Cap width of the error bars: 1.5 % of the x range of all series.
  double x_lo = 0, x_hi = 0;
  bool any_x = false;
  for (const auto& s : spec.series)
    for (double x : s.x) {
      x_lo = any_x ? std::min(x_lo, x) : x, x_hi = any_x ? std::max(x_hi, x) : x;
      any_x = true;
    }
  const double cap = 0.015 * (x_hi > x_lo ? x_hi - x_lo : 1.0);
  std::size_t k = 0;
  for (const auto& s : spec.series) {
    if (s.x.size() != s.y.size())
      throw std::invalid_argument("chart '" + spec.title + "': series '" + s.name +
                                  "' has x and y of different lengths");
    vtkNew<vtkTable> table;
    vtkNew<vtkDoubleArray> xs, ys;
    xs->SetName("x");
    ys->SetName(s.name.c_str());
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      xs->InsertNextValue(s.x[i]);
      ys->InsertNextValue(s.y[i]);
    }
    table->AddColumn(xs);
    table->AddColumn(ys);
    vtkPlot* line = chart->AddPlot(s.points_only ? vtkChart::POINTS : vtkChart::LINE);
    line->SetInputData(table, 0, 1);
    line->SetLabel(s.name);
    const auto* c = kColours[k++ % 8];
    line->SetColor(c[0], c[1], c[2], 255);
    line->SetWidth(2.0);
    if (spec.points || s.points_only)
      if (auto* pl = vtkPlotPoints::SafeDownCast(line)) pl->SetMarkerStyle(vtkPlotPoints::CIRCLE);
    if (s.err.empty()) continue;
    if (s.err.size() != s.x.size())
      throw std::invalid_argument("chart '" + spec.title + "': series '" + s.name +
                                  "' has error bars for " + std::to_string(s.err.size()) +
                                  " of its " + std::to_string(s.x.size()) + " points");
    // One line plot of separate segments: per point the bar and its two caps.
    vtkNew<vtkTable> bars;
    vtkNew<vtkDoubleArray> bx, by;
    bx->SetName("x");
    by->SetName((s.name + " error").c_str());
    auto segment = [&](double x0, double y0, double x1, double y1) {
      bx->InsertNextValue(x0), by->InsertNextValue(y0);
      bx->InsertNextValue(x1), by->InsertNextValue(y1);
    };
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const double e = s.err[i];
      if (!(e > 0) || !std::isfinite(e)) continue;
      segment(s.x[i], s.y[i] - e, s.x[i], s.y[i] + e);
      segment(s.x[i] - cap, s.y[i] - e, s.x[i] + cap, s.y[i] - e);
      segment(s.x[i] - cap, s.y[i] + e, s.x[i] + cap, s.y[i] + e);
    }
    if (bx->GetNumberOfValues() == 0) continue;
    bars->AddColumn(bx);
    bars->AddColumn(by);
    auto* bar = vtkPlotLine::SafeDownCast(chart->AddPlot(vtkChart::LINE));
    bar->SetInputData(bars, 0, 1);
    bar->SetPolyLine(false);
    bar->SetLegendVisibility(false);
    bar->SetColor(c[0], c[1], c[2], 255);
    bar->SetWidth(1.5);
  }
  return chart;
}

void writeChartPng(vtkChartXY* chart, int width, int height, const std::string& png) {
  ensureDisplay();
  const auto lock = lockRendering();
  vtkNew<vtkContextView> view;
  view->GetRenderWindow()->SetOffScreenRendering(1);
  view->GetRenderWindow()->SetSize(width, height);
  view->GetRenderer()->SetBackground(1, 1, 1);
  view->GetScene()->AddItem(chart);
  view->GetRenderWindow()->Render();
  try {
    saveWindowPng(view->GetRenderWindow(), png);
  } catch (...) {
    view->GetScene()->RemoveItem(chart);
    throw;
  }
  view->GetScene()->RemoveItem(chart);
}

void saveWindowPng(vtkRenderWindow* win, const std::string& png) {
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(win);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  // Encoded in memory and written whole (powderbed/output_file.hpp): a full disk or a
  // missing folder gets the system's reason, not VTK's "Ran out of disk space".
  vtkNew<vtkPNGWriter> w;
  w->WriteToMemoryOn();
  w->SetInputConnection(grab->GetOutputPort());
  w->Write();
  vtkUnsignedCharArray* bytes = w->GetResult();
  if (w->GetErrorCode() != 0 || !bytes || bytes->GetNumberOfValues() == 0)
    throw std::runtime_error(png + ": the PNG could not be encoded");
  writeFileAtomically(png, std::string(reinterpret_cast<const char*>(bytes->GetPointer(0)),
                                       static_cast<std::size_t>(bytes->GetNumberOfValues())));
}

}  // namespace powderbed::render
