// The report's stages (sections.hpp).
#include "sections.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/build/build.hpp"
#include "partface/experiments/differences.hpp"
#include "partface/experiments/paper_values.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/model/cohort.hpp"

namespace partface::report::detail {

namespace paper = experiments::paper;

static std::string cohorts(const paper::Cohorts& c, int digits = 0) {
  return num(c.female, digits) + " / " + num(c.male, digits);
}

static void write_table(const fs::path& out, const std::string& rel, const std::string& csv) {
  partface::write_text_atomically(out / rel, csv);
}

// ---- the stages: each writes its tables, charts and figures under `out` and its section of the page ----

void selection_stage(const model::MorphableModel& file, const fs::path& out, const Drawing& draw,
                     Page& page) {
  const auto& sel = file.selection;
  write_table(out, "tables/table1.csv", experiments::table1_csv(file.model.selected));
  write_table(out, "tables/table3.csv", experiments::table3_csv(file.anthropometry));
  page.heading("Table 1: eigenvectors per part");
  std::vector<std::vector<std::string>> t1;
  for (int d = 0; d < parts::kNumParts; ++d)
    t1.push_back(
        {parts::part_names()[d], std::to_string(file.model.selected[d]), cohorts(paper::kTable1[d])});
  page.table({"part", "ours", "paper (F / M)"}, t1);
  page.links({"tables/table1.csv"});
  if (sel.steps.size() > 1) {
    write_table(out, "tables/selection.csv", experiments::selection_csv(sel));
    Series err{"global error (mm)", {}, {}}, tr{"train median (mm)", {}, {}},
        va{"validation median (mm)", {}, {}};
    for (const auto& st : sel.steps) {
      err.x.push_back(st.step);
      err.y.push_back(st.error);
      tr.x.push_back(st.step);
      tr.y.push_back(st.train_median);
      va.x.push_back(st.step);
      va.y.push_back(st.validation_median);
    }
    draw.line_chart({err, tr, va}, {"Eigenvector selection: error per step", "step", "error (mm)"},
                    out / "charts/selection_error.png");
    const auto& s0 = sel.steps.front();
    const auto& s1 = sel.steps.back();
    page.table(
        {"selection", "ours", "paper (F / M)"},
        {{"global error at 0 eigenvectors (mm)", num(s0.error, 3), cohorts(paper::kErrorAtZero, 2)},
         {"after the selection (mm)", num(s1.error, 3) + " after " + std::to_string(s1.step) + " steps",
          cohorts(paper::kSelectionSteps) + " steps"},
         {"validation median at the end (mm)", num(s1.validation_median, 3),
          cohorts(paper::kValidationMedian, 2)}});
    page.image("charts/selection_error.png", "Selection error curve (stop at " + num(1.0, 1) + " mm)");
    page.links({"tables/selection.csv"});
  }
  page.heading("Table 3: selected measurements per part");
  std::vector<std::vector<std::string>> t3;
  for (int d = 0; d < parts::kNumParts; ++d) {
    std::vector<std::string> names;
    for (int k : file.anthropometry.parts[d].measurements)
      names.push_back(measure::measurement_table()[static_cast<std::size_t>(k)].abbr);
    std::sort(names.begin(), names.end());
    std::string list;
    for (const auto& n : names) list += (list.empty() ? "" : " ") + n;
    t3.push_back({parts::part_names()[d], std::to_string(names.size()), cohorts(paper::kTable3[d]), list});
  }
  page.table({"part", "ours", "paper (F / M)", "our selection"}, t3);
  page.links({"tables/table3.csv"});
}

void blend_convergence_stage(const model::MorphableModel& file, std::uint64_t seed, const fs::path& out,
                             const Drawing& draw, Page& page) {
  const auto traces = experiments::blend_convergence(file, 4, 8, seed);
  write_table(out, "tables/blend_convergence.csv", experiments::blend_convergence_csv(traces));
  std::vector<Series> rot, dge;
  for (std::size_t k = 0; k < traces.size(); ++k) {
    const std::string name = "mesh " + std::to_string(k + 1);
    rot.push_back({name, {}, {}});
    dge.push_back({name, {}, {}});
    for (std::size_t it = 0; it < traces[k].rotation_change.size(); ++it) {
      rot.back().x.push_back(static_cast<double>(it + 1));
      rot.back().y.push_back(std::max(1e-12, traces[k].rotation_change[it]));  // log axis
      dge.back().x.push_back(static_cast<double>(it + 1));
      dge.back().y.push_back(traces[k].dge_mm[it]);
    }
  }
  ChartOptions o{"Fig. 3: rotation change between iterations", "iteration", "mean |R(k) - R(k-1)|_F"};
  o.log_y = true;
  draw.line_chart(rot, o, out / "charts/fig3_rotation_change.png");
  draw.line_chart(dge, {"Fig. 5: D_GE to the unblended parts", "iteration", "D_GE (mm)"},
                  out / "charts/fig5_dge.png");
  page.heading("Blending convergence (Fig. 3, Fig. 5)");
  std::string stops;
  for (std::size_t k = 0; k < traces.size(); ++k)
    stops += (k ? ", " : "") + (traces[k].stop_iteration < 0 ? std::string("never")
                                                             : std::to_string(traces[k].stop_iteration + 1));
  page.text(
      "Four meshes: from the mean parts, one random eigenvector per part (among the first ten) set to a "
      "random value in [-2, 2] standard deviations. The stop rule (rotation change below " +
      num(file.blend.tolerance, 2) + ") fires at iteration " + stops + " (marked in the CSV).");
  page.image("charts/fig3_rotation_change.png", "Fig. 3: rotation change per iteration (log scale)");
  page.image("charts/fig5_dge.png", "Fig. 5: D_GE per iteration");
  page.links({"tables/blend_convergence.csv"});
}

experiments::MeasurementExperiment measurement_stage(const experiments::Context& ctx, const fs::path& out,
                                                     const Drawing& draw, Page& page) {
  const auto me = experiments::measurement_experiment(ctx);
  write_table(out, "tables/fig6_measurement_dge.csv", experiments::fig6_csv(me));
  write_table(out, "tables/fig14_measurement_error.csv", experiments::fig14_csv(me));
  std::vector<std::string> cats;
  Series sel_tr{"selected, train", {}, {}}, all_tr{"all, train", {}, {}},
      sel_va{"selected, validation", {}, {}}, all_va{"all, validation", {}, {}};
  std::vector<std::vector<std::string>> rows;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto& tr = me.fig6_train[d];
    const auto& va = me.fig6_validation[d];
    cats.push_back(parts::part_names()[d]);
    sel_tr.y.push_back(tr.selected);
    all_tr.y.push_back(tr.all);
    sel_va.y.push_back(va.selected);
    all_va.y.push_back(va.all);
    rows.push_back({cats.back(), num(tr.selected, 3), num(tr.all, 3), num(va.selected, 3), num(va.all, 3)});
  }
  draw.bar_chart(cats, {sel_tr, all_tr, sel_va, all_va},
                 {"Fig. 6: part D_GE from measurements", "part", "mean D_GE (mm)"}, out / "charts/fig6.png");
  page.heading("Fig. 6: selected vs all measurements (part D_GE, mm)");
  page.text("Paper: all measurements give a higher error than the selected set.");
  page.table({"part", "selected, train", "all, train", "selected, validation", "all, validation"}, rows);
  page.image("charts/fig6.png", "Fig. 6: mean part D_GE when predicted from measurements");
  page.links({"tables/fig6_measurement_dge.csv"});

