// baselines: SPLOCS, clustered PCA, global PCA and the one face-model interface (lib/README.md §9).
#include <gtest/gtest.h>

#include <random>

#include <thread>

#include <algorithm>
#include <cmath>
#include <limits>

#include "partface/base/error.hpp"
#include "partface/base/random.hpp"
#include "partface/baselines/clustered_pca.hpp"
#include "partface/baselines/face_model.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/pca/pca.hpp"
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
  const auto m = baselines::fit_splocs(d.faces, d.grid.F, o);
  ASSERT_EQ(m.num_components(), 6);
  std::vector<int> covered(3, 0);
  for (const auto& [bump, leak] : bump_owners(d, m)) {
    if (bump < 0) continue;
    EXPECT_LT(leak, 0.05) << "a component leaks off bump " << bump;
    ++covered[static_cast<std::size_t>(bump)];
  }
  for (int b = 0; b < 3; ++b)
    EXPECT_GE(covered[static_cast<std::size_t>(b)], 1) << "bump " << b << " has no component";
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

// Two fits sharing a SplocsShared (the report's K = 46 and K = ours' budget), run side by side, give the bits
// of each fitted alone: the shared initialisation's first K components are a K-component one's. A fit on
// other faces is refused by the cache.
TEST(Splocs, FitsThatShareACacheGiveTheBitsOfFitsApart) {
  const auto d = bump_sequence(40, false, 7);
  baselines::SplocsOptions o4, o6;
  o4.components = 4;
  o6.components = 6;
  const auto alone4 = baselines::fit_splocs(d.faces, d.grid.F, o4);
  const auto alone6 = baselines::fit_splocs(d.faces, d.grid.F, o6);
  const auto shared = std::make_shared<baselines::SplocsShared>(6, 2);
  o4.shared = o6.shared = shared;
  baselines::SplocsModel with4, with6;
  std::thread other([&] { with6 = baselines::fit_splocs(d.faces, d.grid.F, o6); });
  with4 = baselines::fit_splocs(d.faces, d.grid.F, o4);
  other.join();
  for (const auto* pair : {&alone4, &alone6}) {
    const auto& a = *pair;
    const auto& b = pair == &alone4 ? with4 : with6;
    EXPECT_EQ(a.components, b.components) << a.num_components();
    EXPECT_EQ(a.weights, b.weights);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) EXPECT_EQ(a.history[i].data, b.history[i].data);
  }
  auto moved = d.faces;
  moved[0](0, 0) += 1.0;
  const auto other_cache = std::make_shared<baselines::SplocsShared>(6, 2);
  o4.shared = other_cache;
  (void)baselines::fit_splocs(d.faces, d.grid.F, o4);
  EXPECT_THROW(baselines::fit_splocs(moved, d.grid.F, o4), Error);
}

// The ADMM runs on vertex chunks over threads; each chunk's sums are added in chunk order, so the thread
// count changes nothing, bit for bit. The data term reported is |X - W C|^2 of the returned model.
TEST(Splocs, ThreadCountChangesNothingAndTheDataTermIsTheModels) {
  const auto d = bump_sequence(40, false, 7);
  baselines::SplocsOptions o;
  o.components = 6;
  o.threads = 1;
  const auto one = baselines::fit_splocs(d.faces, d.grid.F, o);
  o.threads = 2;
  const auto two = baselines::fit_splocs(d.faces, d.grid.F, o);
  EXPECT_EQ(one.components, two.components);
  EXPECT_EQ(one.weights, two.weights);
  ASSERT_EQ(one.history.size(), two.history.size());
  for (std::size_t i = 0; i < one.history.size(); ++i) {
    EXPECT_EQ(one.history[i].data, two.history[i].data);
    EXPECT_EQ(one.history[i].sparsity, two.history[i].sparsity);
  }
  double data = 0;
  for (std::size_t i = 0; i < d.faces.size(); ++i) {
    mesh::Vertices r = d.faces[i] - two.mean;
    for (int k = 0; k < two.num_components(); ++k)
      r -= two.weights(static_cast<Eigen::Index>(i), k) * two.component(k);
    data += r.squaredNorm();
  }
  EXPECT_NEAR(data * two.scale * two.scale, two.history.back().data, 1e-9 * two.history.back().data);
}

