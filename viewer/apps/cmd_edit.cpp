// partface edit: anthropometric edits (§6, Eq. 9 and 11) of a face through the part model.
#include <algorithm>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/statistics.hpp"
#include "partface/build/build.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/vtp.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/patch_vertices.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/model_file.hpp"
#include "partface/registration/carry_displacement.hpp"
#include "partface/registration/register_scan.hpp"
#include "partface/select/measurement_selection.hpp"

namespace partface::app {
namespace {

namespace fs = std::filesystem;

struct EditArgs {
  std::string model, face, unit = "auto", part, out, field, coupling = "dependent", calibrate = "none",
                           mode = "local", scan, registered;
  std::vector<std::string> sets, locks;
  bool global = false, correlated = false, clamp = false;  // --correlated = --coupling correlated
  bool accept_partial = false, accept_poor = false;
  bool calibrate_given = false;
};

// A raw scan to edit (--scan): the scan (mm), its unit, and the face registered to it (the template's
// topology in the scan's frame, mm) with the rigid pose model -> scan.
struct ScanToEdit {
  mesh::Mesh scan;
  double scale = 1.0;  // mm per scan unit
  mesh::Vertices registered;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
};

ScanToEdit prepare_scan(const EditArgs& a, const model::MorphableModel& built) {
  const auto& m = built.model;
  ScanToEdit s;
  s.scan = read_mesh_mm(a.scan, a.unit, &s.scale);
  if (!a.registered.empty()) {  // registered before, in the scan's frame and unit
    mesh::Mesh reg = mesh::read_mesh(a.registered);
    reg.V *= s.scale;
    const auto& lm = built.anthropometry.landmarks;
    s.pose = registration::registration_pose(m, lm.items.empty() ? nullptr : &lm, s.scan, reg, a.registered);
    s.registered = std::move(reg.V);
    return s;
  }
  const registration::RegisterResult r =
      register_or_refuse(built, s.scan, a.scan, {}, a.accept_poor, "edits it", terminal_reporter(false));
  std::printf("registered %s: %.1f%% of the face region matched, the model's fit %.3f mm (median)\n",
              a.scan.c_str(), 100 * r.matched_share, r.model_fit_median_mm);
  s.registered = r.V;
  s.pose = r.pose;
  return s;
}

// "NRLB changed by +0.031 of the requested +0.050 ratio on the written mesh: its home part (nose) alone
// cannot reach it; --part mask reaches it": each unreached measurement, and which part would reach it alone
// (each part that may move it is tried on this face).
std::string unreached_message(const edit::FaceEditor& editor, const mesh::Vertices& face,
                              const mapping::EditRequest& req, const edit::EditOptions& options,
                              const edit::EditResult& r) {
  std::string out;
  const auto& table = measure::measurement_table();
  for (int m : r.unreached) {
    const auto& def = table[static_cast<std::size_t>(m)];
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s changed by %+.3f of the requested %+.3f %s on the written mesh",
                  def.abbr.c_str(), r.shown_change(m), r.requested_change(m), measure::unit_symbol(def.unit));
    std::string moved;
    for (int d : r.moved_parts) moved += (moved.empty() ? "" : ", ") + parts::part_names()[d];
    std::string who = "part " + moved;
    if (req.global) who = "the parts it moves (" + moved + ")";
    if (!req.part && !req.global)
      who = std::string(r.moved_parts.size() > 1 ? "its home parts (" : "its home part (") + moved + ")";
    std::string line = std::string(buf) + ": " + who + " cannot reach it";
    const edit::FaceEditor::Reaching reach = editor.what_reaches(face, req, m, r, options);
    std::vector<std::string> helps;
    for (int d : reach.parts) helps.push_back("--part " + parts::part_names()[d]);
    if (reach.global) helps.push_back("--global");
    std::string list;
    for (const auto& h : helps) list += (list.empty() ? "" : " or ") + h;
    line += helps.empty() ? " (no other part reaches it alone on this face)" : "; " + list + " reaches it";
    out += (out.empty() ? "" : "; ") + line;
  }
  return out;
}

int run_edit(const EditArgs& a) {
  partface::refuse_overwriting_inputs(
      {{"model", a.model}, {"--face", a.face}, {"--scan", a.scan}, {"--registered", a.registered}},
      {{"--out", a.out}, {"--field", a.field}});
  if (!a.scan.empty() && !a.face.empty()) throw Error("edit: --face and --scan exclude each other");
  if (!a.registered.empty() && a.scan.empty())
    throw Error("edit: --registered needs the --scan it registers");
  if (!a.scan.empty() && !a.out.empty() &&
      fs::path(a.out).extension().string() != fs::path(a.scan).extension().string())
    throw file_error(a.out, "an edited scan is written in the scan's own format (" +
                                fs::path(a.scan).extension().string() + "): its bytes are the scan's");
  // The edit uses the selected eigenvectors only; registering a scan fits every one.
  const auto file = std::make_shared<const model::MorphableModel>(
      model::load_part_model(a.model, a.scan.empty() ? model::Components::selected : model::Components::all));
  const model::MorphableModel& f = *file;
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
  edit::EditOptions options;
  options.mode = edit::mode_from_name(a.mode);
  options.calibration = edit::calibration_from_name(a.calibrate);
  if (a.calibrate_given && options.mode != edit::Mode::paper)
    throw Error("edit: --calibrate applies to --mode paper (the local mode always reaches its target)");

  mesh::Mesh face;
  std::optional<ScanToEdit> scan;
  if (!a.scan.empty()) {
    scan = prepare_scan(a, f);
    face = mesh::Mesh{registration::inverse_rigid_transform(scan->pose, scan->registered), m.reference.F};
  } else if (a.face.empty()) {
    face = m.reference;  // the mean face
  } else {
    face = read_mesh_mm(a.face, a.unit);
    if (auto diff = mesh::topology_difference(m.reference, face))
      throw file_error(a.face, *diff + " (model topology)");
  }
  const edit::FaceEditor editor(file);
  const edit::EditResult r = editor.edit(face.V, req, options);
  for (const auto& w : r.warnings)
    if (options.mode == edit::Mode::paper || r.reached || a.accept_partial)
      std::fprintf(stderr, "partface: warning: %s\n", w.c_str());

  // The local edit moves only the parts it names: a target they cannot reach is an error (one line, with
  // the parts that would reach it), unless the user accepts the partial edit.
  if (options.mode == edit::Mode::local && !r.reached && !a.accept_partial)
    throw Error("edit: " + unreached_message(editor, face.V, req, options, r) +
                "; nothing written (--accept-partial writes the partial edit)");
  std::printf("mode: %s (%s)\n", edit::mode_name(options.mode).c_str(),
              options.mode == edit::Mode::local
                  ? "the home parts and their rings move; the written mesh is the input plus the edit"
                  : "the paper's pipeline: Eq. 9/11 through the mapping, then the blend of section 5; the "
                    "written mesh is the model's reconstruction");
  std::printf("moved parts:");
  for (int d : r.moved_parts) std::printf(" %s", parts::part_names()[d].c_str());
  std::printf("; home parts:");
  for (int d : r.home) std::printf(" %s", parts::part_names()[d].c_str());
  // Changes are measured on the written mesh against the unedited face (paper: against its reconstruction).
  std::printf("\n%-6s %10s %10s %10s | %16s %s\n", "abbr", "face", "target", "requested",
              "on the written mesh", "(change achieved)");
  const auto& table = measure::measurement_table();
  for (std::size_t i = 0; i < table.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const bool edited = std::find(r.edited.begin(), r.edited.end(), static_cast<int>(i)) != r.edited.end();
    const bool locked = std::find(req.locks.begin(), req.locks.end(), static_cast<int>(i)) != req.locks.end();
    const bool follows = std::abs(r.requested_change(static_cast<int>(i))) > 0.25 * anth.standardizer.sd(k);
    if (!edited && !locked && !follows) continue;
    const bool missed =
        std::find(r.unreached.begin(), r.unreached.end(), static_cast<int>(i)) != r.unreached.end();
    std::printf("%-6s %10.3f %10.3f %+10.3f | %+16.3f %s%s\n", table[i].abbr.c_str(), r.measured(k),
                r.target(k), r.requested_change(static_cast<int>(i)), r.shown_change(static_cast<int>(i)),
                measure::unit_symbol(table[i].unit),
                missed   ? " (not reached)"
                : edited ? ""
                : locked ? " (locked)"
                         : " (follows)");
  }
  std::string where;
  if (r.crease_vertex >= 0) {
    const auto v = static_cast<std::size_t>(r.crease_vertex);
    where =
        " (at vertex " + std::to_string(r.crease_vertex) + ", " + parts::part_names()[m.mask.labels[v]] + ")";
  }
  std::printf(
      "displacement: max %.3f mm; outside the home parts and their rings: max %.3f mm, %.1f%% of the summed "
      "displacement (locality score); crease: largest dihedral-angle change %.2f deg%s\n",
      r.max_mm, r.max_outside_mm, 100.0 * r.locality, r.crease_deg, where.c_str());
  std::printf("%s\n", edit::side_effects_text(r.side).c_str());
  if (options.mode == edit::Mode::local)
    std::printf("closed loop: %d iteration(s), part-weight change %.3f sd (Mahalanobis)\n", r.iterations,
                r.mahalanobis);

  const mesh::Mesh written{r.written, m.reference.F};
  const mesh::Vertices disp = r.after - r.before;
  if (scan) {
    // The edit carried to the scan's own vertices (each at its closest point on the registered face); the
    // file rewritten with only the moved vertices changed, its topology and attributes kept.
    const Eigen::Matrix3d R = scan->pose.topLeftCorner<3, 3>();
    const mesh::Vertices moved_by = (r.written - face.V) * R.transpose();  // scan frame, mm; zero outside
    const Eigen::MatrixXd D =
        registration::carry_displacement(mesh::Mesh{scan->registered, m.reference.F}, moved_by, scan->scan.V);
    std::vector<char> moved(static_cast<std::size_t>(D.rows()), 0);
    long count = 0;
    for (Eigen::Index i = 0; i < D.rows(); ++i)
      count += moved[static_cast<std::size_t>(i)] = D.row(i).squaredNorm() > 0;
    std::printf(
        "scan: %d vertices, %ld moved (max %.3f mm), the others keep their bytes; the change is "
        "measured on the registered face\n",
        scan->scan.num_vertices(), count, D.rows() ? D.rowwise().norm().maxCoeff() : 0.0);
    const mesh::Vertices at = (scan->scan.V + D) / scan->scale;  // the scan's unit
    if (!a.out.empty()) mesh::write_with_moved_vertices(a.scan, a.out, at, moved);
    if (!a.field.empty())
      io::write_vtp(a.field, mesh::Mesh{at, scan->scan.F},
                    {{"displacement_mm", D.rowwise().norm()}, {"displacement", D}}, {});
    return 0;
  }
  if (!a.out.empty()) mesh::write_mesh(a.out, written);
  if (!a.field.empty()) {
    // The crease field: at each vertex the largest dihedral-angle change of its edges (its maximum is the
    // readout's crease, at the vertex the readout names).
    io::write_vtp(a.field, written,
                  {{"displacement_mm", disp.rowwise().norm()},
                   {"crease_deg", mesh::dihedral_change_field(r.before, r.after, editor.edges())},
                   {"displacement", disp}},
                  {{"part", m.mask.labels}});
  }
  return 0;
}

}  // namespace

