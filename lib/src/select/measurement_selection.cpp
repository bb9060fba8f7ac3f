#include "partface/select/measurement_selection.hpp"

#include <algorithm>
#include <limits>

#include <Eigen/QR>

#include "partface/core/error.hpp"
#include "partface/core/parallel.hpp"
#include "partface/mesh/align.hpp"

namespace partface::select {

void PartPredictionData::prepare() {
  const Eigen::Index c = mean.size() / 3;
  mean_xyz.resize(3 * c);
  basis_xyz.resize(3 * c, basis.cols());
  for (Eigen::Index v = 0; v < c; ++v)
    for (Eigen::Index a = 0; a < 3; ++a) {
      mean_xyz(a * c + v) = mean(3 * v + a);
      basis_xyz.row(a * c + v) = basis.row(3 * v + a);
    }
  truth_centred.clear();
  for (const auto& t : truth) {
    if (t.rows() != c) throw Error("prediction data: a truth has another vertex count than the part");
    truth_centred.push_back(t.rowwise() - t.colwise().mean());
  }
  basis_moments.clear();
  for (const auto& Q : truth_centred) {
    Eigen::MatrixXd M(basis.cols(), 9);  // row j: basis_j's moments with Q, column-major 3 x 3
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) M.col(3 * b + a) = basis_xyz.middleRows(a * c, c).transpose() * Q.col(b);
    basis_moments.push_back(std::move(M));
  }
}