  const Series s{"selected", {}, {me.fig14_train.selected, me.fig14_validation.selected}},
      al{"all", {}, {me.fig14_train.all, me.fig14_validation.all}};
  draw.bar_chart({"train", "validation"}, {s, al},
                 {"Fig. 14: measurement error after reconstruction", "split", "error (% of range)"},
                 out / "charts/fig14.png");
  page.heading("Fig. 14: measurement error after reconstruction from measurements (% of range)");
  page.text("Paper: the selected measurements give lower errors than all measurements.");
  page.table({"measurements", "split", "mean error (% of range)"},
             {{"selected", "train", num(me.fig14_train.selected)},
              {"selected", "validation", num(me.fig14_validation.selected)},
              {"all", "train", num(me.fig14_train.all)},
              {"all", "validation", num(me.fig14_validation.all)}});
  page.image("charts/fig14.png", "Fig. 14: selected vs all");
  page.links({"tables/fig14_measurement_error.csv"});
  return me;
}

// Table 3's three variants: in-sample (the paper's rule as printed), held out and held out with landmark
// noise. Draws nothing: the report runs it beside the stages before its own.
std::vector<experiments::SelectionVariant> selection_variants(const experiments::Context& ctx,
                                                              const ReportOptions& a, Reporter report) {
  experiments::SelectionStudyOptions so;
  so.folds = a.selection_folds;
  so.landmark_sigma = a.landmark_noise;
  so.seed = a.seed;
  so.threads = a.threads;
  so.report = std::move(report);
  return experiments::selection_study(ctx, so);
}

void selection_study_stage(const std::vector<experiments::SelectionVariant>& variants, const ReportOptions& a,
                           const fs::path& out, const Drawing& draw, Page& page) {
  write_table(out, "tables/table3_variants.csv", experiments::selection_study_csv(variants));
  write_table(out, "tables/measurement_selection_curves.csv",
              experiments::selection_study_curves_csv(variants));
  const std::vector<std::string> charts = {"charts/measurement_selection_in_sample.png",
                                           "charts/measurement_selection_held_out.png",
                                           "charts/measurement_selection_held_out_noise.png"};
  const std::vector<std::string> titles = {
      "in-sample (train and validation faces)",
      std::to_string(a.selection_folds) + "-fold held out (train faces)",
      std::to_string(a.selection_folds) + "-fold held out, landmarks +- " + num(a.landmark_noise, 1) + " mm"};
  for (std::size_t v = 0; v < variants.size(); ++v) {
    std::vector<Series> series;
    for (int d = 0; d < parts::kNumParts; ++d) {
      Series s{parts::part_names()[d], {}, {}};
      for (const auto& st : variants[v].selection[d].trajectory) {
        s.x.push_back(st.step);
        s.y.push_back(st.mean_dge);
      }
      series.push_back(std::move(s));
    }
    ChartOptions o{"Measurement selection, " + titles[v], "measurements selected", "mean D_GE (mm)"};
    o.width = 760;
    o.height = 440;
    draw.line_chart(series, o, out / charts[v]);
  }
  page.heading(kHeldOutHeading);
  page.text(
      "In-sample, the paper's stop rule (the best candidate raises the mean D_GE and improves fewer than "
      "half "
      "of the faces) is tested on the faces the mapping was fitted on, where one more predictor rarely "
      "raises "
      "the error, so nearly every measurement is taken. Held out, each train face is predicted by the "
      "mapping "
      "fitted on the other " +
      std::to_string(a.selection_folds - 1) + " of " + std::to_string(a.selection_folds) +
      " folds (seeded), with the same quality formula (Eq. 10) and stop rule; the validation faces take no "
      "part. The third variant measures every face from landmarks moved by N(0, " +
      num(a.landmark_noise, 1) + " mm) per coordinate, as annotated scans are.");
  std::vector<std::vector<std::string>> t;
  for (int d = 0; d < parts::kNumParts; ++d) {
    std::vector<std::string> row = {parts::part_names()[d], cohorts(paper::kTable3[d])};
    for (const auto& v : variants) row.push_back(std::to_string(v.selection[d].selected.size()));
    t.push_back(row);
  }
  page.table({"part", "paper (F / M)", "in-sample", "held out", "held out, landmark noise"}, t);
  // The margin on faces no variant chose with: the validation faces, each part predicted by the mapping
  // fitted on every train face.
  std::vector<std::vector<std::string>> m;
  for (int d = 0; d < parts::kNumParts; ++d) {
    m.push_back({parts::part_names()[d], num(variants[0].validation_selected[d], 3),
                 num(variants[1].validation_selected[d], 3), num(variants[0].validation_all[d], 3),
                 num(variants[2].validation_selected[d], 3), num(variants[2].validation_all[d], 3)});
  }
  page.text(
      "Mean D_GE (mm) of each part on the validation faces, predicted from their measurements by the "
      "mapping fitted on every train face with each variant's selected set, beside every measurement:");
  page.table(
      {"part", "in-sample set", "held-out set", "all measurements", "noisy: held-out set", "noisy: all"}, m);
  for (std::size_t v = 0; v < variants.size(); ++v)
    page.image(charts[v], "Measurement selection, " + titles[v]);
  page.links({"tables/table3_variants.csv", "tables/measurement_selection_curves.csv"});
}

