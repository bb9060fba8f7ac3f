// partface figure: comparison figures (Fig. 9-12 layout) and their JSON state.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/experiments/face_figures.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/viewer/figure.hpp"
#include "partface/viewer/paper_figures.hpp"

namespace partface::app {
namespace {

namespace fs = std::filesystem;

struct FigureArgs {
  std::string state, out;
};

int run_figure_state(const FigureArgs& a) {
  if (a.state.empty())
    throw Error("figure: give --state FILE.json, or a figure kind (partface figure locality ...)");
  const auto s = viewer::read_figure_state(a.state);
  const fs::path png = a.out.empty() ? fs::path(a.state).replace_extension(".png") : fs::path(a.out);
  viewer::render_figure(s, fs::path(a.state).parent_path(), png);
  std::printf("wrote %s\n", png.string().c_str());
  return 0;
}

struct LocalityFigureArgs {
  std::string model, manifest, edit = "LL=+5mm",
                               methods =
                                   "ours-local,ours-paper-local,ours-global,splocs-local,splocs-global,cpca,"
                                   "global";
  std::string out = "fig.png", range, colormap = "paper", view = "front", size = "2400x620",
              coupling = "dependent";
  int face = -1, clusters = 12;
  std::string landmarks;
  bool with_faces = false, quiet = false, closeups = false;
};

int run_locality_figure(const LocalityFigureArgs& a) {
  viewer::LocalityFigureOptions o;
  o.edit = a.edit;
  (void)mapping::parse_change(a.edit);
  o.face = a.face;
  o.coupling = mapping::coupling_from_name(a.coupling);
  o.colormap = viewer::color_map_from_name(a.colormap);
  (void)viewer::camera_view_from_name(a.view);
  o.view = a.view;
  if (!a.range.empty()) o.range = parse_range(a.range);
  std::tie(o.width, o.height) = parse_size(a.size);
  o.with_faces = a.with_faces;
  o.closeups = a.closeups;
  o.out = a.out;
  if (!a.landmarks.empty()) o.landmarks = fs::absolute(project_file(a.landmarks)).string();
  const auto names = experiments::parse_methods(a.methods);
  const fs::path png(a.out);
  partface::ensure_writable_dir(png.parent_path().empty() ? "." : png.parent_path().string());
  const auto ctx = experiments::load_context(a.model, a.manifest, terminal_reporter(a.quiet));
  experiments::MethodOptions mo;
  mo.report = terminal_reporter(a.quiet);
  mo.clustering.clusters = a.clusters;
  const auto methods = experiments::build_methods(ctx, names, mo);
  const auto f = viewer::write_locality_figure(ctx, methods, o);
  std::printf("wrote %s and its state %s (range %.2f-%.2f mm)\n", f.png.string().c_str(),
              f.state_file.string().c_str(), f.range.min, f.range.max);
  if (!f.closeup_png.empty())
    std::printf("wrote %s and its state %s (shaded before and after, crease field)\n",
                f.closeup_png.string().c_str(), f.closeup_state.string().c_str());
  for (const auto& row : f.rows)
    std::printf("  %-14s locality %5.1f%%  max %.2f mm  outside max %.2f mm\n", row.method.c_str(),
                100 * row.locality, row.max_mm, row.max_outside_mm);
  return 0;
}

}  // namespace

void add_figure_commands(CLI::App& app) {
  auto a = std::make_shared<FigureArgs>();
  auto* fig =
      app.add_subcommand("figure", "Render a figure from its JSON state, or make a comparison figure");
  fig->add_option("--state", a->state, "Figure state JSON (regenerates the figure offscreen)");
  fig->add_option("--out", a->out, "PNG (default: the state file with .png)");
  fig->require_subcommand(0, 1);
  fig->callback([a, fig] {
    if (fig->get_subcommands().empty()) run_figure_state(*a);
  });

  auto l = std::make_shared<LocalityFigureArgs>();
  auto* loc =
      fig->add_subcommand("locality", "Fig. 9-12: one heat map per method, shared camera, range and bar");
  loc->add_option("model", l->model, "Model file (built with measurements)")->required();
  loc->add_option("manifest", l->manifest, "Manifest of the faces the model was built from")->required();
  loc->add_option("--edit", l->edit, "The edit, e.g. LL=+5mm")->capture_default_str();
  loc->add_option("--methods", l->methods, "Comma-separated methods")->capture_default_str();
  loc->add_option("--face", l->face, "Validation face index (default: the one nearest the mean)");
  loc->add_option("--out", l->out, "PNG; its state goes beside it (.json) with the fields (_fields/*.vtp)")
      ->capture_default_str();
  loc->add_option("--range", l->range, "Colour range MIN,MAX in mm (default: 0 to the largest displacement)");
  loc->add_option("--colormap", l->colormap, "paper, viridis or diverging")->capture_default_str();
  loc->add_option("--view", l->view, "front, side or three-quarter")->capture_default_str();
  loc->add_flag("--closeups", l->closeups,
                "Also OUT_closeup.png: per method the edited region before and after, shaded, and the crease "
                "field (dihedral-angle change, degrees)");
  loc->add_option("--size", l->size, "Pixel size WIDTHxHEIGHT")->capture_default_str();
  loc->add_option("--coupling", l->coupling, "dependent, hold or correlated")->capture_default_str();
  loc->add_option("--clusters", l->clusters, "Clustered PCA clusters")->capture_default_str();
  loc->add_option("--landmarks", l->landmarks,
                  "Draw these landmarks as dots (e.g. scans/ict/landmarks.json)");
  loc->add_flag("--with-faces", l->with_faces, "Also show the input face and each edited face (Fig. 10a-e)");
  loc->add_flag("--quiet", l->quiet, "No progress output");
  loc->callback([l] { run_locality_figure(*l); });

  struct FacesArgs {
    std::string model, manifest, kind = "generated-parts", out = "faces.png";
    unsigned seed = 1;
    bool quiet = false;
  };
  auto fa = std::make_shared<FacesArgs>();
  auto* faces = fig->add_subcommand(
      "faces", "Fig. 4 (generated-parts), Fig. 7 (all-measurements), Fig. 13 (random-faces), shaded");
  faces->add_option("model", fa->model, "Model file (built with measurements)")->required();
  faces->add_option("manifest", fa->manifest, "Manifest of the faces the model was built from")->required();
  faces->add_option("--kind", fa->kind, "generated-parts, all-measurements or random-faces")
      ->capture_default_str();
  faces->add_option("--seed", fa->seed, "Seed of the random choices")->capture_default_str();
  faces->add_option("--out", fa->out, "PNG; its state goes beside it (.json) with the meshes (_meshes/*.vtp)")
      ->capture_default_str();
  faces->add_flag("--quiet", fa->quiet, "No progress output");
  faces->callback([fa] {
    const auto& kinds = viewer::face_figure_kinds();
    if (std::find(kinds.begin(), kinds.end(), fa->kind) == kinds.end())
      throw Error("figure faces: unknown --kind '" + fa->kind +
                  "' (generated-parts, all-measurements or "
                  "random-faces)");
    const fs::path png(fa->out);
    partface::ensure_writable_dir(png.parent_path().empty() ? "." : png.parent_path().string());
    const auto ctx = experiments::load_context(fa->model, fa->manifest, terminal_reporter(fa->quiet));
    const auto f = viewer::write_face_figure(ctx, fa->kind, png, fa->seed);
    std::printf("wrote %s and its state %s\n", f.png.string().c_str(), f.state_file.string().c_str());
    for (const auto& row : f.rows) {
      std::string line;
      for (std::size_t k = 0; k < row.size(); ++k) line += (k ? " | " : "  ") + f.header[k] + ": " + row[k];
      std::printf("%s\n", line.c_str());
    }
  });
}

}  // namespace partface::app
