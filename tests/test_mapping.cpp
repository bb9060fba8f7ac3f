// mapping: measurement-to-weight mapping (Eq. 6-9), correlations and correlated edits (Eq. 11), edit plans,
// and measurement selection (§6.2).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <random>

#include "partface/base/error.hpp"
#include "partface/build/build.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/regression/regression.hpp"
#include "partface/select/measurement_selection.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

Eigen::MatrixXd gaussian(int rows, int cols, unsigned seed) {
  std::mt19937 g(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::MatrixXd M(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) M(i, j) = N(g);
  return M;
}

}  // namespace

TEST(Mapping, RecoversAnExactLinearMapAndReproducesTrainWeights) {
  // 6 measurements on 40 faces; weights b = A z + c exactly, using measurements 0, 2, 5.
  const Eigen::MatrixXd F = 50.0 + 5.0 * gaussian(6, 40, 1).array();
  const auto s = regression::fit_standardizer(F);
  const Eigen::MatrixXd Z = s.apply(F);
  const Eigen::MatrixXd A = gaussian(4, 3, 2);
  const Eigen::VectorXd c = gaussian(4, 1, 3);
  Eigen::MatrixXd Zs(3, 40);
  Zs << Z.row(0), Z.row(2), Z.row(5);
  const Eigen::MatrixXd B = (A * Zs).colwise() + c;
  const auto map = regression::fit_mapping(Z, B, {0, 2, 5});
  EXPECT_LT((map.M.leftCols(3) - A).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((map.M.col(3) - c).cwiseAbs().maxCoeff(), 1e-10);
  for (int i = 0; i < 40; ++i) EXPECT_LT((map.predict(Z.col(i)) - B.col(i)).norm(), 1e-10);
  // An edit moves the weights by M [Δz; 0] (Eq. 9): the intercept does not enter.
  Eigen::VectorXd dz = Eigen::VectorXd::Zero(6);
  dz(2) = 1.5;
  dz(1) = 7.0;  // not in the set: ignored
  EXPECT_LT((map.delta(dz) - 1.5 * A.col(1)).norm(), 1e-10);
  EXPECT_TRUE(map.uses(5));
  EXPECT_FALSE(map.uses(1));
}

// Numerical guard: two identical measurement rows make [z_S; 1] rank-deficient; the mapping stays finite,
// reports the rank, and still reproduces the train weights (the duplicate adds nothing).
TEST(Mapping, RankDeficientMeasurementsAreDetectedAndStayFinite) {
  Eigen::MatrixXd F = 50.0 + 5.0 * gaussian(4, 30, 4).array();
  F.row(3) = F.row(1);  // measurement 3 duplicates measurement 1
  const auto s = regression::fit_standardizer(F);
  const Eigen::MatrixXd Z = s.apply(F);
  const Eigen::MatrixXd B = gaussian(2, 2, 5) * Z.topRows(2);
  const auto full = regression::fit_mapping(Z, B, {0, 1, 2});
  EXPECT_EQ(full.rank, 4);
  const auto dup = regression::fit_mapping(Z, B, {0, 1, 3});
  EXPECT_EQ(dup.rank, 3);  // 4 columns, one repeated
  EXPECT_TRUE(dup.M.allFinite());
  for (int i = 0; i < 30; ++i) EXPECT_LT((dup.predict(Z.col(i)) - B.col(i)).norm(), 1e-9);
  // The pseudo-inverse splits the duplicated direction evenly between the two copies.
  EXPECT_NEAR(dup.M(0, 1), dup.M(0, 2), 1e-9);
}

TEST(Mapping, ConstantMeasurementsAreFlaggedAndUncorrelated) {
  Eigen::MatrixXd F = gaussian(3, 20, 4);
  F.row(1).setConstant(42.0);
  const auto s = regression::fit_standardizer(F);
  EXPECT_TRUE(s.constant[1]);
  EXPECT_FALSE(s.constant[0]);
  EXPECT_DOUBLE_EQ(s.sd(1), 1.0);
  const Eigen::MatrixXd R = regression::correlation(F);
  EXPECT_DOUBLE_EQ(R(1, 0), 0.0);
  EXPECT_DOUBLE_EQ(R(1, 1), 1.0);
  EXPECT_NEAR(R(0, 2), R(2, 0), 1e-15);
}

TEST(CorrelatedEdit, LocksHoldAndUncorrelatedMeasurementsStay) {
  Eigen::MatrixXd C = Eigen::MatrixXd::Identity(4, 4);
  C(0, 1) = C(1, 0) = 0.8;  // 0 and 1 correlated
  C(0, 2) = C(2, 0) = 0.5;  // 0 and 2 correlated
  C(1, 2) = C(2, 1) = 0.4;  // 3 uncorrelated with all
  Eigen::VectorXd one(1);
  one << 2.0;
  const Eigen::VectorXd d = regression::correlated_delta(C, {0}, one);
  EXPECT_DOUBLE_EQ(d(0), 2.0);
  EXPECT_NEAR(d(1), 1.6, 1e-12);  // Cor_10 * Δz_0
  EXPECT_NEAR(d(2), 1.0, 1e-12);
  EXPECT_NEAR(d(3), 0.0, 1e-12);  // correlation 0: unchanged
  Eigen::VectorXd two(2);
  two << 2.0, 0.0;  // measurement 1 locked
  const Eigen::VectorXd l = regression::correlated_delta(C, {0, 1}, two);
  EXPECT_DOUBLE_EQ(l(1), 0.0);
  // Gaussian conditional mean of 2 given z0 = 2, z1 = 0.
  Eigen::Matrix2d Ckk;
  Ckk << 1, 0.8, 0.8, 1;
  const Eigen::RowVector2d c2(0.5, 0.4);
  EXPECT_NEAR(l(2), (c2 * Ckk.inverse() * Eigen::Vector2d(2, 0))(0), 1e-12);
}

TEST(EditParsing, ChangesValuesAndErrors) {
  const auto c = mapping::parse_change("NB=+3mm");
  EXPECT_EQ(c.measurement, measure::measurement_index("NB"));
  EXPECT_TRUE(c.relative);
  EXPECT_DOUBLE_EQ(c.value, 3.0);
  const auto v = mapping::parse_change("ll=52mm");
  EXPECT_FALSE(v.relative);
  EXPECT_DOUBLE_EQ(v.value, 52.0);
  EXPECT_DOUBLE_EQ(mapping::parse_change("NWRW=-0.1").value, -0.1);
  EXPECT_THROW(mapping::parse_change("NB"), Error);
  EXPECT_THROW(mapping::parse_change("XX=+3mm"), Error);
  EXPECT_THROW(mapping::parse_change("NB=wide"), Error);
  EXPECT_THROW(mapping::parse_change("NWRW=+1mm"), Error);  // a ratio has no mm
}

namespace {

// A part of 25 vertices with 3 eigenvectors; faces are the mean plus the basis times their weights.
// Measurements 0-2 carry weights 0-2 (plus a little noise); measurements 3-17 are noise.
select::PartPredictionData noisy_predictors(int train, int validation) {
  const int c = 25, k = 3, informative = 3, noise = 15, n = train + validation;
  select::PartPredictionData d;
  d.mean = 20.0 * gaussian(3 * c, 1, 1).col(0);
  d.basis = gaussian(3 * c, k, 2);
  const Eigen::MatrixXd B = gaussian(k, n, 3);
  Eigen::MatrixXd Z(informative + noise, n);
  Z.topRows(informative) = B + 0.3 * gaussian(informative, n, 4);
  Z.bottomRows(noise) = gaussian(noise, n, 5);
  d.B_train = B.leftCols(train);
  d.Z_train = Z.leftCols(train);
  d.Z_validation = Z.rightCols(validation);
  for (int i = 0; i < n; ++i) d.truth.push_back(mesh::unflatten(d.mean + d.basis * B.col(i)));
  d.constant.assign(static_cast<std::size_t>(Z.rows()), 0);
  d.prepare();
  return d;
}

}  // namespace

// In-sample, the stop rule never fires here: each noise measurement lowers the error on the faces the
// mapping was fitted on. Held out (5 folds over the train faces), the noise measurements raise the error
// on the faces left out, and the rule stops the selection after the informative ones.
// (The rule accepts a candidate that raises D_GE when most faces improve, so a few noise measurements pass
// by chance before it stops: 8 of 18 here.)
TEST(MeasurementSelection, HeldOutSelectionStopsWhereInSampleTakesEverything) {
  const int train = 60, validation = 6;
  const auto d = noisy_predictors(train, validation);
  const auto in_sample = select::select_measurements(d);
  EXPECT_EQ(in_sample.selected.size(), 18u);
  EXPECT_EQ(in_sample.stop_reason, "no candidate left");

  select::MeasurementSelectionOptions o;
  o.folds = 5;
  const auto held = select::select_measurements(d, o);
  EXPECT_EQ(held.stop_reason, "best candidate raises D_GE with D_NI below 50%");
  EXPECT_LE(held.selected.size(), 12u);
  ASSERT_GE(held.selected.size(), 3u);
  std::vector<int> first(held.selected.begin(), held.selected.begin() + 3);
  std::sort(first.begin(), first.end());
  EXPECT_EQ(first, (std::vector<int>{0, 1, 2})) << "the informative measurements come first";
  // On the validation faces, which neither selection saw choose, the held-out set predicts better.
  const auto e_all = select::prediction_errors(d, in_sample.selected),
             e_held = select::prediction_errors(d, held.selected);
  double v_all = 0, v_held = 0;
  for (int i = train; i < train + validation; ++i) {
    v_all += e_all[static_cast<std::size_t>(i)];
    v_held += e_held[static_cast<std::size_t>(i)];
  }
  EXPECT_LT(v_held, v_all);
  // The trajectory's errors are the held-out errors of the chosen sets (each face predicted by the
  // mapping fitted without its fold), and the validation faces took no part.
  ASSERT_EQ(held.trajectory.size(), held.selected.size() + 1);
  for (std::size_t s = 0; s < held.trajectory.size(); ++s) {
    const std::vector<int> set(held.selected.begin(), held.selected.begin() + static_cast<std::ptrdiff_t>(s));
    const auto e = select::held_out_errors(d, set, 5);
    ASSERT_EQ(e.size(), static_cast<std::size_t>(train));
    double mean = 0;
    for (double x : e) mean += x / static_cast<double>(e.size());
    EXPECT_NEAR(held.trajectory[s].mean_dge, mean, 1e-9) << "step " << s;
  }
  // The rank-one candidate update gives the refit path's selection in held-out mode too.
  o.incremental = false;
  const auto refit = select::select_measurements(d, o);
  EXPECT_EQ(refit.selected, held.selected);
  // Another fold assignment (seed) is another split of the same faces; the choice of the informative
  // measurements does not depend on it.
  o.incremental = true;
  o.seed = 2;
  const auto other = select::select_measurements(d, o);
  for (int m = 0; m < 3; ++m)
    EXPECT_NE(std::find(other.selected.begin(), other.selected.end(), m), other.selected.end());
  o.folds = train + 1;
  EXPECT_THROW(select::select_measurements(d, o), Error);
}

// With one fold per train face the fold assignment drops out: each face's held-out error is that of the
// mapping fitted on every other train face, computed here from scratch (fit_mapping without the face's
// column, its part reconstructed in interleaved coordinates, model::part_error).
TEST(MeasurementSelection, LeaveOneOutErrorsAreTheMappingFittedWithoutTheFace) {
  const int train = 20;
  const auto d = noisy_predictors(train, 3);
  const std::vector<int> set = {0, 2, 5};
  const auto held = select::held_out_errors(d, set, train);
  ASSERT_EQ(held.size(), static_cast<std::size_t>(train));
  std::vector<int> all(static_cast<std::size_t>(d.mean.size() / 3));
  for (std::size_t v = 0; v < all.size(); ++v) all[v] = static_cast<int>(v);
  const auto in_sample = select::prediction_errors(d, set);
  int differs = 0;
  for (int i = 0; i < train; ++i) {
    std::vector<Eigen::Index> others;
    for (int j = 0; j < train; ++j)
      if (j != i) others.push_back(j);
    const Eigen::MatrixXd Z = d.Z_train(Eigen::all, others), B = d.B_train(Eigen::all, others);
    const auto map = regression::fit_mapping(Z, B, set);
    const Eigen::VectorXd x = d.mean + d.basis * map.predict(d.Z_train.col(i));
    const double expected = model::part_error(mesh::unflatten(x), d.truth[static_cast<std::size_t>(i)], all);
    EXPECT_NEAR(held[static_cast<std::size_t>(i)], expected, 1e-9) << "face " << i;
    differs += std::abs(held[static_cast<std::size_t>(i)] - in_sample[static_cast<std::size_t>(i)]) > 1e-6;
  }
  EXPECT_GT(differs, train / 2) << "the held-out errors are the in-sample ones";
}

// The anthropometry tests run on the synthetic labelled surface with its landmarks (always) and on the ICT
// faces (skipped without them).
class Anthropometry : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    // Small on purpose: every test of the suite runs in its own process (ctest), each building this.
    built_ = GetParam() == "synthetic" ? &test::synthetic_model() : test::ict_model(24, 6);
    if (!built_) GTEST_SKIP() << "ICT data not found";
    lm_ = &built_->file.anthropometry.landmarks;
  }
  const measure::Landmarks* lm_ = nullptr;
  const build::BuildResult* built_ = nullptr;
};
INSTANTIATE_TEST_SUITE_P(Data, Anthropometry, ::testing::Values("synthetic", "ict"),
                         [](const auto& info) { return info.param; });

