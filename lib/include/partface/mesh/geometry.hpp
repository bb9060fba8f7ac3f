#pragma once
// Per-vertex geometry: normals, nearest vertices, left-right mirror map.
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

// Area-weighted vertex normals (#V by 3, unit length; zero rows for isolated vertices).
Vertices vertex_normals(const Mesh& mesh);

// For each row of `queries`, the index of the nearest row of V (brute force on a uniform grid).
std::vector<int> nearest_vertices(const Vertices& V, const Vertices& queries);

// mirror[i] = vertex nearest to vertex i reflected through the plane x = 0.
std::vector<int> mirror_map(const Vertices& V);

}  // namespace partface::mesh