void add_edit_commands(CLI::App& app) {
  auto a = std::make_shared<EditArgs>();
  auto* e =
      app.add_subcommand("edit", "Edit a face by anthropometric measurements (local, global or correlated)");
  e->add_option("model", a->model, "Model file (built with measurements)")->required();
  e->add_option("--face", a->face, "Face mesh in the model topology (default: the mean face)");
  e->add_option("--scan", a->scan,
                "A raw scan (any topology): registered to the template, the face edited, the edit carried to "
                "the scan's own vertices; --out then rewrites the scan with its topology and attributes");
  e->add_option("--registered", a->registered,
                "With --scan: the scan's registration (partface register, the scan's frame) instead of "
                "registering it again");
  e->add_flag("--accept-poor", a->accept_poor,
              "With --scan: edit a registration that fails the quality gate");
  e->add_option("--unit", a->unit, "Unit of the face: mm, cm, m or auto")->capture_default_str();
  e->add_option("--set", a->sets, "ABBR=+3mm (change), ABBR=52mm (value), ABBR=-0.1 (ratio); repeatable")
      ->required();
  e->add_option("--part", a->part,
                "Move only this part: a home part of the measurement, one holding its landmarks or one whose "
                "selected set holds it (default: its home parts, `partface measure` lists them; paper mode: "
                "the measurement's own part)");
  e->add_flag("--global", a->global,
              "Also move the parts holding its landmarks and every part whose selected set holds it (paper: "
              "only those)");
  e->add_flag("--accept-partial", a->accept_partial,
              "Write the edit even when the moved parts cannot reach a target (default: exit 1, nothing "
              "written, the parts that would reach it named)");
  e->add_flag("--correlated", a->correlated, "Move the other measurements by their correlation (Eq. 11)");
  e->add_option("--coupling", a->coupling,
                "How the other measurements move: dependent (those sharing a landmark with the edited one "
                "follow by correlation), hold (Eq. 9: all held) or correlated (Eq. 11: all follow)")
      ->capture_default_str();
  e->add_option("--mode", a->mode,
                "local (default: home parts and their rings move, closed loop on the written mesh) or paper "
                "(Eq. 9/11 through the mapping, then the full blend of section 5)")
      ->capture_default_str();
  auto* cal = e->add_option("--calibrate", a->calibrate,
                            "Paper mode: rescale the mapped change until it shows on parts (the synthesised "
                            "parts), blended (the blended face) or none (Eq. 9 as printed)")
                  ->capture_default_str();
  e->add_option("--lock", a->locks, "Measurement held fixed whatever the coupling; repeatable");
  e->add_flag("--clamp", a->clamp, "Clamp targets outside the train range (default: refuse)");
  e->add_option("--out", a->out, "Edited mesh (OBJ or PLY; with --scan the scan's own format)");
  e->add_option("--field", a->field,
                "Per-vertex displacement (mm), crease field (degrees) and part labels (.vtp)");
  e->callback([a, cal] {
    a->calibrate_given = cal->count() > 0;
    run_edit(*a);
  });
}

}  // namespace partface::app
