// experiments: every method through the one FaceModel interface on the ICT data (small fixture), random
// edits reproducible by seed, locality scores, the Fig. 16 nose-height case.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "partface/base/error.hpp"
#include "partface/edit/closed_loop.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/experiments/differences.hpp"
#include "partface/experiments/face_figures.hpp"
#include "partface/experiments/selection_study.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/measurements.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

class IctExperiments : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto* built = test::ict_model(24, 6);
    if (!built) return;
    ctx_ = new experiments::Context(
        experiments::make_context(std::make_shared<const model::MorphableModel>(built->file), built->data));
    experiments::MethodOptions mo;
    mo.splocs.components = 8;  // small and quick: the interface is under test, not SPLOCS's defaults
    mo.splocs.outer_iterations = 3;
    mo.clustering.clusters = 6;
    methods_ = new experiments::Methods(experiments::build_methods(*ctx_, experiments::method_names(), mo));
  }
  void SetUp() override {
    if (!ctx_) GTEST_SKIP() << "ICT data not found";
  }
  // A face and a goal on it (clamped).
  struct FaceGoal {
    const mesh::Vertices* V = nullptr;
    baselines::EditGoal goal;
  };
  // The goal of `change` ("NB=+2mm") on the validation face nearest the mean, with that face.
  static FaceGoal goal_on_mean_face(const char* change) {
    const int face = experiments::nearest_mean_validation_face(*ctx_);
    const Eigen::VectorXd f = ctx_->F_validation.col(face);
    mapping::EditRequest req;
    req.changes.push_back(mapping::parse_change(change));
    req.range = mapping::RangePolicy::clamp;
    return {&ctx_->data.validation[static_cast<std::size_t>(face)],
            baselines::make_goal(ctx_->file().anthropometry, f, req)};
  }
  static FaceGoal nose_breadth_goal() { return goal_on_mean_face("NB=+2mm"); }
  // Goals that move different columns: nose breadth up, bizygomatic width down, nose breadth down.
  static std::vector<baselines::EditGoal> three_goals() {
    return {nose_breadth_goal().goal, goal_on_mean_face("BW=-3mm").goal, goal_on_mean_face("NB=-1mm").goal};
  }
  static experiments::Context* ctx_;
  static experiments::Methods* methods_;
};
experiments::Context* IctExperiments::ctx_ = nullptr;
experiments::Methods* IctExperiments::methods_ = nullptr;

}  // namespace

TEST_F(IctExperiments, OneEditRunsThroughEveryMethod) {
  ASSERT_EQ(methods_->models.size(), experiments::method_names().size());
  const int nb = measure::measurement_index("NB");
  const auto [Vp, goal] = nose_breadth_goal();
  const auto& V = *Vp;
  for (const auto& m : methods_->models) {
    const auto e = m->edit_face(V, goal, baselines::Protocol::open_loop);
    ASSERT_EQ(e.before.rows(), V.rows()) << m->name();
    const Eigen::VectorXd d = e.displacement();
    EXPECT_TRUE(d.allFinite()) << m->name();
    EXPECT_GT(d.maxCoeff(), 1e-3) << m->name() << " did not move";
    // The reconstruction is near the face it came from (a few mm on average on the ICT head).
    // (SPLOCS with this fixture's 8 components and 3 iterations: mean 2.9 mm, max 14.3 mm with the
    // reference's support radii; 2.6 / 9.2 with the mean's extent.)
    EXPECT_LT((e.before - V).rowwise().norm().mean(), 3.5) << m->name();
    EXPECT_LT((e.before - V).rowwise().norm().maxCoeff(), 16.0) << m->name();
    const double got = measure::measure_all(e.after, ctx_->file().anthropometry.landmarks)(nb) -
                       measure::measure_all(e.before, ctx_->file().anthropometry.landmarks)(nb);
    EXPECT_GT(got, 0.0) << m->name() << ": the nose did not get broader";
  }
  // A local edit of ours leaves everything outside the nose's zone closer to still than the global edit.
  const auto zone = baselines::target_zone(ctx_->file(), {nb});
  const auto local = methods_->get("ours-paper-local").edit_face(V, goal, baselines::Protocol::open_loop);
  const auto global = methods_->get("global").edit_face(V, goal, baselines::Protocol::open_loop);
  EXPECT_LT(baselines::locality_score(local.displacement(), zone),
            baselines::locality_score(global.displacement(), zone));
  // Ours in its default mode moves nothing outside the zone, and the input itself is the unedited face.
  const auto ours = methods_->get("ours-local").edit_face(V, goal, baselines::Protocol::open_loop);
  EXPECT_EQ(baselines::locality_score(ours.displacement(), zone), 0.0);
  EXPECT_LT((ours.before - V).cwiseAbs().maxCoeff(), 1e-9);
}

