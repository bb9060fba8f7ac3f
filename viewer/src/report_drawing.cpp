#include "partface/viewer/report_drawing.hpp"

#include "partface/viewer/charts.hpp"
#include "partface/viewer/paper_figures.hpp"
#include "partface/viewer/part_figure.hpp"

namespace partface::viewer {

report::Drawing report_drawing() {
  report::Drawing d;
  d.line_chart = line_chart_png;
  d.bar_chart = bar_chart_png;
  d.labels = [](const mesh::Mesh& m, const std::vector<int>& labels, const std::string& title, int width,
                int height, const std::filesystem::path& png) {
    render_labels_png(m, labels, title, width, height, png);
  };
  d.parts = [](const model::MorphableModel& file, const std::filesystem::path& png) {
    render_parts_png(file.model.reference, file.model.mask, &file.anthropometry.landmarks, 1200, 700, png);
  };
  d.locality = [](const experiments::Context& ctx, const experiments::Methods& methods,
                  const report::LocalityFigureRequest& r) {
    LocalityFigureOptions lo;
    lo.edit = r.edit;
    lo.out = r.png.string();
    lo.width = r.width;
    lo.height = r.height;
    ColorRange range;
    range.max = r.range_mm;
    range.locked = true;
    lo.range = range;
    lo.closeups = true;
    lo.crease_range = r.crease_range_deg;
    return write_locality_figure(ctx, methods, lo).rows;
  };
  d.faces = [](const experiments::Context& ctx, const std::string& kind, const std::filesystem::path& png,
               unsigned seed) {
    const auto f = write_face_figure(ctx, kind, png, seed);
    return report::FaceFigureTable{f.header, f.rows};
  };
  return d;
}

}  // namespace partface::viewer
