#pragma once
// The comparison experiments of lib/README.md §10 run through the one FaceModel interface: Fig. 15 random
// edits, Fig. 9-12 locality of single-measurement edits, Fig. 16 nose height before and after blending.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/experiments/context.hpp"
#include "partface/mapping/anthropometry.hpp"

namespace partface::experiments {

// ---- Fig. 15: random edits ----
struct RandomEditOptions {
  baselines::Protocol protocol = baselines::Protocol::open_loop;
  std::vector<std::string> methods;  // the methods to run (empty: every method built)
  int count = 1000;
  std::uint64_t seed = 1;
  mapping::Coupling coupling = mapping::Coupling::dependent;
  int threads = 2;
  Reporter report;  // progress and notes (silent when empty)
};

struct RandomEditRow {
  int face = 0, other = 0, measurement = 0;  // train face i, the face j whose value is the target, m
  double original = 0, target = 0;           // m on face i (measured), m on face j
  std::vector<double> start, achieved;       // per method: m on the unedited / edited face
  // Per method, what the edit cost: share and maximum of the displacement outside the home parts and
  // their rings, the crease measure (largest dihedral-angle change, degrees), the largest displacement.
  std::vector<double> share_outside, max_outside_mm, crease_deg, max_mm;
  std::vector<char> converged;
};

struct RandomEditSummary {
  std::string method;
  double mean_change_error = 0, median_change_error = 0;  // |achieved change - prescribed change|, % range
  double mean_value_error = 0, median_value_error = 0;    // |achieved value - target|, % of range
  double reached = 0;  // share of edits within the acceptance tolerance (max(1%, 0.02 mm); 1% for ratios)
  double mean_share_outside = 0, mean_max_outside_mm = 0, max_max_outside_mm = 0;
  double mean_crease_deg = 0, median_crease_deg = 0, mean_max_mm = 0;
  // The change error's distribution (% of range) at kChangeErrorQuantiles (Fig. 15's bars).
  std::array<double, 5> change_error_quantiles{};
};
inline constexpr std::array<double, 5> kChangeErrorQuantiles = {0.1, 0.25, 0.5, 0.75, 0.9};

struct RandomEditsResult {
  baselines::Protocol protocol = baselines::Protocol::open_loop;
  std::vector<std::string> methods;
  std::vector<RandomEditRow> rows;
  std::vector<RandomEditSummary> summary;
};

// Face i (train), measurement m among the selected ones, target = m of another train face j (lib/README.md
// §10). Open loop: each method's mapping once (ours-local/-global: its default mode, which closes its own
// loop); closed loop: every method solves for its coefficients until its reconstruction shows the change.
RandomEditsResult random_edits(const Context& context, const Methods& methods,
                               const RandomEditOptions& options);
// Both protocols over the same edits in one pass (the report's Fig. 15): o.methods open loop (o.protocol is
// not read), closed_methods closed loop. A method whose edit closes its own loop
// (baselines::FaceModel::closes_own_loop: ours-local, ours-global) is edited once for both, so the pair
// equals two random_edits calls at the cost of one edit per such method.
struct RandomEditsPair {
  RandomEditsResult open, closed;
};
RandomEditsPair random_edits_both(const Context& context, const Methods& methods,
                                  const RandomEditOptions& options,
                                  const std::vector<std::string>& closed_methods);
// The methods the closed-loop protocol runs: all but the paper's pipeline (ours-paper-*, open loop by
// definition), in `methods`' order.
std::vector<std::string> closed_loop_methods(const Methods& methods);
std::string random_edits_csv(const RandomEditsResult& r);          // one row per edit and method
std::string random_edits_summary_csv(const RandomEditsResult& r);  // one row per method

// ---- Fig. 9-12: locality ----
struct LocalityRow {
  std::string edit, method;
  int measurement = 0;
  double prescribed = 0, achieved = 0;  // change of the measurement (its unit)
  double max_mm = 0, max_outside_mm = 0, locality = 0;
  double crease_deg = 0;  // largest dihedral-angle change (degrees)
};

struct LocalityResult {
  int face = 0;  // validation face index
  std::vector<LocalityRow> rows;
  std::vector<Eigen::VectorXd> displacement;  // per row, #V (mm)
  std::vector<mesh::Vertices> edited;         // per row, the edited face (#V by 3)
  std::vector<mesh::Vertices> unedited;       // per row, the method's unedited face (#V by 3)
  std::vector<Eigen::VectorXd> crease;        // per row, #V: mesh::dihedral_change_field (degrees)
  std::vector<std::vector<char>> zone;        // per row, the target part and its rings
  // Mean locality score per method over every selected measurement edited by +1 sd (clamped to range).
  std::vector<std::pair<std::string, double>> mean_locality;
  // The same edits one by one: per selected measurement, per method (mean_locality's order), the share of
  // the summed displacement outside the measurement's home zone and the share beyond the face (scalp, back
  // of the head, neck: outside differences.hpp's face_region).
  struct EveryRow {
    int measurement = 0;
    std::vector<double> share_outside, share_beyond_face;
  };
  std::vector<EveryRow> every;
};

struct LocalityOptions {
  baselines::Protocol protocol = baselines::Protocol::open_loop;
  int face = -1;  // validation face; -1: the one nearest the train mean in z-score space
  mapping::Coupling coupling = mapping::Coupling::dependent;
  bool average_over_all = true;
  int threads = 2;
};

// Edits like "LL=+5mm"; each edited on the same face by every method, with the same Δz.
LocalityResult locality(const Context& context, const Methods& methods, const std::vector<std::string>& edits,
                        const LocalityOptions& options);
std::string locality_csv(const LocalityResult& r);
// Each row's edited face as a field ParaView opens, in `folder`: <edit>_<method>.vtp (the edit's letters,
// digits and + - .) with the displacement (mm), the part labels and the edit's target zone.
void write_locality_fields(const Context& context, const LocalityResult& r,
                           const std::filesystem::path& folder);
// Columns: measurement, home, method, share_outside_home, share_beyond_face (LocalityResult::every).
std::string locality_every_csv(const LocalityResult& r);
int nearest_mean_validation_face(const Context& context);

// ---- Fig. 6 and Fig. 14: selected vs all measurements ----
// Fig. 6: mean part D_GE when each part is predicted from measurements (no blending), train and validation.
// Fig. 14: measurement error in % of each measurement's train range after reconstructing every face from its
// own measurements through the mapping and blending, over the union of the selected measurements.
struct SelectedVsAll {
  double selected = 0, all = 0;
};
struct MeasurementExperiment {
  // Fig. 6, per part: mean part D_GE (mm) on the train and on the validation faces.
  std::array<SelectedVsAll, parts::kNumParts> fig6_train, fig6_validation;
  // Fig. 14: mean measurement error (% of the train range) on the train and on the validation faces.
  SelectedVsAll fig14_train, fig14_validation;
};
MeasurementExperiment measurement_experiment(const Context& context);
// Columns: part, measurements (selected / all), train_mean_dge_mm, validation_mean_dge_mm.
std::string fig6_csv(const MeasurementExperiment& r);
// Columns: measurements, split, mean_error_percent_of_range.
std::string fig14_csv(const MeasurementExperiment& r);

// ---- Fig. 16: an extreme nose-height edit on the mean face (ours, local) ----
struct NoseHeightResult {
  double mean_value = 0, target = 0;    // NH of the mean face (its model fit) and the target (mm)
  double synthesized = 0, blended = 0;  // NH after the edit: on the parts, after blending
  double synthesized_calibrated = 0, blended_calibrated = 0;  // the same with --calibrate parts
  double local = 0;  // the local edit (edit::Mode::local) on the written mesh
  // Share of the summed displacement outside the nose and its rings: the paper's pipeline after blending
  // (from the blend of the unedited weights), and the local edit.
  double blended_share_outside = 0, local_share_outside = 0;
};
NoseHeightResult nose_height(const Context& context, double target_mm);  // target_mm <= 0: the train max
std::string nose_height_csv(const NoseHeightResult& r);  // stage,nose_height_mm: one row per stage

}  // namespace partface::experiments
