#include "partface/mesh/geometry.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::mesh {

namespace {

// Twice a polygon's vector area: the sum of the cross products of its fan from the first corner.
template <typename Polygon>
Eigen::Vector3d fan_cross(const Vertices& V, const Polygon& p) {
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const Eigen::Vector3d a = V.row(p[0]);
  for (std::size_t k = 1; k + 1 < p.size(); ++k) {
    const Eigen::Vector3d b = V.row(p[k]), c = V.row(p[k + 1]);
    n += (b - a).cross(c - a);
  }
  return n;
}

}  // namespace

Vertices vertex_normals(const Mesh& mesh) {
  Vertices N = Vertices::Zero(mesh.V.rows(), 3);
  for (const auto& p : mesh.F) {
    const Eigen::Vector3d n = fan_cross(mesh.V, p);
    for (int v : p) N.row(v) += n.transpose();
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double len = N.row(i).norm();
    if (len > 0) N.row(i) /= len;
  }
  return N;
}

Eigen::VectorXd vertex_areas(const Mesh& mesh) {
  Eigen::VectorXd A = Eigen::VectorXd::Zero(mesh.V.rows());
  for (const auto& p : mesh.F) {
    const double share = 0.5 * fan_cross(mesh.V, p).norm() / static_cast<double>(p.size());
    for (int v : p) A(v) += share;
  }
  return A;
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
// sin) of it, n1 = (j - i) x (k - i) and n2 = (l - i) x (j - i) the triangles' area normals; false if a
// triangle or the edge is degenerate. The operations are spelled out (Eigen's cross and dot, in their order)
// so that the four-edge kernel below repeats them exactly.
bool dihedral_vector(const Vertices& V, const Eigen::Vector4i& e, Eigen::Vector2d& cs) {
  const double* X = V.col(0).data();
  const double* Y = V.col(1).data();
  const double* Z = V.col(2).data();
  const int i = e(0), j = e(1), k = e(2), l = e(3);
  const double ax = X[j] - X[i], ay = Y[j] - Y[i], az = Z[j] - Z[i];
  const double ux = X[k] - X[i], uy = Y[k] - Y[i], uz = Z[k] - Z[i];
  const double wx = X[l] - X[i], wy = Y[l] - Y[i], wz = Z[l] - Z[i];
  const double n1x = ay * uz - az * uy, n1y = az * ux - ax * uz, n1z = ax * uy - ay * ux;
  const double n2x = wy * az - wz * ay, n2y = wz * ax - wx * az, n2z = wx * ay - wy * ax;
  const double a2 = (n1x * n1x + n1y * n1y) + n1z * n1z, b2 = (n2x * n2x + n2y * n2y) + n2z * n2z,
               len2 = (ax * ax + ay * ay) + az * az;
  if (a2 <= 1e-28 || b2 <= 1e-28 || len2 <= 1e-28) return false;
  const double mx = n1y * n2z - n1z * n2y, my = n1z * n2x - n1x * n2z, mz = n1x * n2y - n1y * n2x;
  cs = {(n1x * n2x + n1y * n2y) + n1z * n2z, ((mx * ax + my * ay) + mz * az) / std::sqrt(len2)};
  return true;
}

#if defined(__x86_64__)
// x y - z w, and (x0 y0 + x1 y1) + x2 y2, four lanes.
__attribute__((target("avx2"), always_inline)) inline __m256d cr(__m256d x, __m256d y, __m256d z, __m256d w) {
  return _mm256_sub_pd(_mm256_mul_pd(x, y), _mm256_mul_pd(z, w));
}
__attribute__((target("avx2"), always_inline)) inline __m256d dot(__m256d x0, __m256d x1, __m256d x2,
                                                                  __m256d y0, __m256d y1, __m256d y2) {
  return _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(x0, y0), _mm256_mul_pd(x1, y1)), _mm256_mul_pd(x2, y2));
}

