#include "partface/registration/nonrigid_icp.hpp"

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/numerics/sparse_order.hpp"

namespace partface::registration {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

Eigen::MatrixXd triangle_normals(const mesh::Vertices& V, const mesh::Triangles& T) {
  Eigen::MatrixXd N(T.rows(), 3);
  for (Eigen::Index f = 0; f < T.rows(); ++f) {
    const Eigen::Vector3d n =
        (V.row(T(f, 1)) - V.row(T(f, 0))).transpose().cross((V.row(T(f, 2)) - V.row(T(f, 0))).transpose());
    N.row(f) = n.norm() > 0 ? Eigen::RowVector3d(n.normalized().transpose()) : Eigen::RowVector3d::Zero();
  }
  return N;
}

namespace {

// Every triangle's three edges as (smaller, larger) vertex pairs, sorted: an edge of two triangles twice, a
// boundary edge once.
std::vector<std::pair<int, int>> triangle_edges(const mesh::Triangles& T) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(static_cast<std::size_t>(3 * T.rows()));
  for (Eigen::Index f = 0; f < T.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = T(f, k), b = T(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(edges.begin(), edges.end());
  return edges;
}

}  // namespace

std::vector<char> boundary_triangles(const mesh::Triangles& T, Eigen::Index num_vertices) {
  const std::vector<std::pair<int, int>> edges = triangle_edges(T);
  std::vector<char> on(static_cast<std::size_t>(num_vertices), 0);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i == 1)
      on[static_cast<std::size_t>(edges[i].first)] = on[static_cast<std::size_t>(edges[i].second)] = 1;
    i = j;
  }
  std::vector<char> out(static_cast<std::size_t>(T.rows()), 0);
  for (Eigen::Index f = 0; f < T.rows(); ++f)
    out[static_cast<std::size_t>(f)] = on[static_cast<std::size_t>(T(f, 0))] ||
                                       on[static_cast<std::size_t>(T(f, 1))] ||
                                       on[static_cast<std::size_t>(T(f, 2))];
  return out;
}

namespace {

mesh::Triangles scan_triangles(const mesh::Mesh& scan) {
  if (scan.num_vertices() < 3 || scan.F.empty()) throw Error("registration: the scan has no surface");
  return mesh::triangulate(scan.F, scan.V);
}

}  // namespace

ScanSurface::ScanSurface(const mesh::Mesh& scan)
    : V(scan.V),
      triangles(scan_triangles(scan)),
      normals(triangle_normals(scan.V, triangles)),
      on_boundary(boundary_triangles(triangles, scan.V.rows())),
      tree(std::make_shared<const mesh::ClosestPoints>(scan.V, triangles)) {}

std::vector<mesh::SurfacePoint> ScanSurface::closest(const mesh::Vertices& points,
                                                     const std::vector<char>& which, int threads,
                                                     const std::vector<mesh::SurfacePoint>& hints) const {
  if (which.empty()) return tree->closest(points, hints, threads);
  std::vector<int> rows;
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    if (which[static_cast<std::size_t>(i)]) rows.push_back(static_cast<int>(i));
  std::vector<mesh::SurfacePoint> some_hints;
  if (!hints.empty()) {
    if (hints.size() != static_cast<std::size_t>(points.rows()))
      throw Error("closest points: the hints are for another point count");
    for (int r : rows) some_hints.push_back(hints[static_cast<std::size_t>(r)]);
  }
  const auto some = tree->closest(mesh::gather(points, rows), some_hints, threads);
  mesh::SurfacePoint none;
  none.triangle = 0;
  none.bary << 1, 0, 0;
  none.distance = std::numeric_limits<double>::infinity();
  std::vector<mesh::SurfacePoint> out(static_cast<std::size_t>(points.rows()), none);
  for (std::size_t k = 0; k < rows.size(); ++k) out[static_cast<std::size_t>(rows[k])] = some[k];
  return out;
}

void ScanSurface::flip() {
  normals = -normals;
}

