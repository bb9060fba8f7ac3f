#pragma once
// Charts with VTK's chart module, rendered offscreen to PNG (written next to their CSV by the callers):
// the selection error curve, blend convergence (Fig. 3 / 5), selected-vs-all bars (Fig. 6 / 14) and the
// per-method random-edit errors (Fig. 15).
#include <filesystem>
#include <string>
#include <vector>

namespace partface::viewer {

struct Series {
  std::string name;
  std::vector<double> x, y;  // bar charts use only y (one value per category)
};

struct ChartOptions {
  std::string title, x_label, y_label;
  int width = 900, height = 540;
  bool log_y = false;
};

// Lines with markers; each series its own x.
void line_chart_png(const std::vector<Series>& series, const ChartOptions& options,
                    const std::filesystem::path& png);

// Grouped bars: one group per category, one bar per series.
void bar_chart_png(const std::vector<std::string>& categories, const std::vector<Series>& series,
                   const ChartOptions& options, const std::filesystem::path& png);

}  // namespace partface::viewer
