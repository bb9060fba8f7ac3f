#pragma once
// The anthropometric layer of a part model: measurement standardisation, correlations, per-part selected
// measurement sets and mapping matrices (§6), and measurement edits (Eq. 9, Eq. 11).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "partface/mapping/mapping.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/model/part_model.hpp"
#include "partface/select/measurement_selection.hpp"

namespace partface::model {
struct AlignedCohort;
}

namespace partface::mapping {

struct AnthropometricModel {
  measure::Landmarks landmarks;
  Standardizer standardizer;                        // over the train faces
  Eigen::MatrixXd correlation;                      // #measurements square, Pearson over the train faces
  std::array<PartMapping, parts::kNumParts> parts;  // selected set and M_d per part
  std::array<select::MeasurementSelection, parts::kNumParts> selection;

  bool empty() const { return correlation.size() == 0; }
};

// All measurements of each face: #measurements by #faces.
Eigen::MatrixXd measure_faces(const std::vector<mesh::Vertices>& faces, const measure::Landmarks& landmarks);

// Part d's prediction data for measurement selection and the Fig. 6 / Fig. 14 experiments.
select::PartPredictionData prediction_data(const model::PartModel& model, int d,
                                           const model::AlignedCohort& data, const Standardizer& standardizer,
                                           const Eigen::MatrixXd& F_train,
                                           const Eigen::MatrixXd& F_validation);

struct AnthropometryOptions {
  bool select = true;  // false: every non-constant measurement for every part
  int threads = 2;
  bool quiet = false;
};

AnthropometricModel fit_anthropometry(const model::PartModel& model, const model::AlignedCohort& data,
                                      const measure::Landmarks& landmarks,
                                      const AnthropometryOptions& options);

// ---- Edits ----

struct MeasurementChange {
  int measurement = 0;
  double value = 0;       // mm for distances, unitless for ratios and indices
  bool relative = false;  // "+3mm": a delta; "52mm": a target value
};

enum class RangePolicy { refuse, clamp };

struct EditRequest {
  std::vector<MeasurementChange> changes;
  std::optional<parts::Part> part;  // local edit of this part (default: the measurement's own part)
  bool global = false;              // every part whose selected set holds the measurement
  bool correlated = false;          // move the other measurements by their correlation (Eq. 11)
  std::vector<int> locks;           // measurements held fixed in a correlated edit
  RangePolicy range = RangePolicy::refuse;
};

struct EditPlan {
  model::PartWeights before, after;  // part weights (selected counts)
  std::vector<int> moved_parts;
  Eigen::VectorXd measured;  // the face's measurements
  Eigen::VectorXd target;    // measured + Δf (for every measurement; correlated edits move others)
  Eigen::VectorXd dz;        // Δz
  std::vector<std::string> warnings;
};

// b: the face's full projection (model::project_face); f: its measurements.
EditPlan plan_edit(const model::PartModel& model, const AnthropometricModel& a, const model::PartWeights& b,
                   const Eigen::VectorXd& f, const EditRequest& request);

// Parses "NB=+3mm", "LL=52mm", "NWRW=-0.1", "FH=120" into a change (throws with the text on error).
MeasurementChange parse_change(const std::string& text);

// A mesh whose every vertex comes from its own part's reconstruction (the parts before blending).
mesh::Vertices composite(const model::PartModel& model, const blend::PartPositions& X);

}  // namespace partface::mapping
