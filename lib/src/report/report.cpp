// partface report as a library pipeline: one function per stage, each writing its tables, charts and figures
// under the report folder and returning its section of the page; write_report runs them in the page's order
// with the work that draws nothing beside them (partface::Background).
#include "partface/report/report.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <memory>
#include <optional>

#include "partface/base/atomic_file.hpp"
#include "partface/base/background.hpp"
#include "partface/base/error.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/build/build.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/experiments/differences.hpp"
#include "partface/experiments/paper_values.hpp"
#include "partface/experiments/selection_study.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/manifest.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/model/cohort.hpp"
#include "partface/model/model_file.hpp"
#include "partface/report/page.hpp"
#include "sections.hpp"

namespace partface::report {
namespace {

using namespace detail;

namespace fs = std::filesystem;
namespace paper = experiments::paper;

// A --model inside the report folder is an input the swap would delete: the new report keeps it (a hard link,
// or a copy across file systems) with the tables `partface build` wrote beside it.
void carry_input_model(const fs::path& model, const fs::path& report, const fs::path& staging) {
  std::error_code ec;
  const fs::path m = fs::weakly_canonical(fs::absolute(model), ec);
  const fs::path r = fs::weakly_canonical(fs::absolute(report), ec);
  const fs::path rel = m.lexically_relative(r);
  if (rel.empty() || *rel.begin() == "..") return;
  fs::create_directories((staging / rel).parent_path(), ec);
  const std::string stem = m.stem().string();
  for (const auto& e : fs::directory_iterator(m.parent_path())) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file() || (name != m.filename().string() && name.rfind(stem + ".", 0) != 0)) continue;
    const fs::path to = (staging / rel).parent_path() / name;
    fs::create_hard_link(e.path(), to, ec);
    if (ec) fs::copy_file(e.path(), to, ec);
    if (ec)
      throw file_error(to.string(), "cannot keep the input model in the new report (" + ec.message() + ")");
  }
}

void require_drawing(const Drawing& d) {
  if (!d.line_chart || !d.bar_chart || !d.labels || !d.parts || !d.locality || !d.faces)
    throw Error("the report needs every renderer of its Drawing (viewer::report_drawing())");
}

}  // namespace

const std::vector<std::string>& skippable_work() {
  static const std::vector<std::string> names = {"held-out", "equal-budget", "every-eigenvector"};
  return names;
}

