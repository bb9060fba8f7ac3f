// blend: the cotangent Laplacian and the Laplacian blender (Eq. 5) on the ICT head.
#include <gtest/gtest.h>
#include <algorithm>
#include <map>
#include <memory>
#include <optional>

#include <Eigen/Cholesky>

#include <Eigen/Geometry>

#include "partface/base/error.hpp"
#include "partface/blend/blender.hpp"
#include "partface/blend/fast_blender.hpp"
#include "partface/blend/ring_solver.hpp"
#include "partface/build/build.hpp"
#include "partface/mesh/laplacian.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/model/part_model.hpp"
#include "support/test_support.hpp"

using namespace partface;

TEST(Laplacian, SymmetricRowsSumToZeroAndLinearPrecision) {
  // A bumpy but non-degenerate triangle grid.
  mesh::Mesh g = test::triangle_grid(6, 6, 1.0);
  for (Eigen::Index i = 0; i < g.V.rows(); ++i) g.V(i, 0) += 0.1 * std::sin(3.0 * g.V(i, 1));
  const auto lap = mesh::cotangent_laplacian(g.V, mesh::triangulate(g.F, g.V));
  const Eigen::SparseMatrix<double>& L = lap.L;
  EXPECT_LT((Eigen::MatrixXd(L) - Eigen::MatrixXd(L.transpose())).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((L * Eigen::VectorXd::Ones(L.rows())).cwiseAbs().maxCoeff(), 1e-12);
  // On a planar mesh the cotangent Laplacian of a linear function vanishes at interior vertices.
  mesh::Mesh flat = test::triangle_grid(6, 6, 1.0);
  for (Eigen::Index i = 0; i < flat.V.rows(); ++i)
    flat.V(i, 0) += 0.15 * ((i * 7) % 5 - 2) / 2.0 * (i % 7 != 0);
  // No clamping here: the raw cotangent weights have linear precision, right angles included.
  const auto lf = mesh::cotangent_laplacian(flat.V, mesh::triangulate(flat.F, flat.V), -1e300);
  EXPECT_EQ(lf.clamped, 0);
  const Eigen::VectorXd f =
      2.0 * flat.V.col(0) - 3.0 * flat.V.col(1) + Eigen::VectorXd::Constant(flat.V.rows(), 1.0);
  const Eigen::VectorXd Lf = lf.L * f;
  const auto loops = mesh::boundary_loops(flat.F, flat.num_vertices());
  std::vector<char> on_boundary(static_cast<std::size_t>(flat.num_vertices()), 0);
  for (int v : loops.at(0)) on_boundary[v] = 1;
  for (int v = 0; v < flat.num_vertices(); ++v)
    if (!on_boundary[v]) {
      EXPECT_NEAR(Lf(v), 0.0, 1e-10) << v;
    }
}

// The local edit's ring blend: unknowns inside a flat grid, every other vertex known on a linear field. The
// cotangent Laplacian of a linear field vanishes at interior vertices, so the least squares over the rows the
// unknowns reach has a zero residual there: the unknowns take the field.
TEST(RingSolver, ReproducesALinearFieldFromItsKnownNeighbours) {
  mesh::Mesh g = test::triangle_grid(9, 9, 1.0);
  const auto lap = mesh::cotangent_laplacian(g.V, mesh::triangulate(g.F, g.V), -1e300);
  const Eigen::SparseMatrix<double>& L = lap.L;
  Eigen::MatrixXd f(g.V.rows(), 2);
  f.col(0) = 2.0 * g.V.col(0) - 3.0 * g.V.col(1) + Eigen::VectorXd::Constant(g.V.rows(), 1.0);
  f.col(1) = 0.5 * g.V.col(1);
  std::vector<int> unknown;
  std::vector<char> is_unknown(static_cast<std::size_t>(g.V.rows()), 0);
  for (int v = 0; v < g.V.rows(); ++v)
    if (std::abs(g.V(v, 0)) < 2 && g.V(v, 1) > 3.5 && g.V(v, 1) < 6.5) {  // far from the border
      unknown.push_back(v);
      is_unknown[static_cast<std::size_t>(v)] = 1;
    }
  ASSERT_GE(unknown.size(), 4u);
  const blend::RingSolver ring(L, unknown);
  const auto& rows = ring.rows();
  // The rows are the unknowns and their known neighbours (more rows than unknowns: a least squares).
  EXPECT_GT(rows.size(), unknown.size());
  for (int u : unknown) EXPECT_NE(std::find(rows.begin(), rows.end(), u), rows.end());
  // rhs: the target Laplacian (0) less the known vertices' part, row by row.
  Eigen::MatrixXd known = f;
  for (int u : unknown) known.row(u).setZero();
  const Eigen::MatrixXd Lk = L * known;
  Eigen::MatrixXd rhs(static_cast<Eigen::Index>(rows.size()), 2);
  for (std::size_t q = 0; q < rows.size(); ++q) rhs.row(static_cast<Eigen::Index>(q)) = -Lk.row(rows[q]);
  const Eigen::MatrixXd x = ring.solve(rhs);
  ASSERT_EQ(x.rows(), static_cast<Eigen::Index>(unknown.size()));
  for (std::size_t u = 0; u < unknown.size(); ++u)
    for (int c = 0; c < 2; ++c) EXPECT_NEAR(x(static_cast<Eigen::Index>(u), c), f(unknown[u], c), 1e-9);
  EXPECT_THROW(ring.solve(Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(rows.size()) + 1, 2)),
               partface::Error);
  // No unknowns: nothing to solve.
  const blend::RingSolver none(L, {});
  EXPECT_TRUE(none.rows().empty());
  EXPECT_EQ(none.solve(Eigen::MatrixXd(0, 3)).rows(), 0);
}

