// partface-view: interactive inspection. Load a model and a face (or the mean), pick a part, drag the sliders
// of its selected measurements, and watch the displacement heat map and the locality readout. Keys: h.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <optional>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/version.hpp"
#include "partface/experiments/context.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/model_file.hpp"
#include "partface/viewer/annotate_app.hpp"
#include "partface/viewer/view_app.hpp"

int main(int argc, char** argv) {
  using namespace partface;
  CLI::App app{"partface-view: interactive anthropometric editing of a part-based face model"};
  app.set_version_flag("--version", "partface-view " + partface::version());
  std::string model, face, unit = "auto", manifest, methods = "global,splocs-local,cpca", part = "nose",
                           range = "0,5";
  std::string colormap = "paper", out_dir = ".", preset = "partface-preset.json", size = "1400x860";
  std::vector<std::string> sets;
  std::string screenshot, save_mesh, mode = "local";
  bool timings = false;
  std::string annotate_mesh, annotate_mask, annotate_landmarks;
  app.add_option("model", model, "Model file (built with measurements)");
  app.add_option(
      "--annotate", annotate_mesh,
      "Annotate this template instead: paint its parts, place its landmarks, save both to --out-dir "
      "(mask.json, landmarks.json); keys: h");
  app.add_option("--mask", annotate_mask, "With --annotate: start from this part mask");
  app.add_option("--landmarks", annotate_landmarks, "With --annotate: start from these landmarks");
  app.add_option("--face", face, "Face mesh in the model topology (default: the mean face)");
  app.add_option("--unit", unit, "Unit of the face: mm, cm, m or auto")->capture_default_str();
  app.add_option("--manifest", manifest,
                 "Faces the model was built from: enables the baseline methods (key m)");
  app.add_option("--methods", methods, "Baselines to build with --manifest")->capture_default_str();
  app.add_option("--part", part, "Part selected at start")->capture_default_str();
  app.add_option("--range", range, "Heat-map range MIN,MAX in mm (fixed)")->capture_default_str();
  app.add_option("--colormap", colormap, "paper, viridis or diverging")->capture_default_str();
  app.add_option("--out-dir", out_dir, "Where the save keys write")->capture_default_str();
  app.add_option("--preset", preset, "Preset file for keys w (save) and l (load)")->capture_default_str();
  app.add_option("--size", size, "Window size WIDTHxHEIGHT")->capture_default_str();
  app.add_option("--set", sets, "Start with this edit (ABBR=+3mm or ABBR=52mm); repeatable");
  app.add_option("--screenshot", screenshot, "Render the window to this PNG and exit (no interaction)");
  app.add_option(
      "--save-mesh", save_mesh,
      "Write the edited mesh (the one `partface edit` writes for the same --set) and exit, no window");
  app.add_option("--mode", mode, "Edit mode at start: local or paper")->capture_default_str();
  app.add_flag("--timings", timings, "Log the time of every slider re-edit and the median at exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (!annotate_mesh.empty()) {
      const std::filesystem::path dir(out_dir);
      partface::refuse_overwriting_inputs(
          {{"--annotate", annotate_mesh}, {"--mask", annotate_mask}, {"--landmarks", annotate_landmarks}},
          {{"mask", (dir / "mask.json").string()}, {"landmarks", (dir / "landmarks.json").string()}});
      mesh::Mesh m = app::read_mesh_mm(annotate_mesh, unit);
      std::vector<int> labels;
      if (!annotate_mask.empty()) labels = parts::read_mask(annotate_mask, m).labels;
      std::optional<measure::Landmarks> lm;
      if (!annotate_landmarks.empty()) lm = measure::read_landmarks(annotate_landmarks);
      annotate::AnnotationSession session(std::move(m), std::move(labels), std::move(lm));
      partface::ensure_writable_dir(out_dir);
      viewer::AnnotateOptions ao;
      std::tie(ao.width, ao.height) = app::parse_size(size);
      ao.mask_out = dir / "mask.json";
      ao.landmarks_out = dir / "landmarks.json";
      viewer::AnnotateApp window(session, ao);
      window.start();
      return 0;
    }
    if (model.empty()) throw Error("give a model file (or --annotate MESH)");
    partface::refuse_overwriting_inputs(
        {{"model", model}, {"--face", face}, {"--manifest", manifest}, {"--preset", preset}},
        {{"--save-mesh", save_mesh}, {"--screenshot", screenshot}});
    const auto shared = std::make_shared<const model::MorphableModel>(
        model::load_part_model(model, model::Components::selected));
    const model::MorphableModel& file = *shared;
    mesh::Vertices V;
    if (!face.empty()) {
      const mesh::Mesh m = app::read_mesh_mm(face, unit);
      if (auto diff = mesh::topology_difference(file.model.reference, m))
        throw file_error(face, *diff + " (model topology)");
      V = m.V;  // the session aligns it and writes edits back in this frame
    }
    viewer::ViewOptions o;
    o.range = app::parse_range(range);
    o.colormap = viewer::color_map_from_name(colormap);
    std::tie(o.width, o.height) = app::parse_size(size);
    o.output_dir = out_dir;
    o.preset = preset;
    o.timings = timings;
    partface::ensure_writable_dir(out_dir);
    viewer::EditSession session(shared, V);
    std::optional<experiments::Context> ctx;
    std::optional<experiments::Methods> built;
    if (!manifest.empty()) {
      ctx = experiments::load_context(model, manifest);
      experiments::MethodOptions mo;
      built = experiments::build_methods(*ctx, experiments::parse_methods(methods), mo);
      for (auto& m : built->models) session.add_method(std::move(m));
    }
    auto st = session.settings();
    st.part = parts::part_from_name(part);
    st.mode = edit::mode_from_name(mode);
    for (const auto& text : sets) {
      const auto c = mapping::parse_change(text);
      st.deltas[c.measurement] = c.relative ? c.value : c.value - session.measured()(c.measurement);
    }
    session.set(st, false);
    for (const auto& w : session.warnings()) std::fprintf(stderr, "partface-view: warning: %s\n", w.c_str());
    if (!save_mesh.empty()) {
      mesh::write_mesh(save_mesh, {session.written(), file.model.reference.F});
      return 0;
    }
    if (!screenshot.empty()) {
      o.output_dir = std::filesystem::path(screenshot).parent_path().empty()
                         ? "."
                         : std::filesystem::path(screenshot).parent_path();
    }
    viewer::ViewApp view(session, o);
    if (!screenshot.empty()) {
      view.key("x");  // writes output_dir/partface_view.png
      const auto written = o.output_dir / "partface_view.png";
      if (written != std::filesystem::path(screenshot)) std::filesystem::rename(written, screenshot);
      return 0;
    }
    view.start();
  } catch (const Error& e) {
    std::fprintf(stderr, "partface-view: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "partface-view: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
