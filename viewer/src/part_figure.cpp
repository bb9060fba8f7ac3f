#include "partface/viewer/part_figure.hpp"

#include <vtkRenderer.h>

#include <cmath>

#include "partface/annotate/from_files.hpp"
#include "partface/viewer/scene.hpp"

namespace partface::viewer {

const std::array<Eigen::Vector3d, parts::kNumParts>& part_colors() {
  // The label palette (Okabe-Ito, colour-blind safe; light grey for the mask), so a screenshot of the parts
  // is also a PLY label file's colours.
  static const std::array<Eigen::Vector3d, parts::kNumParts> c = [] {
    std::array<Eigen::Vector3d, parts::kNumParts> out;
    for (int d = 0; d < parts::kNumParts; ++d)
      for (int k = 0; k < 3; ++k)
        out[static_cast<std::size_t>(d)](k) =
            annotate::label_palette()[static_cast<std::size_t>(d)][static_cast<std::size_t>(k)] / 255.0;
    return out;
  }();
  return c;
}

Eigen::MatrixXd part_vertex_colors(const parts::PartMask& mask, bool show_fixed_zone) {
  const auto& W = mask.zones.weights;
  Eigen::MatrixXd rgb = Eigen::MatrixXd::Zero(W.rows(), 3);
  for (int d = 0; d < parts::kNumParts; ++d) rgb += W.col(d) * part_colors()[d].transpose();
  if (show_fixed_zone)
    for (int v : mask.zones.fixed_zone) rgb.row(v) << 0.0, 0.45, 0.70;  // blue, as the paper's Fig. 2
  return rgb;
}

void render_parts_png(const mesh::Mesh& m, const parts::PartMask& mask, const measure::Landmarks* landmarks,
                      int width, int height, const std::filesystem::path& png) {
  MeshView view = make_mesh_view(m);
  set_vertex_colors(view, part_vertex_colors(mask));
  vtkSmartPointer<vtkActor> dots;
  if (landmarks) {
    Eigen::MatrixXd P(static_cast<Eigen::Index>(landmarks->items.size()), 3);
    for (std::size_t k = 0; k < landmarks->items.size(); ++k)
      P.row(static_cast<Eigen::Index>(k)) = landmarks->position(m.V, landmarks->items[k].name).transpose();
    dots = make_points_actor(P, 1.2, Eigen::Vector3d(0.85, 0.1, 0.1));
  }
  std::vector<Panel> panels;
  const std::array<CameraView, 2> views = {CameraView::front, CameraView::side};
  for (std::size_t k = 0; k < views.size(); ++k) {
    Panel p;
    p.renderer = vtkSmartPointer<vtkRenderer>::New();
    p.renderer->SetBackground(1, 1, 1);
    p.renderer->AddActor(view.actor);
    if (dots) p.renderer->AddActor(dots);
    set_camera(p.renderer, views[k], 1.35);
    p.viewport = {0.5 * static_cast<double>(k), 0.0, 0.5 * static_cast<double>(k + 1), 1.0};
    if (k == 0) {
      double y = 0.95;
      for (int d = 0; d < parts::kNumParts; ++d, y -= 0.04) {
        add_text(p.renderer, parts::part_name(static_cast<parts::Part>(d)), 0.02, y, 16,
                 part_colors()[d] * 0.8);
      }
      add_text(p.renderer, "fixed zone", 0.02, y, 16, Eigen::Vector3d(0.0, 0.45, 0.70));
      add_text(p.renderer, "rings 1-3 shaded by beta; dots: landmarks", 0.02, 0.02, 14);
    }
    panels.push_back(p);
  }
  render_png(panels, width, height, png);
}

void render_labels_png(const mesh::Mesh& m, const std::vector<int>& labels, const std::string& title,
                       int width, int height, const std::filesystem::path& png) {
  Eigen::MatrixXd rgb(m.num_vertices(), 3);
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double h = std::fmod(0.618033988749895 * labels[static_cast<std::size_t>(v)], 1.0) * 6.0;
    const double x = 1 - std::abs(std::fmod(h, 2.0) - 1);
    const Eigen::Vector3d c = h < 1   ? Eigen::Vector3d(1, x, 0)
                              : h < 2 ? Eigen::Vector3d(x, 1, 0)
                              : h < 3 ? Eigen::Vector3d(0, 1, x)
                              : h < 4 ? Eigen::Vector3d(0, x, 1)
                              : h < 5 ? Eigen::Vector3d(x, 0, 1)
                                      : Eigen::Vector3d(1, 0, x);
    rgb.row(v) = (0.25 + 0.7 * c.array()).matrix().transpose();
  }
  MeshView view = make_mesh_view(m);
  set_vertex_colors(view, rgb);
  std::vector<Panel> panels;
  const std::array<CameraView, 2> views = {CameraView::front, CameraView::side};
  for (std::size_t k = 0; k < views.size(); ++k) {
    Panel p;
    p.renderer = vtkSmartPointer<vtkRenderer>::New();
    p.renderer->SetBackground(1, 1, 1);
    p.renderer->AddActor(view.actor);
    set_camera(p.renderer, views[k], 1.3);
    p.viewport = {0.5 * static_cast<double>(k), 0.0, 0.5 * static_cast<double>(k + 1), 1.0};
    if (k == 0) add_text(p.renderer, title, 0.03, 0.93, 18);
    panels.push_back(p);
  }
  render_png(panels, width, height, png);
}

}  // namespace partface::viewer