// Closed loop: every method reaches the change on its own reconstruction; ours-local disturbs nothing
// outside the home parts and their rings, every baseline does.
TEST_F(IctExperiments, ClosedLoopReachesTheTargetForEveryMethod) {
  experiments::RandomEditOptions o;
  o.count = 12;
  o.seed = 4;
  o.protocol = baselines::Protocol::closed_loop;
  for (const auto& m : methods_->models)
    if (m->name().rfind("ours-paper", 0) != 0) o.methods.push_back(m->name());
  const auto r = experiments::random_edits(*ctx_, *methods_, o);
  ASSERT_EQ(r.methods, o.methods);
  for (const auto& s : r.summary) {
    EXPECT_GE(s.reached, 0.99) << s.method;
    EXPECT_LT(s.median_change_error, 0.1) << s.method;
  }
  for (const auto& row : r.rows) {
    for (std::size_t k = 0; k < r.methods.size(); ++k) {
      if (r.methods[k] == "ours-local") {
        EXPECT_EQ(row.share_outside[k], 0.0);
        EXPECT_EQ(row.max_outside_mm[k], 0.0);
      }
      EXPECT_TRUE(std::isfinite(row.crease_deg[k]));
    }
  }
  const auto& g = r.summary[static_cast<std::size_t>(std::find(r.methods.begin(), r.methods.end(), "global") -
                                                     r.methods.begin())];
  EXPECT_GT(g.mean_share_outside, 0.05) << "global PCA moves the whole face";
  // Paper mode is open loop only.
  o.methods = {"ours-paper-local"};
  EXPECT_NE(test::error_of([&] { experiments::random_edits(*ctx_, *methods_, o); }).find("open loop only"),
            std::string::npos);
}

TEST_F(IctExperiments, RandomEditsAreReproducibleBySeed) {
  experiments::RandomEditOptions o;
  o.count = 24;
  o.seed = 9;
  const auto a = experiments::random_edits(*ctx_, *methods_, o);
  o.threads = 1;
  const auto b = experiments::random_edits(*ctx_, *methods_, o);
  EXPECT_EQ(experiments::random_edits_csv(a), experiments::random_edits_csv(b));
  o.seed = 10;
  const auto c = experiments::random_edits(*ctx_, *methods_, o);
  EXPECT_NE(experiments::random_edits_csv(a), experiments::random_edits_csv(c));
  ASSERT_EQ(a.summary.size(), methods_->models.size());
  for (const auto& row : a.rows) {
    EXPECT_NE(row.face, row.other);
    EXPECT_DOUBLE_EQ(row.target, ctx_->F_train(row.measurement, row.other));
  }
  for (const auto& s : a.summary) EXPECT_TRUE(std::isfinite(s.mean_change_error)) << s.method;
}

