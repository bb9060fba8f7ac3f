// partface report: the main job (report/report.hpp). Parses the flags, builds the default model through
// `partface build` when no --model is given, and runs the library's report with the viewer's renderers.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "partface/io/manifest.hpp"
#include "partface/report/report.hpp"
#include "partface/viewer/report_drawing.hpp"
#include "partface/viewer/scene.hpp"

namespace partface::app {
namespace {

struct ReportArgs {
  report::ReportOptions options;
  std::string mask = "scans/ict/mask.json", landmarks = "scans/ict/landmarks.json";  // the template's
  model::ErrorWeighting dge = model::ErrorWeighting::area;  // of the model the report builds (no --model)
  bool quiet = false;
};

int run_report(const ReportArgs& args) {
  report::ReportOptions o = args.options;
  (void)io::read_manifest(o.manifest);  // a bad manifest fails first,
  viewer::require_display();            // then a missing display, before the model is built
  o.report = terminal_reporter(args.quiet);
  o.stages.note = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  o.build_model = [&args, &o](const std::filesystem::path& out) {
    BuildArgs b;
    b.manifest = o.manifest;
    b.out = out.string();
    b.threads = o.threads;
    b.quiet = args.quiet;
    b.seed = o.seed;
    b.dge = args.dge;
    b.mask = args.mask;
    b.landmarks = args.landmarks;
    run_build(b);
  };
  const auto index = report::write_report(o, viewer::report_drawing());
  std::printf("wrote %s (and index.md)\n", index.string().c_str());
  return 0;
}

}  // namespace

void add_report_commands(CLI::App& app) {
  auto a = std::make_shared<ReportArgs>();
  auto& o = a->options;
  auto* r = app.add_subcommand("report",
                               "Build the model, run every experiment, write DIR/index.html and index.md");
  r->add_option("--manifest", o.manifest, "Faces (see partface sample-ict)")->capture_default_str();
  r->add_option("--model", o.model, "Use this model instead of building one");
  r->add_option("--mask", a->mask, "Part mask of the faces' template (when the report builds the model)")
      ->capture_default_str();
  r->add_option("--landmarks", a->landmarks, "Landmarks of the faces' template (when it builds the model)")
      ->capture_default_str();
  r->add_option("--out", o.out, "Report folder")->capture_default_str();
  r->add_option("--count", o.count, "Random edits (Fig. 15)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  r->add_option("--seed", o.seed, "Seed of every random choice")->capture_default_str();
  add_dge_option(*r, a->dge);
  r->add_option("--threads", o.threads, "Worker threads")->capture_default_str();
  r->add_option("--clusters", o.clusters, "Clustered PCA clusters")->capture_default_str();
  r->add_option("--splocs-components", o.splocs_components, "SPLOCS K")->capture_default_str();
  r->add_option("--splocs-rest", o.splocs_rest, "SPLOCS rest shape: mean or first (the reference's default)")
      ->capture_default_str()
      ->check(CLI::IsMember({"mean", "first"}));
  r->add_option("--selection-folds", o.selection_folds, "Folds of the held-out measurement selection")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000));
  r->add_option("--landmark-noise", o.landmark_noise, "Landmark noise of the noisy selection variant (mm)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  std::string skippable;
  for (const auto& w : report::skippable_work()) skippable += (skippable.empty() ? "" : ", ") + w;
  r->add_option(
       "--skip", o.skip,
       "Leave out work that checks the paper and this project's fidelity (comma-separated: " + skippable +
           "): Table 3 held out and with landmark noise, Fig. 15 at one coefficient "
           "budget, the model with every eigenvector of the differences section")
      ->delimiter(',')
      ->check(CLI::IsMember(report::skippable_work()));
  r->add_flag("--quiet", a->quiet, "Stage names only");
  r->callback([a] { run_report(*a); });
}

}  // namespace partface::app
