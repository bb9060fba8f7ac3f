#pragma once
// The one edit path: align a face to the model, turn a measurement request into targets
// (mapping::measurement_delta: range checks, coupling, locks), move the home parts, and report what the
// written mesh shows. The CLI, the viewer's edit session, the experiments and the figures all call it.
//
// Two modes:
// - local (default): only the home parts of the edited measurements and their transition rings move
//   (landmarks on other parts are anchors: they stay where they are). The
//   displacement of a part is its PCA change (Eq. 1) on its core; on the rings it is the local Laplacian
//   blend of that change (Eq. 5 applied to the displacement, as least squares over every Laplacian row the
//   rings reach: target sum_d w_d L dX_d over the moved parts, the unmoved parts contributing 0), with the
//   core and everything outside the rings as the Dirichlet boundary. The part weights start at the mapping's
//   change (Eq. 9/11) and are corrected by Gauss-Newton with the smallest change in each part's Mahalanobis
//   norm until the *written* mesh shows every target and every lock (edit/closed_loop.hpp). The written mesh
//   is the input face plus that displacement, so a scan keeps its own detail and every vertex outside the
//   zone is bit-for-bit the input. Edits on separate home parts are solved apart and composed: each moved
//   part's core moves as its own edits alone move it, and only the rings where moved parts meet are solved
//   together (the mask's core yields to the rings of the parts blended into it).
// - paper: the paper's pipeline as printed: Δb = M_d [Δz; 0] (Eq. 9, Eq. 11 by coupling), optionally
//   calibrated, then the full blend of §5; the written mesh is the model's blended reconstruction.
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "partface/blend/fast_blender.hpp"
#include "partface/edit/closed_loop.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/model/model_file.hpp"
#include "partface/model/part_model.hpp"

namespace partface::edit {

enum class Mode { local, paper };
Mode mode_from_name(const std::string& name);  // "local" or "paper"; throws otherwise
std::string mode_name(Mode mode);

// Paper mode only: rescale the mapped Δz by the secant rule until the synthesised parts (parts) or the
// blended face (blended) show the change; none is Eq. 9 as printed.
enum class Calibration { none, parts, blended };
Calibration calibration_from_name(const std::string& name);  // "none", "parts", "blended"
std::string calibration_name(Calibration c);

struct EditOptions {
  Mode mode = Mode::local;
  Calibration calibration = Calibration::none;
  // false: crease_deg and crease_vertex stay 0 and -1 (a caller that measures the crease its own way skips
  // a pass over every moved edge of both embeddings).
  bool crease = true;
};

// The home parts of measurements (measure::MeasurementDef::home: what they measure, whatever the template),
// as part indices, sorted. A default local edit moves these and locality is measured against them.
std::vector<int> home_parts(const std::vector<int>& measurements);
// The parts holding one of the measurements' landmark vertices on a template (sorted).
std::vector<int> landmark_parts(const parts::PartMask& mask, const measure::Landmarks& landmarks,
                                const std::vector<int>& measurements);
// #V flags: a vertex where one of `parts` has beta > 0 (the parts and their transition rings 1-3).
std::vector<char> part_zone(const parts::PartMask& mask, const std::vector<int>& parts);
// The zone locality is measured against, for every method and mode: the home parts of the edited
// measurements and their transition rings.
std::vector<char> home_zone(const parts::PartMask& mask, const std::vector<int>& measurements);

// What else an edit moved (the readout's "what else moved"): the largest changes among the measurements
// that were not edited, by size in train standard deviations, and where the largest displacement is.
struct OtherChange {
  int measurement = 0;
  double change = 0;  // its unit
  double sds = 0;     // |change| / its train standard deviation
};
struct SideEffects {
  std::vector<OtherChange> largest;  // at most `count`, largest first; only those that changed
  int vertex = -1;                   // of the largest displacement (-1: nothing moved)
  int part = -1;                     // its part label
  double mm = 0;                     // its size
};
// before, after: #measurements on the unedited and the edited face; sd: #measurements (a zero sd is a
// constant measurement, left out); displacement: #V (mm).
SideEffects side_effects(const Eigen::VectorXd& before, const Eigen::VectorXd& after,
                         const Eigen::VectorXd& sd, const std::vector<int>& edited,
                         const Eigen::VectorXd& displacement, const parts::PartMask& mask, int count = 3);
// One line: "what else moved: PW +0.41 mm (0.38 sd), ...; largest displacement 2.10 mm on the nose".
std::string side_effects_text(const SideEffects& side);

// What the edit did and what the written mesh shows. Positions are in the model's frame except `written`.
struct EditResult {
  Mode mode = Mode::local;
  mesh::Vertices before, after;  // #V by 3: the unedited face (local: the input; paper: its reconstruction)
                                 // and the edited one
  mesh::Vertices written;        // #V by 3, the input's frame: what `partface edit --out` writes
  Eigen::VectorXd displacement;  // #V, |after - before| in mm
  std::vector<int> edited;       // the edited measurements (request order)
  std::vector<int> moved_parts, home;  // home: the edited measurements' home parts
  std::vector<char> zone;    // #V: the home parts and their rings (where locality is measured against)
  Eigen::VectorXd measured;  // #measurements on the input face
  Eigen::VectorXd target;    // #measurements: the mapping's targets (coupled measurements follow)
  Eigen::VectorXd shown_before, shown_after;            // #measurements on `before` and `after`
  double max_mm = 0, max_outside_mm = 0, locality = 0;  // locality: share of the summed displacement outside
  double crease_deg = 0;   // largest change of a dihedral angle over the mesh's edges (degrees)
  int crease_vertex = -1;  // a vertex of the edge where it is largest (-1: nothing moved)
  double mahalanobis = 0;  // local: ||Δb / sd|| over the moved parts' weights
  int iterations = 0;
  bool reached = true;         // every edited measurement within the acceptance tolerance on the written mesh
  std::vector<int> unreached;  // the edited measurements that are not (request order)
  SideEffects side;            // what else moved
  std::vector<std::string> warnings;