// A linear method's edit adds only the groups and columns it moves to the unedited face: the result is the
// reconstruction of the edited coefficients (open loop; clustered PCA's regions overlap, so the averaging of
// shared vertices is part of the check), and the closed loop's edited face stays in the model's span.
TEST_F(IctExperiments, LinearEditsAreTheReconstructionOfTheEditedCoefficients) {
  const auto [Vp, goal] = nose_breadth_goal();
  const auto& V = *Vp;
  for (const char* name : {"global", "splocs-local", "splocs-local-refit", "cpca"}) {
    const auto& m = dynamic_cast<const baselines::LinearFaceModel&>(methods_->get(name));
    const auto p = m.project_face(V);
    EXPECT_EQ((p.before - m.reconstruct(m.project(V))).cwiseAbs().maxCoeff(), 0.0) << name;
    const auto open = m.edit_face(p, goal, baselines::Protocol::open_loop);
    const auto want = m.reconstruct(m.edit(p.coefficients, goal.dz, goal.edited));
    EXPECT_LT((open.after - want).cwiseAbs().maxCoeff(), 1e-9) << name;
    EXPECT_GT((open.after - open.before).cwiseAbs().maxCoeff(), 1e-3) << name << " did not move";
    EXPECT_EQ(open.after, m.edit_face(V, goal, baselines::Protocol::open_loop).after) << name;
    // Closed loop, one group (global PCA, SPLOCS): the edited face lies in the model's span, so projecting
    // and reconstructing it gives it back. (Clustered PCA averages its overlapping regions, which is no
    // projection; its added change is checked by the open loop above.)
    const auto closed = m.edit_face(p, goal, baselines::Protocol::closed_loop);
    EXPECT_GT((closed.after - closed.before).cwiseAbs().maxCoeff(), 1e-3) << name << " did not move";
    if (m.groups().size() == 1) {
      EXPECT_LT((m.reconstruct(m.project(closed.after)) - closed.after).cwiseAbs().maxCoeff(), 1e-6) << name;
    }
    // Several edits in one call (each basis read once for all) are each edit on its own, bit for bit:
    // goals that move different columns (another measurement, the opposite change) in one batch.
    const auto goals = three_goals();
    for (const auto protocol : {baselines::Protocol::open_loop, baselines::Protocol::closed_loop}) {
      const auto batch = m.edit_faces(p, goals, protocol);
      ASSERT_EQ(batch.size(), goals.size()) << name;
      for (std::size_t k = 0; k < goals.size(); ++k) {
        const auto one = m.edit_face(p, goals[k], protocol);
        EXPECT_EQ(batch[k].before, one.before) << name << " edit " << k;
        EXPECT_EQ(batch[k].after, one.after) << name << " edit " << k;
        EXPECT_EQ(batch[k].iterations, one.iterations) << name << " edit " << k;
      }
      EXPECT_NE(batch[0].after, batch[1].after) << name;
    }
  }
}

// The paper's pipeline blends a face's edits together: each is the edit on its own, bit for bit.
TEST_F(IctExperiments, OursPaperEditsTogetherAreEachEditAlone) {
  const auto* V = nose_breadth_goal().V;
  const auto goals = three_goals();
  for (const char* name : {"ours-paper-local", "ours-paper-global"}) {
    const auto& m = methods_->get(name);
    const auto p = m.project_face(*V);
    const auto batch = m.edit_faces(p, goals, baselines::Protocol::open_loop);
    ASSERT_EQ(batch.size(), goals.size()) << name;
    for (std::size_t k = 0; k < goals.size(); ++k)
      EXPECT_EQ(batch[k].after, m.edit_face(p, goals[k], baselines::Protocol::open_loop).after)
          << name << " edit " << k;
    EXPECT_NE(batch[0].after, batch[1].after) << name;
  }
}