static experiments::MethodOptions method_options(const ReportOptions& a,
                                                 std::shared_ptr<baselines::SplocsShared> splocs) {
  experiments::MethodOptions mo;
  mo.report = a.report;
  mo.clustering.clusters = a.clusters;
  mo.splocs.components = a.splocs_components;
  mo.splocs.rest = baselines::splocs_rest_from_name(a.splocs_rest);
  mo.splocs.shared = std::move(splocs);
  return mo;
}

// splocs: shared with the budget's SPLOCS fit (baselines::SplocsShared).
experiments::Methods baselines_stage(const experiments::Context& ctx, const ReportOptions& a,
                                     const std::shared_ptr<baselines::SplocsShared>& splocs,
                                     const fs::path& out, const Drawing& draw, Page& page) {
  const auto mo = method_options(a, splocs);
  auto methods = experiments::build_methods(ctx, experiments::method_names(), mo);
  const auto& reference = ctx.file().model.reference;
  const auto& clustering = methods.cpca.clustering;
  write_table(out, "tables/splocs_energy.csv", baselines::splocs_energy_csv(methods.splocs));
  io::write_vtp(out / "figures/cpca_clusters.vtp", reference, {}, {{"cluster", clustering.labels}});
  draw.labels(reference, clustering.labels, std::to_string(clustering.clusters) + " clusters", 1000, 560,
              out / "figures/cpca_clusters.png");
  page.heading("Baselines");
  std::vector<std::vector<std::string>> bt;
  for (const auto& [what, s] : methods.seconds) bt.push_back({what, num(s, 2) + " s"});
  page.table({"method", "build time"}, bt);
  if (!methods.splocs.history.empty()) {
    const auto& h = methods.splocs.history.back();
    const auto& sp = methods.splocs;
    page.text(
        "SPLOCS (K = " + std::to_string(sp.num_components()) +
        ", the reference implementation's parameters): rest shape the " +
        (sp.rest == baselines::SplocsRest::first ? "first train face (the reference's default)"
                                                 : "mean of the train faces (the reference's \"average\")") +
        "; support-map distances in units of the largest bounding-box extent of any train face, " +
        num(sp.extent, 1) + " mm, as the reference's -0.5..0.5 box normalisation has it. Final data term " +
        num(h.data, 1) + ", sparsity term " + num(h.sparsity, 1) + " (scaled units).");
  }
  page.text(
      "Local SPLOCS two ways: splocs-local is the paper's rule (a component joins a measurement's edit when "
      "it "
      "moves one of the measurement's vertices by more than 1% of its own maximum) applied to the rows of "
      "the "
      "mapping fitted on all components, so components the joint fit set against each other can be split up; "
      "splocs-local-refit keeps the same components and refits the mapping on their own least-squares "
      "weights of the train faces.");
  page.text("Clustered PCA: " + std::to_string(clustering.clusters) + " clusters, left/right symmetry " +
            num(clustering.symmetry, 3) + " (1 = symmetric; the paper's Fig. 8 shows asymmetric clusters).");
  page.image("figures/cpca_clusters.png", "Clustered PCA regions");
  page.links({"tables/splocs_energy.csv", "figures/cpca_clusters.vtp"});
  return methods;
}

// The open-loop Fig. 15 protocol of the report: --count edits from --seed.
static experiments::RandomEditOptions random_edit_options(const ReportOptions& a) {
  experiments::RandomEditOptions ro;
  ro.count = a.count;
  ro.seed = a.seed;
  ro.threads = a.threads;
  ro.report = a.report;
  return ro;
}

// Ours' total eigenvector count (the equal budget).
int ours_budget(const model::MorphableModel& file) {
  int budget = 0;
  for (int c : file.model.selected) budget += c;
  return budget;
}

// Fig. 15's edits under both protocols. Draws nothing: the report runs it beside the stages (its progress
// goes to `report`, a BesideProgress recorder).
experiments::RandomEditsPair random_edits_run(const experiments::Context& ctx,
                                              const experiments::Methods& methods, const ReportOptions& a,
                                              Reporter report) {
  // One pass for both protocols: ours' local edit closes its own loop, so it is edited once for both.
  auto ro = random_edit_options(a);
  ro.report = std::move(report);
  return experiments::random_edits_both(ctx, methods, ro, experiments::closed_loop_methods(methods));
}

