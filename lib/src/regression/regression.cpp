#include "partface/regression/regression.hpp"

#include <Eigen/Eigenvalues>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "partface/base/error.hpp"

namespace partface::regression {

Standardizer fit_standardizer(const Eigen::MatrixXd& F) {
  if (F.cols() < 2) throw Error("standardisation needs at least 2 faces");
  Standardizer s;
  s.mean = F.rowwise().mean();
  s.min = F.rowwise().minCoeff();
  s.max = F.rowwise().maxCoeff();
  s.sd.resize(F.rows());
  s.constant.assign(static_cast<std::size_t>(F.rows()), 0);
  for (Eigen::Index m = 0; m < F.rows(); ++m) {
    const double var = (F.row(m).array() - s.mean(m)).square().sum() / static_cast<double>(F.cols() - 1);
    const double sd = std::sqrt(var);
    if (!(sd > 1e-12 * std::max(1.0, std::abs(s.mean(m))))) {
      s.sd(m) = 1.0;
      s.constant[static_cast<std::size_t>(m)] = 1;
    } else {
      s.sd(m) = sd;
    }
  }
  return s;
}

Eigen::MatrixXd Standardizer::apply(const Eigen::MatrixXd& F) const {
  return (F.colwise() - mean).array().colwise() / sd.array();
}

namespace {

Eigen::MatrixXd pseudo_inverse_rank(const Eigen::MatrixXd& A, double rcond, int* rank) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  const double cut = rcond * (s.size() ? s(0) : 0.0);
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(s.size());
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (s(i) > cut) {
      inv(i) = 1.0 / s(i);
      ++r;
    }
  if (rank) *rank = r;
  return svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
}

}  // namespace

Eigen::MatrixXd pseudo_inverse(const Eigen::MatrixXd& A, double rcond) {
  return pseudo_inverse_rank(A, rcond, nullptr);
}

Eigen::MatrixXd symmetric_pseudo_inverse(const Eigen::MatrixXd& A, double rcond) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A);
  if (eig.info() != Eigen::Success) throw Error("pseudo-inverse: eigen-decomposition failed");
  const Eigen::VectorXd& l = eig.eigenvalues();
  const double cut = rcond * (l.size() ? l.cwiseAbs().maxCoeff() : 0.0);
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(l.size());
  for (Eigen::Index i = 0; i < l.size(); ++i)
    if (std::abs(l(i)) > cut) inv(i) = 1.0 / l(i);
  return eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose();
}

PartMapping fit_mapping(const Eigen::MatrixXd& Z, const Eigen::MatrixXd& B, const std::vector<int>& set,
                        double rcond) {
  if (Z.cols() != B.cols()) throw Error("mapping: measurements and weights cover different faces");
  PartMapping p;
  p.measurements = set;
  Eigen::MatrixXd F(static_cast<Eigen::Index>(set.size()) + 1, Z.cols());
  for (std::size_t k = 0; k < set.size(); ++k) F.row(static_cast<Eigen::Index>(k)) = Z.row(set[k]);
  F.row(F.rows() - 1).setOnes();
  p.M = B * pseudo_inverse_rank(F, rcond, &p.rank);
  if (!p.M.allFinite()) throw Error("mapping: non-finite mapping matrix (degenerate measurements)");
  return p;
}

Eigen::VectorXd PartMapping::predict(const Eigen::VectorXd& z) const {
  Eigen::VectorXd f(static_cast<Eigen::Index>(measurements.size()) + 1);
  for (std::size_t k = 0; k < measurements.size(); ++k) f(static_cast<Eigen::Index>(k)) = z(measurements[k]);
  f(f.size() - 1) = 1.0;
  return M * f;
}

Eigen::VectorXd PartMapping::delta(const Eigen::VectorXd& dz) const {
  Eigen::VectorXd f = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(measurements.size()) + 1);
  for (std::size_t k = 0; k < measurements.size(); ++k) f(static_cast<Eigen::Index>(k)) = dz(measurements[k]);
  return M * f;
}

bool PartMapping::uses(int m) const {
  return std::find(measurements.begin(), measurements.end(), m) != measurements.end();
}

Eigen::MatrixXd correlation(const Eigen::MatrixXd& F) {
  const Eigen::MatrixXd C = F.colwise() - F.rowwise().mean();
  const Eigen::VectorXd norm = C.rowwise().norm();
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(F.rows(), F.rows());
  for (Eigen::Index i = 0; i < F.rows(); ++i) {
    for (Eigen::Index j = 0; j < F.rows(); ++j) {
      if (i == j)
        R(i, j) = 1.0;
      else if (norm(i) > 0 && norm(j) > 0)
        R(i, j) = C.row(i).dot(C.row(j)) / (norm(i) * norm(j));
    }
  }
  return R;
}

Eigen::VectorXd correlated_delta(const Eigen::MatrixXd& cor, const std::vector<int>& fixed,
                                 const Eigen::VectorXd& dz_fixed) {
  const Eigen::Index n = cor.rows();
  Eigen::MatrixXd Ckk(static_cast<Eigen::Index>(fixed.size()), static_cast<Eigen::Index>(fixed.size()));
  Eigen::MatrixXd Cnk(n, static_cast<Eigen::Index>(fixed.size()));
  for (std::size_t a = 0; a < fixed.size(); ++a) {
    for (std::size_t b = 0; b < fixed.size(); ++b)
      Ckk(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = cor(fixed[a], fixed[b]);
    Cnk.col(static_cast<Eigen::Index>(a)) = cor.col(fixed[a]);
  }
  Eigen::VectorXd dz = Cnk * (symmetric_pseudo_inverse(Ckk) * dz_fixed);
  for (std::size_t a = 0; a < fixed.size(); ++a)
    dz(fixed[a]) = dz_fixed(static_cast<Eigen::Index>(a));  // exact
  return dz;
}

}  // namespace partface::regression