mesh::Vertices transform(const Eigen::Matrix4d& T, const mesh::Vertices& V) {
  return ((V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval();
}

mesh::Vertices inverse_rigid_transform(const Eigen::Matrix4d& T, const mesh::Vertices& V) {
  return ((V.rowwise() - T.topRightCorner<3, 1>().transpose()) * T.topLeftCorner<3, 3>()).eval();
}

namespace {

// similarity_icp against a prepared surface.
SimilarityFit similarity_icp_on(const mesh::Vertices& moving, const ScanSurface& target,
                                const Eigen::Matrix4d& start, int iterations, double keep, bool scale,
                                int threads = 1) {
  const mesh::Triangles& tri = target.triangles;
  const mesh::Vertices& target_V = target.V;
  const Eigen::MatrixXd& normals = target.normals;
  // Point-to-plane ICP with a scale: each round linearises sum_i ((x_i - q_i) . n_i)^2 over a small rotation
  // w, scale change sigma and translation t about the moved points' centroid c (x_i -> x_i + w x (x_i - c) +
  // sigma (x_i - c) + t), q_i the closest point on the target and n_i its triangle's normal. It converges in
  // a few rounds where point-to-point ICP slides for hundreds on a smooth face.
  SimilarityFit fit;
  fit.T = start;
  const auto n = static_cast<std::size_t>(moving.rows());
  std::vector<std::size_t> order(n);
  for (int it = 0; it <= iterations; ++it) {
    const mesh::Vertices moved = transform(fit.T, moving);
    const auto closest = target.tree->closest(moved, threads);
    const mesh::Vertices target = mesh::interpolate(tri, target_V, closest);
    // The kept share: the nearest correspondences.
    std::iota(order.begin(), order.end(), std::size_t{0});
    const auto kept =
        std::max<std::size_t>(3, static_cast<std::size_t>(std::ceil(keep * static_cast<double>(n))));
    if (kept < n)
      std::nth_element(
          order.begin(), order.begin() + static_cast<std::ptrdiff_t>(kept - 1), order.end(),
          [&](std::size_t a, std::size_t b) { return closest[a].distance < closest[b].distance; });
    const std::size_t m = std::min(kept, n);
    double sum = 0;
    for (std::size_t k = 0; k < m; ++k) sum += closest[order[k]].distance * closest[order[k]].distance;
    fit.rms = std::sqrt(sum / static_cast<double>(m));
    if (it == iterations) break;
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    for (std::size_t k = 0; k < m; ++k) c += moved.row(static_cast<Eigen::Index>(order[k]));
    c /= static_cast<double>(m);
    Eigen::Matrix<double, 7, 7> AtA = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> Atb = Eigen::Matrix<double, 7, 1>::Zero();
    for (std::size_t k = 0; k < m; ++k) {
      const auto i = static_cast<Eigen::Index>(order[k]);
      const Eigen::Vector3d nrm = normals.row(closest[order[k]].triangle).transpose();
      const Eigen::Vector3d p = (moved.row(i) - c).transpose();
      Eigen::Matrix<double, 7, 1> row;
      row << p.cross(nrm), scale ? p.dot(nrm) : 0.0, nrm;
      const double res = -(moved.row(i) - target.row(i)).dot(nrm.transpose());
      AtA += row * row.transpose();
      Atb += row * res;
    }
    AtA.diagonal().array() += 1e-9 * AtA.diagonal().maxCoeff();
    const Eigen::Matrix<double, 7, 1> x = AtA.ldlt().solve(Atb);
    const Eigen::Vector3d w = x.head<3>();
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (w.norm() > 0) R = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    step.topLeftCorner<3, 3>() = (1 + x(3)) * R;
    step.topRightCorner<3, 1>() = c.transpose() - step.topLeftCorner<3, 3>() * c.transpose() + x.tail<3>();
    fit.T = step * fit.T;
    if (w.norm() < 1e-9 && std::abs(x(3)) < 1e-9 && x.tail<3>().norm() < 1e-7) {
      // Converged: the rms above is the fit's.
      break;
    }
  }
  return fit;
}

}  // namespace

SimilarityFit similarity_icp(const mesh::Vertices& moving, const mesh::Mesh& target,
                             const Eigen::Matrix4d& start, int iterations, double keep, bool scale) {
  if (moving.rows() < 3) throw Error("registration: fewer than 3 points to align");
  return similarity_icp_on(moving, ScanSurface(target), start, iterations, keep, scale);
}

SimilarityFit automatic_start(const mesh::Vertices& moving, const mesh::Mesh& scan, int threads) {
  return automatic_start(moving, ScanSurface(scan), threads);
}

SimilarityFit automatic_start(const mesh::Vertices& moving, const ScanSurface& scan, int threads) {
  if (moving.rows() < 3) throw Error("registration: fewer than 3 points to align");
  // Both in mm: the pose is searched rigidly (a free scale lets a trimmed fit shrink onto the scan); the
  // face's own size is the non-rigid step's to find.
  const Eigen::RowVector3d cm = moving.colwise().mean(), cs = scan.V.colwise().mean();
  const double scale = 1.0;
  // A subsample of the points for the coarse fits (every k-th).
  const Eigen::Index step = std::max<Eigen::Index>(1, moving.rows() / 300);
  mesh::Vertices sub((moving.rows() + step - 1) / step, 3);
  for (Eigen::Index i = 0, k = 0; i < moving.rows(); i += step, ++k) sub.row(k) = moving.row(i);
  std::vector<Eigen::Matrix4d> starts;
  for (int yaw = -90; yaw <= 90; yaw += 30)
    for (int pitch = -20; pitch <= 20; pitch += 20)
      for (int roll = -20; roll <= 20; roll += 20) {
        const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw * kPi / 180, Eigen::Vector3d::UnitY()) *
                                   Eigen::AngleAxisd(pitch * kPi / 180, Eigen::Vector3d::UnitX()) *
                                   Eigen::AngleAxisd(roll * kPi / 180, Eigen::Vector3d::UnitZ()))
                                      .toRotationMatrix();
        Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
        T.topLeftCorner<3, 3>() = scale * R;
        T.topRightCorner<3, 1>() = cs.transpose() - scale * R * cm.transpose();
        starts.push_back(T);
      }
  std::vector<SimilarityFit> fits(starts.size());
  parallel_for(static_cast<int>(starts.size()), threads, [&](int k) {
    fits[static_cast<std::size_t>(k)] =
        similarity_icp_on(sub, scan, starts[static_cast<std::size_t>(k)], 10, 0.7, false);
  });
  SimilarityFit best;
  best.rms = 1e300;
  for (const auto& fit : fits)
    if (fit.rms < best.rms) best = fit;
  return similarity_icp_on(moving, scan, best.T, 30, 0.8, false, threads);
}

