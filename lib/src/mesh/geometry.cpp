#include "partface/mesh/geometry.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "partface/mesh/topology.hpp"

namespace partface::mesh {

Vertices vertex_normals(const Mesh& mesh) {
  Vertices N = Vertices::Zero(mesh.V.rows(), 3);
  for (const auto& p : mesh.F) {
    // Sum of fan cross products = twice the (vector) area of the polygon.
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    const Eigen::Vector3d a = mesh.V.row(p[0]);
    for (std::size_t k = 1; k + 1 < p.size(); ++k) {
      const Eigen::Vector3d b = mesh.V.row(p[k]), c = mesh.V.row(p[k + 1]);
      n += (b - a).cross(c - a);
    }
    for (int v : p) N.row(v) += n.transpose();
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) N.row(i) /= len;
  }
  return N;
}

std::vector<int> nearest_vertices(const Vertices& V, const Vertices& queries) {
  // Uniform grid with about 4 points per cell; search grows ring by ring until the answer is certain.
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  // Cell size from the diagonal (robust to flat or degenerate extents): about 4 points per cell when filled.
  const double diag = std::max((hi - lo).norm(), 1e-9);
  const double cell = diag * std::cbrt(4.0 / std::max<double>(1.0, static_cast<double>(V.rows())));
  auto key = [&](const Eigen::RowVector3d& p, int(&c)[3]) {
    for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::floor((p(k) - lo(k)) / cell));
  };
  auto hash = [](int x, int y, int z) {
    return (static_cast<long long>(x) * 73856093LL) ^ (static_cast<long long>(y) * 19349663LL) ^
           (static_cast<long long>(z) * 83492791LL);
  };
  std::unordered_map<long long, std::vector<int>> grid;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    int c[3];
    key(V.row(i), c);
    grid[hash(c[0], c[1], c[2])].push_back(static_cast<int>(i));
  }
  std::vector<int> out(static_cast<std::size_t>(queries.rows()), -1);
  for (Eigen::Index q = 0; q < queries.rows(); ++q) {
    const Eigen::RowVector3d p = queries.row(q);
    int c[3];
    key(p, c);
    double best = std::numeric_limits<double>::infinity();
    int best_i = -1;
    for (int r = 0;; ++r) {
      for (int dx = -r; dx <= r; ++dx)
        for (int dy = -r; dy <= r; ++dy)
          for (int dz = -r; dz <= r; ++dz) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;
            auto it = grid.find(hash(c[0] + dx, c[1] + dy, c[2] + dz));
            if (it == grid.end()) continue;
            for (int i : it->second) {
              const double d = (V.row(i) - p).squaredNorm();
              if (d < best || (d == best && i < best_i)) {
                best = d;
                best_i = i;
              }
            }
          }
      // Every point outside the searched cube is at least r*cell away.
      if (best_i >= 0 && std::sqrt(best) <= r * cell) break;
      if (r * cell > 2.0 * diag + (p - lo).norm() + (p - hi).norm()) break;  // searched everything
    }
    out[static_cast<std::size_t>(q)] = best_i;
  }
  return out;
}

std::vector<int> mirror_map(const Vertices& V) {
  Vertices M = V;
  M.col(0) *= -1.0;
  return nearest_vertices(V, M);
}

}  // namespace partface::mesh