  // Change shown on the written mesh for measurement m (after minus before).
  double shown_change(int m) const { return shown_after(m) - shown_before(m); }
  double requested_change(int m) const { return target(m) - measured(m); }
};

// Precompute once per model, edit many: owns the blender, the fast blender (paper mode) and, per set of
// moved parts (built on first use, thread-safe), the factored local Laplacian and the displacement field of
// every eigenvector of the moved parts on their zone. It shares ownership of the model and anthropometry.
class FaceEditor {
 public:
  FaceEditor(std::shared_ptr<const model::PartModel> model,
             std::shared_ptr<const mapping::AnthropometricModel> anthropometry,
             const blend::BlendOptions& blend = {});
  // The model, anthropometry and blend settings of a built model file.
  explicit FaceEditor(const std::shared_ptr<const model::MorphableModel>& file);
  ~FaceEditor();
  FaceEditor(const FaceEditor&) = delete;
  FaceEditor& operator=(const FaceEditor&) = delete;

  // face: #V by 3 in any rigid frame (it is aligned to the model first; `written` is back in that frame).
  // Throws partface::Error for a request the model cannot serve (unknown part, a part that cannot move the
  // measurement, range).
  EditResult edit(const mesh::Vertices& face, const mapping::EditRequest& request,
                  const EditOptions& options = {}) const;
  // edit() for each request on one face, the same results bit for bit: the face is aligned and measured
  // once, and in local mode the edits that move one set read its displacement fields in one pass.
  std::vector<EditResult> edit_many(const mesh::Vertices& face,
                                    const std::vector<mapping::EditRequest>& requests,
                                    const EditOptions& options = {}) const;

