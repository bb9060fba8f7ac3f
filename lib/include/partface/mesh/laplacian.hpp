#pragma once
// Cotangent Laplacian (lib/README.md §5): L_ij = (cot a_ij + cot b_ij) / 2 for an edge ij of the
// triangulation, L_ii = -sum_j L_ij. Negative weights (obtuse opposite angles) are clamped to `min_weight` so
// that -L stays an M-matrix and its Dirichlet blocks are positive definite; `clamped` counts them.
#include <Eigen/Sparse>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

struct Laplacian {
  Eigen::SparseMatrix<double> L;  // #V by #V, symmetric, rows sum to 0
  int clamped = 0;                // edges whose cotangent weight was clamped
};

inline constexpr double kMinCotWeight = 1e-4;

Laplacian cotangent_laplacian(const Vertices& V, const Triangles& T, double min_weight = kMinCotWeight);

}  // namespace partface::mesh
