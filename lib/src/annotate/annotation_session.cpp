#include "partface/annotate/annotation_session.hpp"

#include <algorithm>

#include "partface/base/error.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::annotate {

AnnotationSession::AnnotationSession(mesh::Mesh mesh, std::vector<int> labels,
                                     std::optional<measure::Landmarks> landmarks)
    : mesh_(std::move(mesh)), labels_(std::move(labels)) {
  const int n = mesh_.num_vertices();
  if (n == 0) throw Error("annotate: the mesh has no vertex");
  if (labels_.empty()) labels_.assign(static_cast<std::size_t>(n), static_cast<int>(parts::Part::mask));
  if (static_cast<int>(labels_.size()) != n)
    throw Error("annotate: the labels are for " + std::to_string(labels_.size()) +
                " vertices, the mesh has " + std::to_string(n));
  landmark_vertex_.assign(landmark_order().size(), -1);
  if (landmarks) {
    if (landmarks->vertex_count != n) throw Error("annotate: the landmarks are for another vertex count");
    for (const auto& l : landmarks->items) {
      const auto& order = landmark_order();
      const auto it = std::find(order.begin(), order.end(), l.name);
      if (it != order.end() && !l.vertices.empty())
        landmark_vertex_[static_cast<std::size_t>(it - order.begin())] = l.vertices.front();
    }
  }
  // The mirror of a vertex: the vertex nearest its reflection through the plane x = mean x (templates are
  // modelled facing +z, the left-right axis along x), found on the surface by the closest-point tree.
  const double cx = mesh_.V.col(0).mean();
  mesh::Vertices reflected = mesh_.V;
  reflected.col(0) = (2 * cx - mesh_.V.col(0).array()).matrix();
  const mesh::Triangles tri = mesh::triangulate(mesh_.F, mesh_.V);
  const auto at = mesh::closest_surface_points(mesh_.V, tri, reflected);
  mirror_of_.resize(static_cast<std::size_t>(n));
  for (int v = 0; v < n; ++v) {
    const auto& p = at[static_cast<std::size_t>(v)];
    int corner = 0;
    p.bary.maxCoeff(&corner);
    mirror_of_[static_cast<std::size_t>(v)] = tri(p.triangle, corner);
  }
}

const parts::PartMask& AnnotationSession::mask() const {
  if (!mask_) mask_ = parts::make_mask(labels_, mesh_.F, "painted in partface-view --annotate");
  return *mask_;
}

void AnnotationSession::set_radius(double mm) {
  if (!(mm > 0)) throw Error("annotate: the brush radius must be positive");
  radius_ = mm;
}

void AnnotationSession::begin_stroke() {
  if (!stroke_) stroke_ = Step{};
}

void AnnotationSession::paint(int vertex) {
  if (vertex < 0 || vertex >= mesh_.num_vertices()) return;
  const bool own_stroke = !stroke_;
  if (own_stroke) begin_stroke();
  const int label = static_cast<int>(part_);
  const auto paint_around = [&](int centre) {
    const Eigen::RowVector3d c = mesh_.V.row(centre);
    for (int v = 0; v < mesh_.num_vertices(); ++v) {
      if ((mesh_.V.row(v) - c).squaredNorm() > radius_ * radius_) continue;
      auto& l = labels_[static_cast<std::size_t>(v)];
      if (l == label) continue;
      stroke_->labels.emplace_back(v, l);
      l = label;
    }
  };
  paint_around(vertex);
  if (mirror_) paint_around(mirror_of(vertex));
  mask_.reset();
  if (own_stroke) end_stroke();
}

void AnnotationSession::end_stroke() {
  if (!stroke_) return;
  if (!stroke_->labels.empty()) {
    undo_.push_back(std::move(*stroke_));
    redo_.clear();
  }
  stroke_.reset();
}

const std::vector<std::string>& AnnotationSession::landmark_order() const {
  return measure::landmark_names();
}

std::string AnnotationSession::next_landmark() const {
  for (std::size_t k = 0; k < landmark_vertex_.size(); ++k)
    if (landmark_vertex_[k] < 0) return landmark_order()[k];
  return "";
}

void AnnotationSession::place_landmark(const std::string& name, int vertex) {
  const auto& order = landmark_order();
  const auto it = std::find(order.begin(), order.end(), name);
  if (it == order.end()) throw Error("annotate: unknown landmark '" + name + "'");
  if (vertex < 0 || vertex >= mesh_.num_vertices()) throw Error("annotate: vertex out of range");
  auto& slot = landmark_vertex_[static_cast<std::size_t>(it - order.begin())];
  end_stroke();
  undo_.push_back(Step{{}, name, slot});
  redo_.clear();
  slot = vertex;
}

int AnnotationSession::landmark_vertex(const std::string& name) const {
  const auto& order = landmark_order();
  const auto it = std::find(order.begin(), order.end(), name);
  return it == order.end() ? -1 : landmark_vertex_[static_cast<std::size_t>(it - order.begin())];
}

std::vector<std::string> AnnotationSession::missing_landmarks() const {
  std::vector<std::string> out;
  for (std::size_t k = 0; k < landmark_vertex_.size(); ++k)
    if (landmark_vertex_[k] < 0) out.push_back(landmark_order()[k]);
  return out;
}

measure::Landmarks AnnotationSession::landmarks() const {
  measure::Landmarks lm;
  lm.vertex_count = mesh_.num_vertices();
  lm.topology = mesh::topology_fingerprint(mesh_.F);
  for (std::size_t k = 0; k < landmark_vertex_.size(); ++k)
    if (landmark_vertex_[k] >= 0)
      lm.items.push_back(
          {landmark_order()[k], {landmark_vertex_[k]}, "placed in partface-view --annotate", {}});
  return lm;
}

void AnnotationSession::apply_inverse(Step& step) {
  for (auto it = step.labels.rbegin(); it != step.labels.rend(); ++it) {
    auto& l = labels_[static_cast<std::size_t>(it->first)];
    std::swap(l, it->second);  // the step now holds what it undid: applying it again redoes
  }
  if (!step.landmark.empty()) {
    const auto& order = landmark_order();
    auto& slot = landmark_vertex_[static_cast<std::size_t>(
        std::find(order.begin(), order.end(), step.landmark) - order.begin())];
    std::swap(slot, step.landmark_before);
  }
  mask_.reset();
}

bool AnnotationSession::undo() {
  end_stroke();
  if (undo_.empty()) return false;
  Step s = std::move(undo_.back());
  undo_.pop_back();
  apply_inverse(s);
  redo_.push_back(std::move(s));
  return true;
}

bool AnnotationSession::redo() {
  if (redo_.empty()) return false;
  Step s = std::move(redo_.back());
  redo_.pop_back();
  apply_inverse(s);
  undo_.push_back(std::move(s));
  return true;
}

void AnnotationSession::save(const std::filesystem::path& mask_file,
                             const std::filesystem::path& landmarks_file) const {
  for (int d = 0; d < parts::kNumParts; ++d)
    if (std::find(labels_.begin(), labels_.end(), d) == labels_.end())
      throw Error("annotate: part '" + parts::part_names()[d] +
                  "' has no vertex yet; paint it before saving");
  parts::write_mask(mask_file, mask());
  if (landmarks_file.empty()) return;
  const auto missing = missing_landmarks();
  if (!missing.empty()) {
    std::string list;
    for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
    throw Error("annotate: wrote the mask; the landmarks are not saved until every one is placed (missing: " +
                list + ")");
  }
  measure::write_landmarks(landmarks_file, landmarks());
}

}  // namespace partface::annotate
