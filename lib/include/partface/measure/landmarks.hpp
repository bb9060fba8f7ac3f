#pragma once
// Named surface landmarks (Farkas names with _r/_l for the subject's right/left side): a landmark is a
// template vertex, the centroid of a vertex set, or (format version 2) a weighted sum of vertices such as a
// point inside a triangle (barycentric weights). Stored as versioned JSON (scans/<dataset>/landmarks.json).
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::measure {

struct Landmark {
  std::string name;             // e.g. "al_r"
  std::vector<int> vertices;    // one index, or a set whose centroid is the landmark
  std::string rule;             // how it was found on the template (documentation, reproducible)
  std::vector<double> weights;  // empty: the centroid; else one per vertex, >= 0, summing to 1
};

struct Landmarks {
  int vertex_count = 0;  // of the template topology
  std::string topology;  // mesh::topology_fingerprint of the template's polygons ("" when not recorded)
  std::vector<Landmark> items;

  const Landmark& at(const std::string& name) const;  // throws partface::Error for an unknown name
  bool has(const std::string& name) const;
  Eigen::Vector3d position(const mesh::Vertices& V, const std::string& name) const;
};

// Every landmark name the 33 measurements use, with its Farkas term ("al_r" -> "alare (right)").
const std::vector<std::string>& landmark_names();
std::string farkas_term(const std::string& name);

// Version 1: vertices only; version 2 adds optional weights. Files are written as version 1 unless a
// landmark has weights, so vertex-only files stay readable by older builds.
inline constexpr int kLandmarkFormatVersion = 2;

// Reads and validates: format and version, known names only, no duplicates, indices within vertex_count,
// every required landmark present. Throws "FILE: problem".
Landmarks read_landmarks(const std::filesystem::path& file);
void write_landmarks(const std::filesystem::path& file, const Landmarks& landmarks);
std::string landmarks_to_json(const Landmarks& landmarks);
Landmarks parse_landmarks(const std::string& json_text, const std::string& source_name);

// Landmarks are vertex indices: on another numbering of the same surface they would measure nonsense.
// Throws "MESH_NAME: problem" when `mesh` has another vertex count than the landmarks' template, or (when
// the file records it) other polygons.
void check_landmarks_fit(const Landmarks& landmarks, const mesh::Mesh& mesh, const std::string& mesh_name);

}  // namespace partface::measure
