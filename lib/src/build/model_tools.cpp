#include "partface/build/model_tools.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"

namespace partface::build {

Reconstruction reconstruct(const model::MorphableModel& f, const mesh::Vertices& face, bool all) {
  const auto& m = f.model;
  if (face.rows() != m.reference.V.rows())
    throw Error("reconstruct: the face has " + std::to_string(face.rows()) + " vertices, the model " +
                std::to_string(m.reference.V.rows()));
  // Align the face to the model frame, reconstruct there, and move the result back onto the face.
  const mesh::Rigid to_model = model::align_to_model(m, face);
  const mesh::Vertices aligned = mesh::apply(to_model, face);
  Reconstruction out;
  out.counts = m.selected;
  if (all)
    for (int d = 0; d < parts::kNumParts; ++d) out.counts[d] = m.parts[d].num_components();
  const auto b = model::truncate(model::project_face(m, aligned), out.counts);
  const blend::Blender blender(m.reference, m.mask);
  out.blend = blender.blend(model::part_positions(m, b), f.blend);
  out.V = mesh::apply(mesh::inverse(to_model), out.blend.V);
  out.error_mm = (out.blend.V - aligned).rowwise().norm();
  out.error = model::geometric_error(out.blend.V, aligned, m.mask, model::error_weights(m));
  return out;
}

int export_modes(const model::MorphableModel& f, int part, std::vector<int> modes, double sd, int steps,
                 const std::filesystem::path& folder, const Reporter& reporter) {
  const auto& m = f.model;
  if (part < 0 || part >= parts::kNumParts) throw Error("export-modes: no part " + std::to_string(part));
  const int d = part;
  const auto& P = m.parts[d];
  const std::string name_of_part = parts::part_names()[d];
  if (steps < 2) throw Error("export-modes: --steps must be at least 2");
  if (modes.empty())
    for (int j = 0; j < m.selected[d]; ++j) modes.push_back(j);
  for (int j : modes)
    if (j < 0 || j >= P.num_components()) {
      throw Error("export-modes: part " + name_of_part + " has eigenvectors 0-" +
                  std::to_string(P.num_components() - 1) + ", asked for " + std::to_string(j));
    }
  ensure_writable_dir(folder);
  const blend::Blender blender(m.reference, m.mask);
  Progress progress(reporter, "export modes", modes.size() * static_cast<std::size_t>(steps));
  for (int j : modes) {
    for (int s = 0; s < steps; ++s) {
      const double k = -sd + 2.0 * sd * s / (steps - 1);
      model::PartWeights b;
      for (int e = 0; e < parts::kNumParts; ++e) b[e] = Eigen::VectorXd::Zero(e == d ? j + 1 : 0);
      b[d](j) = k * std::sqrt(P.variance(j));
      const auto r = blender.blend(model::part_positions(m, b), f.blend);
      char name[96];
      std::snprintf(name, sizeof name, "%s_mode%02d_%+.2fsd.obj", name_of_part.c_str(), j, k);
      mesh::write_mesh(folder / name, {r.V, m.reference.F});
      progress.step();
    }
  }
  progress.done();
  std::ostringstream ev;
  ev << "mode,eigenvalue_mm2,sd_mm,selected\n";
  for (int j = 0; j < P.num_components(); ++j)
    ev << j << "," << format("%.9g", P.variance(j)) << "," << format("%.9g", std::sqrt(P.variance(j))) << ","
       << (j < m.selected[d] ? 1 : 0) << "\n";
  partface::write_text_atomically(folder / (name_of_part + "_eigenvalues.csv"), ev.str());
  if (m.scores[d].size() > 0) {
    std::ostringstream w;
    w << "train_face";
    for (int j = 0; j < m.scores[d].rows(); ++j) w << ",w" << j;
    w << "\n";
    for (Eigen::Index i = 0; i < m.scores[d].cols(); ++i) {
      w << i;
      for (Eigen::Index j = 0; j < m.scores[d].rows(); ++j) w << "," << format("%.9g", m.scores[d](j, i));
      w << "\n";
    }
    partface::write_text_atomically(folder / (name_of_part + "_weights.csv"), w.str());
  }
  return static_cast<int>(modes.size()) * steps;
}

std::string model_summary(const model::MorphableModel& f, const std::string& name) {
  const auto& m = f.model;
  std::string out;
  const auto line = [&](const char* fmt, auto... args) {
    char buf[512];
    std::snprintf(buf, sizeof buf, fmt, args...);
    out += buf;
  };
  line("%s\n", name.c_str());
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
  line("  weighting      D_GE by %s, faces aligned on %s, part PCAs %s\n",
       m.error_weighting == model::ErrorWeighting::area ? "vertex area" : "vertex (the paper's)",
       m.alignment == model::Alignment::face_parts ? "the face parts by vertex area (the mask not)"
                                                   : "every vertex alike (the paper's)",
       model::pca_weighting(m) == model::ErrorWeighting::area ? "by vertex area" : "by vertex (the paper's)");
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

}  // namespace partface::build