fs::path write_report(const ReportOptions& a, const Drawing& draw) {
  const auto t_start = std::chrono::steady_clock::now();
  require_drawing(draw);
  (void)io::read_manifest(a.manifest);  // a missing or bad manifest fails before any stage starts
  if (!a.model.empty() && !fs::exists(a.model)) throw file_error(a.model, "file not found");
  if (a.model.empty() && !a.build_model) throw Error("report: no model given and no way to build one");
  // The report replaces its folder as a whole: everything is written into a staging folder beside it, swapped
  // in at the end, so a failed or killed run leaves the previous report as it was (never a mix of two runs).
  const fs::path final_out(a.out);
  std::error_code ec;
  if (fs::is_directory(final_out, ec) && !fs::is_empty(final_out, ec) &&
      !fs::exists(final_out / "index.md", ec))
    throw file_error(a.out,
                     "is a folder that holds no report (no index.md); the report replaces its folder as "
                     "a whole, so choose a new or empty folder");
  io::StagedFolder staged(final_out);
  const fs::path out = staged.path();
  for (const char* sub : {"tables", "charts", "figures"}) partface::ensure_writable_dir(out / sub);
  if (!a.model.empty()) carry_input_model(a.model, final_out, out);

  constexpr int kStages = 13;
  int stage = 0;
  std::vector<std::vector<std::string>> times;
  const auto run_stage = [&](const std::string& name, const std::function<void()>& body) {
    a.stages.say("[report " + std::to_string(++stage) + "/" + std::to_string(kStages) + "] " + name);
    const auto t0 = std::chrono::steady_clock::now();
    body();
    times.push_back(
        {name, num(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1) + " s"});
  };
  Page page;
  page.heading("PartFace report", 1);
  page.text(
      "Part-based 3D face morphable model with anthropometric local control, on the faces of " + a.manifest +
      ". Every number below was computed by `partface report`; the paper's value is given beside ours where "
      "the paper states one (female / male).");

  std::optional<experiments::Context> ctx;
  ReportFaces faces;
  run_stage("model", [&] {
    fs::path model_path = a.model;
    if (model_path.empty()) {
      model_path = out / "model.h5";
      a.build_model(model_path);
    }
    model::MorphableModel file = model::load_part_model(model_path);
    if (file.anthropometry.empty())
      throw file_error(model_path.string(),
                       "has no anthropometric mapping (build it without --no-measurements)");
    faces.manifest = io::read_manifest(a.manifest);
    faces.faces = io::load_faces(faces.manifest, file.model.reference, a.report);
    ctx = experiments::make_context(std::make_shared<const model::MorphableModel>(std::move(file)),
                                    faces.manifest, faces.faces, a.manifest);
  });
  const model::MorphableModel& file = ctx->file();
  // Two pieces of work draw nothing and need only the model and the faces: they run beside the stages
  // (each with its own threads; each is deterministic on its own, so no table depends on the overlap), and
  // the stages that show them wait for them, drawing their progress meanwhile.
  const bool skip_variants = skipped(a, "held-out"), skip_budget = skipped(a, "equal-budget"),
             skip_every = skipped(a, "every-eigenvector");
  Background<std::vector<experiments::SelectionVariant>> variants_task(
      "Table 3's variants", [&](const Reporter& r) {
        return skip_variants ? std::vector<experiments::SelectionVariant>{} : selection_variants(*ctx, a, r);
      });
  Background<EveryEigenvector> every_task("the model with every eigenvector", [&](const Reporter& r) {
    EveryEigenvector e;
    if (skip_every) {
      e.error = "--skip every-eigenvector";
      return e;
    }
    try {
      e.edits = every_eigenvector_edits(a, *ctx, faces, r);
    } catch (const Error& x) {
      e.error = x.what();
    }
    return e;
  });
  const auto not_run = [&](Page& p, const std::string& heading, const std::string& work) {
    p.heading(heading);
    p.text("Not run (--skip " + work + ").");
  };
  run_stage("tables 1 and 3, selection curve", [&] { selection_stage(file, out, draw, page); });
  run_stage("blend convergence (Fig. 3, Fig. 5)",
            [&] { blend_convergence_stage(file, a.seed, out, draw, page); });
  Findings findings;
  run_stage("measurements (Fig. 6, Fig. 14)",
            [&] { findings.measurements = measurement_stage(*ctx, out, draw, page); });
  const auto named = [](const std::string& stage, bool skip, const std::string& work) {
    return skip ? stage + " (not run: --skip " + work + ")" : stage;
  };
  run_stage(named("Table 3 held out and with landmark noise", skip_variants, "held-out"), [&] {
    findings.variants = variants_task.wait(a.report);
    if (skip_variants)
      not_run(page, kHeldOutHeading, "held-out");
    else
      selection_study_stage(findings.variants, a, out, draw, page);
  });
  experiments::Methods methods;
  // The baselines at ours' budget start with the defaults' build (it needs their clustered PCA only later):
  // `built` gets the defaults, or the failure that stopped them.
  std::promise<const experiments::Methods*> built;
  // The two SPLOCS fits (K = --splocs-components and ours' budget) share their geodesics, support maps and
  // greedy initialisation (the same components, bit for bit, as fitted apart).
  const int budget = ours_budget(file);
  const auto splocs = std::make_shared<baselines::SplocsShared>(
      skip_budget ? a.splocs_components : std::max(a.splocs_components, budget), skip_budget ? 1 : 2);
  Background<BudgetRun> budget_task(
      "Fig. 15 at ours' budget", [&, defaults = built.get_future().share()](const Reporter& r) {
        return skip_budget ? BudgetRun{} : budget_run(*ctx, defaults, a, splocs, r);
      });
  run_stage("baselines (global PCA, SPLOCS, clustered PCA)", [&] {
    try {
      methods = baselines_stage(*ctx, a, splocs, out, draw, page);
    } catch (...) {
      built.set_exception(std::current_exception());
      throw;
    }
    built.set_value(&methods);
  });
  findings.cpca_coefficients = coefficient_count(methods.get("cpca"), 0);
  // Two more that draw nothing, on the baselines: Fig. 15's edits and the mean locality. The stages that
  // draw (the locality figures, the nose, the parts picture) run while they and the budget's run do, and
  // write their sections into pages of their own, appended in the page's order.
  Background<experiments::RandomEditsPair> random_task(
      "Fig. 15", [&](const Reporter& r) { return random_edits_run(*ctx, methods, a, r); });
  Background<experiments::LocalityResult> locality_task(
      "the mean locality", [&](const Reporter&) { return mean_locality(*ctx, methods, a); });
  Page random_page, budget_page, locality_page, nose_page, parts_page, faces_page;
  run_stage("locality (Fig. 9-12)", [&] {
    locality_stage(*ctx, methods, locality_task.wait({}), out, draw, locality_page, a.report);
  });
  run_stage("nose height (Fig. 16)", [&] { findings.nose = nose_height_stage(*ctx, nose_page); });
  run_stage("parts picture", [&] { parts_stage(file, out, draw, parts_page); });
  run_stage("faces, shaded (Fig. 4, 7, 13)",
            [&] { faces_stage(*ctx, a.seed, out, draw, faces_page, a.report); });
  run_stage("random edits (Fig. 15)", [&] {
    findings.random = random_edits_stage(random_task.wait(a.report), a, out, draw, random_page);
  });
  run_stage(named(kBudgetHeading, skip_budget, "equal-budget"), [&] {
    const BudgetRun run = budget_task.wait(a.report);
    if (skip_budget)
      not_run(budget_page, kBudgetHeading, "equal-budget");
    else
      findings.budget = equal_budget_stage(*ctx, methods, findings.random, run, a, out, draw, budget_page);
  });
  for (const auto* p : {&random_page, &budget_page, &locality_page, &nose_page, &faces_page, &parts_page})
    page.append(*p);
  run_stage("where this differs from the paper",
            [&] { differences_stage(*ctx, every_task.wait(a.report), findings, a, out, page); });
  const auto seconds = [](double s) { return num(s, 1) + " s"; };
  times.push_back({"beside the stages: Fig. 15's edits (both protocols)", seconds(random_task.seconds())});
  if (!skip_variants)
    times.push_back({"beside the stages: Table 3's variants", seconds(variants_task.seconds())});
  if (!skip_budget)
    times.push_back(
        {"beside the stages: the baselines at ours' budget and their edits", seconds(budget_task.seconds())});
  times.push_back({"beside the stages: the mean locality", seconds(locality_task.seconds())});
  if (!skip_every)
    times.push_back(
        {"beside the stages: the model with every eigenvector and its edits", seconds(every_task.seconds())});

  times.push_back(
      {"total", seconds(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count())});
  page.heading("Run time");
  page.text(
      "The work that draws nothing runs beside the stages (the rows \"beside the stages\"); a stage that "
      "shows such work includes the wait for it." +
      std::string(std::all_of(skippable_work().begin(), skippable_work().end(),
                              [&](const std::string& w) { return skipped(a, w); })
                      ? ""
                      : " The checks of the paper's claims (Table 3 held out, Fig. 15 at one budget, the "
                        "model with every eigenvector) are about half of the report's CPU time: partface "
                        "report --skip held-out,equal-budget,every-eigenvector leaves them out."));
  page.table({"stage", "wall time"}, times);
  partface::write_text_atomically(out / "index.md", page.markdown());
  partface::write_text_atomically(out / "index.html", page.html("PartFace report"));
  staged.commit();
  return final_out / "index.html";
}

}  // namespace partface::report
