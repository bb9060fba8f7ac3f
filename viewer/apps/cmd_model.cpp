// partface build, reconstruct, blend-convergence, export-modes, export-statismo, info
#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/hash.hpp"
#include "partface/base/memory.hpp"
#include "partface/base/progress.hpp"
#include "partface/base/random.hpp"
#include "partface/base/version.hpp"
#include "partface/build/build.hpp"
#include "partface/build/model_file.hpp"
#include "partface/data/screen.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/registration/register_scans.hpp"

namespace fs = std::filesystem;

namespace partface::app {
namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// model.h5 -> model.<cohort>.h5 when a manifest has several cohorts.
fs::path cohort_path(const fs::path& out, const std::string& cohort, bool several) {
  if (!several) return out;
  return out.parent_path() / (out.stem().string() + "." + cohort + out.extension().string());
}

// printf into a string.
void appendf(std::string& s, const char* f, ...) __attribute__((format(printf, 2, 3)));
void appendf(std::string& s, const char* f, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  s += buf;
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
  std::optional<build::BuiltModel> prior;
  if (!a.register_model.empty()) prior = build::load_part_model(a.register_model);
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
  {
    // Refused before any work when it cannot fit (rather than std::bad_alloc halfway).
    const auto need = build::build_memory_estimate(manifest.entries.size(),
                                                   static_cast<std::size_t>(reference.num_vertices()));
    const auto room = partface::memory_room();
    if (need > room.bytes)
      throw Error("the build of " + std::to_string(manifest.entries.size()) + " faces of " +
                  std::to_string(reference.num_vertices()) + " vertices needs about " +
                  partface::format_bytes(need) + " of memory; " + room.limited_by + " leaves " +
                  partface::format_bytes(room.bytes));
  }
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
    build::write_part_model(outputs.stage(out), r.file);
    const auto& sel = r.file.selection;
    const auto table = [&](const char* suffix, bool written, const std::function<std::string()>& text) {
      if (written)
        outputs.stage_text(sibling(out, suffix), text());
      else
        outputs.remove_on_commit(
            sibling(out, suffix));  // an earlier run's table does not describe this model
    };
    table(".table1.csv", true, [&] { return experiments::table1_csv(sel.counts); });
    table(".selection.csv", !sel.steps.empty(), [&] { return experiments::selection_csv(sel); });
    const auto& anth = r.file.anthropometry;
    table(".table3.csv", !anth.empty(), [&] { return experiments::table3_csv(anth); });
    table(".table3.md", !anth.empty(), [&] { return experiments::table3_markdown(anth, c.cohort); });
    table(".measurement_selection.csv", !anth.empty(),
          [&] { return experiments::measurement_trajectory_csv(anth); });
    if (!anth.empty()) {
      appendf(summary, "  Table 3 (measurements per part):");
      for (int d = 0; d < parts::kNumParts; ++d)
        appendf(summary, " %s %zu", parts::part_names()[d].c_str(), anth.parts[d].measurements.size());
      appendf(summary, "\n");
    }
    appendf(summary, "cohort %s: %zu train, %zu validation faces -> %s\n", c.cohort.c_str(), c.train,
            c.validation, out.string().c_str());
    if (mask.transition_mm <= 0)
      appendf(summary, "  transition zone: three rings, %.2f mm wide on the mean face\n",
              parts::transition_width_mm(r.file.model.mask, r.file.model.reference));
    appendf(summary, "  Table 1 (eigenvectors per part):");
    for (int d = 0; d < parts::kNumParts; ++d)
      appendf(summary, " %s %d", parts::part_names()[d].c_str(), sel.counts[d]);
    appendf(summary, "\n");
    if (sel.steps.size() > 1) {
      const auto& s0 = sel.steps.front();
      const auto& s1 = sel.steps.back();
      appendf(summary,
              "  global error %.3f mm at 0 eigenvectors -> %.3f mm after %d steps (%s); medians train %.3f, "
              "validation %.3f mm\n",
              s0.error, s1.error, s1.step, sel.stop_reason.c_str(), s1.train_median, s1.validation_median);
    }
    appendf(summary, "  time:");
    for (const auto& [name, s] : r.stage_seconds) appendf(summary, " %s %.2f s;", name.c_str(), s);
    appendf(summary, "\n");
  }
  outputs.commit();
  std::fputs(summary.c_str(), stdout);
  return 0;
}

