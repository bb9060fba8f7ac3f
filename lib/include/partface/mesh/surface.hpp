#pragma once
// Surface operations on a mesh as a continuous surface (CGAL): isotropic remeshing to another topology, and
// closest points on the surface with their triangle and barycentric coordinates, to carry fields, labels and
// landmarks from one topology to another.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

// The surface of `m` (polygons triangulated) remeshed to triangles of about edge_mm (CGAL's isotropic
// remeshing, `iterations` rounds; border edges split to that length first, then held, so openings keep
// their shape).
// Throws for a mesh CGAL cannot take (non-manifold, no polygon) or edge_mm <= 0.
Mesh isotropic_remesh(const Mesh& m, double edge_mm, int iterations = 3);

// A point on a triangulated surface: triangle index (into `triangles`) and barycentric coordinates.
struct SurfacePoint {
  int triangle = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
  double distance = 0;  // from the query point
};

// For each row of `points` (#P by 3), the closest point on the triangles (V, triangles: #T by 3, e.g.
// triangulate()).
std::vector<SurfacePoint> closest_surface_points(const Vertices& V, const Triangles& triangles,
                                                 const Vertices& points);

// The same for many queries against one surface (the registration asks every iteration): the search tree is
// built once. Thread-safe to query; `threads` share one query's points (results do not depend on it).
class ClosestPoints {
 public:
  ClosestPoints(const Vertices& V, const Triangles& triangles);
  ~ClosestPoints();
  ClosestPoints(const ClosestPoints&) = delete;
  ClosestPoints& operator=(const ClosestPoints&) = delete;
  std::vector<SurfacePoint> closest(const Vertices& points, int threads = 1) const;
  // The same, each search started from hints[i] (a surface point near the answer, such as the previous
  // round's of an iterated fit; triangle -1: none): the same closest point, found with a tight bound from
  // the start instead of the tree's own guess. Where two triangles are equally close (a point over an
  // edge) either may be returned.
  std::vector<SurfacePoint> closest(const Vertices& points, const std::vector<SurfacePoint>& hints,
                                    int threads = 1) const;

 private:
  struct Tree;
  std::unique_ptr<Tree> tree_;
  Vertices V_;
  Triangles triangles_;
};

// A per-vertex field (#V by k) evaluated at surface points: sum of the corners weighted by bary (#P by k).
Eigen::MatrixXd interpolate(const Triangles& triangles, const Eigen::MatrixXd& field,
                            const std::vector<SurfacePoint>& at);

}  // namespace partface::mesh