// The greedy initialisation multiplies by the residual on the support's column ranges only: those ranges
// hold every support column, start at a multiple of 8, end at one or at the end, and the row vector's product
// with each range is, bit for bit, the whole product's columns (the initialisation's bits do not change).
TEST(Splocs, TheSupportsColumnRangesGiveTheWholeProductsBits) {
  std::mt19937 g(5);
  std::normal_distribution<double> N(0.0, 1.0);
  for (const Eigen::Index nv : {1, 2, 3, 5, 37, 400}) {
    for (const Eigen::Index nf : {17, 135}) {
      const Eigen::Index n3 = 3 * nv;
      Eigen::MatrixXd R(nf, n3);
      for (Eigen::Index i = 0; i < R.size(); ++i) R.data()[i] = N(g);
      Eigen::VectorXd w(nf);
      for (Eigen::Index i = 0; i < nf; ++i) w(i) = N(g);
      const Eigen::RowVectorXd whole = w.transpose() * R / 0.7;
      // Supports: one vertex (the first, a middle one, the last), a scattered set, every vertex.
      std::vector<Eigen::RowVectorXd> supports;
      for (const Eigen::Index v : {Eigen::Index{0}, nv / 2, nv - 1}) {
        Eigen::RowVectorXd s = Eigen::RowVectorXd::Zero(nv);
        s(v) = 0.5;
        supports.push_back(s);
      }
      Eigen::RowVectorXd scattered = Eigen::RowVectorXd::Zero(nv);
      for (Eigen::Index v = 0; v < nv; v += 7) scattered(v) = 1.0;
      supports.push_back(scattered);
      supports.push_back(Eigen::RowVectorXd::Ones(nv));
      for (const auto& s : supports) {
        const auto ranges = baselines::splocs_column_ranges(s, n3);
        std::vector<bool> covered(static_cast<std::size_t>(n3), false);
        for (const auto& [lo, len] : ranges) {
          EXPECT_EQ(lo % 8, 0);
          EXPECT_TRUE((lo + len) % 8 == 0 || lo + len == n3) << lo << " " << len;
          EXPECT_TRUE(len >= 2 || n3 == 1) << len;
          const Eigen::RowVectorXd part = w.transpose() * R.middleCols(lo, len) / 0.7;
          for (Eigen::Index c = 0; c < len; ++c) {
            EXPECT_EQ(part(c), whole(lo + c)) << "nv " << nv << " nf " << nf << " column " << lo + c;
            covered[static_cast<std::size_t>(lo + c)] = true;
          }
        }
        for (Eigen::Index c = 0; c < n3; ++c)
          if (s(c / 3) != 0) EXPECT_TRUE(covered[static_cast<std::size_t>(c)]) << "column " << c;
      }
    }
  }
}

