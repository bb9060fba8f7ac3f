#pragma once
// Topology queries on a polygon mesh: adjacency, rings, components, boundary loops, triangulation.
#include <optional>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

using Adjacency = std::vector<std::vector<int>>;  // #V lists of neighbour indices, sorted

// Neighbours over polygon edges (the paper's 1-ring).
Adjacency vertex_adjacency(const Polygons& F, int num_vertices);

// Neighbours through any shared polygon (edges and quad diagonals): a superset of what the cotangent
// Laplacian of any triangulation of F reaches.
Adjacency polygon_adjacency(const Polygons& F, int num_vertices);

// Hop distance from `seeds` over `adj`; -1 where farther than max_hops or unreachable.
std::vector<int> hop_distance(const Adjacency& adj, const std::vector<int>& seeds, int max_hops = -1);

// Edge-path (Dijkstra) distance from seeds over adjacency `adj` with Euclidean edge lengths; +inf where
// unreachable or outside `allowed` (when given, #V flags).
std::vector<double> edge_path_distance(const Vertices& V, const Adjacency& adj, const std::vector<int>& seeds,
                                       const std::vector<char>* allowed = nullptr);

// Connected components of the vertex subset flagged in `in_set` (#V flags); each component sorted.
std::vector<std::vector<int>> connected_components(const Adjacency& adj, const std::vector<char>& in_set);

// Closed boundary loops, each an ordered vertex cycle.
std::vector<std::vector<int>> boundary_loops(const Polygons& F, int num_vertices);

// Triangles of F: quads split along their shorter diagonal measured on V, larger polygons fanned.
Triangles triangulate(const Polygons& F, const Vertices& V);

// The part of a mesh on the vertices with keep[v] (#V flags): those vertices in order, renumbered, and the
// polygons whose every corner is kept (a scan cut to a region).
Mesh submesh(const Mesh& mesh, const std::vector<char>& keep);

// A short fingerprint of the polygon lists ("11144 polygons, fnv1a64 0123456789abcdef"): equal for one
// topology, different once a vertex is renumbered or a polygon rewired.
std::string topology_fingerprint(const Polygons& F);

// Why `other` does not share `reference`'s topology ("vertex count 11247, expected 11248",
// "polygon 17 is (1 2 3 5), expected (1 2 3 4)"), or nullopt when it does.
std::optional<std::string> topology_difference(const Mesh& reference, const Mesh& other);

// Polygons whose area (sum of fan triangle areas) is at or below `eps`.
std::vector<int> degenerate_polygons(const Mesh& mesh, double eps = 1e-12);

}  // namespace partface::mesh