// dihedral_vector for the four edges rows[0..3], lane by lane the same operations.
__attribute__((target("avx2"))) void dihedral_vector4_avx2(const Vertices& V, const InteriorEdges& E,
                                                           const Eigen::Index* rows, double* c, double* s,
                                                           int* ok) {
  __m128i idx[4];
  for (int q = 0; q < 4; ++q)
    idx[q] = _mm_set_epi32(E(rows[3], q), E(rows[2], q), E(rows[1], q), E(rows[0], q));
  const __m256d all = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
  __m256d P[4][3];  // vertex q (i, j, k, l), coordinate a
  for (int q = 0; q < 4; ++q)
    for (int a = 0; a < 3; ++a)
      P[q][a] = _mm256_mask_i32gather_pd(_mm256_setzero_pd(), V.col(a).data(), idx[q], all, 8);
  const __m256d ax = _mm256_sub_pd(P[1][0], P[0][0]), ay = _mm256_sub_pd(P[1][1], P[0][1]),
                az = _mm256_sub_pd(P[1][2], P[0][2]);
  const __m256d ux = _mm256_sub_pd(P[2][0], P[0][0]), uy = _mm256_sub_pd(P[2][1], P[0][1]),
                uz = _mm256_sub_pd(P[2][2], P[0][2]);
  const __m256d wx = _mm256_sub_pd(P[3][0], P[0][0]), wy = _mm256_sub_pd(P[3][1], P[0][1]),
                wz = _mm256_sub_pd(P[3][2], P[0][2]);
  const __m256d n1x = cr(ay, uz, az, uy), n1y = cr(az, ux, ax, uz), n1z = cr(ax, uy, ay, ux);
  const __m256d n2x = cr(wy, az, wz, ay), n2y = cr(wz, ax, wx, az), n2z = cr(wx, ay, wy, ax);
  const __m256d a2 = dot(n1x, n1y, n1z, n1x, n1y, n1z), b2 = dot(n2x, n2y, n2z, n2x, n2y, n2z),
                len2 = dot(ax, ay, az, ax, ay, az);
  const __m256d eps = _mm256_set1_pd(1e-28);
  const __m256d good =
      _mm256_and_pd(_mm256_and_pd(_mm256_cmp_pd(a2, eps, _CMP_NLE_UQ), _mm256_cmp_pd(b2, eps, _CMP_NLE_UQ)),
                    _mm256_cmp_pd(len2, eps, _CMP_NLE_UQ));
  const __m256d mx = cr(n1y, n2z, n1z, n2y), my = cr(n1z, n2x, n1x, n2z), mz = cr(n1x, n2y, n1y, n2x);
  _mm256_storeu_pd(c, dot(n1x, n1y, n1z, n2x, n2y, n2z));
  _mm256_storeu_pd(s, _mm256_div_pd(dot(mx, my, mz, ax, ay, az), _mm256_sqrt_pd(len2)));
  const int bits = _mm256_movemask_pd(good);
  for (int q = 0; q < 4; ++q) ok[q] = (bits >> q) & 1;
}
#endif

// dihedral_vector for `count` edges (rows), four at a time where the CPU has AVX2: c, s per edge, ok = 0
// where degenerate (c, s then unspecified).
void dihedral_vectors_of(const Vertices& V, const InteriorEdges& E, const Eigen::Index* rows,
                         std::size_t count, double* c, double* s, int* ok, Isa isa = Isa::best) {
  if (!cpu_runs(isa)) throw Error("dihedral vectors: this CPU cannot run the requested kernel");
  std::size_t n = 0;
#if defined(__x86_64__)
  if ((isa == Isa::best ? best_isa() : isa) == Isa::avx2)
    for (; n + 4 <= count; n += 4) dihedral_vector4_avx2(V, E, rows + n, c + n, s + n, ok + n);
#endif
  Eigen::Vector2d cs(0, 0);
  for (; n < count; ++n) {
    ok[n] = dihedral_vector(V, E.row(rows[n]).transpose(), cs);
    c[n] = cs(0), s[n] = cs(1);
  }
}

// Per vertex: whether any coordinate differs between V0 and V1 (NaN counts as moved, as != does).
std::vector<char> moved_vertices(const Vertices& V0, const Vertices& V1) {
  std::vector<char> out(static_cast<std::size_t>(V0.rows()));
  for (Eigen::Index v = 0; v < V0.rows(); ++v)
    out[static_cast<std::size_t>(v)] =
        !(V0(v, 0) == V1(v, 0) && V0(v, 1) == V1(v, 1) && V0(v, 2) == V1(v, 2));
  return out;
}

// The interior edges with a moved vertex, in order.
std::vector<Eigen::Index> moved_edges(const Vertices& V0, const Vertices& V1, const InteriorEdges& E) {
  const auto moved = moved_vertices(V0, V1);
  const auto m = [&](Eigen::Index r, int q) { return moved[static_cast<std::size_t>(E(r, q))] != 0; };
  std::vector<Eigen::Index> out;
  out.reserve(static_cast<std::size_t>(E.rows()));  // a global edit moves every edge: no regrowth
  for (Eigen::Index r = 0; r < E.rows(); ++r)
    if (m(r, 0) || m(r, 1) || m(r, 2) || m(r, 3)) out.push_back(r);
  return out;
}