TEST(Laplacian, NegativeWeightsAreClampedAndCounted) {
  // Two triangles sharing an edge, both very obtuse at the far vertex: cot < 0.
  mesh::Vertices V(4, 3);
  V << 0, 0, 0, 10, 0, 0, 5, 0.5, 0, 5, -0.5, 0;
  mesh::Triangles T(2, 3);
  T << 0, 1, 2, 1, 0, 3;
  const auto lap = mesh::cotangent_laplacian(V, T);
  EXPECT_EQ(lap.clamped, 1);
  EXPECT_DOUBLE_EQ(lap.L.coeff(0, 1), mesh::kMinCotWeight);
}

// Numerical guard: a zero-area triangle (two vertices on top of each other) contributes nothing instead of
// an infinite cotangent; every row stays finite and sums to zero, and the Dirichlet block still factors.
TEST(Laplacian, DegenerateTrianglesGiveFiniteRows) {
  auto grid = test::triangle_grid(4, 4);
  grid.V.row(6) = grid.V.row(7);  // collapse an interior edge
  mesh::Triangles T(static_cast<Eigen::Index>(grid.F.size()), 3);
  for (std::size_t f = 0; f < grid.F.size(); ++f)
    T.row(static_cast<Eigen::Index>(f)) << grid.F[f][0], grid.F[f][1], grid.F[f][2];
  const auto lap = mesh::cotangent_laplacian(grid.V, T);
  const Eigen::MatrixXd L(lap.L);
  EXPECT_TRUE(L.allFinite());
  EXPECT_LT((L.rowwise().sum()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT(lap.clamped, 0);  // the collapsed triangles' zero weights are raised to the floor
  // -L on the interior (boundary held) is positive definite.
  std::vector<int> inner;
  for (int v = 0; v < grid.num_vertices(); ++v) {
    const double x = grid.V(v, 0), y = grid.V(v, 1);
    if (x > grid.V.col(0).minCoeff() && x < grid.V.col(0).maxCoeff() && y > grid.V.col(1).minCoeff() &&
        y < grid.V.col(1).maxCoeff())
      inner.push_back(v);
  }
  Eigen::MatrixXd A(inner.size(), inner.size());
  for (std::size_t i = 0; i < inner.size(); ++i)
    for (std::size_t j = 0; j < inner.size(); ++j) A(i, j) = -L(inner[i], inner[j]);
  EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(A).info(), Eigen::Success);
}

// The blending tests run on two data sets: the synthetic labelled surface (always, no ICT data needed) and
// the ICT faces (skipped without them).
struct BlendData {
  model::AlignedCohort aligned;
  parts::PartMask mask;
  model::PartModel model;
  std::unique_ptr<blend::Blender> blender;
};

const BlendData* blend_data(const std::string& source) {
  static std::map<std::string, std::unique_ptr<BlendData>> cache;
  auto& slot = cache[source];
  if (slot) return slot.get();
  model::CohortFaces faces;
  mesh::Polygons F;
  std::optional<parts::PartMask> mask;
  if (source == "synthetic") {
    const auto& s = test::synthetic_faces();
    faces = {"synthetic", s.train, s.validation, {}, {}};
    F = s.reference.F;
    mask = s.mask;
  } else {
    const auto* data = test::ict_dataset(20, 4);
    if (!data) return nullptr;
    faces = {"ict", data->train_raw, data->validation_raw, {}, {}};
    F = data->F;
  }
  auto d = std::make_unique<BlendData>();
  d->aligned = model::align_cohort(faces, F);
  d->mask = mask ? *mask : parts::read_mask(test::source_dir() / "scans/ict/mask.json", d->aligned.reference);
  d->model = model::fit_part_model(d->aligned.train, d->aligned.reference, d->mask, source);
  d->blender = std::make_unique<blend::Blender>(d->aligned.reference, d->mask);
  slot = std::move(d);
  return slot.get();
}

class Blending : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    const BlendData* d = blend_data(GetParam());
    if (!d) GTEST_SKIP() << "ICT data not found";
    aligned_ = &d->aligned;
    mask_ = &d->mask;
    model_ = &d->model;
    blender_ = d->blender.get();
  }
  const model::AlignedCohort* aligned_ = nullptr;
  const parts::PartMask* mask_ = nullptr;
  const model::PartModel* model_ = nullptr;
  const blend::Blender* blender_ = nullptr;
};
INSTANTIATE_TEST_SUITE_P(Data, Blending, ::testing::Values("synthetic", "ict"),
                         [](const auto& info) { return info.param; });

