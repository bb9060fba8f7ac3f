#include "partface/viewer/paper_figures.hpp"

#include <cmath>
#include <cstdio>
#include <memory>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/experiments/face_figures.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/viewer/figure.hpp"

namespace partface::viewer {

namespace fs = std::filesystem;

namespace {

// A front camera on the edited measurement's home zone of validation face `face`: centred on the zone,
// framing it with a margin (explicit, so every panel of the close-up figure frames alike).
nlohmann::json closeup_camera(const experiments::Context& ctx, int face, int measurement) {
  const auto& V = ctx.data.validation[static_cast<std::size_t>(face)];
  const auto zone = edit::home_zone(ctx.file().model.mask, {measurement});
  Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(1e300), hi = -lo;
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (zone[static_cast<std::size_t>(v)]) {
      lo = lo.cwiseMin(V.row(v));
      hi = hi.cwiseMax(V.row(v));
    }
  const Eigen::RowVector3d c = 0.5 * (lo + hi);
  const double half = 0.5 * std::max(hi(0) - lo(0), hi(1) - lo(1)) * 1.15, angle = 30.0;
  const double distance = half / std::tan(0.5 * angle * 3.14159265358979323846 / 180.0);
  return {{"position", {c(0), c(1), hi(2) + distance}},
          {"focal_point", {c(0), c(1), c(2)}},
          {"view_up", {0.0, 1.0, 0.0}},
          {"view_angle", angle}};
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
  FigureState s;
  s.title = o.edit + " on validation face " + std::to_string(r.face) + " (" +
            mapping::coupling_name(o.coupling) + " coupling): per-vertex displacement";
  s.colormap = o.colormap;
  std::vector<Eigen::VectorXd> fields(r.displacement.begin(), r.displacement.end());
  s.range = o.range ? *o.range : shared_range(fields, false);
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
    s.panels.push_back({"input face", "", input, "", "part", false, nullptr});
  }
  LocalityFigure out;
  FigureState close;  // the close-ups: before, after (shaded) and the crease field per method
  close.title = o.edit + " on validation face " + std::to_string(r.face) +
                ": the edited region before and after (shaded), and the crease field";
  close.colormap = o.colormap;
  close.range = {0.0, o.crease_range, true};
  close.unit = "crease: dihedral-angle change (deg)";
  close.camera = closeup_camera(ctx, r.face, mapping::parse_change(o.edit).measurement);
  close.outlines = false;
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const auto& row = r.rows[i];
    const std::string rel = stem + "_fields/" + row.method + ".vtp";
    io::write_vtp(dir / rel, mesh::Mesh{r.edited[i], m.reference.F},
                  {{"displacement_mm", r.displacement[i]}, {"crease_deg", r.crease[i]}},
                  {{"part", m.mask.labels}});
    if (o.closeups) {
      const std::string before = stem + "_fields/" + row.method + "_before.vtp";
      io::write_vtp(dir / before, mesh::Mesh{r.unedited[i], m.reference.F}, {}, {{"part", m.mask.labels}});
      close.panels.push_back({row.method + ": before", "", before, "", "part", true, nullptr});
    }
    char sub[160];
    std::snprintf(sub, sizeof sub, "locality %.0f%%, max %.1f mm, crease %.0f deg, %s %+.2f/%+.2f",
                  100 * row.locality, row.max_mm, row.crease_deg,
                  measure::measurement_table()[static_cast<std::size_t>(row.measurement)].abbr.c_str(),
                  row.achieved, row.prescribed);
    s.panels.push_back({row.method, sub, rel, "displacement_mm", "part", false, nullptr});
    if (o.closeups) {
      char crease[96];
      std::snprintf(crease, sizeof crease, "largest %.1f deg", row.crease_deg);
      close.panels.push_back({row.method + ": after", "", rel, "", "part", true, nullptr});
      close.panels.push_back({row.method + ": crease", crease, rel, "crease_deg", "part", false, nullptr});
    }
    if (o.with_faces) s.panels.push_back({row.method + " (edited)", "", rel, "", "part", false, nullptr});
    out.rows.push_back(row);
  }
  if (o.with_faces) s.columns = 0;  // input, then (heat map, edited) per method: one row
  out.state_file = dir / (stem + ".json");
  write_figure_state(out.state_file, s);
  render_figure(s, dir, png);
  if (o.closeups) {
    // Rows: before, after, crease; one column per method (the panels were added per method above).
    const std::size_t n = r.rows.size();
    std::vector<FigurePanel> by_row;
    for (std::size_t row = 0; row < 3; ++row)
      for (std::size_t k = 0; k < n; ++k) by_row.push_back(close.panels[3 * k + row]);
    close.panels = std::move(by_row);
    close.columns = static_cast<int>(n);
    close.width = 330 * static_cast<int>(n);
    close.height = 1150;
    out.closeup_state = dir / (stem + "_closeup.json");
    out.closeup_png = dir / (stem + "_closeup.png");
    write_figure_state(out.closeup_state, close);
    render_figure(close, dir, out.closeup_png);
  }
  out.png = png;
  out.face = r.face;
  out.range = s.range;
  return out;
}

