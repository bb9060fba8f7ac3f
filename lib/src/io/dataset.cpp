#include "partface/io/dataset.hpp"

#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/progress.hpp"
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

// FNV-1a over the coordinates' 64-bit words: equal for a copy, a link or the same face in another format.
std::uint64_t vertex_hash(const mesh::Vertices& V) {
  std::uint64_t h = 1469598103934665603ull;
  const double* x = V.data();
  for (Eigen::Index i = 0; i < V.size(); ++i) {
    std::uint64_t word;
    std::memcpy(&word, x + i, sizeof word);
    h ^= word;
    h *= 1099511628211ull;
  }
  return h;
}

// Remembers each mesh's content and names the earlier row of its cohort that a later mesh copies.
class DuplicateFinder {
 public:
  std::optional<std::string> add(const mesh::Vertices& V, const ManifestEntry& e) {
    return add(vertex_hash(V), e);
  }
  // `hash`: vertex_hash of the mesh's vertices.
  std::optional<std::string> add(std::uint64_t hash, const ManifestEntry& e) {
    // Within a cohort: cohorts are built and evaluated separately, so a copy leaks only inside one.
    const auto [it, fresh] = seen_.emplace(std::make_pair(e.cohort, hash), &e);
    if (fresh) return std::nullopt;
    return "the same vertices as " + it->second->file.string() + " (manifest line " +
           std::to_string(it->second->line) + ", " + split_name(it->second->split) +
           "): a copy of one face listed twice (a train face among the validation faces hides the error); "
           "remove one of the two rows";
  }

 private:
  std::map<std::pair<std::string, std::uint64_t>, const ManifestEntry*> seen_;
};

}  // namespace

mesh::Mesh read_reference(const Manifest& manifest) {
  mesh::Mesh m = mesh::read_mesh(manifest.entries.at(0).file);
  m.V *= manifest.mesh_to_mm(m.V, manifest.entries.at(0).file);
  return m;
}

DatasetReport check_dataset(const Manifest& manifest, const std::optional<mesh::Mesh>& reference,
                            const Reporter& reporter) {
  DatasetReport report;
  report.bbox_min.setConstant(std::numeric_limits<double>::infinity());
  report.bbox_max.setConstant(-std::numeric_limits<double>::infinity());
  std::optional<mesh::Mesh> ref = reference;
  Progress progress(reporter, "check meshes", manifest.entries.size());
  DuplicateFinder duplicates;
  for (const auto& e : manifest.entries) {
    const std::string file = e.file.string();
    try {
      // The first mesh gets read_mesh's manifold check; the rest are compared with it, polygon by polygon.
      mesh::Mesh m = ref ? mesh::read_polygon_soup(e.file) : mesh::read_mesh(e.file);
      m.V *= manifest.mesh_to_mm(m.V, e.file);
      if (!ref) ref = m;
      if (auto p = mesh_problem(m, *ref)) {
        report.problems.push_back({file, *p});
      } else if (auto d = duplicates.add(m.V, e)) {
        report.problems.push_back({file, *d});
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

std::vector<mesh::Vertices> load_faces(const Manifest& manifest, const mesh::Mesh& reference,
                                       const Reporter& report, int threads) {
  const auto n = manifest.entries.size();
  std::vector<mesh::Vertices> faces(n);
  std::vector<std::optional<std::string>> problem(n);  // a file's error, thrown in manifest order below
  std::vector<std::uint64_t> hash(n);
  Progress progress(report, "load meshes", n);
  std::mutex progress_lock;
  // Read and compare in parallel, keeping only the vertices (the polygons of 154 dense meshes would not fit).
  parallel_for(static_cast<int>(n), threads, [&](int i) {
    const auto& e = manifest.entries[static_cast<std::size_t>(i)];
    try {
      mesh::Mesh m =
          mesh::read_polygon_soup(e.file);  // the reference's polygons, read with read_mesh's checks
      m.V *= manifest.mesh_to_mm(m.V, e.file);
      const auto k = static_cast<std::size_t>(i);
      if (auto p = mesh_problem(m, reference)) {
        problem[k] = file_error(e.file.string(), *p).what();
      } else {
        hash[k] = vertex_hash(m.V);
        faces[k] = std::move(m.V);
      }
    } catch (const Error& err) {
      problem[static_cast<std::size_t>(i)] = err.what();
    }
    const std::lock_guard<std::mutex> lock(progress_lock);
    progress.step();
  });
  DuplicateFinder duplicates;
  for (std::size_t i = 0; i < n; ++i) {
    if (problem[i]) throw Error(*problem[i]);
    if (auto d = duplicates.add(hash[i], manifest.entries[i]))
      throw file_error(manifest.entries[i].file.string(), *d);
  }
  return faces;
}

}  // namespace partface::io
