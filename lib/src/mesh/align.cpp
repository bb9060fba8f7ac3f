#include "partface/mesh/align.hpp"

#include <Eigen/Dense>
#include <cassert>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"

namespace partface::mesh {

Eigen::Matrix3d rotation_from_covariance(const Eigen::Matrix3d& H) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (V * U.transpose()).determinant() < 0 ? -1.0 : 1.0;  // no reflections
  return V * D * U.transpose();
}

Rigid kabsch(const Vertices& P, const Vertices& Q) {
  if (P.rows() != Q.rows() || P.rows() < 3) throw Error("kabsch needs two point sets of equal size >= 3");
  const Eigen::RowVector3d pc = P.colwise().mean(), qc = Q.colwise().mean();
  const Eigen::Matrix3d H = (P.rowwise() - pc).transpose() * (Q.rowwise() - qc);
  Rigid T;
  T.R = rotation_from_covariance(H);
  T.t = qc.transpose() - T.R * pc.transpose();
  return T;
}

Rigid kabsch(const Vertices& P, const Vertices& Q, const Eigen::VectorXd& w) {
  if (w.size() == 0) return kabsch(P, Q);
  if (P.rows() != Q.rows() || P.rows() < 3 || w.size() != P.rows())
    throw Error("weighted kabsch needs two point sets and weights of equal size >= 3");
  const double total = w.sum();
  if (!(total > 0) || (w.array() < 0).any())
    throw Error("weighted kabsch needs non-negative weights, some positive");
  const Eigen::RowVector3d pc = (w.transpose() * P) / total, qc = (w.transpose() * Q) / total;
  const Eigen::Matrix3d H = (P.rowwise() - pc).transpose() * w.asDiagonal() * (Q.rowwise() - qc);
  Rigid T;
  T.R = rotation_from_covariance(H);
  T.t = qc.transpose() - T.R * pc.transpose();
  return T;
}

Eigen::Matrix3d kabsch_rotation(const Vertices& P, const Vertices& Q) {
  return kabsch(P, Q).R;
}

Vertices apply(const Rigid& T, const Vertices& V) {
  return (V * T.R.transpose()).rowwise() + T.t.transpose();
}

Rigid inverse(const Rigid& T) {
  Rigid back;
  back.R = T.R.transpose();
  back.t = -(back.R * T.t);
  return back;
}

Eigen::Matrix4d to_matrix(const Rigid& T) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M.topLeftCorner<3, 3>() = T.R;
  M.topRightCorner<3, 1>() = T.t;
  return M;
}

Rigid rigid_of(const Eigen::Matrix4d& M) {
  Rigid T;
  T.R = M.topLeftCorner<3, 3>();
  T.t = M.topRightCorner<3, 1>();
  return T;
}

ProcrustesResult generalized_procrustes(const std::vector<Vertices>& faces, double tolerance,
                                        int max_iterations, int threads) {
  return generalized_procrustes(std::vector<Vertices>(faces), tolerance, max_iterations, threads);
}

ProcrustesResult generalized_procrustes(std::vector<Vertices>&& faces, double tolerance, int max_iterations,
                                        int threads) {
  return generalized_procrustes(std::move(faces), Eigen::VectorXd(), tolerance, max_iterations, threads);
}

ProcrustesResult generalized_procrustes(std::vector<Vertices>&& faces, const Eigen::VectorXd& weights,
                                        double tolerance, int max_iterations, int threads) {
  if (faces.empty()) throw Error("Procrustes needs at least one face");
  const auto n = static_cast<int>(faces.size());
  const Eigen::Index rows = faces[0].rows();
  for (const auto& f : faces)
    if (f.rows() != rows) throw Error("Procrustes needs faces of one vertex count");
  if (weights.size() != 0 && weights.size() != rows)
    throw Error("Procrustes: " + std::to_string(weights.size()) + " weights for " + std::to_string(rows) +
                " vertices");
  ProcrustesResult r;
  // Start from the first face, centred, so the frame stays that of the data (y up, z forward).
  r.mean = faces[0].rowwise() - faces[0].colwise().mean();
  std::vector<Rigid> T(faces.size());
  // The mean of the moved faces without moving them: by blocks of rows, each block's faces added in order
  // (the mean does not depend on the threads), one block's moved rows at a time.
  constexpr Eigen::Index kRows = 4096;
  const auto blocks = static_cast<int>((rows + kRows - 1) / kRows);
  for (r.iterations = 1; r.iterations <= max_iterations; ++r.iterations) {
    parallel_for(n, threads, [&](int i) {
      T[static_cast<std::size_t>(i)] = kabsch(faces[static_cast<std::size_t>(i)], r.mean, weights);
    });
    Vertices sum = Vertices::Zero(rows, 3);
    parallel_for(blocks, threads, [&](int b) {
      const Eigen::Index lo = b * kRows, h = std::min(kRows, rows - lo);
      for (int i = 0; i < n; ++i) {
        const auto k = static_cast<std::size_t>(i);
        sum.middleRows(lo, h) += apply(T[k], faces[k].middleRows(lo, h));
      }
    });
    Vertices next = sum / static_cast<double>(n);
    // Keep the mean's pose fixed (no drift): align the new mean onto the old one.
    next = apply(kabsch(next, r.mean, weights), next);
    const double change = (next - r.mean).rowwise().norm().maxCoeff();
    r.mean = next;
    if (change < tolerance) break;
  }
  parallel_for(n, threads, [&](int i) {
    Vertices& f = faces[static_cast<std::size_t>(i)];
    f = apply(kabsch(f, r.mean, weights), f);
  });
  r.aligned = std::move(faces);
  return r;
}

}  // namespace partface::mesh