experiments::RandomEditsResult random_edits_stage(const experiments::RandomEditsPair& both,
                                                  const ReportOptions& a, const fs::path& out,
                                                  const Drawing& draw, Page& page) {
  const auto& re = both.open;
  const auto& rec = both.closed;
  write_table(out, "tables/fig15_random_edits.csv", experiments::random_edits_csv(re));
  write_table(out, "tables/fig15_random_edits_closed.csv", experiments::random_edits_csv(rec));
  const std::string closed = experiments::random_edits_summary_csv(rec);
  write_table(out, "tables/fig15_random_edits_summary.csv",
              experiments::random_edits_summary_csv(re) + closed.substr(closed.find('\n') + 1));

  // The distribution per method: quantiles of |achieved change - prescribed change| in % of range.
  std::vector<std::string> cats;
  std::vector<Series> q;
  for (double at : experiments::kChangeErrorQuantiles)
    q.push_back({at == 0.5 ? std::string("median") : num(100 * at, 0) + "th percentile", {}, {}});
  std::vector<std::vector<std::string>> rows;
  for (const auto& s : re.summary) {
    cats.push_back(s.method);
    for (std::size_t i = 0; i < q.size(); ++i) q[i].y.push_back(s.change_error_quantiles[i]);
    rows.push_back({s.method, num(s.mean_change_error), num(s.median_change_error),
                    num(s.change_error_quantiles.back()), num(100 * s.reached, 1) + "%",
                    num(s.mean_value_error), num(s.median_value_error)});
  }
  ChartOptions o{"Fig. 15: random edits, |achieved - prescribed change| per method", "method",
                 "error (% of range)"};
  o.width = 1300;
  draw.bar_chart(cats, q, o, out / "charts/fig15.png");
  page.heading("Fig. 15: " + std::to_string(a.count) + " random edits");
  page.text(
      "Face i, one selected measurement, target = that measurement on another train face. Open loop (the "
      "paper's protocol): every method gets the same measurement change through its mapping (dependent "
      "coupling), once. ours-local and ours-global are this project's default edit (edit::FaceEditor: the "
      "home parts and their rings move, closed on the written mesh); ours-paper-local and "
      "ours-paper-global are the paper's pipeline as printed (Eq. 9/11, then the blend of section 5). Error "
      "= |achieved change - prescribed change| on the written face, in % of the measurement's train range; "
      "'reached' = within max(1% of the change, 0.02 mm) (1% for ratios and indices). Paper ranking: ours "
      "best, SPLOCS second, clustered PCA last.");
  page.table({"method", "mean change error %", "median change error %", "90th percentile %", "reached",
              "mean value error %", "median value error %"},
             rows);
  page.image("charts/fig15.png",
             "Fig. 15: the error distribution per method (10th, 25th, 50th, 75th and 90th percentiles)");
  std::vector<std::vector<std::string>> crows;
  for (const auto& s : rec.summary)
    crows.push_back({s.method, num(100 * s.reached, 1) + "%", num(s.median_change_error, 3),
                     num(100 * s.mean_share_outside, 1) + "%", num(s.mean_max_outside_mm),
                     num(s.max_max_outside_mm), num(s.mean_crease_deg, 1), num(s.median_crease_deg, 1),
                     num(s.mean_max_mm)});
  page.heading("Fig. 15, closed loop: equal accuracy, who disturbs less?");
  page.text(
      "The same edits; every method solves for its own coefficients until its reconstruction shows the "
      "prescribed change (one Gauss-Newton solver for all, smallest change in each method's Mahalanobis "
      "norm, from its mapping's open-loop change). Outside = outside the edited measurement's home parts "
      "(what it measures: lib/README.md section 6) and their transition rings. Crease: the largest change of "
      "a "
      "dihedral "
      "angle over the mesh's edges (degrees).");
  page.table(
      {"method", "reached", "median change error %", "mean share outside", "mean max outside (mm)",
       "worst max outside (mm)", "mean crease (deg)", "median crease (deg)", "mean max displacement (mm)"},
      crows);
  page.links({"tables/fig15_random_edits_summary.csv", "tables/fig15_random_edits.csv",
              "tables/fig15_random_edits_closed.csv"});
  return re;
}

// Eigenvectors a method edits with: ours' selected counts, a linear baseline's columns.
int coefficient_count(const baselines::FaceModel& m, int ours) {
  const auto* linear = dynamic_cast<const baselines::LinearFaceModel*>(&m);
  return linear ? linear->num_coefficients() : ours;
}

// Fig. 15 at one budget: every baseline with ours' total eigenvector count, beside the methods'
// own defaults; the same edits (seed and count) as the open-loop Fig. 15. budget_run makes the baselines and
// their edits; it draws nothing, so the report runs it beside the stages (its progress to `report`). The
// baselines that need nothing of the defaults (global PCA, SPLOCS) are built while the defaults are; the
// clustered PCA is cut from the default fit once `defaults` holds it.

BudgetRun budget_run(const experiments::Context& ctx,
                     const std::shared_future<const experiments::Methods*>& defaults, const ReportOptions& a,
                     const std::shared_ptr<baselines::SplocsShared>& splocs, const Reporter& report) {
  auto options = experiments::budget_options(method_options(a, splocs), ours_budget(ctx.file()));
  options.report = report;
  std::vector<std::string> now, after_defaults;
  for (const auto& n : experiments::budget_method_names()) (n == "cpca" ? after_defaults : now).push_back(n);
  BudgetRun r;
  r.methods = experiments::build_methods(ctx, now, options);
  const experiments::Methods& methods = *defaults.get();
  if (!methods.cpca.regions.empty())
    options.fitted_cpca = &methods.cpca;  // the default fit: cut, not refitted
  auto cut = experiments::build_methods(ctx, after_defaults, options);
  for (auto& m : cut.models) r.methods.models.push_back(std::move(m));  // budget_method_names' order
  r.methods.cpca = std::move(cut.cpca);
  for (auto& s : cut.seconds) r.methods.seconds.push_back(std::move(s));
  auto ro = random_edit_options(a);
  ro.report = report;
  r.edits = experiments::random_edits(ctx, r.methods, ro);
  return r;
}

