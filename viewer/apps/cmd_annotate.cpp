// partface measure, make-landmarks, make-mask, transfer-annotations, render-parts
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "partface/annotate/from_files.hpp"
#include "partface/annotate/grow_mask.hpp"
#include "partface/annotate/ict_rules.hpp"
#include "partface/annotate/transfer.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/data/ict.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/parts/mask.hpp"
#include "partface/viewer/part_figure.hpp"

namespace fs = std::filesystem;

namespace partface::app {
namespace {

constexpr const char* kDefaultLandmarks = "scans/ict/landmarks.json";
constexpr const char* kDefaultMask = "scans/ict/mask.json";

struct MeasureArgs {
  std::string mesh, landmarks = kDefaultLandmarks, unit = "auto", out;
  bool csv = false;
};

int run_measure(const MeasureArgs& a) {
  partface::refuse_overwriting_inputs({{"mesh", a.mesh}, {"--landmarks", project_file(a.landmarks)}},
                                      {{"--out", a.out}});
  const mesh::Mesh m = read_mesh_mm(a.mesh, a.unit);
  const measure::Landmarks lm = measure::read_landmarks(project_file(a.landmarks));
  measure::check_landmarks_fit(lm, m, a.mesh);
  const Eigen::VectorXd values = measure::measure_all(m.V, lm);
  const auto& table = measure::measurement_table();
  std::ostringstream out;
  if (a.csv || !a.out.empty()) {
    out << measure::measurements_csv(values);
  } else {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%-6s %-42s %10s  %-6s %-11s %s\n", "abbr", "measurement", "value", "unit",
                  "home", "adult norm");
    out << buf;
    for (std::size_t i = 0; i < table.size(); ++i) {
      const auto& d = table[i];
      const double v = values(static_cast<Eigen::Index>(i));
      std::snprintf(buf, sizeof buf, "%-6s %-42s %10.2f  %-6s %-11s [%g, %g]%s\n", d.abbr.c_str(),
                    d.name.c_str(), v, measure::unit_symbol(d.unit), measure::home_text(d).c_str(),
                    d.norm_min, d.norm_max, (v >= d.norm_min && v <= d.norm_max) ? "" : "  outside the norm");
      out << buf;
    }
  }
  if (!a.out.empty())
    partface::write_text_atomically(a.out, out.str());
  else
    std::cout << out.str();
  return 0;
}

struct MakeArgs {
  std::string ict, landmarks = kDefaultLandmarks, out;
  int gap = 4;
  std::string mesh, unit = "auto", labels, points;  // your own template: labels or points of MESH
  double tolerance = 3.0;                           // mm: the farthest a point may snap
};

// make-landmarks MESH --points CSV: each point snapped to its nearest vertex, the distances reported.
int run_landmarks_from_points(const MakeArgs& a) {
  if (a.out.empty()) throw Error("make-landmarks: give --out for the landmarks of your own template");
  partface::refuse_overwriting_inputs({{"mesh", a.mesh}, {"--points", a.points}}, {{"--out", a.out}});
  double scale = 1;
  const mesh::Mesh m = read_mesh_mm(a.mesh, a.unit, &scale);
  const auto s = annotate::landmarks_from_points(a.points, m, a.tolerance, scale);
  measure::write_landmarks(a.out, s.landmarks);
  double worst = 0;
  std::size_t at = 0;
  for (std::size_t i = 0; i < s.snap_mm.size(); ++i)
    if (s.snap_mm[i] > worst) worst = s.snap_mm[i], at = i;
  double sum = 0;
  for (double d : s.snap_mm) sum += d;
  std::printf("wrote %zu landmarks to %s (snapped to vertices: mean %.2f mm, largest %.2f mm at %s)\n",
              s.landmarks.items.size(), a.out.c_str(), sum / static_cast<double>(s.snap_mm.size()), worst,
              s.landmarks.items[at].name.c_str());
  return 0;
}

// make-mask MESH --labels FILE: the labels as given, everything else derived.
int run_mask_from_labels(const MakeArgs& a) {
  if (a.out.empty()) throw Error("make-mask: give --out for the mask of your own template");
  partface::refuse_overwriting_inputs({{"mesh", a.mesh}, {"--labels", a.labels}}, {{"--out", a.out}});
  const mesh::Mesh m = read_mesh_mm(a.mesh, a.unit);
  auto labels = annotate::read_part_labels(a.labels, m);
  const parts::PartMask mask =
      parts::make_mask(std::move(labels), m.F, "labels from " + fs::path(a.labels).filename().string());
  for (const auto& w : annotate::part_piece_warnings(mask, m))
    std::fprintf(stderr, "partface: warning: %s\n", w.c_str());
  parts::write_mask(a.out, mask);
  std::printf("wrote %s:", a.out.c_str());
  for (int d = 0; d < parts::kNumParts; ++d)
    std::printf(" %s %zu", parts::part_names()[d].c_str(), mask.zones.members[d].size());
  std::printf(" (blend region %zu, fixed zone %zu)\n", mask.zones.blend_region.size(),
              mask.zones.fixed_zone.size());
  return 0;
}

int run_make_landmarks(const MakeArgs& a) {
  if (!a.points.empty() || !a.mesh.empty()) {
    if (a.points.empty() || a.mesh.empty()) throw Error("make-landmarks: MESH and --points go together");
    return run_landmarks_from_points(a);
  }
  const mesh::Mesh neutral = data::load_ict_neutral(find_ict(a.ict));
  measure::Landmarks lm = annotate::find_ict_landmarks(neutral);
  lm.topology = mesh::topology_fingerprint(neutral.F);
  const fs::path out = a.out.empty() ? fs::path(kDefaultLandmarks) : fs::path(a.out);
  measure::write_landmarks(out, lm);
  std::printf("wrote %zu landmarks to %s\n", lm.items.size(), out.string().c_str());
  return 0;
}

int run_make_mask(const MakeArgs& a) {
  if (!a.labels.empty() || !a.mesh.empty()) {
    if (a.labels.empty() || a.mesh.empty()) throw Error("make-mask: MESH and --labels go together");
    return run_mask_from_labels(a);
  }
  const mesh::Mesh neutral = data::load_ict_neutral(find_ict(a.ict));
  const measure::Landmarks lm = measure::read_landmarks(project_file(a.landmarks));
  annotate::GrowOptions options;
  options.gap_rings = a.gap;
  const auto labels = annotate::grow_part_labels(neutral, lm, options);
  const parts::PartMask mask = parts::make_mask(labels, neutral.F, annotate::grow_rule_description(options));
  const fs::path out = a.out.empty() ? fs::path(kDefaultMask) : fs::path(a.out);
  parts::write_mask(out, mask);
  std::printf("wrote %s:", out.string().c_str());
  for (int d = 0; d < parts::kNumParts; ++d)
    std::printf(" %s %zu", parts::part_names()[d].c_str(), mask.zones.members[d].size());
  std::printf(" (blend region %zu, fixed zone %zu)\n", mask.zones.blend_region.size(),
              mask.zones.fixed_zone.size());
  return 0;
}

struct TransferArgs {
  std::string ict, from_mesh, from_mask = kDefaultMask, from_landmarks = kDefaultLandmarks, to_mesh, out,
                              unit = "auto";
  bool rings = false;
};

// transfer-annotations: the annotated template's mask and landmarks carried to another topology.
int run_transfer(const TransferArgs& a) {
  const mesh::Mesh from =
      a.from_mesh.empty() ? data::load_ict_neutral(find_ict(a.ict)) : read_mesh_mm(a.from_mesh, a.unit);
  const parts::PartMask from_mask = parts::read_mask(project_file(a.from_mask), from);
  const measure::Landmarks from_lm = measure::read_landmarks(project_file(a.from_landmarks));
  const mesh::Mesh to = read_mesh_mm(a.to_mesh, a.unit);
  const fs::path out(a.out);
  partface::refuse_overwriting_inputs(
      {{"--to-mesh", a.to_mesh},
       {"--from-mask", project_file(a.from_mask)},
       {"--from-landmarks", project_file(a.from_landmarks)}},
      {{"mask", (out / "mask.json").string()}, {"landmarks", (out / "landmarks.json").string()}});
  const auto r = annotate::transfer_annotations(from, from_mask.labels, from_lm, to);
  // The source's transition zone in mm (its width, or how wide its three rings are), so that a template
  // meshed more densely or coarsely gets the band the source has, not three of its own edges.
  const double width =
      from_mask.transition_mm > 0 ? from_mask.transition_mm : parts::transition_width_mm(from_mask, from);
  const std::string generator = "transferred from " + from_mask.generator;
  const parts::PartMask mask = a.rings || !(width > 0) ? parts::make_mask(r.labels, to.F, generator)
                                                       : parts::make_mask(r.labels, to, generator, width);
  for (const auto& w : annotate::part_piece_warnings(mask, to))
    std::fprintf(stderr, "partface: warning: %s\n", w.c_str());
  std::string csv = "landmark,transfer_distance_mm\n";
  double worst = 0, sum = 0;
  std::string worst_name;
  for (std::size_t i = 0; i < r.landmarks.items.size(); ++i) {
    char row[96];
    std::snprintf(row, sizeof row, "%s,%.4f\n", r.landmarks.items[i].name.c_str(), r.landmark_mm[i]);
    csv += row;
    sum += r.landmark_mm[i];
    if (r.landmark_mm[i] >= worst) worst = r.landmark_mm[i], worst_name = r.landmarks.items[i].name;
  }
  partface::ensure_writable_dir(a.out);
  parts::write_mask(out / "mask.json", mask);
  measure::write_landmarks(out / "landmarks.json", r.landmarks);
  partface::write_text_atomically(out / "transfer.csv", csv);
  std::printf("aligned %s to the template: scale %.4f, RMS distance %.3f mm\n", a.to_mesh.c_str(), r.scale,
              r.rms_mm);
  std::printf("labels: %.1f%% of the vertices from a triangle with mixed labels\n", 100.0 * r.mixed_share);
  std::printf("landmarks: transfer distance mean %.3f mm, largest %.3f mm (%s); per landmark in %s\n",
              sum / static_cast<double>(r.landmarks.items.size()), worst, worst_name.c_str(),
              (out / "transfer.csv").string().c_str());
  if (mask.transition_mm > 0)
    std::printf(
        "transition zone: %.2f mm wide, the source's (%s); --rings keeps three rings of this "
        "template (%.2f mm)\n",
        mask.transition_mm, from_mask.transition_mm > 0 ? "its width" : "its three rings",
        parts::transition_width_mm(parts::make_mask(r.labels, to.F, generator), to));
  else
    std::printf("transition zone: three rings, %.2f mm wide on this template\n",
                parts::transition_width_mm(mask, to));
  std::printf("wrote %s and %s\n", (out / "mask.json").string().c_str(),
              (out / "landmarks.json").string().c_str());
  return 0;
}

struct RenderArgs {
  std::string ict, mesh, unit = "auto", mask = kDefaultMask, landmarks = kDefaultLandmarks, out = "parts.png";
  int width = 1600, height = 900;
  bool no_landmarks = false;
};

int run_render_parts(const RenderArgs& a) {
  const mesh::Mesh m =
      a.mesh.empty() ? data::load_ict_neutral(find_ict(a.ict)) : read_mesh_mm(a.mesh, a.unit);
  const parts::PartMask mask = parts::read_mask(project_file(a.mask), m);
  std::optional<measure::Landmarks> lm;
  if (!a.no_landmarks) lm = measure::read_landmarks(project_file(a.landmarks));
  viewer::render_parts_png(m, mask, lm ? &*lm : nullptr, a.width, a.height, a.out);
  std::printf("wrote %s (%dx%d)\n", a.out.c_str(), a.width, a.height);
  return 0;
}

}  // namespace