TEST_P(Blending, EveryEigenvectorGivesBackEachTrainFace) {
  for (std::size_t i = 0; i < aligned_->train.size(); i += 4) {
    const auto b = model::project_face(*model_, aligned_->train[i]);
    const auto r = blender_->blend(model::part_positions(*model_, b));
    EXPECT_LT((r.V - aligned_->train[i]).rowwise().norm().mean(), 0.01) << "face " << i;
  }
}

TEST_P(Blending, OutsideTheBlendRegionTheMaskReconstructionStaysExactly) {
  auto b = model::truncate(model::project_face(*model_, aligned_->validation[0]), {3, 2, 4, 1, 5});
  const auto X = model::part_positions(*model_, b);
  const auto r = blender_->blend(X);
  std::vector<char> omega(static_cast<std::size_t>(r.V.rows()), 0);
  for (int v : mask_->zones.blend_region) omega[v] = 1;
  int outside = 0;
  for (Eigen::Index v = 0; v < r.V.rows(); ++v) {
    if (omega[v]) continue;
    ++outside;
    ASSERT_EQ(r.V.row(v), X[static_cast<int>(parts::Part::mask)].row(v)) << v;
  }
  EXPECT_GT(outside, r.V.rows() / 3);
  // And inside, the blend did move vertices away from the mask reconstruction.
  double moved = 0;
  for (int v : mask_->zones.blend_region) moved = std::max(moved, (r.V.row(v) - X[4].row(v)).norm());
  EXPECT_GT(moved, 0.1);
}