TEST(Splocs, SignedVariantKeepsMaxAbsWeightOne) {
  const auto d = bump_sequence(30, true, 3);
  baselines::SplocsOptions o;
  o.components = 3;
  o.signed_weights = true;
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

// The reference scales the whole sequence into a -0.5..0.5 box by the largest bounding-box extent of any
// frame (verts.ptp(axis=1).max()), so the support radii are d_min and d_max times that length, not the
// mean's extent. One face of the sequence is stretched by 1.5 in x: the reference's length is 36, the mean's
// about 25. With no outer iteration a component is its initialisation, nonzero only within d_max (0.7) of
// its source vertex; that radius shows which length was used.
TEST(Splocs, SupportRadiiFollowTheReferencesBoundingBoxRule) {
  const auto grid = test::triangle_grid(24, 24);  // x in [-12, 12], y in [0, 24]: extent 24
  SplitMix64 rng(5);
  std::vector<mesh::Vertices> faces;
  for (int f = 0; f < 12; ++f) {
    mesh::Vertices V = grid.V;
    V.col(2).array() += (2 * rng.uniform01() - 1) * (1.0 + 0.02 * V.col(0).array());
    if (f == 7) V.col(0) *= 1.5;
    faces.push_back(V);
  }
  EXPECT_DOUBLE_EQ(baselines::splocs_extent(faces), 36.0);
  mesh::Vertices mean = mesh::Vertices::Zero(grid.V.rows(), 3);
  for (const auto& f : faces) mean += f / static_cast<double>(faces.size());
  const double mean_extent = (mean.colwise().maxCoeff() - mean.colwise().minCoeff()).maxCoeff();
  ASSERT_LT(mean_extent, 26.0);

  baselines::SplocsOptions o;
  o.components = 1;
  o.outer_iterations = 0;
  const auto m = baselines::fit_splocs(faces, grid.F, o);
  EXPECT_DOUBLE_EQ(m.extent, 36.0);
  // The source is the vertex of largest residual motion: a corner of the stretched face (it moves 6 in x).
  const mesh::Vertices C = m.component(0);
  const Eigen::VectorXd mag = C.rowwise().norm();
  Eigen::Index src = 0;
  (m.mean - faces[7]).rowwise().squaredNorm().maxCoeff(&src);
  double reach = 0;
  for (Eigen::Index v = 0; v < mag.size(); ++v)
    if (mag(v) > 0) reach = std::max(reach, (m.mean.row(v) - m.mean.row(src)).norm());
  // Heat geodesics on the grid are within a cell or two of the straight-line distance.
  EXPECT_NEAR(reach, 0.7 * 36.0, 2.5) << "support radius in units of another length";
  EXPECT_GT(reach, 0.7 * mean_extent + 4.0);
}

// The reference's own default rest shape is the first frame: the data is taken relative to it, the
// geodesics run on it, and the model reconstructs each face as that face plus W C.
TEST(Splocs, FirstFrameRestShapeIsTheFirstFace) {
  const auto d = bump_sequence(30, false, 9);
  baselines::SplocsOptions o;
  o.components = 4;
  o.rest = baselines::SplocsRest::first;
  const auto m = baselines::fit_splocs(d.faces, d.grid.F, o);
  EXPECT_EQ(m.rest, baselines::SplocsRest::first);
  EXPECT_EQ(m.mean, d.faces[0]);
  double data = 0;
  for (std::size_t i = 0; i < d.faces.size(); ++i) {
    mesh::Vertices r = d.faces[i] - m.mean;
    for (int k = 0; k < m.num_components(); ++k)
      r -= m.weights(static_cast<Eigen::Index>(i), k) * m.component(k);
    data += r.squaredNorm();
  }
  EXPECT_NEAR(data * m.scale * m.scale, m.history.back().data, 1e-9 * m.history.back().data);
  // The mean rest shape fits the same faces differently.
  o.rest = baselines::SplocsRest::mean;
  EXPECT_NE(baselines::fit_splocs(d.faces, d.grid.F, o).mean, m.mean);
  EXPECT_EQ(baselines::splocs_rest_from_name("first"), baselines::SplocsRest::first);
  EXPECT_THROW(baselines::splocs_rest_from_name("median"), Error);
}

// Local SPLOCS two ways (group_delta). Two components, measurement 0 moves only component 0. The paper's
// rule applies component 0's row of the mapping fitted jointly on both; the refit variant projects the
// train faces on component 0 alone and fits the mapping to that. With orthogonal components the two agree;
// with overlapping ones the refit weight takes over the share of measurement 1 that component 1 carried.
TEST(Splocs, LocalRefitRefitsTheMappingOnTheChosenComponents) {
  const int n = 40, nv = 6;
  const auto nm = static_cast<Eigen::Index>(measure::measurement_table().size());
  SplitMix64 rng(21);
  NormalDeviates normal(rng);
  for (const bool correlated : {false, true}) {
    baselines::LinearGroup g;
    for (int v = 0; v < nv; ++v) g.domain.push_back(v);
    g.mean = Eigen::VectorXd::Zero(3 * nv);
    g.basis = Eigen::MatrixXd::Zero(3 * nv, 2);
    g.basis.col(0).head(9).setOnes();                         // vertices 0-2
    g.basis.col(1).tail(9).setOnes();                         // vertices 3-5
    if (correlated) g.basis.col(1).head(9).setConstant(0.5);  // overlaps component 0
    Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(nm, n), X(3 * nv, n);
    for (int i = 0; i < n; ++i) {
      const double a = normal(), b = normal();
      X.col(i) = a * g.basis.col(0) + b * g.basis.col(1);
      Z(0, i) = a + 0.1 * normal();  // measurement 0 reads component 0's amount
      Z(1, i) = b + 0.1 * normal();
    }
    const std::vector<int> S = {0, 1};
    const Eigen::MatrixXd gram = g.basis.transpose() * g.basis, inner = g.basis.transpose() * X;
    g.map = regression::fit_mapping(Z, regression::pseudo_inverse(gram) * inner, S);
    g.active = Eigen::Matrix<char, Eigen::Dynamic, Eigen::Dynamic>::Zero(nm, 2);
    g.active(0, 0) = 1;
    g.active(1, 1) = 1;
    // The edit of measurement 0 moves measurement 1 too (a coupled measurement), which the joint fit gives
    // to component 1 alone.
    Eigen::VectorXd dz = Eigen::VectorXd::Zero(nm);
    dz(0) = 1.0;
    dz(1) = 1.0;
    const Eigen::VectorXd joint = baselines::group_delta(g, dz, {0});
    EXPECT_EQ(joint(1), 0.0);
    EXPECT_NEAR(joint(0), g.map.delta(dz)(0), 1e-12);
    auto refit = std::make_shared<baselines::LinearGroup::Refit>();
    refit->gram = gram;
    refit->inner = inner;
    refit->Z = Z;
    refit->measurements = S;
    g.refit = refit;
    const Eigen::VectorXd own = baselines::group_delta(g, dz, {0});
    EXPECT_EQ(own(1), 0.0);
    // Independently: the train faces' least-squares weights on component 0 alone, then their mapping.
    const Eigen::MatrixXd b0 = (g.basis.col(0).transpose() * X) / g.basis.col(0).squaredNorm();
    EXPECT_NEAR(own(0), regression::fit_mapping(Z, b0, S).delta(dz)(0), 1e-12);
    if (correlated)
      EXPECT_GT(std::abs(own(0) - joint(0)), 0.05) << "the refit changed nothing on correlated components";
    else
      EXPECT_NEAR(own(0), joint(0), 1e-12);
    // Each set of moving components keeps its own mapping (computed once): the edit of measurement 1 is
    // component 1's own fit, and measurement 0 again gives the first answer bit for bit.
    const Eigen::VectorXd own1 = baselines::group_delta(g, dz, {1});
    EXPECT_EQ(own1(0), 0.0);
    const Eigen::MatrixXd b1 = (g.basis.col(1).transpose() * X) / g.basis.col(1).squaredNorm();
    EXPECT_NEAR(own1(1), regression::fit_mapping(Z, b1, S).delta(dz)(0), 1e-12);
    const Eigen::VectorXd again = baselines::group_delta(g, dz, {0});
    EXPECT_EQ(again(0), own(0));
    EXPECT_EQ(again(1), 0.0);
    EXPECT_EQ(refit->mappings.size(), 2u);
  }
}

// Two halves of a grid moving independently: left by a, right by b (broad bumps), plus a little noise.
TEST(ClusteredPca, SeparatesIndependentHalvesIntoConnectedRegions) {
  const auto grid = test::quad_grid(24, 12);  // x in [-12, 12]
  SplitMix64 rng(11);
  std::vector<mesh::Vertices> faces;
  mesh::Vertices mean = mesh::Vertices::Zero(grid.V.rows(), 3);
  for (int f = 0; f < 30; ++f) {
    const double a = 2 * rng.uniform01() - 1, b = 2 * rng.uniform01() - 1;
    mesh::Vertices V = grid.V;
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
      const double x = V(v, 0), y = V(v, 1) - 6;
      V(v, 2) +=
          a * std::exp(-((x + 6) * (x + 6) + y * y) / 18) + b * std::exp(-((x - 6) * (x - 6) + y * y) / 18);
      V(v, 2) += 0.01 * (rng.uniform01() - 0.5);
    }
    faces.push_back(V);
    mean += V;
  }
  mean /= static_cast<double>(faces.size());
  baselines::ClusteringOptions o;
  o.clusters = 2;
  const auto c = baselines::spectral_clustering(faces, mesh::Mesh{mean, grid.F}, o);
  ASSERT_EQ(c.clusters, 2);
  int left = -1, right = -1, wrong = 0;
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v) {
    const int l = c.labels[static_cast<std::size_t>(v)];
    if (grid.V(v, 0) < -2) {
      if (left < 0) left = l;
      wrong += l != left;
    } else if (grid.V(v, 0) > 2) {
      if (right < 0) right = l;
      wrong += l != right;
    }
  }
  EXPECT_NE(left, right);
  EXPECT_EQ(wrong, 0);
  // Each region is connected.
  const auto adj = mesh::vertex_adjacency(grid.F, grid.num_vertices());
  for (int k = 0; k < 2; ++k) {
    std::vector<char> in(c.labels.size());
    for (std::size_t v = 0; v < in.size(); ++v) in[v] = c.labels[v] == k;
    EXPECT_EQ(mesh::connected_components(adj, in).size(), 1u) << "region " << k;
  }
  // The halves mirror onto each other: a symmetric clustering.
  EXPECT_GT(c.symmetry, 0.95);
  // Region PCAs over the grown regions, one ring of overlap: the seam vertices are covered twice.
  const auto cp = baselines::fit_clustered_pca(faces, mesh::Mesh{mean, grid.F}, o, 46);
  ASSERT_EQ(cp.regions.size(), 2u);
  EXPECT_EQ(cp.coverage.minCoeff(), 1.0);
  EXPECT_EQ(cp.coverage.maxCoeff(), 2.0);
}

