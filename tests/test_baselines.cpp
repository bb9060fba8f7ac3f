// baselines: SPLOCS, clustered PCA, global PCA and the one face-model interface (METHOD §9).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "partface/baselines/splocs.hpp"
#include "partface/core/random.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

// A flat grid and Gaussian bumps (z displacement, sigma 1.5) at well separated centres.
struct BumpData {
  mesh::Mesh grid;
  std::vector<Eigen::Vector2d> centres;
  std::vector<mesh::Vertices> faces;
  double sigma = 1.5;
};

BumpData bump_sequence(int faces, bool signed_amplitudes, std::uint64_t seed) {
  BumpData d;
  d.grid = test::triangle_grid(24, 24);
  // The grid spans x in [-12, 12], y in [0, 24]; the bumps lie farther apart than d_max (0.7 x 24).
  d.centres = {{-9, 3}, {9, 3}, {0, 21}};
  SplitMix64 rng(seed);
  for (int f = 0; f < faces; ++f) {
    mesh::Vertices V = d.grid.V;
    for (const auto& c : d.centres) {
      const double a = signed_amplitudes ? 2 * rng.uniform01() - 1 : rng.uniform01();
      for (Eigen::Index v = 0; v < V.rows(); ++v) {
        const double r2 = (V.row(v).head<2>().transpose() - c).squaredNorm();
        V(v, 2) += a * std::exp(-r2 / (2 * d.sigma * d.sigma));
      }
    }
    d.faces.push_back(V);
  }
  return d;
}

// For each component: the bump holding most of its displacement, and the share outside that bump's
// support (3 sigma). Components that are zero get bump -1.
std::vector<std::pair<int, double>> bump_owners(const BumpData& d, const baselines::SplocsModel& m) {
  std::vector<std::pair<int, double>> out;
  for (int k = 0; k < m.num_components(); ++k) {
    const Eigen::VectorXd mag = m.component(k).rowwise().norm();
    int best = -1;
    double best_in = -1;
    const double total = mag.sum();
    for (int b = 0; b < static_cast<int>(d.centres.size()) && total > 0; ++b) {
      double in = 0;
      for (Eigen::Index v = 0; v < mag.size(); ++v)
        if ((d.grid.V.row(v).head<2>().transpose() - d.centres[b]).norm() < 3 * d.sigma) in += mag(v);
      if (in > best_in) {
        best_in = in;
        best = b;
      }
    }
    out.emplace_back(best, total > 0 ? 1.0 - best_in / total : 0.0);
  }
  return out;
}

}  // namespace

// Mean-centred data moves each bump both ways; with weights >= 0 (the reference's variant) a bump needs
// two components, so K = 6 for 3 bumps.
TEST(Splocs, RecoversComponentsOnTheBumpsAndTheEnergyDoesNotRise) {
  const auto d = bump_sequence(40, false, 7);
  baselines::SplocsOptions o;
  o.components = 6;
  o.quiet = true;
  const auto m = baselines::fit_splocs(d.faces, d.grid.F, o);
  ASSERT_EQ(m.num_components(), 6);
  std::vector<int> covered(3, 0);
  for (const auto& [bump, leak] : bump_owners(d, m)) {
    if (bump < 0) continue;
    EXPECT_LT(leak, 0.05) << "a component leaks off bump " << bump;
    ++covered[static_cast<std::size_t>(bump)];
  }
  for (int b = 0; b < 3; ++b) EXPECT_GE(covered[static_cast<std::size_t>(b)], 1) << "bump " << b << " has no component";
  ASSERT_EQ(m.history.size(), 10u);
  for (std::size_t i = 1; i < m.history.size(); ++i) {
    const double e0 = m.history[i - 1].data + m.history[i - 1].sparsity;
    const double e1 = m.history[i].data + m.history[i].sparsity;
    EXPECT_LE(e1, e0 * (1 + 1e-9)) << "energy rose at outer iteration " << i;
  }
  // The fitted weights satisfy the reference's constraint set.
  EXPECT_GE(m.weights.minCoeff(), 0.0);
  EXPECT_LE(m.weights.maxCoeff(), 1.0 + 1e-12);
}

TEST(Splocs, SignedVariantKeepsMaxAbsWeightOne) {
  const auto d = bump_sequence(30, true, 3);
  baselines::SplocsOptions o;
  o.components = 3;
  o.signed_weights = true;
  o.quiet = true;
  const auto m = baselines::fit_splocs(d.faces, d.grid.F, o);
  EXPECT_LT(m.weights.minCoeff(), 0.0);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(m.weights.col(k).cwiseAbs().maxCoeff(), 1.0, 1e-12);
  // Three signed components explain the three bumps: one each, little leak, small residual (the scaled
  // data has unit variance per coordinate, so its energy is #faces x 3#V).
  std::vector<int> owners;
  for (const auto& [bump, leak] : bump_owners(d, m)) {
    EXPECT_LT(leak, 0.05) << "a component leaks off bump " << bump;
    owners.push_back(bump);
  }
  std::sort(owners.begin(), owners.end());
  EXPECT_EQ(owners, (std::vector<int>{0, 1, 2}));
  EXPECT_LT(m.history.back().data, 1e-2 * static_cast<double>(d.faces.size() * 3 * d.grid.V.rows()));
}