// Ours' models of one model file share one editor, SPLOCS's variants one set of components, and the
// random edits one projection of each face for the models that project alike: the tables are those of
// models built on their own (each ours on its own editor, each SPLOCS variant from its own fit).
TEST_F(IctExperiments, ModelsThatProjectAlikeShareOneProjectionAndKeepTheirResults) {
  const auto& ours = methods_->get("ours-local");
  EXPECT_TRUE(ours.same_projection(methods_->get("ours-paper-global")));
  EXPECT_TRUE(ours.same_projection(ours));
  EXPECT_FALSE(ours.same_projection(methods_->get("global")));
  EXPECT_FALSE(methods_->get("global").same_projection(ours));
  EXPECT_TRUE(methods_->get("splocs-local").same_projection(methods_->get("splocs-global")));
  EXPECT_TRUE(methods_->get("splocs-local-refit").same_projection(methods_->get("splocs-local")));
  EXPECT_FALSE(methods_->get("splocs-local").same_projection(methods_->get("global")));
  EXPECT_FALSE(methods_->get("cpca").same_projection(methods_->get("global")));
  const std::vector<std::string> names = {
      "ours-local",       "global",        "ours-global",       "splocs-local",
      "ours-paper-local", "splocs-global", "ours-paper-global", "splocs-local-refit"};
  experiments::MethodOptions mo;  // the fixture's
  mo.splocs.components = 8;
  mo.splocs.outer_iterations = 3;
  experiments::Methods apart;
  for (const auto& name : names)
    apart.models.push_back(std::move(experiments::build_methods(*ctx_, {name}, mo).models.front()));
  EXPECT_FALSE(apart.get("ours-local").same_projection(apart.get("ours-paper-global")));
  experiments::RandomEditOptions o;
  o.count = 12;
  o.seed = 5;
  o.methods = names;
  const auto together = experiments::random_edits(*ctx_, *methods_, o);
  for (std::size_t k = 0; k < names.size(); ++k) {
    o.methods = {names[k]};  // alone: nothing to share a projection with
    const auto alone = experiments::random_edits(*ctx_, apart, o);
    ASSERT_EQ(alone.rows.size(), together.rows.size());
    for (std::size_t e = 0; e < alone.rows.size(); ++e) {
      const auto &x = together.rows[e], &y = alone.rows[e];
      EXPECT_EQ(x.start[k], y.start[0]) << names[k] << " edit " << e;
      EXPECT_EQ(x.achieved[k], y.achieved[0]) << names[k] << " edit " << e;
      EXPECT_EQ(x.max_mm[k], y.max_mm[0]) << names[k] << " edit " << e;
      EXPECT_EQ(x.share_outside[k], y.share_outside[0]) << names[k] << " edit " << e;
    }
  }
}

// One pass for both protocols (ours' local edit done once for both) gives the tables of two separate runs.
TEST_F(IctExperiments, BothProtocolsInOnePassEqualTwoRuns) {
  experiments::RandomEditOptions o;
  o.count = 16;
  o.seed = 4;
  o.methods = {"ours-local", "ours-paper-local", "global"};
  const std::vector<std::string> closed_methods = {"global", "ours-local"};
  const auto both = experiments::random_edits_both(*ctx_, *methods_, o, closed_methods);
  const auto open = experiments::random_edits(*ctx_, *methods_, o);
  o.protocol = baselines::Protocol::closed_loop;
  o.methods = closed_methods;
  const auto closed = experiments::random_edits(*ctx_, *methods_, o);
  EXPECT_EQ(experiments::random_edits_csv(both.open), experiments::random_edits_csv(open));
  EXPECT_EQ(experiments::random_edits_csv(both.closed), experiments::random_edits_csv(closed));
  EXPECT_EQ(experiments::random_edits_summary_csv(both.closed),
            experiments::random_edits_summary_csv(closed));
  ASSERT_EQ(both.closed.methods, closed_methods);
  EXPECT_TRUE(methods_->get("ours-local").closes_own_loop());
  EXPECT_FALSE(methods_->get("global").closes_own_loop());
  // The closed table has the crease of ours' shared edit, the open one none.
  double crease_closed = 0, crease_open = 0;
  for (const auto& row : both.closed.rows) crease_closed = std::max(crease_closed, row.crease_deg[1]);
  for (const auto& row : both.open.rows) crease_open = std::max(crease_open, row.crease_deg[0]);
  EXPECT_GT(crease_closed, 0.0);
  EXPECT_EQ(crease_open, 0.0);
  EXPECT_NE(test::error_of([&] { experiments::random_edits_both(*ctx_, *methods_, o, {}); }), "");
}

