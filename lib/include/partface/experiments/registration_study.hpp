#pragma once
// The registration's accuracy on synthetic raw scans with the truth known (`partface experiment
// registration`, data/raw_scan.hpp): each scan registered as `partface register` does, then compared with
// its truth vertex by vertex (the correspondence error over the face region), at the 44 landmarks, and by the
// 33 measurements.
#include <cstdint>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/data/raw_scan.hpp"
#include "partface/model/morphable_model.hpp"
#include "partface/registration/register_scan.hpp"

namespace partface::experiments {

struct RegistrationStudyOptions {
  registration::RegisterOptions registration;
  // Landmarks given to the registration, taken from the truth with noise (per-axis sd noise / sqrt(3), so
  // the RMS offset is noise): the first `landmarks` of en_r en_l ex_r ex_l prn sn ch_r ch_l (0: none).
  int landmarks = 0;
  double landmark_noise_mm = 1.0;
  std::uint64_t seed = 1;
  // Start each registration from its truth (the truth's projection on the model, every eigenvector, at the
  // truth's pose; no annealing): what the registration's objective keeps of a perfect start, its floor (with
  // the joint prior: from the joint weights nearest the truth's, then the part rounds).
  bool from_truth = false;
};

struct RegistrationRow {
  std::string scan;
  int scan_vertices = 0;
  double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;
  double truth_surface_median_mm = 0;  // the truth's face region to the scan: the data's floor
  double median_mm = 0, p95_mm = 0;    // correspondence error over the face region
  double start_median_mm = 0,
         prior_median_mm = 0;      // the same after the start (the mean placed) and the model fit
  double landmark_mean_mm = 0;     // the 44 landmarks, registered against true
  double measurement_mean_mm = 0;  // |registered - true| over the mm measurements, mean
  double surface_p95_mm = 0, prior_p95_mm = 0, matched_share = 0, shape_sd = 0;
  double ears_median_mm = 0;  // correspondence error over the ears (not scored: the scan may miss them)
  double seconds = 0;
  std::string refusal;  // the quality gate's line, empty when it passes
  Eigen::VectorXd
      vertex_error_mm;  // #V: each registered vertex to its truth (mm), NaN outside the face region
};

// Per template vertex over the rows: the mean and the 95th percentile of the correspondence error (#V each,
// NaN outside the face region), for the heat map.
struct RegistrationErrorField {
  Eigen::VectorXd mean_mm, p95_mm;
};
RegistrationErrorField registration_error_field(const std::vector<RegistrationRow>& rows);

// One scan: registered (registration errors are rethrown naming the scan), then compared with its truth.
// Needs the model's landmarks (built with measurements).
RegistrationRow evaluate_registration(const model::MorphableModel& model, const data::RawScanEntry& entry,
                                      const RegistrationStudyOptions& options, std::size_t index);

// Every entry through evaluate_registration, on `threads` threads (one scan each, options.registration's
// threads inside), the rows in the entries' order; progress "register and compare" per scan.
std::vector<RegistrationRow> evaluate_registrations(const model::MorphableModel& model,
                                                    const std::vector<data::RawScanEntry>& entries,
                                                    const RegistrationStudyOptions& options, int threads = 2,
                                                    const Reporter& reporter = {});

// The rows in one line's numbers: means over the scans (the worst scan's median and 95th percentile too)
// and how many the quality gate refused.
struct RegistrationSummary {
  double median_mm = 0, worst_median_mm = 0, p95_mm = 0, worst_p95_mm = 0, landmark_mm = 0,
         measurement_mm = 0, ears_median_mm = 0;
  int refused = 0;
};
RegistrationSummary summarize_registrations(const std::vector<RegistrationRow>& rows);

// The rows as CSV (a header, a row per scan).
std::string registration_csv(const std::vector<RegistrationRow>& rows);

}  // namespace partface::experiments