// The subspace solves, the k-means restarts and the regions' PCAs run on threads; the fit is the same bits on
// one thread and on several.
TEST(ClusteredPca, TheFitDoesNotDependOnTheThreadCount) {
  const auto grid = test::triangle_grid(14, 10);
  SplitMix64 rng(11);
  std::vector<mesh::Vertices> faces;
  mesh::Vertices mean = mesh::Vertices::Zero(grid.V.rows(), 3);
  for (int f = 0; f < 16; ++f) {
    mesh::Vertices V = grid.V;
    for (Eigen::Index v = 0; v < V.rows(); ++v) V(v, 2) += std::sin(V(v, 0) * (1 + f % 3)) * rng.uniform01();
    faces.push_back(V);
    mean += V;
  }
  mean /= static_cast<double>(faces.size());
  baselines::ClusteringOptions o;
  o.clusters = 5;
  o.kmeans_restarts = 7;
  o.threads = 1;
  const auto one = baselines::fit_clustered_pca(faces, mesh::Mesh{mean, grid.F}, o, 6);
  o.threads = 3;
  const auto three = baselines::fit_clustered_pca(faces, mesh::Mesh{mean, grid.F}, o, 6);
  EXPECT_EQ(one.clustering.labels, three.clustering.labels);
  EXPECT_EQ(one.clustering.subspace_iterations, three.clustering.subspace_iterations);
  ASSERT_EQ(one.regions.size(), three.regions.size());
  for (std::size_t r = 0; r < one.regions.size(); ++r) {
    EXPECT_EQ(one.regions[r].domain, three.regions[r].domain) << "region " << r;
    EXPECT_TRUE(one.regions[r].basis == three.regions[r].basis) << "region " << r;
  }
  EXPECT_EQ(one.truncated, three.truncated);
}

