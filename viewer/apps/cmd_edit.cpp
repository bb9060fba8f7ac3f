// partface edit: anthropometric edits (§6, Eq. 9 and 11) of a face through the part model.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "partface/core/error.hpp"
#include "partface/io/atomic_file.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/model_file.hpp"
#include "partface/io/vtp.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/build.hpp"
#include "partface/pca/align.hpp"
#include "partface/select/measurement_selection.hpp"

namespace partface::app {
namespace {

struct EditArgs {
  std::string model, face, unit = "auto", part, out, field, coupling = "dependent", calibrate = "parts";
  std::vector<std::string> sets, locks;
  bool global = false, correlated = false, clamp = false;  // --correlated = --coupling correlated
};

int run_edit(const EditArgs& a) {
  const io::PartModelFile f = io::load_part_model(a.model);
  const auto& m = f.model;
  const auto& anth = f.anthropometry;
  if (anth.empty())
    throw file_error(a.model, "has no anthropometric mapping (build it without --no-measurements)");
  mapping::EditRequest req;
  for (const auto& s : a.sets) req.changes.push_back(mapping::parse_change(s));
  for (const auto& l : a.locks) req.locks.push_back(measure::measurement_index(l));
  if (!a.part.empty()) req.part = parts::part_from_name(a.part);
  if (req.part && a.global) throw Error("edit: --part and --global exclude each other");
  req.global = a.global;
  req.coupling = a.correlated ? mapping::Coupling::correlated : mapping::coupling_from_name(a.coupling);
  req.range = a.clamp ? mapping::RangePolicy::clamp : mapping::RangePolicy::refuse;

  mesh::Mesh face;
  if (a.face.empty()) {
    face = m.reference;  // the mean face
  } else {
    face = read_mesh_mm(a.face, a.unit);
    if (auto diff = mesh::topology_difference(m.reference, face))
      throw file_error(a.face, *diff + " (model topology)");
  }
  const pca::Rigid to_model = pca::kabsch(face.V, m.reference.V);
  const mesh::Vertices aligned = pca::apply(to_model, face.V);
  const Eigen::VectorXd measured = measure::measure_all(aligned, anth.landmarks);
  const blend::Blender blender(m.reference, m.mask);
  const model::PartWeights b = model::project_face(m, aligned);
  mapping::EditPlan plan;
  if (a.calibrate == "none") {
    plan = mapping::plan_edit(m, anth, b, measured, req);
  } else if (a.calibrate == "parts" || a.calibrate == "blended") {
    const bool parts = a.calibrate == "parts";
    const auto c = mapping::calibrate_edit(m, anth, b, measured, req, [&](const model::PartWeights& w) {
      const auto X = model::part_positions(m, w);
      return parts ? mapping::composite(m, X) : blender.blend(X, f.blend).V;
    });
    plan = c.plan;
    std::printf("calibrated on the %s in %d iteration(s)\n", parts ? "synthesised parts" : "blended face",
                c.iterations);
  } else {
    throw Error("edit: --calibrate takes none, parts or blended, not '" + a.calibrate + "'");
  }
  for (const auto& w : plan.warnings) std::fprintf(stderr, "partface: warning: %s\n", w.c_str());

  const auto X0 = model::part_positions(m, plan.before), X1 = model::part_positions(m, plan.after);
  const auto before = blender.blend(X0, f.blend), after = blender.blend(X1, f.blend);
  const Eigen::VectorXd synthesized = measure::measure_all(mapping::composite(m, X1), anth.landmarks);
  const Eigen::VectorXd synthesized0 = measure::measure_all(mapping::composite(m, X0), anth.landmarks);
  const Eigen::VectorXd blended = measure::measure_all(after.V, anth.landmarks);
  const Eigen::VectorXd start = measure::measure_all(before.V, anth.landmarks);

  pca::Rigid back;
  back.R = to_model.R.transpose();
  back.t = -(to_model.R.transpose() * to_model.t);
  const mesh::Mesh edited{pca::apply(back, after.V), m.reference.F};
  const mesh::Mesh unedited{pca::apply(back, before.V), m.reference.F};
  const mesh::Vertices disp = edited.V - unedited.V;
  if (!a.out.empty()) mesh::write_mesh(a.out, edited);
  if (!a.field.empty()) {
    io::write_vtp(a.field, edited, {{"displacement_mm", disp.rowwise().norm()}, {"displacement", disp}},
                  {{"part", m.mask.labels}});
  }
  std::printf("moved parts:");
  for (int d : plan.moved_parts) std::printf(" %s", parts::part_names()[d].c_str());
  // Changes are measured against the same stage before the edit (the model's fit differs from the face).
  std::printf("\n%-6s %10s %10s %10s | %13s %13s %s\n", "abbr", "face", "target", "change", "on the parts",
              "after blending", "(change achieved)");
  const auto& table = measure::measurement_table();
  for (std::size_t i = 0; i < table.size(); ++i) {
    const bool shown =
        std::any_of(req.changes.begin(), req.changes.end(),
                    [&](const auto& c) { return c.measurement == static_cast<int>(i); }) ||
        std::find(req.locks.begin(), req.locks.end(), static_cast<int>(i)) != req.locks.end() ||
        (plan.follows[i] && std::abs(plan.dz(static_cast<Eigen::Index>(i))) > 0.25);
    if (!shown) continue;
    const auto k = static_cast<Eigen::Index>(i);
    std::printf("%-6s %10.3f %10.3f %+10.3f | %+13.3f %+13.3f %s\n", table[i].abbr.c_str(), measured(k),
                plan.target(k), plan.target(k) - measured(k), synthesized(k) - synthesized0(k),
                blended(k) - start(k), measure::unit_symbol(table[i].unit));
  }
  // Locality: how far the rest of the face moved (outside the moved parts and their transition rings).
  std::vector<char> target_zone(static_cast<std::size_t>(m.reference.num_vertices()), 0);
  for (int d : plan.moved_parts)
    for (int v = 0; v < m.reference.num_vertices(); ++v)
      if (m.mask.zones.beta(v, d) > 0) target_zone[v] = 1;
  const Eigen::VectorXd dn = disp.rowwise().norm();
  double outside_max = 0, outside_sum = 0, total = dn.sum();
  for (int v = 0; v < m.reference.num_vertices(); ++v)
    if (!target_zone[v]) {
      outside_max = std::max(outside_max, dn(v));
      outside_sum += dn(v);
    }
  std::printf(
      "displacement: max %.3f mm; outside the moved parts and their rings: max %.3f mm, %.1f%% of the "
      "summed displacement (locality score)\n",
      dn.maxCoeff(), outside_max, total > 0 ? 100.0 * outside_sum / total : 0.0);
  return 0;
}

struct MeasurementExperimentArgs {
  std::string model, manifest, out = "out/experiments";
};

// Fig. 6 (mean part D_GE from measurements, selected vs all) and Fig. 14 (measurement error in % of each
// measurement's train range after reconstruction from the face's own measurements and blending).
int run_measurement_experiment(const MeasurementExperimentArgs& a) {
  const io::PartModelFile f = io::load_part_model(a.model);
  const auto& m = f.model;
  const auto& anth = f.anthropometry;
  if (anth.empty()) throw file_error(a.model, "has no anthropometric mapping");
  const io::Manifest manifest = io::read_manifest(a.manifest);
  const auto faces = io::load_faces(manifest, m.reference, true);
  io::ensure_writable_dir(a.out);
  model::AlignedCohort data;
  data.reference = m.reference;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    if (manifest.entries[i].cohort != m.cohort) continue;
    const auto aligned = pca::apply(pca::kabsch(faces[i], m.reference.V), faces[i]);
    (manifest.entries[i].split == io::Split::train ? data.train : data.validation).push_back(aligned);
  }
  if (data.train.empty() || data.validation.empty()) {
    throw file_error(a.manifest, "needs train and validation faces of cohort '" + m.cohort + "'");
  }
  const Eigen::MatrixXd Ft = mapping::measure_faces(data.train, anth.landmarks);
  const Eigen::MatrixXd Fv = mapping::measure_faces(data.validation, anth.landmarks);
  const Eigen::MatrixXd Zt = anth.standardizer.apply(Ft);
  std::vector<int> all;
  for (int k = 0; k < static_cast<int>(Ft.rows()); ++k)
    if (!anth.standardizer.constant[static_cast<std::size_t>(k)]) all.push_back(k);

