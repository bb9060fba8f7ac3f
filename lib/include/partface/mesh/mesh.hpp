#pragma once
// A polygon mesh: vertices as a #V by 3 matrix, polygons as index lists (0-based, counter-clockwise).
#include <Eigen/Core>
#include <vector>

namespace partface::mesh {

using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3>;  // #V by 3
// The same in single precision: a large cohort's faces while its PCA reads them (build_part_model).
using FloatVertices = Eigen::Matrix<float, Eigen::Dynamic, 3>;
using Polygon = std::vector<int>;
using Polygons = std::vector<Polygon>;
using Triangles = Eigen::Matrix<int, Eigen::Dynamic, 3>;  // #T by 3

struct Mesh {
  Vertices V;
  Polygons F;

  int num_vertices() const { return static_cast<int>(V.rows()); }
  int num_polygons() const { return static_cast<int>(F.size()); }
};

// Flat 3N vector [x0 y0 z0 x1 ...] <-> N x 3 matrix: the one converter at the PCA boundary.
Eigen::VectorXd flatten(const Vertices& V);
Vertices unflatten(const Eigen::VectorXd& x);

// Rows of V listed in `indices`, in that order (#indices by 3).
Vertices gather(const Vertices& V, const std::vector<int>& indices);

}  // namespace partface::mesh
