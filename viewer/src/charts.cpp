#include "partface/viewer/charts.hpp"

#include <vtkAxis.h>
#include <vtkChartLegend.h>
#include <vtkChartXY.h>
#include <vtkContextScene.h>
#include <vtkContextView.h>
#include <vtkDoubleArray.h>
#include <vtkPen.h>
#include <vtkPlot.h>
#include <vtkPlotBar.h>
#include <vtkPlotPoints.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>
#include <vtkTable.h>
#include <vtkTextProperty.h>

#include <array>

#include "partface/base/error.hpp"
#include "partface/viewer/scene.hpp"

namespace partface::viewer {
namespace {

// Okabe-Ito, colour-blind safe.
const std::array<std::array<unsigned char, 3>, 7> kPalette = {
    {{0, 114, 178}, {213, 94, 0}, {0, 158, 115}, {204, 121, 167}, {230, 159, 0}, {86, 180, 233}, {0, 0, 0}}};

struct ChartScene {
  vtkSmartPointer<vtkContextView> view;
  vtkSmartPointer<vtkChartXY> chart;
};

ChartScene make_chart(const ChartOptions& o) {
  if (o.width <= 0 || o.height <= 0) throw Error("chart size must be positive");
  require_display();
  ChartScene s;
  s.view = vtkSmartPointer<vtkContextView>::New();
  s.view->GetRenderWindow()->SetOffScreenRendering(1);
  s.view->GetRenderWindow()->SetMultiSamples(8);
  s.view->GetRenderWindow()->SetSize(o.width, o.height);
  s.view->GetRenderer()->SetBackground(1, 1, 1);
  s.chart = vtkSmartPointer<vtkChartXY>::New();
  s.view->GetScene()->AddItem(s.chart);
  s.chart->SetTitle(o.title);
  s.chart->GetTitleProperties()->SetFontSize(18);
  s.chart->GetAxis(vtkAxis::BOTTOM)->SetTitle(o.x_label);
  s.chart->GetAxis(vtkAxis::LEFT)->SetTitle(o.y_label);
  for (int a : {vtkAxis::BOTTOM, vtkAxis::LEFT}) {
    s.chart->GetAxis(a)->GetTitleProperties()->SetFontSize(15);
    s.chart->GetAxis(a)->GetLabelProperties()->SetFontSize(13);
  }
  if (o.log_y) s.chart->GetAxis(vtkAxis::LEFT)->SetLogScale(true);
  s.chart->SetShowLegend(true);
  s.chart->GetLegend()->GetLabelProperties()->SetFontSize(13);
  return s;
}

void write(ChartScene& s, const std::filesystem::path& png) {
  s.view->GetRenderWindow()->Render();
  write_window_png(s.view->GetRenderWindow(), png);
}

vtkSmartPointer<vtkDoubleArray> column(const std::string& name, const std::vector<double>& v) {
  auto a = vtkSmartPointer<vtkDoubleArray>::New();
  a->SetName(name.c_str());
  a->SetNumberOfTuples(static_cast<vtkIdType>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) a->SetValue(static_cast<vtkIdType>(i), v[i]);
  return a;
}

}  // namespace

void line_chart_png(const std::vector<Series>& series, const ChartOptions& o,
                    const std::filesystem::path& png) {
  if (series.empty()) throw Error("chart '" + o.title + "': no data");
  ChartScene s = make_chart(o);
  std::vector<vtkSmartPointer<vtkTable>> tables;
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& sr = series[k];
    if (sr.x.size() != sr.y.size() || sr.x.empty())
      throw Error("chart '" + o.title + "': series '" + sr.name + "' is empty or ragged");
    auto t = vtkSmartPointer<vtkTable>::New();
    t->AddColumn(column("x", sr.x));
    t->AddColumn(column(sr.name, sr.y));
    vtkPlot* line = s.chart->AddPlot(vtkChart::LINE);
    line->SetInputData(t, 0, 1);
    const auto& c = kPalette[k % kPalette.size()];
    line->SetColor(c[0], c[1], c[2], 255);
    line->SetWidth(2.5);
    if (auto* pts = vtkPlotPoints::SafeDownCast(line)) pts->SetMarkerStyle(vtkPlotPoints::CIRCLE);
    tables.push_back(t);
  }
  write(s, png);
}

void bar_chart_png(const std::vector<std::string>& categories, const std::vector<Series>& series,
                   const ChartOptions& o, const std::filesystem::path& png) {
  if (categories.empty() || series.empty()) throw Error("chart '" + o.title + "': no data");
  ChartScene s = make_chart(o);
  auto t = vtkSmartPointer<vtkTable>::New();
  std::vector<double> x(categories.size());
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<double>(i + 1);
  t->AddColumn(column("x", x));
  for (const auto& sr : series) {
    if (sr.y.size() != categories.size())
      throw Error("chart '" + o.title + "': series '" + sr.name + "' needs one value per category");
    t->AddColumn(column(sr.name, sr.y));
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    vtkPlot* bar = s.chart->AddPlot(vtkChart::BAR);
    bar->SetInputData(t, 0, static_cast<vtkIdType>(k + 1));
    const auto& c = kPalette[k % kPalette.size()];
    bar->SetColor(c[0], c[1], c[2], 255);
  }
  auto pos = column("pos", x);
  auto labels = vtkSmartPointer<vtkStringArray>::New();
  for (const auto& cat : categories) labels->InsertNextValue(cat);
  vtkAxis* bottom = s.chart->GetAxis(vtkAxis::BOTTOM);
  bottom->SetCustomTickPositions(pos, labels);
  bottom->SetBehavior(vtkAxis::FIXED);
  bottom->SetRange(0.4, static_cast<double>(categories.size()) + 0.6);
  s.chart->SetBarWidthFraction(0.8f);
  s.chart->GetAxis(vtkAxis::LEFT)->SetMinimum(0.0);
  write(s, png);
}

}  // namespace partface::viewer