TEST_P(Anthropometry, SelectionIsReproducibleAndStopsByTheRule) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const auto Ft = mapping::measure_faces(built_->data.train, *lm_),
             Fv = mapping::measure_faces(built_->data.validation, *lm_);
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto again =
        select::select_measurements(mapping::prediction_data(m, d, built_->data, a.standardizer, Ft, Fv));
    EXPECT_EQ(again.selected, a.selection[d].selected) << parts::part_names()[d];
    const auto& t = a.selection[d].trajectory;
    ASSERT_FALSE(t.empty());
    EXPECT_EQ(t.size(), a.selection[d].selected.size() + 1);
    EXPECT_FALSE(a.selection[d].stop_reason.empty());
  }
}

// A part evaluated at a grid quadrature (a dense template's mask) sees the errors of every vertex: on the
// mask at a sixth of its vertices, each face's prediction error with no measurement and with three is the
// every-vertex one to 1%, and the selection's first measurement is the same.
TEST_P(Anthropometry, AQuadratureOfThePartGivesItsErrors) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const auto Ft = mapping::measure_faces(built_->data.train, *lm_),
             Fv = mapping::measure_faces(built_->data.validation, *lm_);
  const int d = static_cast<int>(parts::Part::mask);
  const auto n = static_cast<int>(m.mask.zones.members[d].size());
  const auto every = mapping::prediction_data(m, d, built_->data, a.standardizer, Ft, Fv, 0);
  const auto some = mapping::prediction_data(m, d, built_->data, a.standardizer, Ft, Fv, 1000);
  ASSERT_EQ(every.mean.size(), 3 * n);
  ASSERT_LE(some.mean.size(), 3 * 1000);
  ASSERT_GT(n, 2000);
  const double tolerance = std::string(GetParam()) == "ict" ? 0.01 : 0.03;
  for (const std::vector<int>& set : {std::vector<int>{}, a.selection[d].selected}) {
    const std::vector<int> first(set.begin(), set.begin() + std::min<std::size_t>(3, set.size()));
    const auto e = select::prediction_errors(every, first), q = select::prediction_errors(some, first);
    ASSERT_EQ(e.size(), q.size());
    for (std::size_t i = 0; i < e.size(); ++i) EXPECT_NEAR(q[i], e[i], tolerance * e[i]) << "face " << i;
  }
  EXPECT_EQ(select::select_measurements(some).selected.front(),
            select::select_measurements(every).selected.front());
}

