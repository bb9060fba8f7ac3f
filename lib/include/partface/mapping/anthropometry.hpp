#pragma once
// The anthropometric layer of a part model: measurement standardisation, correlations, per-part selected
// measurement sets and mapping matrices (§6), and measurement edits (Eq. 9, Eq. 11).
#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/model/part_model.hpp"
#include "partface/regression/regression.hpp"
#include "partface/select/measurement_selection.hpp"

namespace partface::model {
struct AlignedCohort;
}

namespace partface::mapping {

using model::AnthropometricModel;  // the model's anthropometric layer (model/morphable_model.hpp)

// All measurements of each face: #measurements by #faces.
Eigen::MatrixXd measure_faces(const std::vector<mesh::Vertices>& faces, const measure::Landmarks& landmarks);

// The most vertices a part's prediction error is evaluated at (model::kMaxErrorPoints).
inline constexpr int kMaxErrorPoints = model::kMaxErrorPoints;

// Part d's prediction data for measurement selection and the Fig. 6 / Fig. 14 experiments; the part error
// weighs its vertices as the model's D_GE does (model::error_weights), on at most max_points of them (0:
// every vertex).
select::PartPredictionData prediction_data(const model::PartModel& model, int d,
                                           const model::AlignedCohort& data,
                                           const regression::Standardizer& standardizer,
                                           const Eigen::MatrixXd& F_train,
                                           const Eigen::MatrixXd& F_validation,
                                           int max_points = kMaxErrorPoints);

// What the measurement selection needs of the aligned faces, none of it depending on the eigenvector
// selection, so that a build can take it first and release the faces (a dense template's largest array):
// every face's measurements, and per part its points (its vertices, or a grid quadrature of a part with more
// than max_points) with their weights in the part's error and every face's positions there.
struct FaceSamples {
  Eigen::MatrixXd F_train, F_validation;  // #measurements by #faces
  struct Part {
    std::vector<int> points;            // vertex indices
    Eigen::VectorXd weights;            // per point, or empty (1 each)
    std::vector<mesh::Vertices> truth;  // train then validation faces, #points by 3
    // The faces sampled from float faces (sample_face's float overload), kept in float (exactly: their
    // values are floats); an empty matrix in truth there. prediction_data widens them.
    std::vector<mesh::FloatVertices> truth32;
  };
  std::array<Part, parts::kNumParts> part;
};
FaceSamples sample_faces(const model::PartModel& model, const model::AlignedCohort& data,
                         const measure::Landmarks& landmarks, int max_points = kMaxErrorPoints);
// The same face by face: the points and weights for `train` + `validation` faces (the positions and
// measurements unset), then each face's (i: the train faces, then the validation faces; distinct faces may
// be sampled from different threads).
FaceSamples sample_points(const model::PartModel& model, int train, int validation,
                          int max_points = kMaxErrorPoints);
void sample_face(FaceSamples& samples, int i, const mesh::Vertices& face,
                 const measure::Landmarks& landmarks);
void sample_face(FaceSamples& samples, int i, const mesh::FloatVertices& face,
                 const measure::Landmarks& landmarks);
// Part d's prediction data from its samples (moved in): the same data as from the faces.
select::PartPredictionData prediction_data(const model::PartModel& model, int d, FaceSamples::Part samples,
                                           const regression::Standardizer& standardizer,
                                           const Eigen::MatrixXd& F_train,
                                           const Eigen::MatrixXd& F_validation);

struct AnthropometryOptions {
  bool select = true;  // false: every non-constant measurement for every part
  int threads = 2;
  bool incremental = true;                 // select::MeasurementSelectionOptions::incremental
  int max_error_points = kMaxErrorPoints;  // prediction_data's max_points
  Reporter report;                         // progress and notes (silent when empty)
};

AnthropometricModel fit_anthropometry(const model::PartModel& model, const model::AlignedCohort& data,
                                      const measure::Landmarks& landmarks,
                                      const AnthropometryOptions& options);
// The same from the faces' samples (sample_faces with options.max_error_points).
AnthropometricModel fit_anthropometry(const model::PartModel& model, FaceSamples samples,
                                      const measure::Landmarks& landmarks,
                                      const AnthropometryOptions& options);

// ---- Edits ----

struct MeasurementChange {
  int measurement = 0;
  double value = 0;       // mm for distances, unitless for ratios and indices
  bool relative = false;  // "+3mm": a delta; "52mm": a target value
};

enum class RangePolicy { refuse, clamp };

// How the measurements that are not edited move (the paper's Eq. 9 holds them all; that asks for a face
// whose nose breadth grows while every nose ratio built on the same landmarks stays put, which the mapping
// can only meet half way).
enum class Coupling {
  dependent,   // default: measurements sharing a landmark with an edited one follow it by the Gaussian
               // conditional mean (Eq. 11 restricted to them); every other measurement is held
  hold,        // Eq. 9 as printed: every other measurement is held (Δf = 0)
  correlated,  // Eq. 11: every other measurement follows by correlation, except the locks
};

struct EditRequest {
  std::vector<MeasurementChange> changes;
  std::optional<parts::Part> part;  // local edit of this part (default: the measurement's own part)
  bool global = false;              // every part whose selected set holds the measurement
  Coupling coupling = Coupling::dependent;
  std::vector<int> locks;  // measurements held fixed (Δf = 0) whatever the coupling
  RangePolicy range = RangePolicy::refuse;
  std::vector<double> scale;  // per change: factor on the Δz fed to the mapping (calibration; empty = 1)
};

struct EditPlan {
  model::PartWeights before, after;  // part weights (selected counts)
  std::vector<int> moved_parts;
  Eigen::VectorXd measured;    // the face's measurements
  Eigen::VectorXd target;      // measured + Δf (for every measurement; coupled measurements move too)
  Eigen::VectorXd dz;          // Δz of the targets
  Eigen::VectorXd dz_applied;  // Δz fed to the mapping (dz unless calibrated)
  std::vector<char> follows;   // #measurements: 1 where the measurement moves with the edit (not fixed)
  std::vector<std::string> warnings;
};

// The measurement side of an edit, shared by every method: targets (range-checked), Δz of every measurement
// under the request's coupling and locks, and the Δz fed to a mapping (scaled when calibrated).
struct MeasurementDelta {
  Eigen::VectorXd target, dz, dz_applied;  // #measurements
  std::vector<char> follows;               // #measurements: moved with the edit, not fixed
  std::vector<std::string> warnings;
};
MeasurementDelta measurement_delta(const AnthropometricModel& a, const Eigen::VectorXd& f,
                                   const EditRequest& request);

// The parts an edit moves: the request's part, every holder (global), or the measurement's own part.
std::vector<int> parts_to_move(const AnthropometricModel& a, const EditRequest& request);

// b: the face's full projection (model::project_face); f: its measurements.
EditPlan plan_edit(const model::PartModel& model, const AnthropometricModel& a, const model::PartWeights& b,
                   const Eigen::VectorXd& f, const EditRequest& request);

// Calibrated edit: the linear mapping reaches only part of a requested change (the measurements it holds
// pull against it), so the Δz fed to the mapping is rescaled per change by the secant rule until the face
// that `face_of` makes from the weights shows the requested change (to `tolerance` of it, or 1e-3 sd).
// face_of: the synthesised parts (composite) or the blended face. Scales stay in [1/4, 4]; a change that
// needs more gets a warning with what it reached.
using FaceOf = std::function<mesh::Vertices(const model::PartWeights&)>;
struct CalibratedEdit {
  EditPlan plan;
  Eigen::VectorXd achieved_before, achieved_after;  // measurements of face_of(before / after)
  int iterations = 0;
};
CalibratedEdit calibrate_edit(const model::PartModel& model, const AnthropometricModel& a,
                              const model::PartWeights& b, const Eigen::VectorXd& f, EditRequest request,
                              const FaceOf& face_of, int max_iterations = 8, double tolerance = 0.005);

// Coupling from its name: "dependent", "hold" or "correlated" (throws on anything else).
Coupling coupling_from_name(const std::string& name);
std::string coupling_name(Coupling coupling);

// True when measurements a and b depend on a common landmark vertex.
bool share_landmarks(int a, int b, const measure::Landmarks& landmarks);

// Parses "NB=+3mm", "LL=52mm", "NWRW=-0.1", "FH=120" into a change (throws with the text on error).
MeasurementChange parse_change(const std::string& text);

// A mesh whose every vertex comes from its own part's reconstruction (the parts before blending).
mesh::Vertices composite(const model::PartModel& model, const model::PartPositions& X);

}  // namespace partface::mapping
