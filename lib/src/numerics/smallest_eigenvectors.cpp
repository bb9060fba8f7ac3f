#include "partface/numerics/smallest_eigenvectors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <limits>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/random.hpp"
#include "partface/numerics/sparse_order.hpp"

namespace partface::numerics {

Eigen::MatrixXd smallest_eigenvectors(const Eigen::SparseMatrix<double>& L, int k, std::uint64_t seed,
                                      int threads, int* iterations) {
  const Eigen::Index n = L.rows();
  const int p = std::min<int>(static_cast<int>(n), k + 8);
  Eigen::SparseMatrix<double> I(n, n);
  I.setIdentity();
  // Nested dissection: the clustered-PCA affinity (two rings) fills in under minimum degree; on the 1.5 mm
  // remesh (108,126 vertices) its clustering took 30.6 s with AMD and 21.1 s with it, the same labels.
  const Eigen::SparseMatrix<double> shifted = L + 1e-6 * I;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, NestedDissectionOrdering> solver(shifted);
  if (solver.info() != Eigen::Success)
    throw Error(
        "smallest eigenvectors: the matrix (+ 1e-6 I) cannot be factored: not symmetric positive "
        "semi-definite");
  SplitMix64 rng(seed);
  Eigen::MatrixXd Q(n, p);
  for (Eigen::Index i = 0; i < Q.size(); ++i) Q.data()[i] = rng.uniform01() - 0.5;
  Eigen::VectorXd prev = Eigen::VectorXd::Constant(p, std::numeric_limits<double>::infinity());
  Eigen::MatrixXd ritz;
  // The solve in column blocks, one per thread (each column is solved on its own: the same bits).
  const int blocks = std::max(1, std::min(threads, p));
  Eigen::MatrixXd S(n, p);
  for (int it = 1; it <= 300; ++it) {
    parallel_for(blocks, blocks, [&](int b) {
      const Eigen::Index lo = p * b / blocks, hi = p * (b + 1) / blocks;
      S.middleCols(lo, hi - lo) = solver.solve(Q.middleCols(lo, hi - lo));
    });
    Q.swap(S);
    Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Q).householderQ() * Eigen::MatrixXd::Identity(n, p);
    const Eigen::MatrixXd H = Q.transpose() * (L * Q);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(H);
    Q = Q * eig.eigenvectors();  // ascending eigenvalues
    const Eigen::VectorXd lambda = eig.eigenvalues();
    if (iterations) *iterations = it;
    if ((lambda.head(k) - prev.head(k)).cwiseAbs().maxCoeff() < 1e-10 * std::max(1.0, lambda(k - 1))) break;
    prev = lambda;
  }
  return Q.leftCols(k);
}

}  // namespace partface::numerics
