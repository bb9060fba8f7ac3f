#pragma once
// The state behind partface-view, without any VTK: one face, the measurement deltas the user has set, the
// edit mode, undo/redo (one drag = one step) and presets. Each change re-runs the one edit path
// (edit::FaceEditor: the local edit by default, the paper's pipeline on request) and keeps the displacement
// from the unedited face, each edit's requested and achieved change, and the locality readout. An edit
// moves the home parts of its measurement: selecting a part changes the slider page, never an edit.
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "partface/baselines/face_model.hpp"
#include "partface/model/model_file.hpp"

namespace partface::viewer {

inline constexpr int kPresetVersion = 1;

struct EditSettings {
  std::map<int, double> deltas;          // measurement -> change (its unit), relative to the face
  parts::Part part = parts::Part::nose;  // the selected part: which slider page is shown
  bool global = false;                   // also move every part whose selected set holds the measurement
  mapping::Coupling coupling = mapping::Coupling::dependent;
  edit::Mode mode = edit::Mode::local;  // local edit (default) or the paper's pipeline
  bool calibrate = false;               // paper mode: rescale until the synthesised parts show the change
  std::string method = "ours";          // "ours" or a baseline name (see EditSession::methods)
  bool operator==(const EditSettings& o) const {
    return deltas == o.deltas && part == o.part && global == o.global && coupling == o.coupling &&
           mode == o.mode && calibrate == o.calibrate && method == o.method;
  }
};

// One edit as the readout lists it: the measurement, its requested and its achieved change (its unit), and
// whether the achieved change is within the acceptance tolerance (edit::acceptance_tolerance).
struct EditReadout {
  int measurement = 0;
  double requested = 0, achieved = 0;
  bool reached = true;
};

class EditSession {
 public:
  // The session shares ownership of `file`. face: #V by 3 in its own frame (aligned to the model here; the
  // mean when empty).
  EditSession(std::shared_ptr<const model::MorphableModel> file, const mesh::Vertices& face);
  ~EditSession();

  // Baselines the method switch can choose (built by the caller, e.g. experiments::build_methods).
  void add_method(std::unique_ptr<baselines::FaceModel> model);
  std::vector<std::string> methods() const;  // "ours" first

  const EditSettings& settings() const { return settings_; }
  // Changes the settings and recomputes. push_undo = false while a drag is in progress (the drag's start is
  // pushed once by begin_step()).
  void set(const EditSettings& s, bool push_undo = true);
  void set_delta(int measurement, double value, bool push_undo = true);
  void begin_step();  // remember the current settings as one undo step
  bool undo();
  bool redo();
  void reset_delta(int measurement);
  void reset_all();

  const mesh::Vertices& unedited() const { return unedited_; }  // #V by 3: the method's reconstruction
  const mesh::Vertices& edited() const { return edited_; }
  const Eigen::VectorXd& displacement() const { return displacement_; }  // #V, mm
  double locality() const { return locality_; }  // share outside the home parts and their rings
  double max_outside_mm() const { return max_outside_; }
  double crease_deg() const { return crease_; }  // largest dihedral-angle change (degrees)
  const std::vector<EditReadout>& readout() const { return readout_; }  // every edit, in measurement order
  // What else moved: the largest changes of the measurements not edited, where the largest displacement is.
  const edit::SideEffects& side_effects() const { return side_; }
  // The edited face in the input's own frame: what `partface edit` writes for the same request (ours: the
  // input plus the edit in local mode, the reconstruction in paper mode; a baseline: its reconstruction).
  mesh::Vertices written() const;
  double last_seconds() const { return last_seconds_; }  // time of the last recompute (plan + blend)
  const std::vector<std::string>& warnings() const { return warnings_; }
  const Eigen::VectorXd& measured() const { return measured_; }  // the face's measurements
  const model::MorphableModel& file() const { return file_; }

  // Presets: {"format": "partface-preset", "version": 1, "model": {...identity...}, "deltas": {"NB": 3},
  //           "part": "nose", "global": false, "coupling": "dependent", "mode": "local", "calibrate": false,
  //           "method": "ours"} ("mode" absent: local)
  nlohmann::json preset() const;
  void load_preset(const nlohmann::json& j);  // throws partface::Error (other model, version, names)
  void save_preset(const std::filesystem::path& file) const;
  void load_preset(const std::filesystem::path& file);

  // The measurements a slider panel offers for the selected part: those whose home it is first (those at
  // home on it alone before those with a second home part), then the rest of its selected set; `owned`
  // (when given) is the count of the ones at home on it.
  std::vector<int> part_measurements(std::size_t* owned = nullptr) const;
  // The edit path behind "ours" (for writing exactly what `partface edit` writes).
  const edit::FaceEditor& editor() const { return *editor_; }

 private:
  void recompute();
  nlohmann::json model_identity() const;
  std::shared_ptr<const model::MorphableModel> file_ptr_;
  const model::MorphableModel& file_;  // *file_ptr_
  std::unique_ptr<edit::FaceEditor> editor_;
  mesh::Vertices face_input_;  // as given
  mesh::Rigid to_model_;       // input frame -> model frame
  mesh::Vertices face_;        // aligned to the model
  Eigen::VectorXd measured_;
  model::PartWeights b_;
  std::vector<std::unique_ptr<baselines::FaceModel>> baselines_;
  EditSettings settings_;
  std::vector<EditSettings> undo_, redo_;
  mesh::Vertices unedited_, edited_;
  std::string unedited_method_;  // the method unedited_ belongs to
  Eigen::VectorXd displacement_;
  double locality_ = 0, max_outside_ = 0, last_seconds_ = 0, crease_ = 0;
  std::vector<EditReadout> readout_;
  edit::SideEffects side_;
  edit::EditResult last_;
  std::vector<std::string> warnings_;
};

}  // namespace partface::viewer