experiments::RandomEditsResult equal_budget_stage(const experiments::Context& ctx,
                                                  const experiments::Methods& methods,
                                                  const experiments::RandomEditsResult& defaults,
                                                  const BudgetRun& run, const ReportOptions& a,
                                                  const fs::path& out, const Drawing& draw, Page& page) {
  const int budget = ours_budget(ctx.file());
  const auto& budgeted = run.methods;
  const auto& re = run.edits;
  write_table(out, "tables/fig15_equal_budget_summary.csv", experiments::random_edits_summary_csv(re));
  write_table(out, "tables/fig15_equal_budget.csv", experiments::random_edits_csv(re));
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> cats;
  std::vector<Series> q = {{"median", {}, {}}, {"90th percentile", {}, {}}};
  const auto add = [&](const experiments::RandomEditSummary& s, int coefficients, const std::string& which) {
    rows.push_back({s.method, std::to_string(coefficients), which, num(s.mean_change_error),
                    num(s.median_change_error), num(s.change_error_quantiles.back()),
                    num(100 * s.reached, 1) + "%"});
    cats.push_back(s.method);
    q[0].y.push_back(s.median_change_error);
    q[1].y.push_back(s.change_error_quantiles.back());
  };
  for (const auto& s : defaults.summary) {
    const bool ours = s.method.rfind("ours", 0) == 0;
    add(s, coefficient_count(methods.get(s.method), budget), ours ? "ours" : "own default");
  }
  for (const auto& s : re.summary) add(s, coefficient_count(budgeted.get(s.method), budget), "equal budget");
  ChartOptions o{"Fig. 15 at ours' coefficient budget (" + std::to_string(budget) + ")", "method",
                 "error (% of range)"};
  o.width = 1500;
  draw.bar_chart(cats, q, o, out / "charts/fig15_equal_budget.png");
  page.heading(kBudgetHeading);
  page.text(
      "Clustered PCA's default holds " + std::to_string(coefficient_count(methods.get("cpca"), budget)) +
      " eigenvectors (" + std::to_string(a.clusters) + " regions, up to 46 each), global PCA and SPLOCS " +
      std::to_string(a.splocs_components) + ", ours " + std::to_string(budget) +
      " (the 1 mm selection). The open-loop edits reward capacity, so the same " + std::to_string(a.count) +
      " edits are run again with every baseline at ours' total of " + std::to_string(budget) +
      ": global PCA with " + std::to_string(budget) + " modes, SPLOCS with K = " + std::to_string(budget) +
      ", clustered PCA with " + std::to_string(budget) +
      " eigenvectors split over its regions by explained variance (each region keeps its first).");
  page.table({"method", "coefficients", "budget", "mean change error %", "median change error %",
              "90th percentile %", "reached"},
             rows);
  page.image("charts/fig15_equal_budget.png",
             "Fig. 15: own defaults and equal budget (median, 90th percentile)");
  page.links({"tables/fig15_equal_budget_summary.csv", "tables/fig15_equal_budget.csv"});
  return re;
}

// Fig. 9-12's mean locality over every selected measurement. Draws nothing: the report runs it beside the
// stages.
experiments::LocalityResult mean_locality(const experiments::Context& ctx,
                                          const experiments::Methods& methods, const ReportOptions& a) {
  experiments::LocalityOptions lo;
  lo.threads = a.threads;
  return experiments::locality(ctx, methods, {}, lo);
}