// An equal budget: each region keeps its first eigenvector, the rest follow the largest variances over
// every region, and the total is the budget.
TEST(ClusteredPca, BudgetSplitsTheEigenvectorsByExplainedVariance) {
  baselines::ClusteredPca c;
  const std::vector<std::vector<double>> variances = {{9, 5, 1, 0.5}, {6, 4, 3, 0.2}, {2, 0.1}};
  for (const auto& v : variances) {
    pca::PcaBasis p;
    p.variance = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
    p.basis = Eigen::MatrixXd::Identity(6, static_cast<Eigen::Index>(v.size()));
    c.regions.push_back(p);
  }
  EXPECT_EQ(baselines::num_coefficients(c), 10);
  // Budget 6: the firsts (9, 6, 2), then 5, 4, 3.
  const auto b = baselines::with_budget(c, 6);
  EXPECT_EQ(b.regions[0].num_components(), 2);
  EXPECT_EQ(b.regions[1].num_components(), 3);
  EXPECT_EQ(b.regions[2].num_components(), 1);
  EXPECT_EQ(b.regions[1].variance.size(), 3);
  EXPECT_EQ(baselines::num_coefficients(b), 6);
  EXPECT_EQ(baselines::num_coefficients(baselines::with_budget(c, 3)), 3);
  EXPECT_THROW(baselines::with_budget(c, 2), Error);   // below one per region
  EXPECT_THROW(baselines::with_budget(c, 11), Error);  // more than the regions hold
}

