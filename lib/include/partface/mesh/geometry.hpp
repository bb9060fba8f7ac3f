#pragma once
// Per-vertex geometry: normals, nearest vertices, left-right mirror map; dihedral angles (crease measure).
#include <vector>

#include "partface/base/kernels.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

// Area-weighted vertex normals (#V by 3, unit length; zero rows for isolated vertices).
Vertices vertex_normals(const Mesh& mesh);

// Each vertex's share of the surface (#V, the mesh's unit squared): every polygon's area (fanned from its
// first corner) split equally among its corners (a third of each triangle: the barycentric area). Sums to
// the surface's area; a vertex on no polygon gets 0. The weight that makes a per-vertex mean a surface mean,
// whatever the meshing.
Eigen::VectorXd vertex_areas(const Mesh& mesh);

// A quadrature of a weighted sum over `vertices` (indices into V, #V by 3) with `weights` (one per listed
// vertex): at most max_points of them, one per occupied cell of a uniform grid (the finest whose occupied
// cells number at most max_points), the vertex nearest its cell's weighted centroid standing for the cell
// with the cell's total weight. With at most max_points vertices listed: all of them, their weights.
// Deterministic (no seed): the same V gives the same points.
struct Quadrature {
  std::vector<int> at;      // positions into `vertices`, ascending
  Eigen::VectorXd weights;  // one per point; they sum to the weights' sum
};
Quadrature grid_quadrature(const Vertices& V, const std::vector<int>& vertices,
                           const Eigen::VectorXd& weights, int max_points);

// Signed volume enclosed by the polygons (each fanned from its first corner), taken about the centroid of
// the vertices, in the mesh's unit cubed: positive when the faces wind counter-clockwise seen from outside.
// On an open surface (a head with eye sockets) it is that of the surface closed through the centroid; its
// sign still tells the winding.
double signed_volume(const Mesh& mesh);

// For each row of `queries`, the index of the nearest row of V (brute force on a uniform grid).
std::vector<int> nearest_vertices(const Vertices& V, const Vertices& queries);

// mirror[i] = vertex nearest to vertex i reflected through the plane x = 0.
std::vector<int> mirror_map(const Vertices& V);

// Interior edges of a triangle mesh, one row (i, j, k, l) per edge ij shared by the triangles (i, j, k) and
// (j, i, l) (#E by 4). Edges with one triangle (the border) are left out.
using InteriorEdges = Eigen::Matrix<int, Eigen::Dynamic, 4>;
InteriorEdges interior_edges(const Triangles& T);

// Crease measure of a deformation: the largest change of dihedral angle over the interior edges, in degrees,
// between the embeddings V0 and V1 (#V by 3 each). Edges next to a degenerate triangle are skipped.
double max_dihedral_change(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges);
// The same per edge (#E, degrees; 0 for an edge next to a degenerate triangle).
Eigen::VectorXd dihedral_changes(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges);
// The crease field (#V, degrees): at each vertex, the largest dihedral_changes value over the interior edges
// it is an end of (0 where none changed). Its maximum is max_dihedral_change's, at both ends of that edge.
Eigen::VectorXd dihedral_change_field(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges);
// The largest change and the row of `edges` where it is (-1 when no edge's angle changed).
struct DihedralChange {
  double degrees = 0;
  Eigen::Index edge = -1;
};
DihedralChange largest_dihedral_change(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges);
// Each interior edge's signed dihedral angle of V as the vector |n1||n2| (cos, sin) (#E by 2, NaN where a
// triangle is degenerate), for one embedding compared with many: max_dihedral_change(V0, at_V0, V1, edges)
// equals max_dihedral_change(V0, V1, edges) with at_V0 = dihedral_vectors(V0, edges). Every path (`isa`,
// core/kernels.hpp) gives the same bits; throws when the CPU cannot run it.
using DihedralVectors = Eigen::Matrix<double, Eigen::Dynamic, 2>;
DihedralVectors dihedral_vectors(const Vertices& V, const InteriorEdges& edges, Isa isa = Isa::best);
double max_dihedral_change(const Vertices& V0, const DihedralVectors& at_V0, const Vertices& V1,
                           const InteriorEdges& edges);

}  // namespace partface::mesh
