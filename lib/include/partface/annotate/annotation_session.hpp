#pragma once
// The state behind the annotation window (partface-view --annotate): part labels painted with a brush
// (optionally mirrored across the template's symmetry plane), landmarks placed one by one from the guided
// list of Farkas names, undo and redo, and the files saved. VTK-free, so it is tested without a window.
#include <optional>
#include <string>
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/mesh/mesh.hpp"
#include "partface/parts/mask.hpp"

namespace partface::annotate {

class AnnotationSession {
 public:
  // mesh in mm. labels: #V parts to start from (empty: every vertex mask); landmarks: those already placed
  // (vertex_count must be the mesh's; may be incomplete).
  explicit AnnotationSession(mesh::Mesh mesh, std::vector<int> labels = {},
                             std::optional<measure::Landmarks> landmarks = std::nullopt);

  const mesh::Mesh& mesh() const { return mesh_; }
  const std::vector<int>& labels() const { return labels_; }
  // The mask the labels make (rings, blend region, fixed zone), recomputed after a change.
  const parts::PartMask& mask() const;

  // Brush: the part painted, its radius (mm, Euclidean around the vertex under the mouse), mirroring.
  void set_part(parts::Part part) { part_ = part; }
  parts::Part part() const { return part_; }
  void set_radius(double mm);
  double radius() const { return radius_; }
  void set_mirror(bool on) { mirror_ = on; }
  bool mirror() const { return mirror_; }
  int mirror_of(int vertex) const { return mirror_of_[static_cast<std::size_t>(vertex)]; }

  // A stroke: every paint() between begin and end is one undo step.
  void begin_stroke();
  void paint(int vertex);
  void end_stroke();

  // Landmarks in the guided order of measure::landmark_names().
  const std::vector<std::string>& landmark_order() const;
  std::string next_landmark() const;                         // the first one not placed, "" when every one is
  void place_landmark(const std::string& name, int vertex);  // one undo step
  int landmark_vertex(const std::string& name) const;        // -1 when not placed
  std::vector<std::string> missing_landmarks() const;
  measure::Landmarks landmarks() const;  // the placed ones (vertex_count and topology set)

  bool undo();
  bool redo();

  // Writes the mask and, when every landmark is placed, the landmarks (nothing is written when a part has no
  // vertex; an incomplete landmark set is named in the throw after the mask is written, unless `landmarks`
  // is empty).
  void save(const std::filesystem::path& mask_file, const std::filesystem::path& landmarks_file) const;

 private:
  struct Step {
    std::vector<std::pair<int, int>> labels;  // vertex, label before
    std::string landmark;                     // "" or the landmark changed
    int landmark_before = -1;
  };
  void apply_inverse(Step& step);  // restores the state before `step`; turns it into its own inverse

  mesh::Mesh mesh_;
  std::vector<int> labels_;
  std::vector<int> landmark_vertex_;  // per name of landmark_order(), -1 when not placed
  std::vector<int> mirror_of_;
  parts::Part part_ = parts::Part::nose;
  double radius_ = 5.0;
  bool mirror_ = false;
  std::optional<Step> stroke_;
  std::vector<Step> undo_, redo_;
  mutable std::optional<parts::PartMask> mask_;
};

}  // namespace partface::annotate