void add_annotate_commands(CLI::App& app) {
  auto ma = std::make_shared<MeasureArgs>();
  auto* measure = app.add_subcommand("measure", "Print the 33 anthropometric measurements of a mesh");
  measure->add_option("mesh", ma->mesh, "Mesh (OBJ, PLY, OFF) in the template topology")->required();
  measure->add_option("--landmarks", ma->landmarks, "Landmark JSON")->capture_default_str();
  measure->add_option("--unit", ma->unit, "Mesh unit: mm, cm, m or auto")->capture_default_str();
  measure->add_flag("--csv", ma->csv, "CSV instead of a table");
  measure->add_option("--out", ma->out, "Write the CSV to this file instead of stdout");
  measure->callback([ma] { run_measure(*ma); });

  auto la = std::make_shared<MakeArgs>();
  auto* ml =
      app.add_subcommand("make-landmarks",
                         "Landmarks of your template from points (MESH --points CSV), or of the ICT neutral "
                         "mesh by their rules");
  ml->add_option("mesh", la->mesh, "Your template mesh (OBJ, PLY, OFF)");
  ml->add_option("--points", la->points,
                 "CSV name,x,y,z (Farkas names: al_r, al_l, sn, ...) in the mesh's frame and unit");
  ml->add_option("--tolerance", la->tolerance, "Refuse a point farther than this from every vertex (mm)")
      ->capture_default_str();
  ml->add_option("--unit", la->unit, "Unit of MESH and the points: mm, cm, m or auto")->capture_default_str();
  ml->add_option("--ict", la->ict, "ICT data folder");
  ml->add_option("--out", la->out, std::string("Output JSON (default ") + kDefaultLandmarks + ")");
  ml->callback([la] { run_make_landmarks(*la); });

  auto mk = std::make_shared<MakeArgs>();
  auto* mm = app.add_subcommand("make-mask",
                                "The part mask of your template from per-vertex labels (MESH --labels FILE), "
                                "or grown on the ICT neutral "
                                "mesh from the landmarks");
  mm->add_option("mesh", mk->mesh, "Your template mesh (OBJ, PLY, OFF)");
  mm->add_option(
      "--labels", mk->labels,
      "Per-vertex parts: CSV 'vertex,part'; PLY vertex colours eyes (204,121,167), nose (0,158,115), "
      "mouth (213,94,0), ears (230,159,0), mask (209,209,204); or OBJ groups 'g nose'");
  mm->add_option("--unit", mk->unit, "Unit of MESH: mm, cm, m or auto")->capture_default_str();
  mm->add_option("--ict", mk->ict, "ICT data folder");
  mm->add_option("--landmarks", mk->landmarks, "Landmark JSON")->capture_default_str();
  mm->add_option("--gap", mk->gap, "Mask rings between any two parts")->capture_default_str();
  mm->add_option("--out", mk->out, std::string("Output JSON (default ") + kDefaultMask + ")");
  mm->callback([mk] { run_make_mask(*mk); });

  auto ta = std::make_shared<TransferArgs>();
  auto* tr = app.add_subcommand("transfer-annotations",
                                "Carry a template's mask and landmarks to another topology (rigid + scale "
                                "alignment, closest surface points)");
  tr->add_option("--from-mesh", ta->from_mesh, "The annotated template (default: the ICT neutral)");
  tr->add_option("--from-mask", ta->from_mask, "Its part mask")->capture_default_str();
  tr->add_option("--from-landmarks", ta->from_landmarks, "Its landmarks")->capture_default_str();
  tr->add_option("--to-mesh", ta->to_mesh, "The new template (OBJ, PLY, OFF)")->required();
  tr->add_option("--out", ta->out, "Folder for mask.json, landmarks.json and transfer.csv")->required();
  tr->add_option("--unit", ta->unit, "Unit of the meshes: mm, cm, m or auto")->capture_default_str();
  tr->add_option("--ict", ta->ict, "ICT data folder (for the default --from-mesh)");
  tr->add_flag("--rings", ta->rings,
               "Three rings of the new template as the transition zone (default: the source's width in mm)");
  tr->callback([ta] { run_transfer(*ta); });

  auto ra = std::make_shared<RenderArgs>();
  auto* rp =
      app.add_subcommand("render-parts", "PNG of the head coloured by part, rings shaded, landmarks as dots");
  rp->add_option("--ict", ra->ict, "ICT data folder (the neutral mesh is drawn)");
  rp->add_option("--mesh", ra->mesh, "Draw this mesh instead of the ICT neutral");
  rp->add_option("--unit", ra->unit, "Unit of --mesh: mm, cm, m or auto")->capture_default_str();
  rp->add_option("--mask", ra->mask, "Part mask JSON")->capture_default_str();
  rp->add_option("--landmarks", ra->landmarks, "Landmark JSON")->capture_default_str();
  rp->add_flag("--no-landmarks", ra->no_landmarks, "Do not draw landmarks");
  rp->add_option("--out", ra->out, "Output PNG")->capture_default_str();
  rp->add_option("--width", ra->width, "Width in pixels")->capture_default_str();
  rp->add_option("--height", ra->height, "Height in pixels")->capture_default_str();
  rp->callback([ra] { run_render_parts(*ra); });
}

}  // namespace partface::app