  // Fig. 6.
  std::ostringstream fig6;
  fig6 << "part,measurements,train_mean_dge_mm,validation_mean_dge_mm\n";
  std::array<mapping::PartMapping, parts::kNumParts> all_maps;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto pd = mapping::prediction_data(m, d, data, anth.standardizer, Ft, Fv);
    for (int variant = 0; variant < 2; ++variant) {
      const auto& set = variant == 0 ? anth.parts[d].measurements : all;
      const auto e = select::prediction_errors(pd, set);
      double tr = 0, va = 0;
      for (std::size_t i = 0; i < e.size(); ++i) (i < data.train.size() ? tr : va) += e[i];
      fig6 << parts::part_names()[d] << "," << (variant == 0 ? "selected" : "all") << ","
           << tr / static_cast<double>(data.train.size()) << ","
           << va / static_cast<double>(data.validation.size()) << "\n";
    }
    all_maps[d] = mapping::fit_mapping(Zt, m.scores[d].topRows(m.selected[d]), all);
  }
  io::write_text_atomically(std::filesystem::path(a.out) / "fig6_measurement_dge.csv", fig6.str());

  // Fig. 14, over the union of the selected measurements.
  std::vector<char> counted(Ft.rows(), 0);
  for (int d = 0; d < parts::kNumParts; ++d)
    for (int k : anth.parts[d].measurements) counted[static_cast<std::size_t>(k)] = 1;
  const blend::Blender blender(m.reference, m.mask);
  std::ostringstream fig14;
  fig14 << "measurements,split,mean_error_percent_of_range\n";
  for (int variant = 0; variant < 2; ++variant) {
    for (int split = 0; split < 2; ++split) {
      const auto& set = split == 0 ? data.train : data.validation;
      const Eigen::MatrixXd& F = split == 0 ? Ft : Fv;
      double sum = 0;
      int count = 0;
      for (std::size_t i = 0; i < set.size(); ++i) {
        const Eigen::VectorXd z = anth.standardizer.apply(F.col(static_cast<Eigen::Index>(i)));
        model::PartWeights b;
        for (int d = 0; d < parts::kNumParts; ++d)
          b[d] = (variant == 0 ? anth.parts[d] : all_maps[d]).predict(z);
        const auto r = blender.blend(model::part_positions(m, b), f.blend);
        const Eigen::VectorXd got = measure::measure_all(r.V, anth.landmarks);
        for (Eigen::Index k = 0; k < got.size(); ++k) {
          if (!counted[static_cast<std::size_t>(k)]) continue;
          const double range = anth.standardizer.max(k) - anth.standardizer.min(k);
          if (range <= 0) continue;
          sum += 100.0 * std::abs(got(k) - F(k, static_cast<Eigen::Index>(i))) / range;
          ++count;
        }
      }
      fig14 << (variant == 0 ? "selected" : "all") << "," << (split == 0 ? "train" : "validation") << ","
            << sum / std::max(1, count) << "\n";
    }
  }
  io::write_text_atomically(std::filesystem::path(a.out) / "fig14_measurement_error.csv", fig14.str());
  std::printf("%s", fig6.str().c_str());
  std::printf("%s", fig14.str().c_str());
  return 0;
}

}  // namespace