// The dihedral vectors of `rows` at V0 and V1; ok per edge where both are non-degenerate.
struct ChangeVectors {
  std::vector<double> c0, s0, c1, s1;
  std::vector<int> ok;
};
ChangeVectors change_vectors(const Vertices& V0, const Vertices& V1, const InteriorEdges& E,
                             const std::vector<Eigen::Index>& rows) {
  const std::size_t n = rows.size();
  ChangeVectors out{std::vector<double>(n), std::vector<double>(n), std::vector<double>(n),
                    std::vector<double>(n), std::vector<int>(n)};
  std::vector<int> ok1(n);
  dihedral_vectors_of(V0, E, rows.data(), n, out.c0.data(), out.s0.data(), out.ok.data());
  dihedral_vectors_of(V1, E, rows.data(), n, out.c1.data(), out.s1.data(), ok1.data());
  for (std::size_t k = 0; k < n; ++k) out.ok[k] = out.ok[k] && ok1[k];
  return out;
}

// The difference angle of the dihedral vectors a (before) and b (after) as a vector (cos-like, sin >= 0), in
// [0, pi] by construction (no wrap needed): (b0 a0 + b1 a1, |b1 a0 - b0 a1|).
Eigen::Vector2d difference(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return {b(0) * a(0) + b(1) * a(1), std::abs(b(1) * a(0) - b(0) * a(1))};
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
  const auto rows = moved_edges(V0, V1, edges);
  const auto v = change_vectors(V0, V1, edges, rows);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (!v.ok[k]) continue;
    const Eigen::Vector2d d = difference({v.c0[k], v.s0[k]}, {v.c1[k], v.s1[k]});
    out(rows[k]) = std::atan2(d(1), d(0)) * kDegrees;
  }
  return out;
}

Eigen::VectorXd dihedral_change_field(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges) {
  const Eigen::VectorXd per_edge = dihedral_changes(V0, V1, edges);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(V0.rows());
  for (Eigen::Index e = 0; e < edges.rows(); ++e)
    for (int end = 0; end < 2; ++end) out(edges(e, end)) = std::max(out(edges(e, end)), per_edge(e));
  return out;
}

// The largest difference angle found by comparing the vectors (keep_larger), one atan2 at the end.
DihedralChange largest_dihedral_change(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges) {
  Eigen::Vector2d best(1, 0);
  DihedralChange out;
  const auto rows = moved_edges(V0, V1, edges);
  const auto v = change_vectors(V0, V1, edges, rows);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if (!v.ok[k]) continue;
    const Eigen::Vector2d before = best;
    keep_larger(best, difference({v.c0[k], v.s0[k]}, {v.c1[k], v.s1[k]}));
    if (best != before) out.edge = rows[k];
  }
  out.degrees = std::atan2(best(1), best(0)) * kDegrees;
  return out;
}

double max_dihedral_change(const Vertices& V0, const Vertices& V1, const InteriorEdges& edges) {
  return largest_dihedral_change(V0, V1, edges).degrees;
}

