#pragma once
// Charts with VTK's chart module, rendered offscreen to PNG (written next to their CSV by the callers):
// the selection error curve, blend convergence (Fig. 3 / 5), selected-vs-all bars (Fig. 6 / 14) and the
// per-method random-edit errors (Fig. 15).
#include <filesystem>
#include <string>
#include <vector>

#include "partface/report/drawing.hpp"

namespace partface::viewer {

using report::ChartOptions;  // the chart's data: the report's (lib), drawn here
using report::Series;

// Lines with markers; each series its own x.
void line_chart_png(const std::vector<Series>& series, const ChartOptions& options,
                    const std::filesystem::path& png);

// Grouped bars: one group per category, one bar per series.
void bar_chart_png(const std::vector<std::string>& categories, const std::vector<Series>& series,
                   const ChartOptions& options, const std::filesystem::path& png);

}  // namespace partface::viewer
