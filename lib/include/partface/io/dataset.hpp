#pragma once
// Loading and checking the meshes a manifest lists against one reference topology.
#include <optional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/io/manifest.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::io {

struct DatasetProblem {
  std::string file;
  std::string problem;  // "vertex count 11247, expected 11248", "NaN or Inf coordinate at vertex 12", ...
};

struct DatasetReport {
  std::vector<DatasetProblem> problems;
  int meshes_ok = 0;
  Eigen::RowVector3d bbox_min, bbox_max;  // over every good mesh, in mm
};

// Reads every mesh of the manifest and compares it with `reference` (by default the first mesh listed).
// Never throws for a bad mesh: each becomes one problem. Reports progress.
DatasetReport check_dataset(const Manifest& manifest, const std::optional<mesh::Mesh>& reference,
                            const Reporter& reporter = {});

// Every mesh's vertices in mm (#V by 3 each), in manifest order; throws on the first bad mesh (in manifest
// order, whatever the thread count). The meshes are read on `threads` threads.
std::vector<mesh::Vertices> load_faces(const Manifest& manifest, const mesh::Mesh& reference,
                                       const Reporter& reporter = {}, int threads = 2);

// The first mesh listed, in mm: the default reference topology.
mesh::Mesh read_reference(const Manifest& manifest);

}  // namespace partface::io
