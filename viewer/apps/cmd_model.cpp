// partface reconstruct, blend-convergence, export-modes, export-statismo, info
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"
#include "partface/build/build.hpp"
#include "partface/build/model_tools.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/io/vtp.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/model_file.hpp"

namespace fs = std::filesystem;

namespace partface::app {
namespace {

struct ReconstructArgs {
  std::string model, face, unit = "auto", out, field;
  bool all = false;
};

int run_reconstruct(const ReconstructArgs& a) {
  partface::refuse_overwriting_inputs({{"model", a.model}, {"--face", a.face}},
                                      {{"--out", a.out}, {"--field", a.field}});
  const model::MorphableModel f = model::load_part_model(a.model);
  const auto& m = f.model;
  const mesh::Mesh face = read_mesh_mm(a.face, a.unit);
  if (auto diff = mesh::topology_difference(m.reference, face))
    throw file_error(a.face, *diff + " (model topology)");
  const build::Reconstruction rec = build::reconstruct(f, face.V, a.all);
  const auto& r = rec.blend;
  const auto& counts = rec.counts;
  const Eigen::VectorXd& err = rec.error_mm;
  const auto& ge = rec.error;
  const mesh::Mesh result{rec.V, m.reference.F};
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
  const model::MorphableModel f = model::load_part_model(a.model);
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
  const model::MorphableModel f = model::load_part_model(a.model);
  const int d = static_cast<int>(parts::part_from_name(a.part));
  const int n = build::export_modes(f, d, a.modes, a.sd, a.steps, a.out, terminal_reporter(false));
  std::printf("wrote %d x %d meshes of part %s to %s\n", n / a.steps, a.steps, a.part.c_str(), a.out.c_str());
  return 0;
}

}  // namespace

void add_model_commands(CLI::App& app) {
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
    const model::MorphableModel f = model::load_part_model(st->model);
    const int d = static_cast<int>(parts::part_from_name(st->part));
    model::export_statismo(f, d, st->out);
    std::printf("wrote %s (%s: %d components, %zu points)\n", st->out.c_str(), st->part.c_str(),
                f.model.selected[d], f.model.parts[d].domain.size());
  });

  // info: what a model file holds.
  auto model_file = std::make_shared<std::string>();
  auto* info = app.add_subcommand("info", "Summarise a model: parts, counts, measurements, cohort, settings");
  info->add_option("model", *model_file, "Model file")->required();
  info->callback([model_file] {
    std::printf("%s", build::model_summary(model::load_part_model(*model_file), *model_file).c_str());
  });
}

}  // namespace partface::app
