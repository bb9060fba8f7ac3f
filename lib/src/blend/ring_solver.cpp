#include "partface/blend/ring_solver.hpp"

#include <Eigen/SparseCholesky>

#include "partface/base/error.hpp"

namespace partface::blend {

struct RingSolver::Factor {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
};

RingSolver::RingSolver(const Eigen::SparseMatrix<double>& L, const std::vector<int>& unknown)
    : factor_(std::make_unique<Factor>()) {
  if (unknown.empty()) return;
  std::vector<int> unknown_row(static_cast<std::size_t>(L.cols()), -1);
  for (std::size_t u = 0; u < unknown.size(); ++u) unknown_row[static_cast<std::size_t>(unknown[u])] = int(u);
  std::vector<int> row_of(static_cast<std::size_t>(L.rows()), -1);
  std::vector<Eigen::Triplet<double>> t;
  for (int col = 0; col < L.outerSize(); ++col)
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
      const int i = static_cast<int>(it.row()), j = unknown_row[static_cast<std::size_t>(it.col())];
      if (j < 0) continue;
      if (row_of[static_cast<std::size_t>(i)] < 0) {
        row_of[static_cast<std::size_t>(i)] = static_cast<int>(rows_.size());
        rows_.push_back(i);
      }
      t.emplace_back(row_of[static_cast<std::size_t>(i)], j, it.value());
    }
  L_RU_.resize(static_cast<Eigen::Index>(rows_.size()), static_cast<Eigen::Index>(unknown.size()));
  L_RU_.setFromTriplets(t.begin(), t.end());
  const Eigen::SparseMatrix<double> A = Eigen::SparseMatrix<double>(L_RU_.transpose()) * L_RU_;
  factor_->ldlt.compute(A);
  if (factor_->ldlt.info() != Eigen::Success)
    throw Error("local edit: the ring Laplacian could not be factored");
}

RingSolver::~RingSolver() = default;
RingSolver::RingSolver(RingSolver&&) noexcept = default;
RingSolver& RingSolver::operator=(RingSolver&&) noexcept = default;

Eigen::MatrixXd RingSolver::solve(const Eigen::MatrixXd& rhs) const {
  if (rhs.rows() != static_cast<Eigen::Index>(rows_.size()))
    throw Error("ring solve: the right-hand side has " + std::to_string(rhs.rows()) + " rows, not " +
                std::to_string(rows_.size()));
  if (rows_.empty()) return Eigen::MatrixXd(0, rhs.cols());
  Eigen::MatrixXd x = factor_->ldlt.solve(Eigen::MatrixXd(L_RU_.transpose() * rhs));
  if (factor_->ldlt.info() != Eigen::Success) throw Error("local edit: the ring solve failed");
  return x;
}

}  // namespace partface::blend