TEST_F(IctExperiments, LocalityScoresAreSharesOfTheDisplacement) {
  experiments::LocalityOptions o;
  o.average_over_all = false;
  const auto r = experiments::locality(*ctx_, *methods_, {"NB=+2mm"}, o);
  ASSERT_EQ(r.rows.size(), methods_->models.size());
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const auto& d = r.displacement[i];
    double outside = 0;
    for (Eigen::Index v = 0; v < d.size(); ++v)
      if (!r.zone[i][static_cast<std::size_t>(v)]) outside += d(v);
    EXPECT_NEAR(r.rows[i].locality, outside / d.sum(), 1e-12);
    EXPECT_GE(r.rows[i].locality, 0.0);
    EXPECT_LE(r.rows[i].locality, 1.0);
    EXPECT_DOUBLE_EQ(r.rows[i].max_mm, d.maxCoeff());
  }
  experiments::LocalityOptions bad;
  bad.face = 99;
  EXPECT_THROW(experiments::locality(*ctx_, *methods_, {"NB=+2mm"}, bad), Error);
  EXPECT_THROW(experiments::parse_methods("ours-local,pca"), Error);
}

TEST_F(IctExperiments, NoseHeightBlendingPullsTheExtremeBack) {
  const auto r = experiments::nose_height(*ctx_, 0);
  EXPECT_DOUBLE_EQ(r.target, ctx_->file().anthropometry.standardizer.max(measure::measurement_index("NH")));
  EXPECT_GT(r.synthesized_calibrated, r.mean_value);
  EXPECT_NEAR(r.synthesized_calibrated - r.mean_value, r.target - r.mean_value,
              0.01 * (r.target - r.mean_value) + 1e-6);
  // What the name says: the blend pulls the extreme nose height back toward the mean, with and without the
  // calibration, and by a visible amount (Fig. 16).
  EXPECT_LT(r.blended - r.mean_value, r.synthesized - r.mean_value);
  EXPECT_LT(r.blended_calibrated - r.mean_value, r.synthesized_calibrated - r.mean_value);
  EXPECT_LT(r.blended_calibrated - r.mean_value, 0.99 * (r.synthesized_calibrated - r.mean_value));
  std::printf("NH mean %.2f -> target %.2f: synthesised %.2f blended %.2f; calibrated %.2f / %.2f mm\n",
              r.mean_value, r.target, r.synthesized, r.blended, r.synthesized_calibrated,
              r.blended_calibrated);
}

// The report draws Fig. 15's bars from the summary: its quantiles are the distribution of the rows' change
// errors (recomputed here from the rows), ordered, with the median among them.
TEST_F(IctExperiments, SummaryQuantilesAreTheChangeErrorDistribution) {
  experiments::RandomEditOptions o;
  o.count = 41;
  o.seed = 3;
  o.methods = {"ours-local", "global"};
  const auto r = experiments::random_edits(*ctx_, *methods_, o);
  const auto& st = ctx_->file().anthropometry.standardizer;
  for (std::size_t k = 0; k < r.methods.size(); ++k) {
    std::vector<double> e;
    for (const auto& row : r.rows) {
      const double range = st.max(row.measurement) - st.min(row.measurement);
      e.push_back(100.0 * std::abs((row.achieved[k] - row.start[k]) - (row.target - row.original)) / range);
    }
    std::sort(e.begin(), e.end());
    const auto& q = r.summary[k].change_error_quantiles;
    EXPECT_DOUBLE_EQ(q[0], e[4]);   // floor(0.1 * 41)
    EXPECT_DOUBLE_EQ(q[2], e[20]);  // the median of 41
    EXPECT_DOUBLE_EQ(q[4], e[36]);  // floor(0.9 * 41)
    EXPECT_DOUBLE_EQ(q[2], r.summary[k].median_change_error);
    EXPECT_TRUE(std::is_sorted(q.begin(), q.end()));
    EXPECT_LT(q[0], q[4]) << r.methods[k];
  }
}

