#pragma once
// Mesh IO through OpenMesh: OBJ, PLY, OFF in; OBJ, PLY out. Every failure throws partface::Error
// naming the file.
#include <filesystem>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

// Reads a mesh keeping the file's vertex and polygon order. Throws if the file is missing, empty,
// unreadable, has an unsupported extension, or has a non-finite coordinate (naming the vertex).
Mesh read_mesh(const std::filesystem::path& file);

// The vertices and polygons as the file lists them, without building connectivity, so without read_mesh's
// check that the polygons form a manifold: for meshes compared against one read by read_mesh, such as a
// cohort's scans against its reference (equal polygons are as manifold as the reference's). About half of
// read_mesh's time. Throws as read_mesh does, and when a polygon names a vertex the file does not have.
Mesh read_polygon_soup(const std::filesystem::path& file);

// The same with the file's vertex colours (#V by 3, 0-255): PLY red/green/blue or OFF colours. Throws when
// the file carries none.
struct ColoredMesh {
  Mesh mesh;
  Eigen::MatrixXi colors;
};
ColoredMesh read_colored_mesh(const std::filesystem::path& file);

// Writes OBJ or PLY (by extension) atomically: the target appears complete or not at all.
void write_mesh(const std::filesystem::path& file, const Mesh& mesh);

}  // namespace partface::mesh