// The rank-one candidate update gives the selection the refit of every candidate gives.
TEST_P(Anthropometry, IncrementalSelectionMatchesTheRefitPath) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const auto Ft = mapping::measure_faces(built_->data.train, *lm_),
             Fv = mapping::measure_faces(built_->data.validation, *lm_);
  const Eigen::VectorXd areas = model::error_weights(m.reference, model::ErrorWeighting::area);
  for (int run = 0; run < parts::kNumParts * 2; ++run) {
    const int d = run / 2;
    auto data = mapping::prediction_data(m, d, built_->data, a.standardizer, Ft, Fv);
    // By area, then the paper's per-vertex means, whatever the fixture's model uses.
    const auto& core = m.mask.zones.members[d];
    data.weights.resize(run % 2 ? 0 : static_cast<Eigen::Index>(core.size()));
    for (Eigen::Index k = 0; k < data.weights.size(); ++k) data.weights(k) = areas(core[k]);
    data.prepare();
    SCOPED_TRACE(run % 2 ? "vertex" : "area");
    const auto fast = select::select_measurements(data, {2, true});
    const auto refit = select::select_measurements(data, {2, false});
    EXPECT_EQ(fast.selected, refit.selected) << parts::part_names()[d];
    EXPECT_EQ(fast.stop_reason, refit.stop_reason);
    ASSERT_EQ(fast.trajectory.size(), refit.trajectory.size());
    EXPECT_GT(fast.trajectory.size(), 3u);
    for (std::size_t k = 0; k < fast.trajectory.size(); ++k) {
      EXPECT_NEAR(fast.trajectory[k].mean_dge, refit.trajectory[k].mean_dge, 1e-9);
      EXPECT_NEAR(fast.trajectory[k].dni, refit.trajectory[k].dni, 1e-12);
    }
    // Both paths share the split-coordinate error loop: check it against the plain one (reconstruct the
    // part in interleaved coordinates, Kabsch by mesh::kabsch, mean distance: model::part_error).
    const auto errors = select::prediction_errors(data, fast.selected);
    const auto map = regression::fit_mapping(data.Z_train, data.B_train, fast.selected);
    std::vector<int> all(static_cast<std::size_t>(data.mean.size() / 3));
    for (std::size_t v = 0; v < all.size(); ++v) all[v] = static_cast<int>(v);
    for (Eigen::Index i : {Eigen::Index(0), data.Z_train.cols() + 1}) {
      const bool train = i < data.Z_train.cols();
      const Eigen::VectorXd z = train ? Eigen::VectorXd(data.Z_train.col(i))
                                      : Eigen::VectorXd(data.Z_validation.col(i - data.Z_train.cols()));
      const Eigen::VectorXd x = data.mean + data.basis * map.predict(z);
      const double expected =
          model::part_error(mesh::unflatten(x), data.truth[static_cast<std::size_t>(i)], all, data.weights);
      EXPECT_NEAR(errors[static_cast<std::size_t>(i)], expected, 1e-9)
          << parts::part_names()[d] << " face " << i;
      EXPECT_GT(expected, 0.0);
    }
  }
}

