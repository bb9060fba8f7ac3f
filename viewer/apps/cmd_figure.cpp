// partface figure: comparison figures (Fig. 9-12 layout) and their JSON state.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "partface/core/atomic_file.hpp"
#include "partface/core/error.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/viewer/figure.hpp"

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

}  // namespace

LocalityFigure write_locality_figure(const experiments::Context& ctx, const experiments::Methods& methods,
                                     const LocalityFigureOptions& o) {
  experiments::LocalityOptions lo;
  lo.face = o.face;
  lo.coupling = o.coupling;
  lo.average_over_all = false;
  const auto r = experiments::locality(ctx, methods, {o.edit}, lo);
  const fs::path png(o.out);
  const fs::path dir = png.parent_path().empty() ? fs::path(".") : png.parent_path();
  const std::string stem = png.stem().string();
  partface::ensure_writable_dir((dir / (stem + "_fields")).string());
  const auto& m = ctx.file().model;
  viewer::FigureState s;
  s.title = o.edit + " on validation face " + std::to_string(r.face) + " (" +
            mapping::coupling_name(o.coupling) + " coupling): per-vertex displacement";
  s.colormap = o.colormap;
  std::vector<Eigen::VectorXd> fields(r.displacement.begin(), r.displacement.end());
  s.range = o.range ? *o.range : viewer::shared_range(fields, false);
  s.range.locked = true;
  s.camera = {{"view", o.view}, {"zoom", 1.25}};
  s.width = o.width;
  s.height = o.height;
  s.landmarks = o.landmarks;
  if (o.with_faces) {
    const std::string input = stem + "_fields/input.vtp";
    io::write_vtp(dir / input,
                  mesh::Mesh{ctx.data.validation[static_cast<std::size_t>(r.face)], m.reference.F}, {},
                  {{"part", m.mask.labels}});
    s.panels.push_back({"input face", "", input, "", "part"});
  }
  LocalityFigure out;
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const auto& row = r.rows[i];
    const std::string rel = stem + "_fields/" + row.method + ".vtp";
    io::write_vtp(dir / rel, mesh::Mesh{r.edited[i], m.reference.F}, {{"displacement_mm", r.displacement[i]}},
                  {{"part", m.mask.labels}});
    char sub[160];
    std::snprintf(sub, sizeof sub, "locality %.0f%%, max %.1f mm, crease %.0f deg, %s %+.2f/%+.2f",
                  100 * row.locality, row.max_mm, row.crease_deg,
                  measure::measurement_table()[static_cast<std::size_t>(row.measurement)].abbr.c_str(),
                  row.achieved, row.prescribed);
    s.panels.push_back({row.method, sub, rel, "displacement_mm", "part"});
    if (o.with_faces) s.panels.push_back({row.method + " (edited)", "", rel, "", "part"});
    out.rows.push_back(row);
  }
  if (o.with_faces) s.columns = 0;  // input, then (heat map, edited) per method: one row
  out.state_file = dir / (stem + ".json");
  viewer::write_figure_state(out.state_file, s);
  viewer::render_figure(s, dir, png);
  out.png = png;
  out.face = r.face;
  out.range = s.range;
  return out;
}

namespace {

struct LocalityFigureArgs {
  std::string model, manifest, edit = "LL=+5mm",
                               methods =
                                   "ours-local,ours-paper-local,ours-global,splocs-local,splocs-global,cpca,"
                                   "global";
  std::string out = "fig.png", range, colormap = "paper", view = "front", size = "2400x620",
              coupling = "dependent";
  int face = -1, clusters = 12;
  std::string landmarks;
  bool with_faces = false, quiet = false;
};

int run_locality_figure(const LocalityFigureArgs& a) {
  LocalityFigureOptions o;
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
  const auto f = write_locality_figure(ctx, methods, o);
  std::printf("wrote %s and its state %s (range %.2f-%.2f mm)\n", f.png.string().c_str(),
              f.state_file.string().c_str(), f.range.min, f.range.max);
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
  loc->add_option("--size", l->size, "Pixel size WIDTHxHEIGHT")->capture_default_str();
  loc->add_option("--coupling", l->coupling, "dependent, hold or correlated")->capture_default_str();
  loc->add_option("--clusters", l->clusters, "Clustered PCA clusters")->capture_default_str();
  loc->add_option("--landmarks", l->landmarks,
                  "Draw these landmarks as dots (e.g. scans/ict/landmarks.json)");
  loc->add_flag("--with-faces", l->with_faces, "Also show the input face and each edited face (Fig. 10a-e)");
  loc->add_flag("--quiet", l->quiet, "No progress output");
  loc->callback([l] { run_locality_figure(*l); });
}

}  // namespace partface::app
