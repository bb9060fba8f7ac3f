#include "partface/mesh/geometry.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>

#include "partface/core/error.hpp"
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

double signed_volume(const Mesh& m) {
  if (m.V.rows() == 0) return 0.0;
  const Eigen::RowVector3d c = m.V.colwise().mean();
  double six = 0;
  for (const auto& p : m.F)
    for (std::size_t k = 1; k + 1 < p.size(); ++k) {
      const Eigen::Vector3d a = (m.V.row(p[0]) - c).transpose(), b = (m.V.row(p[k]) - c).transpose(),
                            d = (m.V.row(p[k + 1]) - c).transpose();
      six += a.dot(b.cross(d));
    }
  return six / 6.0;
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

InteriorEdges interior_edges(const Triangles& T) {
  // Directed edge (a, b) -> the vertex opposite it in its triangle.
  std::unordered_map<std::uint64_t, int> opposite;
  opposite.reserve(static_cast<std::size_t>(T.rows()) * 3);
  const auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
  };
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (int c = 0; c < 3; ++c) opposite[key(T(t, c), T(t, (c + 1) % 3))] = T(t, (c + 2) % 3);
  std::vector<Eigen::Vector4i> rows;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (int c = 0; c < 3; ++c) {
      const int i = T(t, c), j = T(t, (c + 1) % 3);
      if (i > j) continue;  // each edge once, from the side with i < j
      const auto it = opposite.find(key(j, i));
      if (it != opposite.end()) rows.emplace_back(i, j, T(t, (c + 2) % 3), it->second);
    }
  }
  InteriorEdges E(static_cast<Eigen::Index>(rows.size()), 4);
  for (std::size_t e = 0; e < rows.size(); ++e) E.row(static_cast<Eigen::Index>(e)) = rows[e].transpose();
  return E;
}

namespace {

// The signed dihedral angle at edge ij between triangles (i, j, k) and (j, i, l) as a vector: |n1||n2| (cos,
// sin) of it, n1 and n2 the triangles' area normals; false if a triangle or the edge is degenerate.
bool dihedral_vector(const Vertices& V, const Eigen::Vector4i& e, Eigen::Vector2d& cs) {
  const Eigen::Vector3d vi = V.row(e(0)), vj = V.row(e(1)), vk = V.row(e(2)), vl = V.row(e(3));
  const Eigen::Vector3d axis = vj - vi;
  const Eigen::Vector3d n1 = axis.cross(vk - vi), n2 = (vl - vi).cross(axis);
  const double a2 = n1.squaredNorm(), b2 = n2.squaredNorm(), len2 = axis.squaredNorm();
  if (a2 <= 1e-28 || b2 <= 1e-28 || len2 <= 1e-28) return false;
  cs = {n1.dot(n2), n1.cross(n2).dot(axis) / std::sqrt(len2)};
  return true;
}

bool moved(const Vertices& V0, const Vertices& V1, const Eigen::Vector4i& e) {
  for (int c = 0; c < 4; ++c)
    if (V0.row(e(c)) != V1.row(e(c))) return true;
  return false;
}

// The difference angle of the dihedral vectors a (before) and b (after) as a vector (cos-like, sin >= 0), in
// [0, pi] by construction (no wrap needed): (b0 a0 + b1 a1, |b1 a0 - b0 a1|).
Eigen::Vector2d difference(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return {b(0) * a(0) + b(1) * a(1), std::abs(b(1) * a(0) - b(0) * a(1))};
}

// The change of dihedral angle at edge e between V0 and V1 as that vector. False when no vertex of the edge
// moved (the change is 0) or a triangle is degenerate (skipped).
bool dihedral_change_vector(const Vertices& V0, const Vertices& V1, const Eigen::Vector4i& e,
                            Eigen::Vector2d& d) {
  Eigen::Vector2d a, b;
  if (!moved(V0, V1, e) || !dihedral_vector(V0, e, a) || !dihedral_vector(V1, e, b)) return false;
  d = difference(a, b);
  return true;
}

// Keeps the larger angle in `best`: in the upper half plane angle d > angle best when best x d > 0, or when
// they are opposite (best at 0, d at pi).
void keep_larger(Eigen::Vector2d& best, const Eigen::Vector2d& d) {
  const double cross = best(0) * d(1) - best(1) * d(0);
  if (cross > 0 || (cross == 0 && best.dot(d) < 0)) best = d;
}

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

}  // namespace

// One atan2 per moved edge, of the difference angle (the two angles' atan2 and the wrap past pi before).
Eigen::VectorXd dihedral_changes(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(edges.rows());
  Eigen::Vector2d d;
  for (Eigen::Index r = 0; r < edges.rows(); ++r)
    if (dihedral_change_vector(V0, V1, edges.row(r).transpose(), d))
      out(r) = std::atan2(d(1), d(0)) * kDegrees;
  return out;
}

// The largest difference angle found by comparing the vectors (keep_larger), one atan2 at the end.
DihedralChange largest_dihedral_change(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges) {
  Eigen::Vector2d best(1, 0), d;
  DihedralChange out;
  for (Eigen::Index r = 0; r < edges.rows(); ++r) {
    if (!dihedral_change_vector(V0, V1, edges.row(r).transpose(), d)) continue;
    const Eigen::Vector2d before = best;
    keep_larger(best, d);
    if (best != before) out.edge = r;
  }
  out.degrees = std::atan2(best(1), best(0)) * kDegrees;
  return out;
}

double max_dihedral_change(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges) {
  return largest_dihedral_change(V0, V1, edges).degrees;
}

DihedralVectors dihedral_vectors(const Vertices& V, const InteriorEdges& edges) {
  DihedralVectors out(edges.rows(), 2);
  Eigen::Vector2d a;
  for (Eigen::Index r = 0; r < edges.rows(); ++r) {
    if (dihedral_vector(V, edges.row(r).transpose(), a))
      out.row(r) = a.transpose();
    else
      out.row(r).setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  return out;
}

double max_dihedral_change(const Vertices& V0, const DihedralVectors& at_V0, const Vertices& V1,
                           const InteriorEdges& edges) {
  if (at_V0.rows() != edges.rows()) throw Error("dihedral change: one vector per interior edge expected");
  Eigen::Vector2d best(1, 0), b;
  for (Eigen::Index r = 0; r < edges.rows(); ++r) {
    const Eigen::Vector4i e = edges.row(r).transpose();
    const Eigen::Vector2d a = at_V0.row(r).transpose();
    if (std::isnan(a(0)) || !moved(V0, V1, e) || !dihedral_vector(V1, e, b)) continue;
    keep_larger(best, difference(a, b));
  }
  return std::atan2(best(1), best(0)) * kDegrees;
}

}  // namespace partface::mesh
