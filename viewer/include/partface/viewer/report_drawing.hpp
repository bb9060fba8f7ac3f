#pragma once
// The report's pictures (report::Drawing) drawn with VTK: charts (charts.hpp), the parts picture and label
// maps (part_figure.hpp), the locality figures and the faces, shaded (paper_figures.hpp).
#include "partface/report/drawing.hpp"

namespace partface::viewer {

report::Drawing report_drawing();

}  // namespace partface::viewer