// Fig. 6 / Fig. 14 come back as numbers; the CSVs format the same numbers (the report reads no CSV back).
TEST_F(IctExperiments, MeasurementExperimentTablesFormatItsNumbers) {
  const auto r = experiments::measurement_experiment(*ctx_);
  for (int d = 0; d < parts::kNumParts; ++d) {
    EXPECT_GT(r.fig6_train[d].selected, 0.0) << d;
    EXPECT_GT(r.fig6_validation[d].all, 0.0) << d;
  }
  EXPECT_GT(r.fig14_validation.selected, 0.0);
  std::istringstream six(experiments::fig6_csv(r));
  std::string line;
  std::getline(six, line);
  EXPECT_EQ(line, "part,measurements,train_mean_dge_mm,validation_mean_dge_mm");
  for (int d = 0; d < parts::kNumParts; ++d)
    for (const char* which : {"selected", "all"}) {
      ASSERT_TRUE(std::getline(six, line));
      const auto& tr = r.fig6_train[d];
      const auto& va = r.fig6_validation[d];
      const bool sel = std::string(which) == "selected";
      std::ostringstream want;
      want << parts::part_names()[d] << "," << which << "," << (sel ? tr.selected : tr.all) << ","
           << (sel ? va.selected : va.all);
      EXPECT_EQ(line, want.str());
    }
  EXPECT_NE(experiments::fig14_csv(r).find("all,validation," +
                                           [&] {
                                             std::ostringstream s;
                                             s << r.fig14_validation.all;
                                             return s.str();
                                           }()),
            std::string::npos);
}

// Fig. 3 / Fig. 5: every iteration is run and the stop rule is recorded where the rotation change first
// falls below the model's tolerance; the CSV has one row per mesh and iteration with that one mark.
TEST_F(IctExperiments, BlendConvergenceRecordsWhereTheStopRuleFires) {
  const auto traces = experiments::blend_convergence(ctx_->file(), 3, 7, 5);
  ASSERT_EQ(traces.size(), 3u);
  const double tol = ctx_->file().blend.tolerance;
  for (const auto& t : traces) {
    ASSERT_EQ(t.rotation_change.size(), 7u);
    ASSERT_EQ(t.dge_mm.size(), 7u);
    int first = -1;
    for (int i = 0; i < 7 && first < 0; ++i)
      if (t.rotation_change[static_cast<std::size_t>(i)] < tol) first = i;
    EXPECT_EQ(t.stop_iteration, first);
    EXPECT_GT(t.rotation_change.front(), t.rotation_change.back());  // it converges
    for (double e : t.dge_mm) EXPECT_TRUE(std::isfinite(e) && e >= 0);
  }
  const std::string csv = experiments::blend_convergence_csv(traces);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 3 * 7);
  int marks = 0;
  for (const auto& t : traces) marks += t.stop_iteration >= 0;
  EXPECT_EQ(static_cast<int>(std::count(csv.begin(), csv.end(), '\n')) - 1, 21);
  std::istringstream in(csv);
  std::string line;
  int marked = 0;
  while (std::getline(in, line)) marked += line.size() > 2 && line.substr(line.size() - 2) == ",1";
  EXPECT_EQ(marked, marks);
}