const std::vector<std::string>& face_figure_kinds() {
  static const std::vector<std::string> k = {"generated-parts", "all-measurements", "random-faces"};
  return k;
}

FaceFigure write_face_figure(const experiments::Context& ctx, const std::string& kind, const fs::path& png,
                             unsigned seed) {
  const auto& kinds = face_figure_kinds();
  if (std::find(kinds.begin(), kinds.end(), kind) == kinds.end())
    throw Error("figure: unknown kind '" + kind + "' (generated-parts, all-measurements or random-faces)");
  const fs::path dir = png.parent_path().empty() ? fs::path(".") : png.parent_path();
  const std::string stem = png.stem().string();
  partface::ensure_writable_dir((dir / (stem + "_meshes")).string());
  const auto& m = ctx.file().model;
  const auto& table = measure::measurement_table();
  FigureState s;
  s.scalar_bar = false;
  s.outlines = false;
  s.range = {0.0, 1.0, true};
  FaceFigure out;
  // One shaded panel of mesh V (the model's frame); its mesh file is NAME.vtp with the part labels.
  const auto panel = [&](const std::string& name, const std::string& title, const std::string& subtitle,
                         const mesh::Vertices& V, const nlohmann::json& camera) {
    const std::string rel = stem + "_meshes/" + name + ".vtp";
    io::write_vtp(dir / rel, mesh::Mesh{V, m.reference.F}, {}, {{"part", m.mask.labels}});
    s.panels.push_back({title, subtitle, rel, "", "part", true, camera});
  };
  const nlohmann::json front = {{"view", "front"}, {"zoom", 1.3}},
                       three_quarter = {{"view", "three_quarter"}, {"zoom", 1.3}};
  char buf[256];
  if (kind == "generated-parts") {
    const auto g = experiments::generated_parts(ctx, seed);
    s.title = "Fig. 4: one random eigenvector per part (seed " + std::to_string(seed) + "), and the blend";
    for (const auto& [cam, view] : {std::pair{front, "front"}, std::pair{three_quarter, "three-quarter"}}) {
      panel(std::string("parts_") + view, std::string("(a) generated parts, ") + view, "", g.parts, cam);
      std::snprintf(buf, sizeof buf, "%d blend iterations", g.blend_iterations);
      panel(std::string("blended_") + view, std::string("(b) blended, ") + view, buf, g.blended, cam);
    }
    s.columns = 2;
    s.width = 1000;
    s.height = 1150;
    out.header = {"part", "eigenvector", "weight (sd)"};
    for (int d = 0; d < parts::kNumParts; ++d) {
      std::snprintf(buf, sizeof buf, "%+.2f", g.weight_sd[d]);
      out.rows.push_back(
          {parts::part_names()[d],
           g.eigenvector[d] < 0 ? std::string("none selected") : std::to_string(g.eigenvector[d] + 1),
           g.eigenvector[d] < 0 ? std::string("-") : std::string(buf)});
    }
  } else if (kind == "all-measurements") {
    const auto es = experiments::all_measurements_edits(ctx);
    if (es.empty()) throw Error("Fig. 7: neither the nose nor the mask has selected measurements");
    s.title = "Fig. 7: rebuilt from an edited measurement, selected set vs every measurement";
    out.header = {"part", "measurement", "requested", "selected set (n): achieved",
                  "every measurement (n): achieved"};
    for (const auto& e : es) {
      const auto& def = table[static_cast<std::size_t>(e.measurement)];
      const std::string part = parts::part_names()[e.part];
      std::snprintf(buf, sizeof buf, "%s %+.2f of %+.2f %s", def.abbr.c_str(), e.achieved_selected, e.change,
                    measure::unit_symbol(def.unit));
      panel(part + "_selected", part + ": " + std::to_string(e.selected_count) + " selected measurements",
            buf, e.selected, front);
      std::snprintf(buf, sizeof buf, "%s %+.2f of %+.2f %s", def.abbr.c_str(), e.achieved_all, e.change,
                    measure::unit_symbol(def.unit));
      panel(part + "_all", part + ": all " + std::to_string(e.all_count) + " measurements", buf, e.all,
            front);
      char a[64], b[64], c[64];
      std::snprintf(a, sizeof a, "%+.3f %s", e.change, measure::unit_symbol(def.unit));
      std::snprintf(b, sizeof b, "(%d) %+.3f", e.selected_count, e.achieved_selected);
      std::snprintf(c, sizeof c, "(%d) %+.3f", e.all_count, e.achieved_all);
      out.rows.push_back({part, def.abbr, std::string(a), std::string(b), std::string(c)});
    }
    s.columns = 2;
    s.width = 1000;
    s.height = 600 * static_cast<int>(es.size()) + 60;
  } else {
    const auto faces = experiments::random_face_edits(ctx, seed);
    s.title = "Fig. 13: random faces (seed " + std::to_string(seed) + "), two measurements up and down";
    out.header = {"face", "edit", "requested", "achieved (written mesh)"};
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const std::string id = std::string(1, static_cast<char>('a' + i));
      panel("face_" + id, "(" + id + ") random face", "", faces[i].face, front);
      for (std::size_t q = 0; q < faces[i].edits.size(); ++q) {
        const auto& e = faces[i].edits[q];
        std::string req, got;
        for (std::size_t k = 0; k < e.measurements.size(); ++k) {
          const auto& def = table[static_cast<std::size_t>(e.measurements[k])];
          std::snprintf(buf, sizeof buf, "%s%s %+.2f %s", k ? ", " : "", def.abbr.c_str(), e.requested[k],
                        measure::unit_symbol(def.unit));
          req += buf;
          std::snprintf(buf, sizeof buf, "%s%s %+.2f", k ? ", " : "", def.abbr.c_str(), e.achieved[k]);
          got += buf;
        }
        panel("face_" + id + (q == 0 ? "_plus" : "_minus"), "(" + id + ") " + e.label, got, e.after, front);
        out.rows.push_back({id, e.label, req, got});
      }
    }
    s.columns = 3;
    s.width = 1200;
    s.height = 440 * static_cast<int>(faces.size()) + 60;
  }
  out.png = png;
  out.state_file = dir / (stem + ".json");
  write_figure_state(out.state_file, s);
  render_figure(s, dir, png);
  return out;
}

