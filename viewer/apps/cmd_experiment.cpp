// partface experiment: the experiments of lib/README.md §10 (CSV tables and .vtp fields).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/experiments/registration_study.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/model/model_file.hpp"
#include "partface/viewer/figure.hpp"
#include "partface/viewer/paper_figures.hpp"

namespace partface::app {
namespace {

namespace fs = std::filesystem;

struct CommonArgs {
  std::string model, manifest, out = "out/experiments",
                               methods =
                                   "ours-local,ours-global,ours-paper-local,ours-paper-global,global,"
                                   "splocs-local,splocs-local-refit,splocs-global,cpca";
  std::string coupling = "dependent";
  int clusters = 12, threads = 2;
  bool quiet = false;
};

void add_common(CLI::App* c, CommonArgs& a, bool with_methods) {
  c->add_option("model", a.model, "Model file (built with measurements)")->required();
  c->add_option("manifest", a.manifest, "Manifest of the faces the model was built from")->required();
  c->add_option("--out", a.out, "Output folder")->capture_default_str();
  c->add_option("--threads", a.threads, "Worker threads")->capture_default_str();
  c->add_flag("--quiet", a.quiet, "No progress output");
  if (!with_methods) return;
  c->add_option("--methods", a.methods,
                "Comma-separated: ours-local, ours-global (the local edit), ours-paper-local, "
                "ours-paper-global (the paper's pipeline), global, splocs-local (the paper's rule), "
                "splocs-local-refit (refitted on the chosen components), splocs-global, cpca")
      ->capture_default_str();
  c->add_option("--coupling", a.coupling, "How the other measurements move: dependent, hold, correlated")
      ->capture_default_str();
  c->add_option("--clusters", a.clusters,
                "Clustered PCA: number of clusters (12; 13 as in the paper's option)")
      ->capture_default_str();
}

experiments::Methods build(const experiments::Context& ctx, const CommonArgs& a) {
  experiments::MethodOptions o;
  o.report = terminal_reporter(a.quiet);
  o.clustering.clusters = a.clusters;
  auto methods = experiments::build_methods(ctx, experiments::parse_methods(a.methods), o);
  const fs::path out(a.out);
  if (!methods.splocs.history.empty())
    partface::write_text_atomically(out / "splocs_energy.csv", baselines::splocs_energy_csv(methods.splocs));
  if (!methods.cpca.regions.empty()) {
    const auto& cl = methods.cpca.clustering;
    io::write_vtp(out / ("cpca_clusters_" + std::to_string(a.clusters) + ".vtp"), ctx.data.reference, {},
                  {{"cluster", cl.labels}});
    std::printf("clustered PCA: %d clusters, left/right symmetry %.3f (1 = symmetric)\n", cl.clusters,
                cl.symmetry);
  }
  for (const auto& [what, s] : methods.seconds)
    if (!a.quiet) std::fprintf(stderr, "[methods] %s: %.2f s\n", what.c_str(), s);
  return methods;
}

// Fig. 6 (mean part D_GE from measurements, selected vs all) and Fig. 14 (measurement error in % of each
// measurement's train range after reconstruction from the face's own measurements and blending).
int run_measurements(const CommonArgs& a) {
  partface::ensure_writable_dir(a.out);
  const auto ctx = experiments::load_context(a.model, a.manifest, terminal_reporter(a.quiet));
  const auto r = experiments::measurement_experiment(ctx);
  const std::string fig6 = experiments::fig6_csv(r), fig14 = experiments::fig14_csv(r);
  partface::write_text_atomically(fs::path(a.out) / "fig6_measurement_dge.csv", fig6);
  partface::write_text_atomically(fs::path(a.out) / "fig14_measurement_error.csv", fig14);
  std::printf("%s%s", fig6.c_str(), fig14.c_str());
  return 0;
}

struct RandomArgs : CommonArgs {
  int count = 1000;
  std::uint64_t seed = 1;
  std::string protocol = "both";
};

int run_random_edits(const RandomArgs& a) {
  (void)experiments::parse_methods(a.methods);  // bad arguments fail before any work
  if (a.protocol != "open" && a.protocol != "closed" && a.protocol != "both")
    throw Error("random-edits: --protocol takes open, closed or both, not '" + a.protocol + "'");
  (void)mapping::coupling_from_name(a.coupling);
  partface::ensure_writable_dir(a.out);
  const auto ctx = experiments::load_context(a.model, a.manifest, terminal_reporter(a.quiet));
  const auto methods = build(ctx, a);
  experiments::RandomEditOptions o;
  o.count = a.count;
  o.seed = a.seed;
  o.coupling = mapping::coupling_from_name(a.coupling);
  o.threads = a.threads;
  o.report = terminal_reporter(a.quiet);
  const std::vector<std::string> closed_methods = experiments::closed_loop_methods(methods);
  std::optional<experiments::RandomEditsResult> open, closed;
  if (a.protocol == "both" && !closed_methods.empty()) {
    auto both = experiments::random_edits_both(ctx, methods, o, closed_methods);  // one pass
    open = std::move(both.open);
    closed = std::move(both.closed);
  } else {
    if (a.protocol != "closed") open = experiments::random_edits(ctx, methods, o);
    if (a.protocol != "open") {
      o.protocol = baselines::Protocol::closed_loop;
      o.methods = closed_methods;
      closed = experiments::random_edits(ctx, methods, o);
    }
  }
  std::string summary;
  if (open) {
    partface::write_text_atomically(fs::path(a.out) / "fig15_random_edits.csv",
                                    experiments::random_edits_csv(*open));
    summary = experiments::random_edits_summary_csv(*open);
  }
  if (closed) {
    partface::write_text_atomically(fs::path(a.out) / "fig15_random_edits_closed.csv",
                                    experiments::random_edits_csv(*closed));
    const std::string c = experiments::random_edits_summary_csv(*closed);
    summary += summary.empty() ? c : c.substr(c.find('\n') + 1);
  }
  partface::write_text_atomically(fs::path(a.out) / "fig15_random_edits_summary.csv", summary);
  std::printf("%s", summary.c_str());
  return 0;
}

struct LocalityArgs : CommonArgs {
  std::vector<std::string> edits = {"LL=+5mm", "NB=+3mm", "BB=+6mm"};
  int face = -1;
  bool no_average = false;
};

int run_locality(const LocalityArgs& a) {
  for (const auto& e : a.edits) (void)mapping::parse_change(e);  // bad arguments fail before any work
  (void)experiments::parse_methods(a.methods);
  (void)mapping::coupling_from_name(a.coupling);
  partface::ensure_writable_dir(a.out);
  const auto ctx = experiments::load_context(a.model, a.manifest, terminal_reporter(a.quiet));
  const auto methods = build(ctx, a);
  experiments::LocalityOptions o;
  o.face = a.face;
  o.coupling = mapping::coupling_from_name(a.coupling);
  o.average_over_all = !a.no_average;
  o.threads = a.threads;
  const auto r = experiments::locality(ctx, methods, a.edits, o);
  experiments::write_locality_fields(ctx, r, fs::path(a.out) / "locality");
  const std::string csv = experiments::locality_csv(r);
  partface::write_text_atomically(fs::path(a.out) / "locality.csv", csv);
  std::printf("validation face %d%s\n%s", r.face,
              ctx.validation_files.empty()
                  ? ""
                  : (" (" + ctx.validation_files[static_cast<std::size_t>(r.face)] + ")").c_str(),
              csv.c_str());
  return 0;
}

struct NoseHeightArgs : CommonArgs {
  double target = 0;
};

int run_nose_height(const NoseHeightArgs& a) {
  partface::ensure_writable_dir(a.out);
  const auto ctx = experiments::load_context(a.model, a.manifest, terminal_reporter(a.quiet));
  const auto r = experiments::nose_height(ctx, a.target);
  const std::string csv = experiments::nose_height_csv(r);
  partface::write_text_atomically(fs::path(a.out) / "fig16_nose_height.csv", csv);
  std::printf("%s", csv.c_str());
  return 0;
}

struct RegistrationArgs {
  std::string model, scans, out = "out/experiments/registration.csv", only = "validation", figure;
  int landmarks = 0, threads = 2;
  double noise = 1.0;
  std::uint64_t seed = 1;
  bool quiet = false, from_truth = false, part_prior = false;
};

// Each scan of the list registered and compared with its truth; the scans run in parallel (one thread
// each), the table in the list's order.
int run_registration(const RegistrationArgs& a) {
  partface::refuse_overwriting_inputs({{"model", a.model}, {"scans", a.scans}},
                                      {{"--out", a.out}, {"--figure", a.figure}});
  if (!a.figure.empty()) viewer::require_display();  // before the registrations, not after
  const model::MorphableModel built = model::load_part_model(a.model);
  std::vector<data::RawScanEntry> entries;
  for (auto& e : data::read_raw_scan_list(a.scans))
    if (a.only == "all" || e.truth.filename().string().rfind(a.only, 0) == 0) entries.push_back(std::move(e));
  if (entries.empty()) throw file_error(a.scans, "no scan whose truth's name starts with '" + a.only + "'");
  experiments::RegistrationStudyOptions o;
  o.landmarks = a.landmarks;
  o.landmark_noise_mm = a.noise;
  o.seed = a.seed;
  o.from_truth = a.from_truth;
  o.registration.fit.joint_prior = !a.part_prior;
  o.registration.threads = 1;
  const auto rows =
      experiments::evaluate_registrations(built, entries, o, a.threads, terminal_reporter(a.quiet));
  const std::string csv = experiments::registration_csv(rows);
  partface::write_text_atomically(a.out, csv);
  if (!a.figure.empty())
    viewer::write_registration_figure(
        built.model, rows, a.figure,
        format("Correspondence error of the registration, mean over %zu raw scans (%s, %d landmarks given)",
               rows.size(), a.only.c_str(), a.landmarks));
  std::printf("%s", csv.c_str());
  const auto sum = experiments::summarize_registrations(rows);
  std::printf(
      "%zu scans (%s, %d landmarks given): correspondence error median %.3f mm (worst scan %.3f), 95th "
      "percentile %.3f mm (worst %.3f); landmarks %.3f mm on average; mm measurements off by %.3f mm on "
      "average; the ears (not scored) median %.3f mm; %d refused by the quality gate; wrote %s\n",
      rows.size(), a.only.c_str(), a.landmarks, sum.median_mm, sum.worst_median_mm, sum.p95_mm,
      sum.worst_p95_mm, sum.landmark_mm, sum.measurement_mm, sum.ears_median_mm, sum.refused, a.out.c_str());
  return 0;
}

}  // namespace

void add_experiment_commands(CLI::App& app) {
  auto* exp = app.add_subcommand("experiment", "Run an experiment of the paper (lib/README.md §10)");
  exp->require_subcommand(1);

  auto me = std::make_shared<CommonArgs>();
  auto* c = exp->add_subcommand("measurements", "Fig. 6 and Fig. 14: selected vs all measurements (CSV)");
  add_common(c, *me, false);
  c->callback([me] { run_measurements(*me); });

  auto re = std::make_shared<RandomArgs>();
  c = exp->add_subcommand("random-edits", "Fig. 15: seeded random edits, prescribed vs achieved, per method");
  add_common(c, *re, true);
  c->add_option("--count", re->count, "Number of edits")->capture_default_str()->check(CLI::PositiveNumber);
  c->add_option("--seed", re->seed, "Seed of the edit choices")->capture_default_str();
  c->add_option("--protocol", re->protocol,
                "open (each method's mapping once; ours-local/-global in their default mode), closed (every "
                "method solves until its reconstruction shows the change) or both")
      ->capture_default_str();
  c->callback([re] { run_random_edits(*re); });

  auto lo = std::make_shared<LocalityArgs>();
  c = exp->add_subcommand("locality", "Fig. 9-12: displacement fields and locality scores per method");
  add_common(c, *lo, true);
  c->add_option("--edit", lo->edits, "Edit, e.g. LL=+5mm; repeatable")->capture_default_str();
  c->add_option("--face", lo->face, "Validation face index (default: the one nearest the mean)");
  c->add_flag("--no-average", lo->no_average, "Skip the score averaged over every selected measurement");
  c->callback([lo] { run_locality(*lo); });

  auto nh = std::make_shared<NoseHeightArgs>();
  c = exp->add_subcommand("nose-height", "Fig. 16: an extreme nose-height edit, synthesised vs blended");
  add_common(c, *nh, false);
  c->add_option("--target", nh->target, "Target nose height in mm (default: the train maximum)");
  c->callback([nh] { run_nose_height(*nh); });

  auto rg = std::make_shared<RegistrationArgs>();
  c = exp->add_subcommand("registration",
                          "The registration's accuracy on raw scans with the truth known (sample-ict --raw)");
  c->add_option("model", rg->model, "Model file (built with measurements)")->required();
  c->add_option("scans", rg->scans, "The raw scan list (raw/scans.csv of sample-ict --raw)")->required();
  c->add_option("--out", rg->out, "Table (CSV)")->capture_default_str();
  c->add_option("--only", rg->only, "Scans whose truth's name starts with this (validation, train) or all")
      ->capture_default_str();
  c->add_option("--landmarks", rg->landmarks, "Landmarks given, from the truth with noise (0-8)")
      ->capture_default_str()
      ->check(CLI::Range(0, 8));
  c->add_option("--noise", rg->noise, "RMS noise of the given landmarks (mm)")->capture_default_str();
  c->add_option("--seed", rg->seed, "Seed of the landmark noise")->capture_default_str();
  c->add_option("--threads", rg->threads, "Scans registered at once")->capture_default_str();
  c->add_option("--figure", rg->figure,
                "Heat map of the correspondence error (PNG; its state .json and field .vtp beside it)");
  c->add_flag("--from-truth", rg->from_truth,
              "Start each registration from its truth (projected on the model, at its pose, no annealing): "
              "the objective's floor");
  c->add_flag("--part-prior", rg->part_prior,
              "The model fit with each part's own prior only, not the parts' joint prior first");
  c->add_flag("--quiet", rg->quiet, "No progress output");
  c->callback([rg] { run_registration(*rg); });
}

}  // namespace partface::app