// Landmark noise: sigma 0 measures exactly as measure_faces; sigma 1 mm moves a two-landmark distance (NB,
// al-al) by (d_r - d_l).u, whose spread is sqrt(2) sigma; the same seed gives the same values.
TEST_F(IctExperiments, LandmarkNoiseMovesADistanceBySqrtTwoSigma) {
  const auto& lm = ctx_->file().anthropometry.landmarks;
  const auto& faces = ctx_->data.train;
  EXPECT_EQ(experiments::measure_faces_with_landmark_noise(faces, lm, 0.0, 1), ctx_->F_train);
  const int nb = measure::measurement_index("NB");
  double sum2 = 0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const auto F = experiments::measure_faces_with_landmark_noise(faces, lm, 1.0, seed);
    for (Eigen::Index i = 0; i < F.cols(); ++i, ++n) sum2 += std::pow(F(nb, i) - ctx_->F_train(nb, i), 2);
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), std::sqrt(2.0), 0.2 * std::sqrt(2.0)) << n << " samples";
  EXPECT_EQ(experiments::measure_faces_with_landmark_noise(faces, lm, 1.0, 3),
            experiments::measure_faces_with_landmark_noise(faces, lm, 1.0, 3));
  EXPECT_THROW(experiments::measure_faces_with_landmark_noise(faces, lm, -1.0, 3), Error);
}

// The three Table 3 variants: in-sample is the in-sample selection (the build's, reused); held out, each
// trajectory's error is the held-out error of its set (each train face predicted without its fold); the
// validation margins are the validation errors of the mapping fitted on every train face.
TEST_F(IctExperiments, SelectionStudyVariantsAreTheirSelections) {
  experiments::SelectionStudyOptions o;
  o.folds = 4;
  const auto v = experiments::selection_study(*ctx_, o);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].folds, 0);
  EXPECT_EQ(v[1].folds, 4);
  EXPECT_EQ(v[2].landmark_sigma, 1.0);
  const auto& file = ctx_->file();
  const auto standardizer = regression::fit_standardizer(ctx_->F_train);
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto data =
        mapping::prediction_data(file.model, d, ctx_->data, standardizer, ctx_->F_train, ctx_->F_validation);
    EXPECT_EQ(v[0].selection[d].selected, select::select_measurements(data).selected) << d;
    const auto& sel = v[1].selection[d];
    const auto e = select::held_out_errors(data, sel.selected, 4, o.seed);
    double mean = 0;
    for (double x : e) mean += x / static_cast<double>(e.size());
    EXPECT_NEAR(sel.trajectory.back().mean_dge, mean, 1e-9) << d;
    const auto ev = select::prediction_errors(data, sel.selected);
    double val = 0;
    const auto nt = ctx_->data.train.size(), nv = ctx_->data.validation.size();
    for (std::size_t i = nt; i < nt + nv; ++i) val += ev[i] / static_cast<double>(nv);
    EXPECT_NEAR(v[1].validation_selected[d], val, 1e-12) << d;
  }
  // The noisy variant measured other values: some part's trajectory starts elsewhere or chooses otherwise.
  bool differs = false;
  for (int d = 0; d < parts::kNumParts; ++d)
    differs = differs || v[2].selection[d].selected != v[1].selection[d].selected ||
              v[2].validation_all[d] != v[1].validation_all[d];
  EXPECT_TRUE(differs);
  std::istringstream csv(experiments::selection_study_csv(v));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "variant,part,count,stop_reason,validation_selected_mm,validation_all_mm,measurements");
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 3 * parts::kNumParts);
}