  // The parts an edit moves in `mode`. Local: the home parts of the edited measurements; request.part
  // alone (any part among a measurement's home parts, the parts holding its landmarks and those whose
  // selected set holds it: the paper's local mode); with request.global the home parts, the landmarks' parts
  // and every part whose selected set holds the measurement. Paper: as in §6.
  std::vector<int> moved_parts(const mapping::EditRequest& request, Mode mode) const;
  // The parts request.part may name for measurement m (sorted), as above.
  std::vector<int> part_choices(int measurement) const;
  // For measurement m that `result` (this request's edit of `face`) did not reach: the parts that reach it
  // alone on this face (request.part values among part_choices(m) not moved already, sorted), and when none
  // does, whether the global edit reaches it (asked only when the request was not global). Each is an edit
  // of m's change alone.
  struct Reaching {
    std::vector<int> parts;
    bool global = false;
  };
  Reaching what_reaches(const mesh::Vertices& face, const mapping::EditRequest& request, int m,
                        const EditResult& result, const EditOptions& options = {}) const;
  // The independent solves of a local edit: its changes grouped so that two changes whose moved parts
  // overlap are solved together (request-change indices per group, and the group's moved parts). Edits on
  // separate parts compose: each part's core moves as its own edits alone move it.
  struct EditGroup {
    std::vector<int> parts;
    std::vector<std::size_t> changes;
  };
  std::vector<EditGroup> edit_groups(const mapping::EditRequest& request) const;

  const model::PartModel& model() const { return model_; }
  const mapping::AnthropometricModel& anthropometry() const { return anth_; }
  const blend::FastBlender& fast_blender() const { return *fast_; }
  const blend::BlendOptions& blend_options() const { return blend_; }
  const mesh::InteriorEdges& edges() const { return edges_; }
  const LandmarkFrame& frame() const { return frame_; }

 private:
  struct MovedSet;
  // The moved set of `parts`, made once per set of parts (threads asking for one being made wait for it).
  const MovedSet& moved_set(const std::vector<int>& parts) const;
  std::shared_ptr<const MovedSet> make_moved_set(const std::vector<int>& parts) const;
  // A local edit's closed-loop solve: its set and the eigenvector weights x (k) of the set's fields.
  struct LocalSolve {
    const MovedSet* set = nullptr;
    Eigen::VectorXd x;
  };
  LocalSolve solve_local(const mesh::Vertices& aligned, const mapping::EditRequest& request,
                         EditResult& r) const;
  // What the written mesh shows: written, the measurements shown, displacement, locality, crease, warnings.
  void finish(const mesh::Vertices& face, const mesh::Rigid& to_model, const EditOptions& options,
              EditResult& r) const;
  void edit_paper(const mesh::Vertices& aligned, const mapping::EditRequest& request, Calibration c,
                  EditResult& r) const;

  std::shared_ptr<const model::PartModel> model_ptr_;
  std::shared_ptr<const mapping::AnthropometricModel> anth_ptr_;
  const model::PartModel& model_;             // *model_ptr_
  const mapping::AnthropometricModel& anth_;  // *anth_ptr_
  blend::BlendOptions blend_;
  // model::alignment_weights(model_), computed once: each edit aligns its face with them.
  Eigen::VectorXd alignment_weights_;
  std::unique_ptr<blend::Blender> blender_;
  std::unique_ptr<blend::FastBlender> fast_;
  mesh::InteriorEdges edges_;
  LandmarkFrame frame_;
  struct SetSlot {
    std::once_flag made;
    std::shared_ptr<const MovedSet> set;
  };
  mutable std::mutex mutex_;                              // guards sets_ (not the slots' making)
  mutable std::map<int, std::shared_ptr<SetSlot>> sets_;  // key: bit mask of the moved parts
};

// The locality readout of a displacement field against a zone: largest displacement, largest outside the
// zone, share of the summed displacement outside it (lib/README.md §10 locality score).
struct Locality {
  double max_mm = 0, max_outside_mm = 0, share_outside = 0;
};
Locality locality_of(const Eigen::VectorXd& displacement, const std::vector<char>& zone);

}  // namespace partface::edit
