#pragma once
// Dataset manifests (lib/README.md §1): a versioned CSV of `file,cohort,split` rows, paths relative to the
// manifest.
//   # partface-manifest 1
//   # unit: mm
//   file,cohort,split
//   faces/train_000.obj,ict,train
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::io {

enum class Split { train, validation };
const char* split_name(Split s);

struct ManifestEntry {
  std::filesystem::path file;  // resolved against the manifest's folder
  std::string cohort;
  Split split;
  int line;  // 1-based line in the manifest
};

struct Manifest {
  std::filesystem::path path;
  std::string unit = "mm";  // mm, cm, m or auto (each mesh's own, from its size: raw scans)
  double to_mm = 1.0;       // factor from the unit to mm; 0 for auto
  // The factor for one mesh of the manifest: to_mm, or for auto the unit its size says (throws naming the
  // file when none does).
  double mesh_to_mm(const mesh::Vertices& V, const std::filesystem::path& file) const;
  std::vector<ManifestEntry> entries;

  std::vector<std::string> cohorts() const;  // in first-seen order
  // count[cohort][split]
  std::map<std::string, std::map<std::string, int>> counts() const;
};

inline constexpr int kManifestFormatVersion = 1;

// Parses and validates the manifest's own content: version line, unit, header, three fields a row, a known
// split, a non-empty cohort, no file listed twice. Throws "FILE:LINE: problem". Does not open the meshes.
Manifest read_manifest(const std::filesystem::path& file);

// Checks a manifest can build a model: every cohort has at least `min_train` train and one validation face.
void require_model_splits(const Manifest& manifest, int min_train);

// Writes atomically; entry paths are written relative to the manifest's folder when possible.
void write_manifest(const std::filesystem::path& file, const Manifest& manifest);

}  // namespace partface::io
