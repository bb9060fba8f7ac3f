#include "partface/io/dataset.hpp"

#include <limits>

#include "partface/core/error.hpp"
#include "partface/core/progress.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::io {
namespace {

// The problem part of "FILE: problem".
std::string strip_file(const std::string& message, const std::string& file) {
  const std::string prefix = file + ": ";
  return message.rfind(prefix, 0) == 0 ? message.substr(prefix.size()) : message;
}

std::optional<std::string> mesh_problem(const mesh::Mesh& m, const mesh::Mesh& reference) {
  if (auto diff = mesh::topology_difference(reference, m)) return diff;
  const auto degenerate = mesh::degenerate_polygons(m);
  if (!degenerate.empty()) {
    return "zero-area polygon " + std::to_string(degenerate.front()) +
           (degenerate.size() > 1 ? " (and " + std::to_string(degenerate.size() - 1) + " more)" : "");
  }
  return std::nullopt;
}

}  // namespace

mesh::Mesh read_reference(const Manifest& manifest) {
  mesh::Mesh m = mesh::read_mesh(manifest.entries.at(0).file);
  m.V *= manifest.to_mm;
  return m;
}

DatasetReport check_dataset(const Manifest& manifest, const std::optional<mesh::Mesh>& reference,
                            bool quiet) {
  DatasetReport report;
  report.bbox_min.setConstant(std::numeric_limits<double>::infinity());
  report.bbox_max.setConstant(-std::numeric_limits<double>::infinity());
  std::optional<mesh::Mesh> ref = reference;
  Progress progress("check meshes", manifest.entries.size(), quiet);
  for (const auto& e : manifest.entries) {
    const std::string file = e.file.string();
    try {
      mesh::Mesh m = mesh::read_mesh(e.file);
      m.V *= manifest.to_mm;
      if (!ref) ref = m;
      if (auto p = mesh_problem(m, *ref)) {
        report.problems.push_back({file, *p});
      } else {
        report.meshes_ok++;
        report.bbox_min = report.bbox_min.cwiseMin(m.V.colwise().minCoeff());
        report.bbox_max = report.bbox_max.cwiseMax(m.V.colwise().maxCoeff());
      }
    } catch (const Error& err) {
      report.problems.push_back({file, strip_file(err.what(), file)});
    }
    progress.step();
  }
  return report;
}

std::vector<mesh::Vertices> load_faces(const Manifest& manifest, const mesh::Mesh& reference, bool quiet) {
  std::vector<mesh::Vertices> faces;
  faces.reserve(manifest.entries.size());
  Progress progress("load meshes", manifest.entries.size(), quiet);
  for (const auto& e : manifest.entries) {
    mesh::Mesh m = mesh::read_mesh(e.file);
    m.V *= manifest.to_mm;
    if (auto p = mesh_problem(m, reference)) throw file_error(e.file.string(), *p);
    faces.push_back(std::move(m.V));
    progress.step();
  }
  return faces;
}

}  // namespace partface::io