TEST_P(Anthropometry, NeverSelectsAConstantMeasurement) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  auto Ft = mapping::measure_faces(built_->data.train, *lm_);
  auto Fv = mapping::measure_faces(built_->data.validation, *lm_);
  const int nb = measure::measurement_index("NB");
  Ft.row(nb).setConstant(35.0);  // make NB constant on every face
  Fv.row(nb).setConstant(35.0);
  const auto s = regression::fit_standardizer(Ft);
  ASSERT_TRUE(s.constant[static_cast<std::size_t>(nb)]);
  const auto sel = select::select_measurements(mapping::prediction_data(m, 1, built_->data, s, Ft, Fv));
  EXPECT_EQ(std::count(sel.selected.begin(), sel.selected.end(), nb), 0);
  EXPECT_FALSE(sel.selected.empty());
  (void)a;
}

TEST_P(Anthropometry, LocalNoseEditMovesOnlyTheNoseBeforeBlending) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  // The validation face whose nose breadth is nearest the train mean, so +2 mm stays in range.
  const int nb = measure::measurement_index("NB");
  std::size_t pick = 0;
  double best = 1e300;
  for (std::size_t i = 0; i < built_->data.validation.size(); ++i) {
    const double z =
        std::abs(measure::measure_all(built_->data.validation[i], *lm_)(nb) - a.standardizer.mean(nb));
    if (z < best) {
      best = z;
      pick = i;
    }
  }
  const auto& face = built_->data.validation[pick];
  const Eigen::VectorXd f = measure::measure_all(face, *lm_);
  mapping::EditRequest req;
  req.changes.push_back(mapping::parse_change("NB=+2mm"));
  req.part = parts::Part::nose;
  const auto plan = mapping::plan_edit(m, a, model::project_face(m, face), f, req);
  ASSERT_EQ(plan.moved_parts, std::vector<int>{static_cast<int>(parts::Part::nose)});
  for (int d = 0; d < parts::kNumParts; ++d)
    if (d != 1) {
      EXPECT_EQ(plan.after[d], plan.before[d]);
    }
  EXPECT_GT((plan.after[1] - plan.before[1]).norm(), 0.0);
  const auto X0 = model::part_positions(m, plan.before), X1 = model::part_positions(m, plan.after);
  const mesh::Vertices c0 = mapping::composite(m, X0), c1 = mapping::composite(m, X1);
  for (int v = 0; v < m.reference.num_vertices(); ++v) {
    if (m.mask.labels[v] == static_cast<int>(parts::Part::nose)) continue;
    ASSERT_EQ(c0.row(v), c1.row(v)) << "vertex " << v << " outside the nose moved before blending";
  }
  // The synthesised nose got broader.
  EXPECT_GT(measure::measure_all(c1, *lm_)(nb), measure::measure_all(c0, *lm_)(nb));
}

