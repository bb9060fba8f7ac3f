#include "partface/select/measurement_selection.hpp"

#include <algorithm>
#include <limits>

#include "partface/core/error.hpp"
#include "partface/core/parallel.hpp"
#include "partface/mesh/align.hpp"

namespace partface::select {

void PartPredictionData::prepare() {
  truth_centred.clear();
  for (const auto& t : truth) {
    Eigen::Matrix3Xd q = t.transpose();
    q.colwise() -= q.rowwise().mean();
    truth_centred.push_back(std::move(q));
  }
}

std::vector<double> prediction_errors(const PartPredictionData& d, const std::vector<int>& set) {
  if (d.truth_centred.size() != d.truth.size()) throw Error("prediction data: call prepare() first");
  const mapping::PartMapping map = mapping::fit_mapping(d.Z_train, d.B_train, set);
  const Eigen::Index nt = d.Z_train.cols(), nv = d.Z_validation.cols();
  Eigen::MatrixXd Fz(static_cast<Eigen::Index>(set.size()) + 1, nt + nv);
  for (std::size_t k = 0; k < set.size(); ++k) {
    Fz.row(static_cast<Eigen::Index>(k)) << d.Z_train.row(set[k]), d.Z_validation.row(set[k]);
  }
  Fz.row(Fz.rows() - 1).setOnes();
  const Eigen::MatrixXd X = (d.basis * (map.M * Fz)).colwise() + d.mean;  // 3c by #faces
  std::vector<double> err(static_cast<std::size_t>(nt + nv));
  // Kabsch per face on 3 x c column blocks (the part error after rigid alignment, lib/README.md §3).
  for (Eigen::Index i = 0; i < nt + nv; ++i) {
    const auto& Q = d.truth_centred[static_cast<std::size_t>(i)];
    Eigen::Matrix3Xd P = Eigen::Map<const Eigen::Matrix3Xd>(X.col(i).data(), 3, Q.cols());
    P.colwise() -= P.rowwise().mean();
    const Eigen::Matrix3d R = mesh::rotation_from_covariance(P * Q.transpose());
    err[static_cast<std::size_t>(i)] = (R * P - Q).colwise().norm().mean();
  }
  return err;
}

MeasurementSelection select_measurements(const PartPredictionData& d, int threads) {
  const int nm = static_cast<int>(d.Z_train.rows());
  if (static_cast<Eigen::Index>(d.truth.size()) != d.Z_train.cols() + d.Z_validation.cols()) {
    throw Error("measurement selection: one truth per train and validation face is needed");
  }
  MeasurementSelection out;
  std::vector<double> current = prediction_errors(d, {});
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  double current_mean = mean(current);
  out.trajectory.push_back({0, -1, current_mean, 0.0, 0.0});
  for (int step = 1;; ++step) {
    std::vector<int> cand;
    for (int m = 0; m < nm; ++m)
      if (!d.constant[static_cast<std::size_t>(m)] &&
          std::find(out.selected.begin(), out.selected.end(), m) == out.selected.end())
        cand.push_back(m);
    if (cand.empty()) {
      out.stop_reason = "no candidate left";
      break;
    }
    std::vector<double> dge(cand.size()), dni(cand.size());
    parallel_for(static_cast<int>(cand.size()), threads, [&](int c) {
      auto set = out.selected;
      set.push_back(cand[static_cast<std::size_t>(c)]);
      const auto e = prediction_errors(d, set);
      int improved = 0;
      for (std::size_t i = 0; i < e.size(); ++i) improved += e[i] < current[i];
      dge[static_cast<std::size_t>(c)] = mean(e);
      dni[static_cast<std::size_t>(c)] = static_cast<double>(improved) / static_cast<double>(e.size());
    });
    auto norm = [](const std::vector<double>& v, std::size_t i) {
      const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
      return *hi > *lo ? (v[i] - *lo) / (*hi - *lo) : 0.0;
    };
    std::size_t best = 0;
    double best_q = -std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < cand.size(); ++c) {
      const double q = norm(dni, c) + 1.0 - norm(dge, c);
      if (q > best_q) {
        best_q = q;
        best = c;
      }
    }
    if (dge[best] > current_mean && dni[best] < 0.5) {
      out.stop_reason = "best candidate raises D_GE with D_NI below 50%";
      break;
    }
    out.selected.push_back(cand[best]);
    auto set = out.selected;
    current = prediction_errors(d, set);
    current_mean = mean(current);
    out.trajectory.push_back({step, cand[best], dge[best], dni[best], best_q});
  }
  return out;
}

}  // namespace partface::select