// The face in front of the ears holds the nose tip and the eye corners, not the ear landmarks nor the
// back of the head; the mask's vertices and its error split between the region and the rest.
TEST_F(IctExperiments, FaceRegionIsTheFaceInFrontOfTheEars) {
  const auto& file = ctx_->file();
  const auto region = experiments::face_region(file);
  const auto& lm = file.anthropometry.landmarks;
  const auto& V = file.model.reference.V;
  const auto at = [&](const std::string& name) {
    const auto& l = lm.at(name);
    return region[static_cast<std::size_t>(l.vertices.front())] != 0;
  };
  for (const char* inside : {"prn", "en_r", "ex_l", "ch_r", "sn"}) EXPECT_TRUE(at(inside)) << inside;
  for (const char* outside : {"sa_r", "sba_l", "pra_r"}) {
    if (lm.has(outside)) {
      EXPECT_FALSE(at(outside)) << outside;
    }
  }
  // The vertex farthest behind the nose tip is outside.
  const Eigen::Vector3d prn = lm.position(V, "prn");
  Eigen::Index back = 0;
  (V.rowwise() - prn.transpose()).rowwise().squaredNorm().maxCoeff(&back);
  EXPECT_FALSE(region[static_cast<std::size_t>(back)]);
  const auto r = experiments::region_study(*ctx_);
  EXPECT_GT(r.region_vertices, 0);
  EXPECT_LT(r.region_vertices, r.vertices);
  EXPECT_GT(r.mask_outside, 0);
  EXPECT_LT(r.mask_outside, r.mask_vertices);
  EXPECT_GT(r.mask_error_share_outside, 0.0);
  EXPECT_LT(r.mask_error_share_outside, 1.0);
  // On the ICT heads the rest of the head varies more than the face: the mask's distance on the face alone
  // is the smaller (5.9 vs 3.8 mm on the default data).
  EXPECT_LT(r.mask_error_at_zero_face, r.mask_error_at_zero);
  EXPECT_LT(r.error_at_zero_face_mask, r.error_at_zero);
}

// The paper's figures of faces as data. Fig. 4: one eigenvector per part within its selected ones, the weight
// in [-2, 2] sd, the same for a seed and not for another; the blend moves the parts' seams, not the face.
// Fig. 13: every random face's edits, up and down, reach their targets on the written mesh. Fig. 7: the nose
// and the mask, each rebuilt through its selected set and through every measurement.
TEST_F(IctExperiments, TheFacesOfFigures4_7And13) {
  const auto& m = ctx_->file().model;
  const auto a = experiments::generated_parts(*ctx_, 3), b = experiments::generated_parts(*ctx_, 3),
             c = experiments::generated_parts(*ctx_, 4);
  EXPECT_EQ(a.eigenvector, b.eigenvector);
  EXPECT_TRUE(a.blended == b.blended);
  EXPECT_FALSE(a.weight_sd == c.weight_sd);
  for (int d = 0; d < parts::kNumParts; ++d) {
    EXPECT_GE(a.eigenvector[d], m.selected[d] > 0 ? 0 : -1);
    EXPECT_LT(a.eigenvector[d], m.selected[d]);
    EXPECT_LE(std::abs(a.weight_sd[d]), 2.0);
  }
  const Eigen::VectorXd moved = (a.blended - a.parts).rowwise().norm();
  EXPECT_GT(moved.maxCoeff(), 1e-3) << "the blend changed nothing";
  EXPECT_LT(moved.mean(), 1.0) << "the blend moved the whole face";
  EXPECT_GT(a.blend_iterations, 0);
  const auto faces = experiments::random_face_edits(*ctx_, 2, 2);
  ASSERT_EQ(faces.size(), 2u);
  for (const auto& f : faces) {
    ASSERT_EQ(f.edits.size(), 2u);
    for (const auto& e : f.edits)
      for (std::size_t k = 0; k < e.measurements.size(); ++k) {
        SCOPED_TRACE(e.label);
        EXPECT_LE(std::abs(e.achieved[k] - e.requested[k]),
                  edit::acceptance_tolerance(e.measurements[k], e.requested[k], 1.0) + 1e-9);
        EXPECT_GT(std::abs(e.requested[k]), 0.0);
      }
    EXPECT_GT(f.edits[0].requested[0], 0.0);
    EXPECT_LT(f.edits[1].requested[0], 0.0);
  }
  const auto all = experiments::all_measurements_edits(*ctx_);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].part, static_cast<int>(parts::Part::nose));
  EXPECT_EQ(all[1].part, static_cast<int>(parts::Part::mask));
  for (const auto& e : all) {
    EXPECT_GE(e.all_count, e.selected_count);
    EXPECT_GT(e.change, 0.0);
    EXPECT_GT(e.achieved_selected, 0.0) << "the selected mapping did not move the measurement up";
  }
}
