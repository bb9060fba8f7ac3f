#pragma once
// Table 3 three ways: the measurement selection in-sample as the paper prints it, held out
// (k-fold over the train faces, the validation faces never choose), and held out on measurements taken
// from landmarks moved by seeded Gaussian noise (real scans carry annotation noise this data lacks). Each
// variant's selected sets are then judged on the validation faces, beside every measurement.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/experiments/context.hpp"
#include "partface/select/measurement_selection.hpp"

namespace partface::experiments {

struct SelectionStudyOptions {
  int folds = 5;
  double landmark_sigma = 1.0;  // mm, per landmark coordinate, independently per face
  std::uint64_t seed = 1;       // the folds and the landmark noise
  int threads = 2;
  Reporter report;  // progress and notes (silent when empty)
};

struct SelectionVariant {
  std::string name;  // "in-sample", "held-out", "held-out-landmark-noise"
  int folds = 0;
  double landmark_sigma = 0;  // mm
  std::array<select::MeasurementSelection, parts::kNumParts> selection;
  // Mean D_GE (mm) over the validation faces of part d predicted by the mapping fitted on every train face:
  // with the selected set, and with every non-constant measurement (the same measurements of the variant).
  std::array<double, parts::kNumParts> validation_selected{}, validation_all{};
};

std::vector<SelectionVariant> selection_study(const Context& context, const SelectionStudyOptions& options);

// Per variant and part: variant, part, count, stop_reason, validation_selected_mm, validation_all_mm,
// measurements (space-separated abbreviations in selection order).
std::string selection_study_csv(const std::vector<SelectionVariant>& variants);
// Per variant, part and step: variant, part, step, measurement, mean_dge_mm, dni, quality.
std::string selection_study_curves_csv(const std::vector<SelectionVariant>& variants);

// Every face's measurements with each landmark moved by N(0, sigma^2) per coordinate (#measurements by
// #faces; one seeded stream over the faces in order).
Eigen::MatrixXd measure_faces_with_landmark_noise(const std::vector<mesh::Vertices>& faces,
                                                  const measure::Landmarks& landmarks, double sigma,
                                                  std::uint64_t seed);

}  // namespace partface::experiments