DihedralVectors dihedral_vectors(const Vertices& V, const InteriorEdges& edges, Isa isa) {
  const auto n = static_cast<std::size_t>(edges.rows());
  std::vector<Eigen::Index> rows(n);
  for (std::size_t k = 0; k < n; ++k) rows[k] = static_cast<Eigen::Index>(k);
  std::vector<double> c(n), s(n);
  std::vector<int> ok(n);
  dihedral_vectors_of(V, edges, rows.data(), n, c.data(), s.data(), ok.data(), isa);
  DihedralVectors out(edges.rows(), 2);
  for (std::size_t k = 0; k < n; ++k) {
    const auto r = static_cast<Eigen::Index>(k);
    if (ok[k])
      out.row(r) << c[k], s[k];
    else
      out.row(r).setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  return out;
}

double max_dihedral_change(const Vertices& V0, const DihedralVectors& at_V0, const Vertices& V1,
                           const InteriorEdges& edges) {
  if (at_V0.rows() != edges.rows()) throw Error("dihedral change: one vector per interior edge expected");
  std::vector<Eigen::Index> rows = moved_edges(V0, V1, edges);
  rows.erase(
      std::remove_if(rows.begin(), rows.end(), [&](Eigen::Index r) { return std::isnan(at_V0(r, 0)); }),
      rows.end());
  const std::size_t n = rows.size();
  std::vector<double> c(n), s(n);
  std::vector<int> ok(n);
  dihedral_vectors_of(V1, edges, rows.data(), n, c.data(), s.data(), ok.data());
  Eigen::Vector2d best(1, 0);
  for (std::size_t k = 0; k < n; ++k)
    if (ok[k]) keep_larger(best, difference(at_V0.row(rows[k]).transpose(), {c[k], s[k]}));
  return std::atan2(best(1), best(0)) * kDegrees;
}

Quadrature grid_quadrature(const Vertices& V, const std::vector<int>& vertices,
                           const Eigen::VectorXd& weights, int max_points) {
  const auto n = static_cast<Eigen::Index>(vertices.size());
  if (weights.size() != n) throw Error("grid quadrature: one weight per listed vertex is needed");
  if (max_points < 1) throw Error("grid quadrature: at least one point is needed");
  Quadrature q;
  if (n <= max_points) {
    for (Eigen::Index k = 0; k < n; ++k) q.at.push_back(static_cast<int>(k));
    q.weights = weights;
    return q;
  }
  Eigen::MatrixX3d P(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) {
    const int v = vertices[static_cast<std::size_t>(k)];
    if (v < 0 || v >= V.rows()) throw Error("grid quadrature: vertex " + std::to_string(v) + " out of range");
    P.row(k) = V.row(v);
  }
  const Eigen::RowVector3d lo = P.colwise().minCoeff();
  const double extent = (P.colwise().maxCoeff() - lo).maxCoeff();
  // Cell k of each vertex at cell size h (21 bits per axis: the sizes tried keep below 2^21 cells a side).
  const auto cells = [&](double h, std::vector<std::uint64_t>& key) {
    key.resize(static_cast<std::size_t>(n));
    std::unordered_map<std::uint64_t, int> index;
    for (Eigen::Index k = 0; k < n; ++k) {
      std::uint64_t c = 0;
      for (int a = 0; a < 3; ++a)
        c = (c << 21) | static_cast<std::uint64_t>(std::min(std::floor((P(k, a) - lo(a)) / h), 2097151.0));
      key[static_cast<std::size_t>(k)] = c;
      index.emplace(c, static_cast<int>(index.size()));
    }
    return index;
  };
  // The finest cell size whose occupied cells number at most max_points (bisection on h).
  std::vector<std::uint64_t> key;
  double fine = extent / 2097151.0, coarse = 2.0 * extent + 1e-12;
  for (int it = 0; it < 50 && coarse - fine > 1e-9 * coarse; ++it) {
    const double h = 0.5 * (fine + coarse);
    (static_cast<int>(cells(h, key).size()) <= max_points ? coarse : fine) = h;
  }
  const auto index = cells(coarse, key);
  const auto nc = index.size();
  std::vector<int> cell_of(static_cast<std::size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k)
    cell_of[static_cast<std::size_t>(k)] = index.at(key[static_cast<std::size_t>(k)]);
  Eigen::MatrixX3d centroid = Eigen::MatrixX3d::Zero(static_cast<Eigen::Index>(nc), 3);
  Eigen::VectorXd total = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(nc)), count = total;
  for (Eigen::Index k = 0; k < n; ++k) {
    const int c = cell_of[static_cast<std::size_t>(k)];
    centroid.row(c) += weights(k) * P.row(k);
    total(c) += weights(k);
    count(c) += 1.0;
  }
  for (Eigen::Index c = 0; c < centroid.rows(); ++c)  // a cell of zero weight: its plain centroid
    centroid.row(c) = total(c) > 0 ? Eigen::RowVector3d(centroid.row(c) / total(c))
                                   : Eigen::RowVector3d(Eigen::RowVector3d::Zero());
  for (Eigen::Index k = 0; k < n; ++k) {
    const int c = cell_of[static_cast<std::size_t>(k)];
    if (!(total(c) > 0)) centroid.row(c) += P.row(k) / count(c);
  }
  std::vector<int> best(nc, -1);
  std::vector<double> best_d(nc, std::numeric_limits<double>::infinity());
  for (Eigen::Index k = 0; k < n; ++k) {
    const int c = cell_of[static_cast<std::size_t>(k)];
    const double d = (P.row(k) - centroid.row(c)).squaredNorm();
    if (d < best_d[static_cast<std::size_t>(c)])
      best_d[static_cast<std::size_t>(c)] = d, best[static_cast<std::size_t>(c)] = static_cast<int>(k);
  }
  std::vector<std::pair<int, int>> chosen;  // (position, cell), by position
  for (std::size_t c = 0; c < nc; ++c) chosen.emplace_back(best[c], static_cast<int>(c));
  std::sort(chosen.begin(), chosen.end());
  q.weights.resize(static_cast<Eigen::Index>(nc));
  for (std::size_t i = 0; i < chosen.size(); ++i) {
    q.at.push_back(chosen[i].first);
    q.weights(static_cast<Eigen::Index>(i)) = total(chosen[i].second);
  }
  return q;
}

}  // namespace partface::mesh
