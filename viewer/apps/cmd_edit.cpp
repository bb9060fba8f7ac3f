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
  if (!after.converged) {
    std::fprintf(
        stderr, "partface: warning: the blend did not converge in %zu iterations (rotation change %.3g)\n",
        after.iterations.size(), after.iterations.empty() ? 0.0 : after.iterations.back().rotation_change);
  }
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

}  // namespace

void add_edit_commands(CLI::App& app) {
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