void locality_stage(const experiments::Context& ctx, const experiments::Methods& methods,
                    const experiments::LocalityResult& loc, const fs::path& out, const Drawing& draw,
                    Page& page, const Reporter& report) {
  const auto& file = ctx.file();
  page.heading("Locality: Fig. 9-12");
  page.text(
      "Per-vertex displacement of one edit on the validation face nearest the mean, every method, one shared "
      "camera and colour range (the paper's range for that figure). ours-local is this project's edit, "
      "ours-paper-local the paper's pipeline. Locality score: share of the summed displacement outside the "
      "edited measurement's home parts and their transition rings (lower is more local); crease: largest "
      "dihedral-angle change (degrees).");
  struct FigureSpec {
    std::string edit, name, caption;
    double range;
  };
  const std::vector<FigureSpec> specs = {
      {"LL=+5mm", "fig9_lip_length", "Fig. 9 / 11: Lip Length +5 mm", paper::kFig9RangeMm},
      {"NB=+3mm", "fig10_nose_breadth", "Fig. 10: Nose Breadth +3 mm", paper::kFig10RangeMm},
      {"BB=+6mm", "fig12_bizygomatic_breadth", "Fig. 12: Bizygomatic Breadth +6 mm", paper::kFig12RangeMm}};
  std::vector<std::vector<std::string>> lrows;
  Progress progress(report, "locality figures", specs.size());  // each a render of every method's head
  progress.step(0);
  for (const auto& sp : specs) {
    const int k = mapping::parse_change(sp.edit).measurement;
    bool held = false;
    for (int d = 0; d < parts::kNumParts; ++d) held |= file.anthropometry.parts[d].uses(k);
    if (!held) {
      page.text(sp.caption + ": not drawn, no part of this model selected " +
                measure::measurement_table()[static_cast<std::size_t>(k)].abbr + ".");
      progress.step();
      continue;
    }
    LocalityFigureRequest lo;
    lo.edit = sp.edit;
    lo.png = out / "figures" / (sp.name + ".png");
    lo.width = 400 * static_cast<int>(methods.models.size());
    lo.height = 680;
    lo.range_mm = sp.range;
    const auto figure_rows = draw.locality(ctx, methods, lo);
    page.image("figures/" + sp.name + ".png", sp.caption + " (blue 0 to red " + num(sp.range, 1) + " mm)");
    page.links({"figures/" + sp.name + ".json"});
    page.image("figures/" + sp.name + "_closeup.png",
               sp.caption +
                   ", close-up: the edited region before and after, shaded, and the crease field "
                   "(the largest dihedral-angle change at each vertex, blue 0 to red " +
                   num(lo.crease_range_deg, 0) + " deg)");
    page.links({"figures/" + sp.name + "_closeup.json"});
    for (const auto& row : figure_rows)
      lrows.push_back({sp.edit, row.method, num(row.achieved) + " of " + num(row.prescribed), num(row.max_mm),
                       num(row.max_outside_mm), num(100 * row.locality, 1) + "%", num(row.crease_deg, 1)});
    progress.step();
  }
  progress.done();
  page.table({"edit", "method", "achieved change", "max displacement (mm)", "max outside (mm)",
              "locality score", "crease (deg)"},
             lrows);
  std::vector<std::vector<std::string>> rows;
  for (const auto& [method, score] : loc.mean_locality) rows.push_back({method, num(100 * score, 1) + "%"});
  page.text("Locality averaged over every selected measurement (each edited by +1 standard deviation):");
  page.table({"method", "mean locality score"}, rows);
  write_table(out, "tables/locality_mean.csv", experiments::locality_csv(loc));
  page.links({"tables/locality_mean.csv"});
  // Every selected measurement alone: how much lands outside its home zone, and how much beyond the face
  // (the paper's facial mask is cheeks, jaws, forehead and chin; this template's mask is the whole head).
  std::vector<std::string> head = {"measurement", "home"};
  for (const auto& [method, score] : loc.mean_locality) head.push_back(method);
  std::vector<std::vector<std::string>> erows;
  const auto& table = measure::measurement_table();
  for (const auto& row : loc.every) {
    const auto& def = table[static_cast<std::size_t>(row.measurement)];
    std::vector<std::string> cells = {def.abbr, measure::home_text(def)};
    for (std::size_t k = 0; k < row.share_outside.size(); ++k)
      cells.push_back(num(100 * row.share_outside[k], 1) + "% / " + num(100 * row.share_beyond_face[k], 1) +
                      "%");
    erows.push_back(std::move(cells));
  }
  page.text(
      "Every selected measurement edited alone by +1 standard deviation on the same face: per method, the "
      "share of the summed displacement outside the measurement's home parts and their rings / the share "
      "beyond the face (scalp, back of the head, neck: behind the tragions or above the trichion or below "
      "the "
      "gnathion).");
  page.table(head, erows);
  write_table(out, "tables/locality_every.csv", experiments::locality_every_csv(loc));
  page.links({"tables/locality_every.csv"});
}

std::optional<experiments::NoseHeightResult> nose_height_stage(const experiments::Context& ctx, Page& page) {
  page.heading("Fig. 16: an extreme Nose Height edit on the mean face");
  try {
    const auto nh = experiments::nose_height(ctx, 0);
    const auto& p = paper::kFig16;
    page.table({"stage", "ours (mm)", "paper (mm)"},
               {{"mean face", num(nh.mean_value), num(p.mean_face)},
                {"target", num(nh.target) + " (train maximum)", num(p.target)},
                {"synthesised nose", num(nh.synthesized), num(p.synthesized)},
                {"after blending", num(nh.blended), num(p.blended)},
                {"synthesised, calibrated edit", num(nh.synthesized_calibrated), "-"},
                {"after blending, calibrated edit", num(nh.blended_calibrated), "-"},
                {"local edit (this project's default), written mesh", num(nh.local), "-"}});
    page.text("Share of the summed displacement outside the nose and its rings: " +
              num(100 * nh.blended_share_outside, 1) + "% after the paper's blend, " +
              num(100 * nh.local_share_outside, 1) + "% for the local edit.");
    return nh;
  } catch (const Error& e) {
    page.text(std::string("Not run: ") + e.what() + ".");
  }
  return std::nullopt;
}

// What the other stages found, for the section of differences.

static const experiments::RandomEditSummary* summary_of(const experiments::RandomEditsResult& r,
                                                        const std::string& method) {
  for (const auto& s : r.summary)
    if (s.method == method) return &s;
  return nullptr;
}

static std::string count_range(const std::vector<experiments::SelectionVariant>& v, std::size_t which) {
  int lo = 1 << 30, hi = 0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const int n = static_cast<int>(v[which].selection[d].selected.size());
    lo = std::min(lo, n);
    hi = std::max(hi, n);
  }
  return std::to_string(lo) + "-" + std::to_string(hi);
}

// "Where this differs from the paper": each disagreeing result, its measured cause, and the number the
// report computed to show it.
// The faces of the report's manifest as read (manifest order), for its contexts and the model it builds
// with every eigenvector.

// Fig. 15's ours-paper rows with every eigenvector kept: the model `partface build --all` makes from the same
// faces and the model's own mask and landmarks (built in memory from the faces the report read), the same
// edits. Draws nothing: the report runs it beside the stages.
experiments::RandomEditsResult every_eigenvector_edits(const ReportOptions& a,
                                                       const experiments::Context& ctx, const ReportFaces& in,
                                                       Reporter report) {
  const auto& file = ctx.file();
  build::BuildOptions b;  // partface build --all with the report's seed and threads, silent
  b.run_selection = false;
  b.selection.seed = a.seed;
  b.selection.threads = a.threads;
  b.landmarks = &file.anthropometry.landmarks;
  b.error_weighting = file.model.error_weighting;
  b.keep_aligned = false;
  std::optional<model::CohortFaces> cohort;
  for (auto& c : model::split_by_cohort(in.manifest, in.faces))
    if (c.cohort == file.model.cohort) cohort = std::move(c);
  if (!cohort) throw file_error(a.manifest, "has no face of cohort '" + file.model.cohort + "'");
  auto all = std::make_shared<const model::MorphableModel>(
      build::build_part_model(std::move(*cohort), file.model.reference.F, file.model.mask, b).file);
  const auto all_ctx = experiments::make_context(std::move(all), in.manifest, in.faces, a.manifest);
  const auto methods = experiments::build_methods(all_ctx, {"ours-paper-local", "ours-paper-global"}, {});
  auto ro = random_edit_options(a);
  ro.report = std::move(report);
  return experiments::random_edits(all_ctx, methods, ro);
}