void write_registration_figure(const model::PartModel& m,
                               const std::vector<experiments::RegistrationRow>& rows, const fs::path& png,
                               const std::string& title) {
  const fs::path dir = png.parent_path().empty() ? fs::path(".") : png.parent_path();
  const std::string field = png.stem().string() + ".vtp";
  const auto f = experiments::registration_error_field(rows);
  const auto zeroed = [](Eigen::VectorXd v) {  // outside the face region: drawn as 0
    for (Eigen::Index i = 0; i < v.size(); ++i)
      if (!std::isfinite(v(i))) v(i) = 0;
    return v;
  };
  std::vector<int> face(f.mean_mm.size());
  for (Eigen::Index v = 0; v < f.mean_mm.size(); ++v)
    face[static_cast<std::size_t>(v)] = std::isfinite(f.mean_mm(v));
  partface::ensure_writable_dir(dir);
  io::write_vtp(dir / field, m.reference,
                {{"mean_error_mm", zeroed(f.mean_mm)}, {"p95_error_mm", zeroed(f.p95_mm)}},
                {{"part", m.mask.labels}, {"face_region", face}});
  FigureState st;
  st.title = title;
  st.unit = "correspondence error (mm)";
  st.range = {0.0, 5.0, true};
  st.width = 1400;
  st.height = 700;
  // The outline is the face region's border: outside it nothing is scored (drawn as 0).
  st.panels.push_back({"front", "outlined: the face region scored", field, "mean_error_mm", "face_region",
                       false, nlohmann::json{{"view", "front"}, {"zoom", 1.3}}});
  st.panels.push_back(
      {"side", "", field, "mean_error_mm", "part", false, nlohmann::json{{"view", "side"}, {"zoom", 1.3}}});
  write_figure_state(dir / (png.stem().string() + ".json"), st);
  render_figure(st, dir, png);
}

}  // namespace partface::viewer