NicpResult nonrigid_icp(const mesh::Mesh& source, const mesh::Mesh& scan, const NicpOptions& o) {
  return nonrigid_icp(source, ScanSurface(scan), o);
}

NicpResult nonrigid_icp(const mesh::Mesh& source, const ScanSurface& scan, const NicpOptions& o) {
  const auto n = source.V.rows();
  if (n < 3) throw Error("registration: the template has fewer than 3 vertices");
  if (!o.active.empty() && static_cast<Eigen::Index>(o.active.size()) != n)
    throw Error("registration: the active flags are for another vertex count than the template");
  const mesh::Triangles& tri = scan.triangles;
  const mesh::ClosestPoints& surface = *scan.tree;
  const Eigen::MatrixXd& scan_normals = scan.normals;
  const std::vector<char>& on_boundary = scan.on_boundary;
  const mesh::Triangles src_tri = mesh::triangulate(source.F, source.V);
  const mesh::Polygons src_faces = [&] {
    mesh::Polygons F;
    for (Eigen::Index f = 0; f < src_tri.rows(); ++f)
      F.push_back({src_tri(f, 0), src_tri(f, 1), src_tri(f, 2)});
    return F;
  }();
  // Edges of the template (each once).
  std::vector<std::pair<int, int>> edges = triangle_edges(src_tri);
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  // Coordinates about the template's centroid (the affine blocks' translations stay small).
  const Eigen::RowVector3d centre = source.V.colwise().mean();
  const mesh::Vertices V0 = source.V.rowwise() - centre;
  const double cos_limit = std::cos(o.max_normal_angle_deg * kPi / 180.0);
  // The unknowns: the vertices within free_rings edges of an active one (all without active flags); the
  // others keep their place (identity blocks), which the stiffness term meets as a fixed boundary, so the
  // template outside the scan's reach stays as it came (the model's prior) and the system is the face's size.
  std::vector<int> unknown(static_cast<std::size_t>(n), -1);
  {
    std::vector<int> seeds;
    for (Eigen::Index i = 0; i < n; ++i)
      if (o.active.empty() || o.active[static_cast<std::size_t>(i)]) seeds.push_back(static_cast<int>(i));
    const auto hops = mesh::hop_distance(mesh::vertex_adjacency(src_faces, static_cast<int>(n)), seeds,
                                         std::max(0, o.free_rings));
    int count = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      if (hops[static_cast<std::size_t>(i)] >= 0) unknown[static_cast<std::size_t>(i)] = count++;
    if (count == 0) throw Error("registration: no template vertex seeks a correspondence");
  }
  const Eigen::Index nu = *std::max_element(unknown.begin(), unknown.end()) + 1;
  const auto u_of = [&](Eigen::Index i) {
    return static_cast<Eigen::Index>(unknown[static_cast<std::size_t>(i)]);
  };
  const Eigen::Matrix<double, 4, 3> I43 = Eigen::Matrix<double, 4, 3>::Identity();
  Eigen::MatrixXd X(4 * nu, 3);  // the free vertices' affine blocks, identity to start
  for (Eigen::Index u = 0; u < nu; ++u) X.middleRows<4>(4 * u) = I43;
  const auto deformed = [&] {
    mesh::Vertices V = V0;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (u_of(i) < 0) continue;
      Eigen::RowVector4d v;
      v << V0.row(i), 1.0;
      V.row(i) = v * X.middleRows<4>(4 * u_of(i));
    }
    return V;
  };
  for (const auto& l : o.landmarks) {
    if (l.vertices.empty() || l.vertices.size() != l.weights.size())
      throw Error("registration: a landmark needs one weight per vertex");
    for (int v : l.vertices)
      if (v < 0 || v >= n) throw Error("registration: a landmark vertex is outside the template");
  }
  // The stiffness term (alpha = 1): the same at every iteration, scaled by alpha^2; an edge to a fixed
  // vertex pulls its free end towards the identity (K_rhs). The data and landmark terms change per
  // iteration; their pattern (each free vertex's 4 by 4 block, the blocks a landmark couples) does not, so
  // the system's pattern and its fill-reducing order are analysed once. (CHOLMOD's supernodal LLT measured
  // about 5% faster per iteration on the default template, with Debian's reference BLAS; METIS' nested
  // dissection rather than the default minimum degree: 0.19 against 0.32 s per factorisation there.)
  Eigen::SparseMatrix<double> K(4 * nu, 4 * nu);
  Eigen::MatrixXd K_rhs = Eigen::MatrixXd::Zero(4 * nu, 3);
  {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(16 * edges.size());
    for (const auto& [i, j] : edges) {
      const Eigen::Index ui = u_of(i), uj = u_of(j);
      if (ui < 0 && uj < 0) continue;
      for (int a = 0; a < 4; ++a) {
        const double g = a == 3 ? o.gamma * o.gamma : 1.0;
        if (ui >= 0) t.emplace_back(4 * ui + a, 4 * ui + a, g);
        if (uj >= 0) t.emplace_back(4 * uj + a, 4 * uj + a, g);
        if (ui >= 0 && uj >= 0) {
          t.emplace_back(4 * ui + a, 4 * uj + a, -g);
          t.emplace_back(4 * uj + a, 4 * ui + a, -g);
        } else {
          K_rhs.row(4 * (ui >= 0 ? ui : uj) + a) += g * I43.row(a);
        }
      }
    }
    K.setFromTriplets(t.begin(), t.end());
  }
  const auto homogeneous = [&](Eigen::Index i) {
    Eigen::Vector4d v;
    v << V0.row(i).transpose(), 1.0;
    return v;
  };
  // Landmarks whose every vertex is free (a landmark on a fixed part helped the start only).
  std::vector<const NicpOptions::Landmark*> landmarks;
  for (const auto& l : o.landmarks)
    if (std::all_of(l.vertices.begin(), l.vertices.end(), [&](int v) { return u_of(v) >= 0; }))
      landmarks.push_back(&l);
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, numerics::NestedDissectionOrdering> solver;
  bool analysed = false;
  NicpResult r;
  std::vector<char> matched(static_cast<std::size_t>(n), 0);
  std::vector<mesh::SurfacePoint> closest;
  mesh::Mesh current{V0, src_faces};  // the deformed template, for its normals
  std::vector<Eigen::Triplet<double>> t;
  const double alpha0 = o.stiffness.empty() ? 1.0 : o.stiffness.front();
  for (const double alpha : o.stiffness) {
    mesh::Vertices V = deformed();
    const double beta2 = std::pow(o.landmark_weight * alpha / alpha0, 2);
    for (int it = 0; it < o.max_iterations_per_step; ++it) {
      closest = scan.closest(V.rowwise() + centre, o.active, o.threads);
      const mesh::Vertices U = mesh::interpolate(tri, scan.V, closest).rowwise() - centre;
      current.V = V;
      const mesh::Vertices N = mesh::vertex_normals(current);
      t.clear();
      t.reserve(static_cast<std::size_t>(16 * nu));
      Eigen::MatrixXd rhs = alpha * alpha * K_rhs;
      for (Eigen::Index i = 0; i < n; ++i) {
        const Eigen::Index u = u_of(i);
        if (u < 0) continue;
        const auto& c = closest[static_cast<std::size_t>(i)];
        bool keep = o.active.empty() || o.active[static_cast<std::size_t>(i)];
        keep = keep && c.distance <= o.max_distance;
        keep = keep && !(o.reject_boundary && on_boundary[static_cast<std::size_t>(c.triangle)]);
        keep = keep && N.row(i).dot(scan_normals.row(c.triangle)) >= cos_limit;
        matched[static_cast<std::size_t>(i)] = keep;
        const double w2 = keep ? 1.0 : 0.0;
        const Eigen::Vector4d v = homogeneous(i);
        // A faint pull towards the identity (1e-6) keeps a region without any correspondence determined.
        const Eigen::Matrix4d B = w2 * v * v.transpose() + 1e-6 * Eigen::Matrix4d::Identity();
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) t.emplace_back(4 * u + a, 4 * u + b, B(a, b));
        rhs.middleRows<4>(4 * u) += w2 * v * U.row(i) + 1e-6 * I43;
      }
      for (const auto* l : landmarks) {
        const Eigen::RowVector3d target = l->target.transpose() - centre;
        for (std::size_t p = 0; p < l->vertices.size(); ++p) {
          const Eigen::Vector4d vp = l->weights[p] * homogeneous(l->vertices[p]);
          const Eigen::Index up = u_of(l->vertices[p]);
          rhs.middleRows<4>(4 * up) += beta2 * vp * target;
          for (std::size_t q = 0; q < l->vertices.size(); ++q) {
            const Eigen::Matrix4d B = beta2 * vp * (l->weights[q] * homogeneous(l->vertices[q])).transpose();
            const Eigen::Index uq = u_of(l->vertices[q]);
            for (int a = 0; a < 4; ++a)
              for (int b = 0; b < 4; ++b) t.emplace_back(4 * up + a, 4 * uq + b, B(a, b));
          }
        }
      }
      Eigen::SparseMatrix<double> D(4 * nu, 4 * nu);
      D.setFromTriplets(t.begin(), t.end());
      const Eigen::SparseMatrix<double> A = alpha * alpha * K + D;
      if (!analysed) {
        solver.analyzePattern(A);
        analysed = true;
      }
      solver.factorize(A);
      if (solver.info() != Eigen::Success)
        throw Error("registration: the non-rigid ICP system could not be factored (too few correspondences)");
      X = solver.solve(rhs);
      if (solver.info() != Eigen::Success) throw Error("registration: the non-rigid ICP solve failed");
      ++r.iterations;
      // Next stiffness once the template stops moving (Amberg et al.: until ||X - X_prev|| is small).
      const mesh::Vertices next = deformed();
      const double moved = (next - V).rowwise().norm().maxCoeff();
      V = next;
      if (moved < o.tolerance) break;
    }
  }
  r.V = deformed().rowwise() + centre;
  closest = surface.closest(r.V, o.threads);
  r.distance.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) r.distance(i) = closest[static_cast<std::size_t>(i)].distance;
  r.matched = std::move(matched);
  return r;
}

}  // namespace partface::registration