TEST_P(Anthropometry, OutOfRangeTargetsAreRefusedOrClamped) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const auto& face = built_->data.validation[0];
  const Eigen::VectorXd f = measure::measure_all(face, *lm_);
  mapping::EditRequest req;
  req.changes.push_back(mapping::parse_change("NB=90mm"));
  EXPECT_THROW(mapping::plan_edit(m, a, model::project_face(m, face), f, req), Error);
  req.range = mapping::RangePolicy::clamp;
  const auto plan = mapping::plan_edit(m, a, model::project_face(m, face), f, req);
  ASSERT_EQ(plan.warnings.size(), 1u);
  const int nb = measure::measurement_index("NB");
  EXPECT_DOUBLE_EQ(plan.target(nb), a.standardizer.max(nb));
}

// Picks the validation face whose measurement k is nearest the train mean (so a few mm stay in range).
static std::size_t face_nearest_mean(const build::BuildResult& built, const measure::Landmarks& lm, int k) {
  std::size_t pick = 0;
  double best = 1e300;
  for (std::size_t i = 0; i < built.data.validation.size(); ++i) {
    const double z = std::abs(measure::measure_all(built.data.validation[i], lm)(k) -
                              built.file.anthropometry.standardizer.mean(k));
    if (z < best) {
      best = z;
      pick = i;
    }
  }
  return pick;
}

