// partface build: a part-based model per cohort of a manifest (faces registered to a template, or raw scans)
#include <cstdio>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/hash.hpp"
#include "partface/base/progress.hpp"
#include "partface/build/build.hpp"
#include "partface/data/screen.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/io.hpp"
#include "partface/model/model_file.hpp"
#include "partface/registration/register_scans.hpp"

namespace fs = std::filesystem;

namespace partface::app {
namespace {

// model.h5 -> model.<cohort>.h5 when a manifest has several cohorts.
fs::path cohort_path(const fs::path& out, const std::string& cohort, bool several) {
  if (!several) return out;
  return out.parent_path() / (out.stem().string() + "." + cohort + out.extension().string());
}

fs::path sibling(const fs::path& model, const std::string& suffix) {
  return model.parent_path() / (model.stem().string() + suffix);
}

}  // namespace

build::BuildOptions build_options(const BuildArgs& a, const measure::Landmarks* landmarks) {
  build::BuildOptions opt;
  opt.report = terminal_reporter(a.quiet);
  opt.run_selection = !a.all;
  opt.selection.threshold_mm = a.threshold;
  opt.selection.seed = a.seed;
  opt.selection.max_steps = a.max_steps;
  opt.selection.threads = a.threads;
  opt.landmarks = landmarks;
  opt.select_measurements = !a.all_measurements;
  opt.error_weighting = a.dge;
  opt.alignment = a.align;
  opt.pca_weighting = a.pca;
  opt.keep_aligned = false;  // the command writes the model and tables only
  return opt;
}

int run_build(const BuildArgs& a) {
  const io::Manifest manifest = io::read_manifest(a.manifest);
  io::require_model_splits(manifest, 2);
  {
    // Nothing the build writes (each cohort's model and the tables beside it) may be one of its inputs.
    partface::NamedPaths inputs = {{"manifest", a.manifest}};
    if (a.register_model.empty()) {
      inputs.emplace_back("--mask", project_file(a.mask));
      if (!a.no_measurements) inputs.emplace_back("--landmarks", project_file(a.landmarks));
    } else {
      inputs.emplace_back("--register", a.register_model);
    }
    for (const auto& e : manifest.entries)
      inputs.emplace_back("manifest line " + std::to_string(e.line), e.file);
    partface::NamedPaths outputs;
    const auto cohorts = manifest.cohorts();
    for (const auto& c : cohorts) {
      const fs::path out = cohort_path(a.out, c, cohorts.size() > 1);
      outputs.emplace_back("--out", out);
      for (const char* t :
           {".table1.csv", ".selection.csv", ".table3.csv", ".table3.md", ".measurement_selection.csv"})
        outputs.emplace_back("table beside the model", sibling(out, t));
    }
    partface::refuse_overwriting_inputs(inputs, outputs);
  }
  // From registered faces: the template's topology, mask and landmarks. Raw scans: the model's, each scan
  // registered to it (or read from its cache).
  std::optional<model::MorphableModel> prior;
  if (!a.register_model.empty()) prior = model::load_part_model(a.register_model);
  const mesh::Mesh reference = prior ? prior->model.reference : io::read_reference(manifest);
  parts::PartMask mask = prior ? prior->model.mask : parts::read_mask(project_file(a.mask), reference);
  if (a.transition_mm > 0) mask = parts::make_mask(mask.labels, reference, mask.generator, a.transition_mm);
  if (!a.quiet) {
    if (mask.transition_mm > 0)
      std::fprintf(stderr, "transition zone: %.2f mm wide\n", mask.transition_mm);
    else  // how wide: on the mean face, with the model (the first face's rings are another width)
      std::fprintf(stderr, "transition zone: three rings (--transition-mm sets a width)\n");
  }
  std::optional<measure::Landmarks> landmarks;
  if (!a.no_measurements) {
    if (prior) {
      if (prior->anthropometry.landmarks.items.empty())
        throw file_error(a.register_model, "has no landmarks to build measurements with (--no-measurements)");
      landmarks = prior->anthropometry.landmarks;
    } else {
      landmarks = measure::read_landmarks(project_file(a.landmarks));
    }
    if (landmarks->vertex_count != reference.num_vertices()) {
      throw file_error(a.landmarks, "landmarks are for " + std::to_string(landmarks->vertex_count) +
                                        " vertices, the meshes have " +
                                        std::to_string(reference.num_vertices()));
    }
  }
  partface::ensure_writable_dir(fs::path(a.out).parent_path().empty() ? fs::path(".")
                                                                      : fs::path(a.out).parent_path());
  build::require_build_memory(manifest.entries.size(), static_cast<std::size_t>(reference.num_vertices()));
  std::vector<mesh::Vertices> faces;
  if (prior) {
    registration::RegisterScansOptions ro;
    ro.to_mm = manifest.to_mm;
    ro.threads = a.threads;
    ro.accept_poor = a.accept_poor;
    ro.use_cache = !a.no_cache;
    std::vector<fs::path> scans;
    for (const auto& e : manifest.entries) scans.push_back(e.file);
    auto reg = registration::register_scans(*prior, hash_file(a.register_model), scans, ro,
                                            terminal_reporter(a.quiet));
    for (const auto& w : reg.warnings) std::fprintf(stderr, "partface: warning: %s\n", w.c_str());
    if (!a.quiet)
      std::fprintf(stderr, "registered %d scan(s), %d from the cache beside them\n", reg.registered,
                   reg.from_cache);
    faces = std::move(reg.faces);
  } else {
    faces = io::load_faces(manifest, reference, terminal_reporter(a.quiet), a.threads);
  }
  for (const auto& o : data::screen_faces(manifest, faces)) {
    const std::string file = manifest.entries[o.index].file.string();
    if (!a.allow_outliers)
      throw file_error(file, "outlier: " + o.problem + " (--allow-outliers builds anyway)");
    std::fprintf(stderr, "partface: warning: %s: outlier: %s (kept: --allow-outliers)\n", file.c_str(),
                 o.problem.c_str());
  }
  // Every cohort's model and tables are staged and appear together at the end (io::OutputSet): a build that
  // fails or is killed part-way leaves the earlier outputs as they were.
  io::OutputSet outputs(fs::path(a.out).parent_path().empty() ? fs::path(".")
                                                              : fs::path(a.out).parent_path());
  auto cohorts = model::split_by_cohort(manifest, std::move(faces));
  std::string summary;  // printed once every output is in place
  for (auto& cohort : cohorts) {
    const struct {
      std::string cohort;
      std::size_t train, validation;
    } c{cohort.cohort, cohort.train.size(), cohort.validation.size()};
    const build::BuildResult r = build::build_part_model(std::move(cohort), reference.F, mask,
                                                         build_options(a, landmarks ? &*landmarks : nullptr));
    const fs::path out = cohort_path(a.out, c.cohort, cohorts.size() > 1);
    model::write_part_model(outputs.stage(out), r.file);
    for (const auto& [suffix, text] : experiments::model_tables(r.file, c.cohort)) {
      if (text)
        outputs.stage_text(sibling(out, suffix), *text);
      else
        outputs.remove_on_commit(sibling(out, suffix));
    }
    summary += experiments::build_summary(r, c.cohort, c.train, c.validation, out.string());
  }
  outputs.commit();
  std::fputs(summary.c_str(), stdout);
  return 0;
}

void add_build_commands(CLI::App& app) {
  auto b = std::make_shared<BuildArgs>();
  auto* build = app.add_subcommand(
      "build", "Build the part-based model (per cohort): PCA, blending, eigenvector selection");
  build->add_option("manifest", b->manifest, "Manifest CSV")->required();
  build->add_option("--mask", b->mask, "Part mask JSON")->capture_default_str();
  build->add_option("--out", b->out, "Model file (HDF5); cohorts get model.<cohort>.h5")
      ->capture_default_str();
  build->add_option("--threshold", b->threshold, "Selection stops at this global error (mm)")
      ->capture_default_str();
  build->add_option("--seed", b->seed, "Seed of the selection's sampling")->capture_default_str();
  build->add_option("--max-steps", b->max_steps, "Selection step budget")->capture_default_str();
  build->add_option("--threads", b->threads, "Threads for the selection")->capture_default_str();
  build->add_flag("--all", b->all, "Keep every eigenvector (no selection)");
  add_dge_option(*build, b->dge);
  build
      ->add_option_function<std::string>(
          "--align", [b](const std::string& s) { b->align = model::parse_alignment(s); },
          "What the faces' rigid alignment weighs: face-parts (the eyes, nose, mouth and ears by vertex "
          "area, the facial mask not: the same alignment whatever the meshing) or every-vertex (the whole "
          "template alike, the paper's); default: face-parts with --dge area, every-vertex with --dge vertex")
      ->check(CLI::IsMember({"every-vertex", "face-parts"}));
  build
      ->add_option_function<std::string>(
          "--pca", [b](const std::string& s) { b->pca = model::parse_error_weighting(s); },
          "What each part PCA's covariance weighs: area (each vertex by its share of the surface: the same "
          "modes whatever the meshing) or vertex (every vertex alike, the paper's); default: as --dge")
      ->check(CLI::IsMember({"area", "vertex"}));
  build
      ->add_option("--transition-mm", b->transition_mm,
                   "The transition zone around each part as a width in mm, its weights falling with the "
                   "distance (default: the mask's own, three rings for a mask without a width)")
      ->check(CLI::Range(0.0, parts::kMaxTransitionMm));
  build->add_option("--landmarks", b->landmarks, "Landmark JSON (for the measurements)")
      ->capture_default_str();
  build->add_flag("--no-measurements", b->no_measurements, "Skip measurement selection and mapping");
  build->add_flag("--all-measurements", b->all_measurements,
                  "Map every measurement (no measurement selection)");
  build->add_flag("--quiet,-q", b->quiet, "No progress output");
  build->add_flag("--allow-outliers", b->allow_outliers, "Build even with faces far from their cohort");
  build
      ->add_option("--register", b->register_model,
                   "The manifest lists raw scans: register each to this model's template (its mask and "
                   "landmarks are used), in parallel (--threads), cached beside each scan")
      ->excludes(build->get_option("--mask"))
      ->excludes(build->get_option("--landmarks"));
  build->add_flag("--accept-poor", b->accept_poor,
                  "With --register: build with scans the registration's quality gate refuses");
  build->add_flag("--no-cache", b->no_cache, "With --register: register every scan again, write no cache");
  build->callback([b] { run_build(*b); });
}

}  // namespace partface::app