namespace {

// The mapping with `set`, fitted on the train faces, applied to every face: its design rows, the
// reconstructed part of each face and, per face, the moments the alignment needs.
struct Fit {
  Eigen::MatrixXd F;                    // #set + 1 by #train + #validation (the last row ones)
  Eigen::MatrixXd X;                    // 3c by #train + #validation, coordinates split as in mean_xyz
  std::vector<Eigen::Matrix3d> H;       // per face: sum_v x_v q_v^T (q the centred truth)
  std::vector<Eigen::Vector3d> centre;  // per face: the centroid of x
  int rank = 0;
};

Eigen::Vector3d centroid(const double* x, Eigen::Index c) {
  using Col = Eigen::Map<const Eigen::ArrayXd>;
  return {Col(x, c).mean(), Col(x + c, c).mean(), Col(x + 2 * c, c).mean()};
}

// sum_v x_v q_v^T for x split by coordinate (3c) and Q (c by 3).
Eigen::Matrix3d moments(const double* x, const mesh::Vertices& Q) {
  const Eigen::Index c = Q.rows();
  Eigen::Matrix3d H;
  for (int a = 0; a < 3; ++a) H.row(a) = Eigen::Map<const Eigen::VectorXd>(x + a * c, c).transpose() * Q;
  return H;
}

Fit fit_and_reconstruct(const PartPredictionData& d, const std::vector<int>& set) {
  const mapping::PartMapping map = mapping::fit_mapping(d.Z_train, d.B_train, set);
  const Eigen::Index nt = d.Z_train.cols(), nv = d.Z_validation.cols();
  Fit f;
  f.F.resize(static_cast<Eigen::Index>(set.size()) + 1, nt + nv);
  for (std::size_t k = 0; k < set.size(); ++k)
    f.F.row(static_cast<Eigen::Index>(k)) << d.Z_train.row(set[k]), d.Z_validation.row(set[k]);
  f.F.row(f.F.rows() - 1).setOnes();
  f.X = (d.basis_xyz * (map.M * f.F)).colwise() + d.mean_xyz;
  f.rank = map.rank;
  const Eigen::Index c = d.mean.size() / 3;
  for (Eigen::Index i = 0; i < f.X.cols(); ++i) {
    f.H.push_back(moments(f.X.col(i).data(), d.truth_centred[static_cast<std::size_t>(i)]));
    f.centre.push_back(centroid(f.X.col(i).data(), c));
  }
  return f;
}

// Mean distance of the part p = x + u g (3c each, coordinates split) to the centred truth Q (c by 3) after
// the rigid alignment of the part (lib/README.md §3), given p's moments H = sum_v p_v q_v^T (which is the
// centred cross-covariance, Q being centred) and centroid. One pass over the vertices.
double aligned_error(const double* x, const double* g, double u, const mesh::Vertices& Q,
                     const Eigen::Matrix3d& H, const Eigen::Vector3d& centre) {
  const Eigen::Index c = Q.rows();
  using Col = Eigen::Map<const Eigen::ArrayXd>;
  const Eigen::Matrix3d R = mesh::rotation_from_covariance(H);
  const Eigen::Vector3d t = R * centre;
  const Col x0(x, c), x1(x + c, c), x2(x + 2 * c, c);
  const auto q0 = Q.col(0).array(), q1 = Q.col(1).array(), q2 = Q.col(2).array();
  if (!g) {
    const auto r0 = R(0, 0) * x0 + R(0, 1) * x1 + R(0, 2) * x2 - (t(0) + q0);
    const auto r1 = R(1, 0) * x0 + R(1, 1) * x1 + R(1, 2) * x2 - (t(1) + q1);
    const auto r2 = R(2, 0) * x0 + R(2, 1) * x1 + R(2, 2) * x2 - (t(2) + q2);
    return (r0.square() + r1.square() + r2.square()).sqrt().sum() / static_cast<double>(c);
  }
  const Col g0(g, c), g1(g + c, c), g2(g + 2 * c, c);
  const Eigen::Matrix3d S = u * R;  // R (x + u g) = R x + (u R) g
  const auto r0 =
      R(0, 0) * x0 + R(0, 1) * x1 + R(0, 2) * x2 + S(0, 0) * g0 + S(0, 1) * g1 + S(0, 2) * g2 - (t(0) + q0);
  const auto r1 =
      R(1, 0) * x0 + R(1, 1) * x1 + R(1, 2) * x2 + S(1, 0) * g0 + S(1, 1) * g1 + S(1, 2) * g2 - (t(1) + q1);
  const auto r2 =
      R(2, 0) * x0 + R(2, 1) * x1 + R(2, 2) * x2 + S(2, 0) * g0 + S(2, 1) * g1 + S(2, 2) * g2 - (t(2) + q2);
  return (r0.square() + r1.square() + r2.square()).sqrt().sum() / static_cast<double>(c);
}

std::vector<double> errors_of(const Fit& f, const PartPredictionData& d) {
  std::vector<double> err(static_cast<std::size_t>(f.X.cols()));
  for (Eigen::Index i = 0; i < f.X.cols(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    err[k] = aligned_error(f.X.col(i).data(), nullptr, 0.0, d.truth_centred[k], f.H[k], f.centre[k]);
  }
  return err;
}

}  // namespace

std::vector<double> prediction_errors(const PartPredictionData& d, const std::vector<int>& set) {
  if (d.truth_centred.size() != d.truth.size()) throw Error("prediction data: call prepare() first");
  return errors_of(fit_and_reconstruct(d, set), d);
}

MeasurementSelection select_measurements(const PartPredictionData& d,
                                         const MeasurementSelectionOptions& opt) {
  const int nm = static_cast<int>(d.Z_train.rows());
  if (static_cast<Eigen::Index>(d.truth.size()) != d.Z_train.cols() + d.Z_validation.cols()) {
    throw Error("measurement selection: one truth per train and validation face is needed");
  }
  if (d.truth_centred.size() != d.truth.size()) throw Error("prediction data: call prepare() first");
  const Eigen::Index nt = d.Z_train.cols(), c_vertices = d.mean.size() / 3;
  MeasurementSelection out;
  Fit fit = fit_and_reconstruct(d, {});
  std::vector<double> current = errors_of(fit, d);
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
    // Adding measurement z to a full-rank design changes every face's predicted weights by a rank-one term
    // (Frisch-Waugh): with r the residual of z's train row on the current design rows and u_f the same
    // residual at face f, W_new(:, f) = W(:, f) + gamma u_f, gamma = B_train r / |r|^2. So a candidate's
    // reconstruction is X + g u^T with g = basis gamma, and only the alignments remain per face.
    const bool incremental = opt.incremental && fit.rank == static_cast<int>(fit.F.rows());
    Eigen::HouseholderQR<Eigen::MatrixXd> qr;
    if (incremental) qr.compute(fit.F.leftCols(nt).transpose());
    std::vector<double> dge(cand.size()), dni(cand.size());
    parallel_for(static_cast<int>(cand.size()), opt.threads, [&](int c) {
      const int m = cand[static_cast<std::size_t>(c)];
      std::vector<double> e;
      bool done = false;
      if (incremental) {
        Eigen::VectorXd z(fit.F.cols());
        z << d.Z_train.row(m).transpose(), d.Z_validation.row(m).transpose();
        const Eigen::VectorXd beta = qr.solve(z.head(nt));
        const Eigen::VectorXd u = z - fit.F.transpose() * beta;
        const double r2 = u.head(nt).squaredNorm();
        // A candidate (nearly) in the span of the set: the pseudo-inverse's rank rule decides, exactly.
        if (r2 > 1e-12 * z.head(nt).squaredNorm()) {
          const Eigen::VectorXd gamma = d.B_train * u.head(nt) / r2;
          const Eigen::VectorXd g = d.basis_xyz * gamma;
          const Eigen::Vector3d g_centre = centroid(g.data(), c_vertices);
          e.resize(static_cast<std::size_t>(fit.X.cols()));
          for (Eigen::Index i = 0; i < fit.X.cols(); ++i) {
            const auto k = static_cast<std::size_t>(i);
            // The candidate's moments in reduced coordinates: g = basis gamma, so sum_v g_v q_v^T is
            // sum_j gamma_j (basis_j's moments), precomputed per face.
            Eigen::Matrix3d G;
            const Eigen::VectorXd gm = d.basis_moments[k].transpose() * gamma;  // 9, column-major 3 x 3
            G = Eigen::Map<const Eigen::Matrix3d>(gm.data());
            e[k] = aligned_error(fit.X.col(i).data(), g.data(), u(i), d.truth_centred[k], fit.H[k] + u(i) * G,
                                 fit.centre[k] + u(i) * g_centre);
          }
          done = true;
        }
      }
      if (!done) {
        auto set = out.selected;
        set.push_back(m);
        e = prediction_errors(d, set);
      }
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
    fit = fit_and_reconstruct(d, out.selected);  // the set's exact fit: no drift from the updates
    current = errors_of(fit, d);
    current_mean = mean(current);
    out.trajectory.push_back({step, cand[best], dge[best], dni[best], best_q});
  }
  return out;
}

}  // namespace partface::select