// every_eigenvector_edits' result, or why it could not run.

void differences_stage(const experiments::Context& ctx, const EveryEigenvector& every_run, const Findings& f,
                       const ReportOptions& a, const fs::path& out, Page& page) {
  const auto& file = ctx.file();
  const auto& sel = file.selection;
  const int mask = static_cast<int>(parts::Part::mask);
  page.heading("Where this differs from the paper");
  std::vector<std::vector<std::string>> rows;
  std::string csv = "result,paper,ours,cause,evidence\n";
  const auto row = [&](const std::string& what, const std::string& paper_value, const std::string& ours,
                       const std::string& cause, const std::string& evidence) {
    rows.push_back({what, paper_value, ours, cause, evidence});
    const auto field = [](std::string x) {
      for (auto& ch : x)
        if (ch == ',') ch = ';';
      return x;
    };
    csv += field(what) + "," + field(paper_value) + "," + field(ours) + "," + field(cause) + "," +
           field(evidence) + "\n";
  };
  try {
    const auto r = experiments::region_study(ctx);
    row("Table 1: mask eigenvectors", cohorts(paper::kTable1[mask]),
        std::to_string(file.model.selected[mask]),
        "this template's mask part holds the rest of the head (scalp, back of the head, neck); the paper's "
        "facial mask is the face",
        std::to_string(r.mask_outside) + " of the mask's " + std::to_string(r.mask_vertices) +
            " vertices lie outside the face in front of the ears, and hold " +
            num(100 * r.mask_error_share_outside, 1) + "% of its distance at 0 eigenvectors");
    row("error at 0 eigenvectors (mm)", cohorts(paper::kErrorAtZero, 2),
        num(sel.steps.empty() ? r.error_at_zero : sel.steps.front().error, 3),
        "the same: the head beyond the face",
        "D_GE of the train mean to each train face: " + num(r.error_at_zero, 3) +
            " mm; with the mask part restricted to the face in front of the ears (" +
            std::to_string(r.mask_vertices - r.mask_outside) +
            " vertices): " + num(r.error_at_zero_face_mask, 3) + " mm (the mask's own mean distance " +
            num(r.mask_error_at_zero, 2) + " mm over the head, " + num(r.mask_error_at_zero_face, 2) +
            " mm on the face)");
  } catch (const Error& e) {
    row("Table 1, error at 0 eigenvectors", "-", "-", "not measured", e.what());
  }
  if (f.variants.size() == 3) {
    row("Table 3: measurements per part", "8-20", count_range(f.variants, 0),
        "the stop rule is tested in-sample on exact landmarks, where one more predictor rarely raises the "
        "error",
        "held out (" + std::to_string(f.variants[1].folds) + "-fold): " + count_range(f.variants, 1) +
            "; held out with landmark noise (" + num(f.variants[2].landmark_sigma, 1) +
            " mm): " + count_range(f.variants, 2));
    int better = 0, fig6_better = 0;
    for (int d = 0; d < parts::kNumParts; ++d) {
      better += f.variants[1].validation_selected[d] < f.variants[1].validation_all[d];
      fig6_better += f.measurements.fig6_validation[d].selected < f.measurements.fig6_validation[d].all;
    }
    row("Fig. 6: selected vs all measurements (validation part D_GE)",
        "all measurements are worse than the selected set",
        std::to_string(fig6_better) + " of 5 parts better with the selected set; Fig. 14 validation " +
            num(f.measurements.fig14_validation.selected) + "% vs " +
            num(f.measurements.fig14_validation.all) + "%",
        "the in-sample sets hold nearly every measurement, so selected and all differ little",
        "the held-out sets beat all measurements on the validation faces in " + std::to_string(better) +
            " of 5 parts");
  } else {
    page.text("Table 3 and Fig. 6: no row (their evidence, Table 3 held out, was not run).");
  }
  const auto* paper_local = summary_of(f.random, "ours-paper-local");
  const auto* global = summary_of(f.random, "global");
  const auto* cpca = summary_of(f.random, "cpca");
  const int budget = ours_budget(file);
  const auto* global_b = summary_of(f.budget, "global-" + std::to_string(budget));
  const auto* cpca_b = summary_of(f.budget, "cpca-" + std::to_string(budget));
  const auto& every = every_run.edits;
  if (!every_run.error.empty())  // e.g. a manifest of several cohorts: the row below is left out
    page.text("Fig. 15 with every eigenvector kept: not run (" + every_run.error + ").");
  const auto* every_local = summary_of(every, "ours-paper-local");
  const auto* every_global = summary_of(every, "ours-paper-global");
  const auto* paper_global = summary_of(f.random, "ours-paper-global");
  if (paper_local && paper_global && global && cpca && global_b && cpca_b && every_local && every_global) {
    std::string blend;
    if (f.nose)
      blend = "; the blend pulls an edit back (Fig. 16: Nose Height " + num(f.nose->synthesized) +
              " mm on the synthesised parts, " + num(f.nose->blended) + " mm after blending)";
    row("Fig. 15 (open loop): ranking", "ours best, SPLOCS second, clustered PCA last",
        "median change error: ours-paper-local " + num(paper_local->median_change_error) +
            "%, ours-paper-global " + num(paper_global->median_change_error) + "%, global " +
            num(global->median_change_error) + "%, cpca " + num(cpca->median_change_error) + "%",
        "capacity: ours edits with its 1 mm selection (" + std::to_string(budget) +
            " eigenvectors), clustered PCA with " + std::to_string(f.cpca_coefficients),
        "with every eigenvector kept (partface build --all, the same edits): ours-paper-local " +
            num(every_local->median_change_error) + "%, ours-paper-global " +
            num(every_global->median_change_error) + "%; at ours' budget of " + std::to_string(budget) +
            ": cpca " + num(cpca_b->median_change_error) + "%, global " + num(global_b->median_change_error) +
            "%" + blend);
  } else {
    std::string missing;
    const auto lacks = [&](bool gone, const char* what) {
      if (gone) missing += (missing.empty() ? "" : ", ") + std::string(what);
    };
    lacks(!paper_local || !paper_global || !global || !cpca, "Fig. 15's own rows");
    lacks(!global_b || !cpca_b, "Fig. 15 at ours' budget");
    lacks(!every_local || !every_global, "Fig. 15 with every eigenvector kept");
    page.text("Fig. 15's ranking: no row (its evidence was not run: " + missing + ").");
  }
  page.table({"result", "paper", "ours", "measured cause", "evidence (computed by this report)"}, rows);
  write_table(out, "tables/differences.csv", csv);
  page.links({"tables/differences.csv"});

  // Table 1 both ways (lib/README.md §3): the paper's per-vertex D_GE weighs each region by how densely the
  // template meshes it; by area, another meshing of the same faces gives the same model.
  try {
    const auto w = experiments::weighting_study(ctx, 1.0, a.seed, a.threads);
    page.text(
        "This model's D_GE weighs the vertices by " +
        std::string(w.used == model::ErrorWeighting::area ? "area (the default)"
                                                          : "vertex (the paper's, --dge vertex)") +
        ", its faces aligned on " +
        std::string(ctx.file().model.alignment == model::Alignment::face_parts
                        ? "the face parts (the default with area)"
                        : "every vertex (the paper's)") +
        ", its part PCAs " +
        std::string(model::pca_weighting(ctx.file().model) == model::ErrorWeighting::area
                        ? "weighing the vertices by area (the default with area)"
                        : "weighing the vertices alike (the paper's)") +
        ". Table 1 under both weightings: the model's own, and the other's selection from the same aligned "
        "faces and parts' PCA with the report's seed and a 1 mm threshold (the paper's pipeline, --dge "
        "vertex, also aligns on every vertex and weighs the part PCAs' vertices alike):");
    std::vector<std::vector<std::string>> t;
    std::string tcsv = "weighting,eyes,nose,mouth,ears,mask,error_at_zero_mm,final_error_mm,stop\n";
    for (std::size_t k = 0; k < 2; ++k) {
      std::vector<std::string> r = {k == 0 ? "vertex (paper)" : "area"};
      tcsv += k == 0 ? "vertex" : "area";
      for (int d = 0; d < parts::kNumParts; ++d) {
        r.push_back(std::to_string(w.counts[k][d]));
        tcsv += "," + std::to_string(w.counts[k][d]);
      }
      r.push_back(num(w.error_at_zero[k], 3));
      r.push_back(num(w.final_error[k], 3));
      t.push_back(r);
      tcsv +=
          "," + num(w.error_at_zero[k], 4) + "," + num(w.final_error[k], 4) + "," + w.stop_reason[k] + "\n";
    }
    page.table({"D_GE weighting", "eyes", "nose", "mouth", "ears", "mask", "error at 0 (mm)", "final (mm)"},
               t);
    write_table(out, "tables/table1_weighting.csv", tcsv);
    page.links({"tables/table1_weighting.csv"});
  } catch (const Error& e) {
    page.text(std::string("Table 1 under both weightings: not run (") + e.what() + ").");
  }
}