namespace {

struct ReconstructArgs {
  std::string model, face, unit = "auto", out, field;
  bool all = false;
};

int run_reconstruct(const ReconstructArgs& a) {
  partface::refuse_overwriting_inputs({{"model", a.model}, {"--face", a.face}},
                                      {{"--out", a.out}, {"--field", a.field}});
  const build::BuiltModel f = build::load_part_model(a.model);
  const auto& m = f.model;
  const mesh::Mesh face = read_mesh_mm(a.face, a.unit);
  if (auto diff = mesh::topology_difference(m.reference, face))
    throw file_error(a.face, *diff + " (model topology)");
  // Align the face to the model frame, reconstruct there, and move the result back onto the face.
  const mesh::Rigid to_model = mesh::kabsch(face.V, m.reference.V);
  const mesh::Vertices aligned = mesh::apply(to_model, face.V);
  std::array<int, parts::kNumParts> counts = m.selected;
  if (a.all)
    for (int d = 0; d < parts::kNumParts; ++d) counts[d] = m.parts[d].num_components();
  const auto b = model::truncate(model::project_face(m, aligned), counts);
  const blend::Blender blender(m.reference, m.mask);
  const blend::BlendResult r = blender.blend(model::part_positions(m, b), f.blend);
  const mesh::Mesh result{mesh::apply(mesh::inverse(to_model), r.V), m.reference.F};
  const Eigen::VectorXd err = (r.V - aligned).rowwise().norm();
  const auto ge = model::geometric_error(r.V, aligned, m.mask, model::error_weights(m));
  if (!a.out.empty()) mesh::write_mesh(a.out, result);
  if (!a.field.empty()) {
    io::write_vtp(a.field, result, {{"error_mm", err}, {"displacement", result.V - face.V}},
                  {{"part", m.mask.labels}});
  }
  std::printf("eigenvectors:");
  for (int d = 0; d < parts::kNumParts; ++d) std::printf(" %s %d", parts::part_names()[d].c_str(), counts[d]);
  std::printf("\nblend: %zu iteration(s), %s\n", r.iterations.size(),
              r.converged ? "converged" : "iteration budget reached");
  std::printf("per-vertex error: mean %.3f mm, max %.3f mm; D_GE %.3f mm (all %.3f, part %.3f)\n", err.mean(),
              err.maxCoeff(), ge.dge, ge.all, ge.part);
  return 0;
}

struct ConvergenceArgs {
  std::string model, out = "blend_convergence.csv";
  int meshes = 4, iterations = 6;
  std::uint64_t seed = 1;
};

int run_convergence(const ConvergenceArgs& a) {
  const build::BuiltModel f = build::load_part_model(a.model);
  partface::write_text_atomically(a.out, experiments::blend_convergence_csv(experiments::blend_convergence(
                                             f, a.meshes, a.iterations, a.seed)));
  std::printf("wrote %s (%d meshes x %d iterations)\n", a.out.c_str(), a.meshes, a.iterations);
  return 0;
}

struct ModesArgs {
  std::string model, part = "nose", out = "modes";
  std::vector<int> modes;
  double sd = 3.0;
  int steps = 7;
};

int run_export_modes(const ModesArgs& a) {
  const build::BuiltModel f = build::load_part_model(a.model);
  const auto& m = f.model;
  const int d = static_cast<int>(parts::part_from_name(a.part));
  const auto& P = m.parts[d];
  if (a.steps < 2) throw Error("export-modes: --steps must be at least 2");
  std::vector<int> modes = a.modes;
  if (modes.empty())
    for (int j = 0; j < m.selected[d]; ++j) modes.push_back(j);
  for (int j : modes)
    if (j < 0 || j >= P.num_components()) {
      throw Error("export-modes: part " + a.part + " has eigenvectors 0-" +
                  std::to_string(P.num_components() - 1) + ", asked for " + std::to_string(j));
    }
  partface::ensure_writable_dir(a.out);
  const blend::Blender blender(m.reference, m.mask);
  const Reporter reporter = terminal_reporter(false);
  Progress progress(reporter, "export modes", modes.size() * static_cast<std::size_t>(a.steps));
  for (int j : modes) {
    for (int s = 0; s < a.steps; ++s) {
      const double k = -a.sd + 2.0 * a.sd * s / (a.steps - 1);
      model::PartWeights b;
      for (int e = 0; e < parts::kNumParts; ++e) b[e] = Eigen::VectorXd::Zero(e == d ? j + 1 : 0);
      b[d](j) = k * std::sqrt(P.variance(j));
      const auto r = blender.blend(model::part_positions(m, b), f.blend);
      char name[96];
      std::snprintf(name, sizeof name, "%s_mode%02d_%+.2fsd.obj", a.part.c_str(), j, k);
      mesh::write_mesh(fs::path(a.out) / name, {r.V, m.reference.F});
      progress.step();
    }
  }
  progress.done();
  std::ostringstream ev;
  ev << "mode,eigenvalue_mm2,sd_mm,selected\n";
  for (int j = 0; j < P.num_components(); ++j)
    ev << j << "," << fmt("%.9g", P.variance(j)) << "," << fmt("%.9g", std::sqrt(P.variance(j))) << ","
       << (j < m.selected[d] ? 1 : 0) << "\n";
  partface::write_text_atomically(fs::path(a.out) / (a.part + "_eigenvalues.csv"), ev.str());
  if (m.scores[d].size() > 0) {
    std::ostringstream w;
    w << "train_face";
    for (int j = 0; j < m.scores[d].rows(); ++j) w << ",w" << j;
    w << "\n";
    for (Eigen::Index i = 0; i < m.scores[d].cols(); ++i) {
      w << i;
      for (Eigen::Index j = 0; j < m.scores[d].rows(); ++j) w << "," << fmt("%.9g", m.scores[d](j, i));
      w << "\n";
    }
    partface::write_text_atomically(fs::path(a.out) / (a.part + "_weights.csv"), w.str());
  }
  std::printf("wrote %zu x %d meshes of part %s to %s\n", modes.size(), a.steps, a.part.c_str(),
              a.out.c_str());
  return 0;
}

// The text of `partface info`: one block per topic, the numbers as the file stores them.
std::string model_summary(const std::string& path) {
  const build::BuiltModel f = build::load_part_model(path);
  const auto& m = f.model;
  std::string out;
  const auto line = [&](const char* fmt, auto... args) {
    char buf[512];
    std::snprintf(buf, sizeof buf, fmt, args...);
    out += buf;
  };
  line("%s\n", path.c_str());
  line("  written by     %s\n",
       f.written_by.empty() ? "a version before 0.1 (not recorded)" : f.written_by.c_str());
  line("  cohort         %s, %d train faces\n", m.cohort.c_str(), m.train_count);
  line("  template       %d vertices, %zu polygons; mask: %s\n", m.reference.num_vertices(),
       m.reference.F.size(), m.mask.generator.c_str());
  if (m.mask.transition_mm > 0)
    line("  transition     %.2f mm wide, the weights falling with the distance\n", m.mask.transition_mm);
  else
    line("  transition     three rings (%.2f mm wide on this template)\n",
         parts::transition_width_mm(m.mask, m.reference));
  line("  %-6s %9s %12s %10s %13s\n", "part", "vertices", "eigenvectors", "selected", "measurements");
  int total = 0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto& P = m.parts[d];
    const int measurements =
        f.anthropometry.empty() ? 0 : static_cast<int>(f.anthropometry.parts[d].measurements.size());
    line("  %-6s %9zu %12d %10d %13d\n", parts::part_names()[d].c_str(), m.mask.zones.members[d].size(),
         P.num_components(), m.selected[d], measurements);
    total += m.selected[d];
  }
  line("  coefficients   %d in all (the selected eigenvectors)\n", total);
  if (!f.selection.steps.empty()) {
    const auto& s0 = f.selection.steps.front();
    const auto& s1 = f.selection.steps.back();
    line("  selection      global error %.3f mm at 0 eigenvectors -> %.3f mm after %d steps (%s)\n", s0.error,
         s1.error, s1.step, f.selection.stop_reason.c_str());
  } else {
    line("  selection      none stored (every eigenvector, or selected elsewhere)\n");
  }
  line("  blend          up to %d iterations, stop at rotation change < %g, rotations %s\n",
       f.blend.max_iterations, f.blend.tolerance, f.blend.rotations ? "on" : "off");
  if (f.anthropometry.empty()) {
    line("  anthropometry  none (built with --no-measurements)\n");
  } else {
    line("  anthropometry  %zu landmarks\n", f.anthropometry.landmarks.items.size());
    for (int d = 0; d < parts::kNumParts; ++d) {
      std::string names;
      for (int k : f.anthropometry.parts[d].measurements)
        names += (names.empty() ? "" : " ") + measure::measurement_table()[static_cast<std::size_t>(k)].abbr;
      line("    %-6s %s\n", parts::part_names()[d].c_str(), names.empty() ? "-" : names.c_str());
    }
  }
  // The home parts belong to the measurements, not to the file: the same table for every template.
  line(
      "  home parts     what a default edit of each measurement moves (locality is measured against them)\n");
  for (const auto& def : measure::measurement_table()) {
    line("    %-6s %-11s %s\n", def.abbr.c_str(), measure::home_text(def).c_str(), def.home_reason.c_str());
  }
  return out;
}

}  // namespace

