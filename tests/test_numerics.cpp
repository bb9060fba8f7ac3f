// numerics: k-means and the subspace eigensolver (the clustered-PCA baseline's spectral clustering).
#include <gtest/gtest.h>

#include <Eigen/SparseCore>
#include <cmath>
#include <limits>
#include <vector>

#include "partface/base/random.hpp"
#include "partface/numerics/kmeans.hpp"
#include "partface/numerics/smallest_eigenvectors.hpp"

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