TEST_P(Anthropometry, CorrelatedEditKeepsLockedMeasurementsTarget) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const auto& face =
      built_->data.validation[face_nearest_mean(*built_, *lm_, measure::measurement_index("BB"))];
  const Eigen::VectorXd f = measure::measure_all(face, *lm_);
  mapping::EditRequest req;
  req.changes.push_back(mapping::parse_change("BB=+3mm"));
  req.coupling = mapping::Coupling::correlated;
  req.locks = {measure::measurement_index("FH")};
  const auto plan = mapping::plan_edit(m, a, model::project_face(m, face), f, req);
  const int fh = measure::measurement_index("FH"), bb = measure::measurement_index("BB");
  EXPECT_DOUBLE_EQ(plan.target(fh), f(fh));
  EXPECT_NEAR(plan.target(bb), f(bb) + 3.0, 1e-9);
  // Unlocked measurements move with their correlation to BB: the most correlated one (a strong correlation on
  // this data) moves, in the sign of the correlation, by about cor * sd_k / sd_BB * 3 mm.
  int best = -1;
  for (int k = 0; k < static_cast<int>(f.size()); ++k)
    if (k != bb && k != fh &&
        (best < 0 || std::abs(a.correlation(k, bb)) > std::abs(a.correlation(best, bb))))
      best = k;
  ASSERT_GE(best, 0);
  const double cor = a.correlation(best, bb);
  ASSERT_GT(std::abs(cor), 0.3) << measure::measurement_table()[best].name;
  const double moved = plan.target(best) - f(best);
  EXPECT_GT(moved * cor, 0.0) << measure::measurement_table()[best].name << " moved " << moved << ", cor "
                              << cor;
}