// The paper's figures of faces, shaded (Fig. 4, 7, 13), each with the numbers behind it.
void faces_stage(const experiments::Context& ctx, std::uint64_t seed, const fs::path& out,
                 const Drawing& draw, Page& page, const Reporter& report) {
  page.heading("Faces, shaded: Fig. 4, Fig. 7, Fig. 13");
  page.text(
      "The paper's figures that show faces as faces, drawn with a skin-like material, a specular highlight "
      "and "
      "two lights: an artist judges an edit by its shading. Each regenerates from its state file "
      "(partface figure --state).");
  struct Spec {
    std::string kind, name, caption;
  };
  const std::vector<Spec> specs = {
      {"generated-parts", "fig4_generated_parts",
       "Fig. 4: every part's mean with the weight of one random eigenvector changed (a), and the blend (b)"},
      {"all-measurements", "fig7_all_measurements",
       "Fig. 7: the nose and the mask rebuilt from an edited measurement through the part's selected "
       "measurements and through every measurement"},
      {"random-faces", "fig13_random_faces",
       "Fig. 13: random faces from the model, each edited by increasing and by decreasing two measurements "
       "(the local edit; achieved change on the written mesh under each)"}};
  Progress progress(report, "faces, shaded", specs.size());
  progress.step(0);
  for (const auto& sp : specs) {
    try {
      const auto f =
          draw.faces(ctx, sp.kind, out / "figures" / (sp.name + ".png"), static_cast<unsigned>(seed));
      page.image("figures/" + sp.name + ".png", sp.caption);
      page.table(f.header, f.rows);
      page.links({"figures/" + sp.name + ".json"});
    } catch (const Error& e) {
      page.text(sp.caption + ": not drawn (" + e.what() + ").");
    }
    progress.step();
  }
  progress.done();
}

void parts_stage(const model::MorphableModel& file, const fs::path& out, const Drawing& draw, Page& page) {
  draw.parts(file, out / "figures/parts.png");
  page.heading("Parts, transition rings and landmarks");
  page.image("figures/parts.png",
             "Parts (Okabe-Ito colours), rings shaded by weight, fixed zone blue, landmarks");
}

}  // namespace partface::report::detail
