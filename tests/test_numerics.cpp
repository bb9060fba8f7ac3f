// numerics: k-means and the subspace eigensolver (the clustered-PCA baseline's spectral clustering), the
// nested-dissection ordering.
#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <limits>
#include <vector>

#include "partface/base/random.hpp"
#include "partface/numerics/kmeans.hpp"
#include "partface/numerics/smallest_eigenvectors.hpp"
#include "partface/numerics/sparse_order.hpp"

using namespace partface;

// k-means' restarts: restart r is the single run seeded r k draws into the seed's stream (a SplitMix64 state
// advances by one constant per draw), the best of them by inertia is kept, and threads change nothing. Fails
// for restarts that all start at the seed (checked).
TEST(KMeans, KeepsTheBestRestartOfTheSeedsStream) {
  SplitMix64 rng(5);
  Eigen::MatrixXd Y(4000, 4);  // uniform points: many local minima
  for (Eigen::Index i = 0; i < Y.size(); ++i) Y.data()[i] = rng.uniform01();
  const int k = 9, restarts = 6;
  const std::uint64_t seed = 42, gamma = 0x9E3779B97F4A7C15ULL;
  double best = std::numeric_limits<double>::infinity();
  int best_r = -1;
  std::vector<int> best_labels;
  for (int r = 0; r < restarts; ++r) {
    const auto one = numerics::kmeans(Y, k, 1, seed + static_cast<std::uint64_t>(r * k) * gamma);
    if (one.inertia < best) {
      best = one.inertia;
      best_r = r;
      best_labels = one.labels;
    }
  }
  ASSERT_GT(best_r, 0) << "the first restart is the best: the data cannot tell the restarts' streams apart";
  const auto all = numerics::kmeans(Y, k, restarts, seed);
  EXPECT_EQ(all.inertia, best);
  EXPECT_EQ(all.labels, best_labels);
  const auto threaded = numerics::kmeans(Y, k, restarts, seed, 3);
  EXPECT_EQ(threaded.inertia, all.inertia);
  EXPECT_EQ(threaded.labels, all.labels);
}

// The Laplacian of a path of n vertices has the eigenvalues 2 - 2 cos(pi j / n), j = 0 .. n-1: the solver's
// k vectors are orthonormal, span the k smallest (each one's Rayleigh quotient is its eigenvalue, and L v =
// lambda v), and do not depend on the thread count. A solver that returned the largest, or any orthonormal
// set, fails.
TEST(SmallestEigenvectors, APathsLaplacianGivesItsKnownSpectrum) {
  const int n = 300, k = 6;
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i + 1 < n; ++i) {
    t.emplace_back(i, i + 1, -1.0);
    t.emplace_back(i + 1, i, -1.0);
    t.emplace_back(i, i, 1.0);
    t.emplace_back(i + 1, i + 1, 1.0);
  }
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(t.begin(), t.end());
  int iterations = 0;
  const Eigen::MatrixXd Q = numerics::smallest_eigenvectors(L, k, 7, 1, &iterations);
  ASSERT_EQ(Q.rows(), n);
  ASSERT_EQ(Q.cols(), k);
  EXPECT_LT((Q.transpose() * Q - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-9);
  const double pi = 3.14159265358979323846;
  for (int j = 0; j < k; ++j) {
    const double lambda = 2 - 2 * std::cos(pi * j / n);
    const Eigen::VectorXd v = Q.col(j);
    EXPECT_NEAR(v.dot(L * v), lambda, 1e-9) << j;
    EXPECT_LT((L * v - lambda * v).norm(), 1e-6) << j;
  }
  EXPECT_GT(iterations, 1);
  const Eigen::MatrixXd threaded = numerics::smallest_eigenvectors(L, k, 7, 3, nullptr);
  EXPECT_EQ((threaded - Q).cwiseAbs().maxCoeff(), 0.0);
}

namespace {

// The graph Laplacian of an n by n grid triangulated (six neighbours a node, as on a triangle mesh) plus a
// small diagonal shift (positive definite), each node a block of `block` unknowns coupled to each other as
// the non-rigid ICP's affine blocks are.
Eigen::SparseMatrix<double> grid_system(int n, int block) {
  std::vector<Eigen::Triplet<double>> t;
  const auto id = [&](int x, int y) { return x + n * y; };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x)
      for (int a = 0; a < block; ++a) {
        const int i = block * id(x, y) + a;
        double degree = 0;
        for (const auto& [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}}) {
          if (x + dx < 0 || x + dx >= n || y + dy < 0 || y + dy >= n) continue;
          t.emplace_back(i, block * id(x + dx, y + dy) + a, -1.0);
          ++degree;
        }
        for (int b = 0; b < block; ++b) t.emplace_back(i, block * id(x, y) + b, b == a ? degree + 0.1 : 0.01);
      }
  Eigen::SparseMatrix<double> A(block * n * n, block * n * n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

template <class Solver>
Eigen::Index factor_entries(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& b,
                            double* residual) {
  Solver s(A);
  EXPECT_EQ(s.info(), Eigen::Success);
  *residual = (A * s.solve(b) - b).norm() / b.norm();
  return s.matrixL().nestedExpression().nonZeros();
}

}  // namespace

// The ordering is a permutation, the factorisation it orders solves the system, and on a mesh-shaped system
// (a grid, 4 unknowns per node) it leaves less fill than Eigen's minimum degree, which is what it is for.
// Fails when the permutation is handed to Eigen inverted (the fill is then 4.7 times AMD's; checked).
TEST(SparseOrder, NestedDissectionLeavesLessFillThanMinimumDegreeOnAGrid) {
  const Eigen::SparseMatrix<double> A = grid_system(60, 4);
  const numerics::Permutation p = numerics::nested_dissection_order(A);
  ASSERT_EQ(p.size(), A.rows());
  std::vector<char> seen(static_cast<std::size_t>(A.rows()), 0);
  for (Eigen::Index k = 0; k < p.size(); ++k) {
    const int i = p.indices()(k);
    ASSERT_TRUE(i >= 0 && i < A.rows() && !seen[static_cast<std::size_t>(i)]) << "not a permutation at " << k;
    seen[static_cast<std::size_t>(i)] = 1;
  }
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(A.rows(), -1.0, 2.0);
  double r_nd = 1, r_amd = 1;
  const Eigen::Index nd = factor_entries<
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, numerics::NestedDissectionOrdering>>(
      A, b, &r_nd);
  const Eigen::Index amd = factor_entries<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>(A, b, &r_amd);
  EXPECT_LT(r_nd, 1e-12);
  EXPECT_LT(r_amd, 1e-12);
  std::printf("factor entries: nested dissection %ld, minimum degree %ld\n", static_cast<long>(nd),
              static_cast<long>(amd));
  EXPECT_LT(nd, 0.9 * amd);
  // Without off-diagonal entries METIS has no graph to cut: the fallback orders it and it solves.
  Eigen::SparseMatrix<double> D(5, 5);
  for (int i = 0; i < 5; ++i) D.insert(i, i) = 1.0 + i;
  double r_d = 1;
  factor_entries<
      Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, numerics::NestedDissectionOrdering>>(
      D, Eigen::VectorXd::Ones(5), &r_d);
  EXPECT_LT(r_d, 1e-15);
}