// A budget cut from a fit whose regions were capped is exact unless the split fills a capped region (which
// might have won more eigenvectors): then the same split as from the uncapped regions, else refused.
TEST(ClusteredPca, ABudgetCutFromACappedFitIsExactOnlyBelowTheCap) {
  baselines::ClusteredPca full;
  const std::vector<std::vector<double>> variances = {{9, 8, 7, 6, 5}, {4, 3, 2, 1, 0.5}};
  for (const auto& v : variances) {
    pca::PcaBasis p;
    p.variance = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
    p.basis = Eigen::MatrixXd::Identity(6, static_cast<Eigen::Index>(v.size()));
    full.regions.push_back(p);
  }
  const auto capped = [&](int cap) {  // what fit_clustered_pca(..., cap) keeps of `full`
    baselines::ClusteredPca c = full;
    for (auto& p : c.regions) {
      c.truncated.push_back(cap < p.num_components());
      p.basis.conservativeResize(Eigen::NoChange, cap);
      p.variance.conservativeResize(cap);
    }
    return c;
  };
  const auto c3 = capped(3);
  // Budget 4: the firsts (9, 4), then 8, 7 -> (3, 1): region 0 reaches its cap of 3 and had 6 and 5 left;
  // at budget 5 the cap binds (the full regions give region 0 a fourth).
  EXPECT_FALSE(baselines::budget_is_exact(c3, 4));
  EXPECT_EQ(baselines::with_budget(full, 5).regions[0].num_components(), 4);  // the cap did bind
  EXPECT_EQ(baselines::with_budget(c3, 5).regions[0].num_components(), 3);
  // Budget 3: (2, 1), below the cap: the same split and eigenvectors as from the full regions.
  ASSERT_TRUE(baselines::budget_is_exact(c3, 3));
  const auto a = baselines::with_budget(c3, 3), b = baselines::with_budget(full, 3);
  for (std::size_t r = 0; r < a.regions.size(); ++r) {
    EXPECT_EQ(a.regions[r].num_components(), b.regions[r].num_components());
    EXPECT_EQ(a.regions[r].basis, b.regions[r].basis);
  }
  // An uncapped fit is exact at any budget it holds, even when the split takes a region's last eigenvector.
  EXPECT_TRUE(baselines::budget_is_exact(full, 9));
  EXPECT_TRUE(baselines::budget_is_exact(capped(5), 9));
}

TEST(ClusteredPca, SymmetryScoreSeesALopsidedLabelling) {
  const auto grid = test::quad_grid(10, 4);  // x in [-5, 5]
  std::vector<int> sym(grid.V.rows()), lop(grid.V.rows());
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v) {
    sym[static_cast<std::size_t>(v)] = std::abs(grid.V(v, 0)) < 2.5 ? 0 : 1;  // centre vs both sides
    lop[static_cast<std::size_t>(v)] = grid.V(v, 0) < -2.5 ? 0 : 1;           // one side vs the rest
  }
  EXPECT_DOUBLE_EQ(baselines::clustering_symmetry(sym, 2, grid.V), 1.0);
  EXPECT_LT(baselines::clustering_symmetry(lop, 2, grid.V), 0.8);
}

TEST(GlobalPca, AllEigenvectorsReconstructTrainFacesExactly) {
  const auto grid = test::triangle_grid(8, 8);
  SplitMix64 rng(5);
  std::vector<mesh::Vertices> faces;
  for (int f = 0; f < 12; ++f) {
    mesh::Vertices V = grid.V;
    for (Eigen::Index i = 0; i < V.size(); ++i) V.data()[i] += 0.3 * (rng.uniform01() - 0.5);
    faces.push_back(V);
  }
  mesh::Vertices mean = mesh::Vertices::Zero(grid.V.rows(), 3);
  for (const auto& f : faces) mean += f;
  mean /= static_cast<double>(faces.size());
  const measure::Landmarks no_landmarks;
  baselines::TrainingSet t;
  t.faces = &faces;
  t.mean = mesh::Mesh{mean, grid.F};
  t.Z = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(measure::measurement_table().size()), 12);
  for (Eigen::Index i = 0; i < t.Z.size(); ++i) t.Z.data()[i] = rng.uniform01();
  t.measurements = {0, 1, 2};
  t.landmarks = &no_landmarks;
  const auto all = baselines::make_global_pca(t, 1000);  // 11 = #faces - 1 components
  ASSERT_EQ(all->groups()[0].basis.cols(), 11);
  const auto few = baselines::make_global_pca(t, 3);
  double few_error = 0;
  for (const auto& f : faces) {
    EXPECT_LT((all->reconstruct(all->project(f)) - f).cwiseAbs().maxCoeff(), 1e-9);
    few_error += (few->reconstruct(few->project(f)) - f).norm();
  }
  EXPECT_GT(few_error, 1e-3);  // three eigenvectors do not reproduce random faces
  // An edit moves every component's weight by the mapping's Δb, nothing else.
  Eigen::VectorXd dz = Eigen::VectorXd::Zero(t.Z.rows());
  dz(1) = 1.0;
  const auto c = all->project(faces[0]);
  const auto e = all->edit(c, dz, {1});
  EXPECT_TRUE((e[0] - c[0]).isApprox(all->groups()[0].map.delta(dz)));
}
