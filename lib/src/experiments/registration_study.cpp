#include "partface/experiments/registration_study.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/random.hpp"
#include "partface/base/statistics.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/part_model.hpp"

namespace partface::experiments {
RegistrationRow evaluate_registration(const model::MorphableModel& built, const data::RawScanEntry& e,
                                      const RegistrationStudyOptions& o, std::size_t index) {
  const auto& m = built.model;
  const auto& landmarks = built.anthropometry.landmarks;
  if (landmarks.items.empty()) throw Error("the registration study needs a model built with measurements");
  mesh::Mesh scan = mesh::read_mesh(e.scan);
  scan.V *= e.to_mm;
  const mesh::Mesh truth_ict = mesh::read_mesh(e.truth);
  if (truth_ict.V.rows() != m.reference.V.rows())
    throw file_error(e.truth.string(), "the truth has another vertex count than the model's template");
  // The truth in the scan's frame (mm).
  const mesh::Vertices truth = mesh::apply(mesh::rigid_of(e.pose), truth_ict.V);
  registration::RegisterOptions ro = o.registration;
  ro.landmarks.clear();
  static const char* const kGiven[] = {"en_r", "en_l", "ex_r", "ex_l", "prn", "sn", "ch_r", "ch_l"};
  SplitMix64 rng(o.seed ^ (0x9E3779B97F4A7C15ULL * (index + 1)));
  NormalDeviates normal(rng);
  for (int k = 0; k < std::min(o.landmarks, 8); ++k) {
    Eigen::Vector3d p = landmarks.position(truth, kGiven[k]);
    for (int c = 0; c < 3; ++c) p(c) += o.landmark_noise_mm / std::sqrt(3.0) * normal();
    ro.landmarks.push_back({kGiven[k], p});
  }
  if (o.from_truth) {
    // The truth in the model's frame (a rigid fit onto the reference), projected on every part's PCA.
    const mesh::Rigid to_model = model::align_to_model(m, truth_ict.V);
    ro.fit.start_weights = model::project_face(m, mesh::apply(to_model, truth_ict.V));
    ro.fit.every_eigenvector = true;
    ro.fit.anneal_iterations = 0;
    // The truth's own weights: no face-or-not test.
    ro.max_shape_sd = ro.max_shape_sd_part_prior = std::numeric_limits<double>::infinity();
    ro.start_pose = e.pose * mesh::to_matrix(mesh::inverse(to_model));  // model -> truth -> scan
  }
  const auto t0 = std::chrono::steady_clock::now();
  registration::RegisterResult r;
  try {
    r = registration::register_scan(m, &landmarks, scan, ro);
  } catch (const Error& err) {
    throw file_error(e.scan.string(), err.what());
  }
  RegistrationRow row;
  row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  row.scan = e.scan.filename().string();
  row.scan_vertices = scan.num_vertices();
  row.yaw_deg = e.yaw_deg;
  row.pitch_deg = e.pitch_deg;
  row.roll_deg = e.roll_deg;
  std::vector<double> err, at_start, at_prior;
  row.vertex_error_mm = Eigen::VectorXd::Constant(truth.rows(), std::numeric_limits<double>::quiet_NaN());
  const mesh::Vertices placed = mesh::apply(mesh::rigid_of(r.start), m.reference.V);
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    if (r.face[static_cast<std::size_t>(v)]) {
      err.push_back((r.V.row(v) - truth.row(v)).norm());
      row.vertex_error_mm(v) = err.back();
      at_start.push_back((placed.row(v) - truth.row(v)).norm());
      at_prior.push_back((r.prior.row(v) - truth.row(v)).norm());
    }
  {
    // The data's own floor: the truth's distance to the scan (noise, detail sampling, holes aside).
    std::vector<int> face;
    for (Eigen::Index v = 0; v < truth.rows(); ++v)
      if (r.face[static_cast<std::size_t>(v)]) face.push_back(static_cast<int>(v));
    const auto c =
        mesh::closest_surface_points(scan.V, mesh::triangulate(scan.F, scan.V), mesh::gather(truth, face));
    std::vector<double> d;
    for (const auto& p : c) d.push_back(p.distance);
    row.truth_surface_median_mm = quantile(d, 0.5);
  }
  std::vector<double> ears;
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    if (m.mask.labels[static_cast<std::size_t>(v)] == static_cast<int>(parts::Part::ears))
      ears.push_back((r.V.row(v) - truth.row(v)).norm());
  row.ears_median_mm = quantile(ears, 0.5);
  row.start_median_mm = quantile(at_start, 0.5);
  row.prior_median_mm = quantile(at_prior, 0.5);
  row.median_mm = quantile(err, 0.5);
  row.p95_mm = quantile(err, 0.95);
  double lm = 0;
  for (const auto& l : landmarks.items)
    lm += (landmarks.position(r.V, l.name) - landmarks.position(truth, l.name)).norm();
  row.landmark_mean_mm = lm / static_cast<double>(landmarks.items.size());
  const Eigen::VectorXd a = measure::measure_all(r.V, landmarks), b = measure::measure_all(truth, landmarks);
  const auto& table = measure::measurement_table();
  double sum = 0;
  int count = 0;
  for (std::size_t k = 0; k < table.size(); ++k)
    if (table[k].unit == measure::Unit::mm) {
      sum += std::abs(a(static_cast<Eigen::Index>(k)) - b(static_cast<Eigen::Index>(k)));
      ++count;
    }
  row.measurement_mean_mm = count ? sum / count : 0.0;
  row.surface_p95_mm = r.p95_mm;
  row.prior_p95_mm = r.model_fit_p95_mm;
  row.shape_sd = r.shape_sd;
  row.matched_share = r.matched_share;
  row.refusal = r.refusal;
  return row;
}

RegistrationErrorField registration_error_field(const std::vector<RegistrationRow>& rows) {
  RegistrationErrorField f;
  if (rows.empty()) return f;
  const Eigen::Index n = rows.front().vertex_error_mm.size();
  f.mean_mm = f.p95_mm = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<double> at;
  for (Eigen::Index v = 0; v < n; ++v) {
    at.clear();
    for (const auto& r : rows)
      if (r.vertex_error_mm.size() == n && std::isfinite(r.vertex_error_mm(v)))
        at.push_back(r.vertex_error_mm(v));
    if (at.empty()) continue;
    double sum = 0;
    for (double x : at) sum += x;
    f.mean_mm(v) = sum / static_cast<double>(at.size());
    f.p95_mm(v) = quantile(at, 0.95);
  }
  return f;
}

std::string registration_csv(const std::vector<RegistrationRow>& rows) {
  std::string out =
      "scan,scan_vertices,yaw_deg,pitch_deg,roll_deg,truth_surface_median_mm,start_median_mm,prior_median_mm,"
      "median_mm,p95_mm,"
      "landmark_mean_mm,measurement_mean_mm,"
      "surface_p95_mm,prior_p95_mm,matched_share,shape_sd,ears_median_mm,seconds,refusal\n";
  for (const auto& r : rows)
    out +=
        format("%s,%d,%.2f,%.2f,%.2f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.2f,%s\n",
               r.scan.c_str(), r.scan_vertices, r.yaw_deg, r.pitch_deg, r.roll_deg, r.truth_surface_median_mm,
               r.start_median_mm, r.prior_median_mm, r.median_mm, r.p95_mm, r.landmark_mean_mm,
               r.measurement_mean_mm, r.surface_p95_mm, r.prior_p95_mm, r.matched_share, r.shape_sd,
               r.ears_median_mm, r.seconds, r.refusal.empty() ? "" : ("\"" + r.refusal + "\"").c_str());
  return out;
}

std::vector<RegistrationRow> evaluate_registrations(const model::MorphableModel& model,
                                                    const std::vector<data::RawScanEntry>& entries,
                                                    const RegistrationStudyOptions& options, int threads,
                                                    const Reporter& reporter) {
  std::vector<RegistrationRow> rows(entries.size());
  Progress progress(reporter, "register and compare", entries.size());
  std::mutex step;
  parallel_for(static_cast<int>(entries.size()), threads, [&](int i) {
    const auto k = static_cast<std::size_t>(i);
    rows[k] = evaluate_registration(model, entries[k], options, k);
    std::lock_guard<std::mutex> lock(step);
    progress.step();
  });
  progress.done();
  return rows;
}

RegistrationSummary summarize_registrations(const std::vector<RegistrationRow>& rows) {
  RegistrationSummary s;
  if (rows.empty()) throw Error("registration summary: no scans");
  for (const auto& r : rows) {  // sums, then the means (in this order, as the summary line always had them)
    s.median_mm += r.median_mm;
    s.p95_mm += r.p95_mm;
    s.landmark_mm += r.landmark_mean_mm;
    s.measurement_mm += r.measurement_mean_mm;
    s.ears_median_mm += r.ears_median_mm;
    s.worst_median_mm = std::max(s.worst_median_mm, r.median_mm);
    s.worst_p95_mm = std::max(s.worst_p95_mm, r.p95_mm);
    s.refused += !r.refusal.empty();
  }
  const double n = static_cast<double>(rows.size());
  for (double* m : {&s.median_mm, &s.p95_mm, &s.landmark_mm, &s.measurement_mm, &s.ears_median_mm}) *m /= n;
  return s;
}

}  // namespace partface::experiments