TEST_P(Anthropometry, DependentCouplingMovesExactlyTheMeasurementsSharingALandmark) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const int nb = measure::measurement_index("NB");
  const auto& face = built_->data.validation[face_nearest_mean(*built_, *lm_, nb)];
  const Eigen::VectorXd f = measure::measure_all(face, *lm_);
  mapping::EditRequest req;
  req.changes.push_back(mapping::parse_change("NB=+2mm"));
  req.part = parts::Part::nose;
  const auto plan = mapping::plan_edit(m, a, model::project_face(m, face), f, req);
  int followers = 0, held = 0;
  for (int j = 0; j < static_cast<int>(f.size()); ++j) {
    if (j == nb || a.standardizer.constant[static_cast<std::size_t>(j)]) continue;
    const bool shares = mapping::share_landmarks(j, nb, *lm_);
    EXPECT_EQ(plan.follows[static_cast<std::size_t>(j)] != 0, shares) << measure::measurement_table()[j].abbr;
    if (shares) {
      ++followers;
    } else {
      ++held;
      EXPECT_EQ(plan.dz(j), 0.0) << measure::measurement_table()[j].abbr << " should be held";
    }
  }
  EXPECT_GT(followers, 0);  // the nose ratios over al-al
  EXPECT_GT(held, 0);
  EXPECT_NEAR(plan.target(nb), f(nb) + 2.0, 1e-9);
}

TEST_P(Anthropometry, NoseBreadthPlusThreeMmShowsOnTheSynthesisedNose) {
  const auto& m = built_->file.model;
  const auto& a = built_->file.anthropometry;
  const int nb = measure::measurement_index("NB");
  const auto& face = built_->data.validation[face_nearest_mean(*built_, *lm_, nb)];
  const Eigen::VectorXd f = measure::measure_all(face, *lm_);
  const auto b = model::project_face(m, face);
  mapping::EditRequest req;
  req.changes.push_back(mapping::parse_change("NB=+3mm"));
  req.part = parts::Part::nose;
  req.range = mapping::RangePolicy::clamp;
  const auto parts_face = [&](const model::PartWeights& w) {
    return mapping::composite(m, model::part_positions(m, w));
  };
  const double wanted = mapping::plan_edit(m, a, b, f, req).target(nb) - f(nb);
  const auto c = mapping::calibrate_edit(m, a, b, f, req, parts_face);
  const double got = c.achieved_after(nb) - c.achieved_before(nb);
  if (wanted < 3.0 - 1e-9) {
    EXPECT_FALSE(c.plan.warnings.empty()) << "a clamped target is said";
  } else {
    EXPECT_TRUE(c.plan.warnings.empty()) << c.plan.warnings.front();
  }
  EXPECT_NEAR(got, wanted, 0.005 * std::abs(wanted) + 1e-9) << "synthesised nose breadth change";
  // Only the nose moved: every part but the nose keeps its weights.
  for (int d = 0; d < parts::kNumParts; ++d)
    if (d != static_cast<int>(parts::Part::nose)) {
      EXPECT_EQ(c.plan.after[d], c.plan.before[d]);
    }
  // The Fig. 16 limitation: the value after blending, reported, not asserted beyond its sign.
  const blend::Blender blender(m.reference, m.mask);
  const auto blended = [&](const model::PartWeights& w) {
    return measure::measure_all(blender.blend(model::part_positions(m, w), built_->file.blend).V, *lm_)(nb);
  };
  const double after_blend = blended(c.plan.after) - blended(c.plan.before);
  const double uncalibrated =
      measure::measure_all(parts_face(mapping::plan_edit(m, a, b, f, req).after), *lm_)(nb) -
      c.achieved_before(nb);
  std::printf("NB %+.3f mm requested: synthesised %+.3f mm (uncalibrated %+.3f), after blending %+.3f mm\n",
              wanted, got, uncalibrated, after_blend);
  EXPECT_GT(after_blend, 0.0);
}