TEST_P(Blending, ARotatedPartBlendsLikeTheUnrotatedOne) {
  const auto b = model::truncate(model::project_face(*model_, aligned_->validation[1]), {4, 4, 4, 4, 4});
  auto X = model::part_positions(*model_, b);
  // Rotate the nose's reconstruction by 4 degrees about its centroid.
  const int nose = static_cast<int>(parts::Part::nose);
  const auto& dom = model_->parts[nose].domain;
  const Eigen::RowVector3d c = mesh::gather(X[nose], dom).colwise().mean();
  const Eigen::Matrix3d Rot =
      Eigen::AngleAxisd(4.0 * M_PI / 180.0, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  auto Xr = X;
  for (int v : dom) Xr[nose].row(v) = (X[nose].row(v) - c) * Rot.transpose() + c;
  // Run the alternation to its fixed point: there R_nose absorbs the rotation exactly.
  const blend::BlendOptions converge{200, 1e-9, true};
  const auto plain = blender_->blend(X, converge);
  const auto rotated = blender_->blend(Xr, converge);
  EXPECT_TRUE(rotated.converged);
  EXPECT_LT((rotated.V - plain.V).rowwise().norm().maxCoeff(), 1e-4) << "mm";
  EXPECT_LT((rotated.R[nose] * Rot - plain.R[nose]).norm(), 1e-6);
  // With the paper's stop rule (< 0.01, at most 6 solves) the result is within 1 mm, and much closer than
  // a blend that ignores the rotation (R = I), which bends the nose.
  const auto plain6 = blender_->blend(X);
  const auto rotated6 = blender_->blend(Xr);
  const auto naive = blender_->blend(Xr, {1, 0.01, false});
  const double diff = (rotated6.V - plain6.V).rowwise().norm().maxCoeff();
  const double naive_diff = (naive.V - plain6.V).rowwise().norm().maxCoeff();
  EXPECT_LT(diff, 1.0);
  EXPECT_LT(diff, 0.5 * naive_diff);
  std::printf(
      "rotated nose: fixed-point diff %.2e mm; stop-rule diff %.3f mm after %zu solves; R = I diff %.3f mm\n",
      (rotated.V - plain.V).rowwise().norm().maxCoeff(), diff, rotated6.iterations.size(), naive_diff);
}

TEST_P(Blending, TheStopRuleFiresAsSpecified) {
  for (std::size_t i = 0; i < aligned_->validation.size(); ++i) {
    const auto b = model::truncate(model::project_face(*model_, aligned_->validation[i]), {6, 6, 6, 6, 6});
    const auto X = model::part_positions(*model_, b);
    const auto r = blender_->blend(X);
    ASSERT_FALSE(r.iterations.empty());
    EXPECT_LE(r.iterations.size(), 6u);
    for (std::size_t k = 0; k + 1 < r.iterations.size(); ++k)
      EXPECT_GE(r.iterations[k].rotation_change, 0.01);
    if (r.converged)
      EXPECT_LT(r.iterations.back().rotation_change, 0.01);
    else
      EXPECT_EQ(r.iterations.size(), 6u);
    const auto all = blender_->blend(X, {6, -1.0, true});  // never satisfied: the budget decides
    EXPECT_EQ(all.iterations.size(), 6u);
    EXPECT_FALSE(all.converged);
    const auto one = blender_->blend(X, {6, 1e9, true});
    EXPECT_EQ(one.iterations.size(), 1u);
  }
}

TEST_P(Blending, ExtremeWeightsNeverProduceNaN) {
  model::PartWeights b;
  for (int d = 0; d < parts::kNumParts; ++d) b[d] = 10.0 * model_->parts[d].variance.head(5).cwiseSqrt();
  const auto r = blender_->blend(model::part_positions(*model_, b));
  EXPECT_TRUE(r.V.allFinite());
}

TEST_P(Blending, FastPathAgreesWithTheDirectSolve) {
  const blend::FastBlender fast(*model_, *blender_, {8, 8, 8, 8, 8});
  for (const auto& counts : {std::array<int, 5>{0, 0, 0, 0, 0}, std::array<int, 5>{8, 3, 5, 1, 7}}) {
    const auto b = model::truncate(model::project_face(*model_, aligned_->validation[2]), counts);
    std::vector<double> direct_dge, quick_dge;
    const auto& truth = aligned_->validation[2];
    const auto direct =
        blender_->blend(model::part_positions(*model_, b), {}, [&](int, const mesh::Vertices& V) {
          direct_dge.push_back(model::geometric_error(V, truth, model_->mask).dge);
        });
    const auto quick = fast.blend(b, {}, [&](int, const mesh::Vertices& V) {
      quick_dge.push_back(model::geometric_error(V, truth, model_->mask).dge);
    });
    EXPECT_LT((direct.V - quick.V).cwiseAbs().maxCoeff(), 1e-8);
    // blend() takes the core covariances from the weights (a bilinear form), blend_responses from a pass
    // over the responses it is given: the same blend.
    std::array<Eigen::MatrixXd, parts::kNumParts> H;
    std::array<const Eigen::MatrixXd*, parts::kNumParts> ptr;
    for (int d = 0; d < parts::kNumParts; ++d) H[d] = fast.response(d, b[d]), ptr[d] = &H[d];
    const auto passed = fast.blend_responses(ptr, b);
    EXPECT_LT((passed.V - quick.V).cwiseAbs().maxCoeff(), 1e-10);
    for (int d = 0; d < parts::kNumBlendParts; ++d) EXPECT_LT((passed.R[d] - quick.R[d]).norm(), 1e-12);
    ASSERT_EQ(direct.iterations.size(), quick.iterations.size());
    for (std::size_t k = 0; k < direct.iterations.size(); ++k) {
      EXPECT_NEAR(direct.iterations[k].rotation_change, quick.iterations[k].rotation_change, 1e-9);
      EXPECT_NEAR(direct_dge[k], quick_dge[k], 1e-9);
    }
  }
  EXPECT_THROW(fast.response(0, Eigen::VectorXd::Zero(9)), Error);
}

// The fast blender keeps the rows of the components the part's first fields touch, and starts over should a
// later field reach another: here the eyes' mean and first seven eigenvectors are zero, so the first fields
// solved touch nothing and only eigenvector 8 reaches the blend region. The fast blend must still match the
// direct solve (keeping only the first fields' rows, the eyes' response would be lost).
TEST_P(Blending, FastPathKeepsTheRowsOnlyALaterEigenvectorReaches) {
  model::PartModel m = *model_;
  auto& eyes = m.parts[static_cast<int>(parts::Part::eyes)];
  ASSERT_GE(eyes.num_components(), 10);
  eyes.mean.setZero();
  eyes.basis.leftCols(7).setZero();
  const blend::FastBlender fast(m, *blender_, {10, 10, 10, 10, 10});
  EXPECT_FALSE(fast.response_rows(static_cast<int>(parts::Part::eyes)).empty());
  auto b = model::truncate(model::project_face(*model_, aligned_->validation[2]), {10, 10, 10, 10, 10});
  b[static_cast<int>(parts::Part::eyes)].setZero();
  b[static_cast<int>(parts::Part::eyes)](8) = 40.0;
  blend::BlendOptions linear;
  linear.rotations = false;
  const auto direct = blender_->blend(model::part_positions(m, b), linear);
  const auto quick = fast.blend(b, linear);
  EXPECT_LT((direct.V - quick.V).cwiseAbs().maxCoeff(), 1e-8);
  // The eyes' eigenvector 8 moves the blend region (the test would pass without it otherwise).
  auto b0 = b;
  b0[static_cast<int>(parts::Part::eyes)](8) = 0.0;
  EXPECT_GT((fast.blend(b0, linear).V - quick.V).cwiseAbs().maxCoeff(), 1e-3);
}

// The single-precision responses (the editor's) stay within 1e-4 mm of the double path, on faces with
// every part's weights set.
TEST_P(Blending, Float32ResponsesStayWithinATenthOfAMicronOfDouble) {
  const std::array<int, 5> counts{8, 8, 8, 8, 8};
  const blend::FastBlender fast(*model_, *blender_, counts);
  const blend::FastBlender fast32(*model_, *blender_, counts, blend::FastBlender::Precision::float32);
  double worst = 0;
  for (std::size_t i = 0; i < aligned_->validation.size(); ++i) {
    const auto b = model::truncate(model::project_face(*model_, aligned_->validation[i]), counts);
    const double moved =
        (fast.blend(b).V - fast.blend(model::truncate(b, {0, 0, 0, 0, 0})).V).cwiseAbs().maxCoeff();
    ASSERT_GT(moved, 0.1);  // the weights move the face, so the products matter
    worst = std::max(worst, (fast.blend(b).V - fast32.blend(b).V).cwiseAbs().maxCoeff());
  }
  std::printf("float32 responses: largest coordinate difference %.2e mm\n", worst);
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(worst, 0.0);  // it is the float path
  // Several faces blended together (the responses read once for all) are each face's blend, bit for bit,
  // in either precision; the weights differ in length, so the shorter ones' missing terms are skipped.
  // Also without the bilinear terms (a budget of 0, as a blender for every eigenvector has): the cores are
  // then summed for all the faces in one pass, each as blend() sums it alone.
  const blend::FastBlender passes(*model_, *blender_, counts, blend::FastBlender::Precision::float64, 0);
  for (const auto* f : {&fast, &fast32, &passes}) {
    std::vector<model::PartWeights> bs;
    for (std::size_t i = 0; i < 3 && i < aligned_->validation.size(); ++i)
      bs.push_back(model::truncate(model::project_face(*model_, aligned_->validation[i]),
                                   i == 1 ? std::array<int, 5>{3, 8, 0, 5, 8} : counts));
    // As the edits of one face come: a set that shares all parts but one with another (the shared parts'
    // responses are computed once), and a repeated set.
    if (bs.size() == 3) {
      auto mixed = bs[0];
      mixed[1] = bs[2][1];
      bs.push_back(mixed);
      bs.push_back(bs[2]);
    }
    const auto many = f->blend_many(bs);
    ASSERT_EQ(many.size(), bs.size());
    for (std::size_t i = 0; i < bs.size(); ++i) {
      const auto one = f->blend(bs[i]);
      EXPECT_EQ(many[i].V, one.V) << "face " << i;
      EXPECT_EQ(many[i].iterations.size(), one.iterations.size()) << "face " << i;
    }
    EXPECT_NE(many[0].V, many[1].V);
  }
}