void add_model_commands(CLI::App& app) {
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

  auto r = std::make_shared<ReconstructArgs>();
  auto* rec =
      app.add_subcommand("reconstruct", "Project a face onto the model, blend, write the mesh and its error");
  rec->add_option("model", r->model, "Model file")->required();
  rec->add_option("--face", r->face, "Face mesh in the model's topology")->required();
  rec->add_option("--unit", r->unit, "Unit of the face: mm, cm, m or auto")->capture_default_str();
  rec->add_option("--out", r->out, "Reconstructed mesh (OBJ or PLY)");
  rec->add_option("--field", r->field, "Per-vertex error and displacement (.vtp)");
  rec->add_flag("--all", r->all, "Use every eigenvector instead of the selected ones");
  rec->callback([r] { run_reconstruct(*r); });

  auto c = std::make_shared<ConvergenceArgs>();
  auto* conv = app.add_subcommand("blend-convergence",
                                  "Fig. 3 / Fig. 5: rotation change and D_GE per blend iteration (CSV)");
  conv->add_option("model", c->model, "Model file")->required();
  conv->add_option("--out", c->out, "CSV")->capture_default_str();
  conv->add_option("--meshes", c->meshes, "Random meshes")->capture_default_str();
  conv->add_option("--iterations", c->iterations, "Iterations to run")->capture_default_str();
  conv->add_option("--seed", c->seed, "Seed")->capture_default_str();
  conv->callback([c] { run_convergence(*c); });

  auto e = std::make_shared<ModesArgs>();
  auto* modes = app.add_subcommand(
      "export-modes", "Blended meshes along a part's eigenvectors, eigenvalues and weights (CSV)");
  modes->add_option("model", e->model, "Model file")->required();
  modes->add_option("--part", e->part, "eyes, nose, mouth, ears or mask")->capture_default_str();
  modes->add_option("--mode", e->modes, "Eigenvector index (repeatable; default: the selected ones)");
  modes->add_option("--sd", e->sd, "Range: mean +- this many standard deviations")->capture_default_str();
  modes->add_option("--steps", e->steps, "Meshes per eigenvector")->capture_default_str();
  modes->add_option("--out", e->out, "Output folder")->capture_default_str();
  modes->callback([e] { run_export_modes(*e); });

  // export-statismo: one part as a root-layout statismo file (Scalismo, statismo tools).
  struct StatismoArgs {
    std::string model, part = "nose", out;
  };
  auto st = std::make_shared<StatismoArgs>();
  auto* stat = app.add_subcommand(
      "export-statismo",
      "One part as a statismo model file (float32, the selected components), for Scalismo");
  stat->add_option("model", st->model, "Model file")->required();
  stat->add_option("--part", st->part, "eyes, nose, mouth, ears or mask")->capture_default_str();
  stat->add_option("--out", st->out, "Output .h5")->required();
  stat->callback([st] {
    partface::refuse_overwriting_inputs({{"model", st->model}}, {{"--out", st->out}});
    const build::BuiltModel f = build::load_part_model(st->model);
    const int d = static_cast<int>(parts::part_from_name(st->part));
    build::export_statismo(f, d, st->out);
    std::printf("wrote %s (%s: %d components, %zu points)\n", st->out.c_str(), st->part.c_str(),
                f.model.selected[d], f.model.parts[d].domain.size());
  });

  // info: what a model file holds.
  auto model_file = std::make_shared<std::string>();
  auto* info = app.add_subcommand("info", "Summarise a model: parts, counts, measurements, cohort, settings");
  info->add_option("model", *model_file, "Model file")->required();
  info->callback([model_file] { std::printf("%s", model_summary(*model_file).c_str()); });
}

}  // namespace partface::app