void add_edit_commands(CLI::App& app) {
  auto x = std::make_shared<MeasurementExperimentArgs>();
  auto* exp = app.add_subcommand("experiment", "Run an experiment of METHOD section 10");
  exp->require_subcommand(1);
  auto* me = exp->add_subcommand("measurements", "Fig. 6 and Fig. 14: selected vs all measurements (CSV)");
  me->add_option("model", x->model, "Model file (built with measurements)")->required();
  me->add_option("manifest", x->manifest, "Manifest of the faces the model was built from")->required();
  me->add_option("--out", x->out, "Output folder")->capture_default_str();
  me->callback([x] { run_measurement_experiment(*x); });

  auto a = std::make_shared<EditArgs>();
  auto* e =
      app.add_subcommand("edit", "Edit a face by anthropometric measurements (local, global or correlated)");
  e->add_option("model", a->model, "Model file (built with measurements)")->required();
  e->add_option("--face", a->face, "Face mesh in the model topology (default: the mean face)");
  e->add_option("--unit", a->unit, "Unit of the face: mm, cm, m or auto")->capture_default_str();
  e->add_option("--set", a->sets, "ABBR=+3mm (change), ABBR=52mm (value), ABBR=-0.1 (ratio); repeatable")
      ->required();
  e->add_option("--part", a->part, "Local edit of this part (default: the measurement's own part)");
  e->add_flag("--global", a->global, "Move every part whose selected set holds the measurement");
  e->add_flag("--correlated", a->correlated, "Move the other measurements by their correlation (Eq. 11)");
  e->add_option("--coupling", a->coupling,
                "How the other measurements move: dependent (those sharing a landmark with the edited one "
                "follow by correlation), hold (Eq. 9: all held) or correlated (Eq. 11: all follow)")
      ->capture_default_str();
  e->add_option("--calibrate", a->calibrate,
                "Rescale the mapped change until it shows on: parts (the synthesised parts), blended (the "
                "blended face) or none (the mapping as is, Eq. 9)")
      ->capture_default_str();
  e->add_option("--lock", a->locks, "Measurement held fixed whatever the coupling; repeatable");
  e->add_flag("--clamp", a->clamp, "Clamp targets outside the train range (default: refuse)");
  e->add_option("--out", a->out, "Edited mesh (OBJ or PLY)");
  e->add_option("--field", a->field, "Per-vertex displacement (mm) and part labels (.vtp)");
  e->callback([a] { run_edit(*a); });
}

}  // namespace partface::app
