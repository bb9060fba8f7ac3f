#pragma once
// What the report asks to be drawn: charts from numbers, pictures of the model's meshes. The library never
// draws (it never includes VTK): the viewer layer fills a Drawing with its renderers
// (viewer/report_drawing.hpp), and the report refuses a Drawing with a renderer missing.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "partface/experiments/comparison.hpp"
#include "partface/model/morphable_model.hpp"

namespace partface::report {

struct Series {
  std::string name;
  std::vector<double> x, y;  // bar charts use only y (one value per category)
};

struct ChartOptions {
  std::string title, x_label, y_label;
  int width = 900, height = 540;
  bool log_y = false;
};

// The locality comparison figure of one edit (Fig. 9-12 layout) and its close-up, on the context's face
// nearest the mean, in one colour range from 0 to range_mm.
struct LocalityFigureRequest {
  std::string edit;  // "LL=+5mm"
  std::filesystem::path png;
  int width = 2400, height = 620;
  double range_mm = 0;
  double crease_range_deg = 30;  // top of the close-up's crease colour bar
};

// A figure of faces, shaded, and the numbers behind it as a table.
struct FaceFigureTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

struct Drawing {
  // Lines with markers, each series its own x.
  std::function<void(const std::vector<Series>&, const ChartOptions&, const std::filesystem::path&)>
      line_chart;
  // Grouped bars: one group per category, one bar per series.
  std::function<void(const std::vector<std::string>& categories, const std::vector<Series>&,
                     const ChartOptions&, const std::filesystem::path&)>
      bar_chart;
  // A label per vertex on the reference mesh, coloured.
  std::function<void(const mesh::Mesh&, const std::vector<int>& labels, const std::string& title, int width,
                     int height, const std::filesystem::path&)>
      labels;
  // The model's parts, rings and landmarks.
  std::function<void(const model::MorphableModel&, const std::filesystem::path&)> parts;
  // The locality figure (PNG, state JSON beside it, and <stem>_closeup.png/.json); returns its rows.
  std::function<std::vector<experiments::LocalityRow>(
      const experiments::Context&, const experiments::Methods&, const LocalityFigureRequest&)>
      locality;
  // The figures of faces, shaded: kind "generated-parts", "all-measurements" or "random-faces".
  std::function<FaceFigureTable(const experiments::Context&, const std::string& kind,
                                const std::filesystem::path& png, unsigned seed)>
      faces;
};

}  // namespace partface::report
