#include "partface/registration/nonrigid_icp.hpp"

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "partface/core/error.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"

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

std::vector<char> boundary_triangles(const mesh::Triangles& T, Eigen::Index num_vertices) {
  std::vector<std::pair<int, int>> edges;
  for (Eigen::Index f = 0; f < T.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = T(f, k), b = T(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(edges.begin(), edges.end());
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

mesh::Vertices transform(const Eigen::Matrix4d& T, const mesh::Vertices& V) {
  return ((V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval();
}

namespace {

// similarity_icp against a prepared surface.
SimilarityFit similarity_icp_on(const mesh::Vertices& moving, const mesh::ClosestPoints& surface,
                                const mesh::Triangles& tri, const mesh::Vertices& target_V,
                                const Eigen::MatrixXd& normals, const Eigen::Matrix4d& start, int iterations,
                                double keep, bool scale) {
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
    const auto closest = surface.closest(moved);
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
  const mesh::Triangles tri = scan_triangles(target);
  const mesh::ClosestPoints surface(target.V, tri);
  return similarity_icp_on(moving, surface, tri, target.V, triangle_normals(target.V, tri), start, iterations,
                           keep, scale);
}

SimilarityFit automatic_start(const mesh::Vertices& moving, const mesh::Mesh& scan) {
  if (moving.rows() < 3) throw Error("registration: fewer than 3 points to align");
  const mesh::Triangles tri = scan_triangles(scan);
  const mesh::ClosestPoints surface(scan.V, tri);
  const Eigen::MatrixXd normals = triangle_normals(scan.V, tri);
  // Both in mm: the pose is searched rigidly (a free scale lets a trimmed fit shrink onto the scan); the
  // face's own size is the non-rigid step's to find.
  const Eigen::RowVector3d cm = moving.colwise().mean(), cs = scan.V.colwise().mean();
  const double scale = 1.0;
  // A subsample of the points for the coarse fits (every k-th).
  const Eigen::Index step = std::max<Eigen::Index>(1, moving.rows() / 400);
  mesh::Vertices sub((moving.rows() + step - 1) / step, 3);
  for (Eigen::Index i = 0, k = 0; i < moving.rows(); i += step, ++k) sub.row(k) = moving.row(i);
  SimilarityFit best;
  best.rms = 1e300;
  for (int yaw = -90; yaw <= 90; yaw += 30)
    for (int pitch = -20; pitch <= 20; pitch += 20) {
      const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw * kPi / 180, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(pitch * kPi / 180, Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
      Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
      T.topLeftCorner<3, 3>() = scale * R;
      T.topRightCorner<3, 1>() = cs.transpose() - scale * R * cm.transpose();
      const auto fit = similarity_icp_on(sub, surface, tri, scan.V, normals, T, 12, 0.7, false);
      if (fit.rms < best.rms) best = fit;
    }
  return similarity_icp_on(moving, surface, tri, scan.V, normals, best.T, 30, 0.8, false);
}

NicpResult nonrigid_icp(const mesh::Mesh& source, const mesh::Mesh& scan, const NicpOptions& o) {
  const auto n = source.V.rows();
  if (n < 3) throw Error("registration: the template has fewer than 3 vertices");
  if (!o.active.empty() && static_cast<Eigen::Index>(o.active.size()) != n)
    throw Error("registration: the active flags are for another vertex count than the template");
  const mesh::Triangles tri = scan_triangles(scan);
  const mesh::ClosestPoints surface(scan.V, tri);
  const Eigen::MatrixXd scan_normals = triangle_normals(scan.V, tri);
  const std::vector<char> on_boundary = boundary_triangles(tri, scan.V.rows());
  const mesh::Triangles src_tri = mesh::triangulate(source.F, source.V);
  const mesh::Polygons src_faces = [&] {
    mesh::Polygons F;
    for (Eigen::Index f = 0; f < src_tri.rows(); ++f)
      F.push_back({src_tri(f, 0), src_tri(f, 1), src_tri(f, 2)});
    return F;
  }();
  // Edges of the template (each once).
  std::vector<std::pair<int, int>> edges;
  for (Eigen::Index f = 0; f < src_tri.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = src_tri(f, k), b = src_tri(f, (k + 1) % 3);
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  // Coordinates about the template's centroid (the affine blocks' translations stay small).
  const Eigen::RowVector3d centre = source.V.colwise().mean();
  const mesh::Vertices V0 = source.V.rowwise() - centre;
  const double cos_limit = std::cos(o.max_normal_angle_deg * kPi / 180.0);
  Eigen::MatrixXd X(4 * n, 3);  // the affine blocks, identity to start
  for (Eigen::Index i = 0; i < n; ++i) X.middleRows<4>(4 * i) << 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0;
  const auto deformed = [&] {
    mesh::Vertices V(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::RowVector4d v;
      v << V0.row(i), 1.0;
      V.row(i) = v * X.middleRows<4>(4 * i);
    }
    return V;
  };
  // The system is #V 4 square with the template's edge pattern, factored every iteration; the pattern (and
  // its fill-reducing order) is analysed once. (CHOLMOD's supernodal LLT measured about 5% faster per
  // iteration on the default template: the factorisation is not where the time goes.)
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analysed = false;
  NicpResult r;
  std::vector<char> matched(static_cast<std::size_t>(n), 0);
  std::vector<mesh::SurfacePoint> closest;
  const double g2 = o.gamma * o.gamma;
  for (const double alpha : o.stiffness) {
    mesh::Vertices V = deformed();
    for (int it = 0; it < o.max_iterations_per_step; ++it) {
      closest = surface.closest(V.rowwise() + centre);
      const mesh::Vertices U = mesh::interpolate(tri, scan.V, closest).rowwise() - centre;
      const mesh::Vertices N = mesh::vertex_normals(mesh::Mesh{V, src_faces});
      std::vector<Eigen::Triplet<double>> t;
      t.reserve(static_cast<std::size_t>(16 * n + 32 * static_cast<Eigen::Index>(edges.size())));
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(4 * n, 3);
      for (Eigen::Index i = 0; i < n; ++i) {
        const auto& c = closest[static_cast<std::size_t>(i)];
        bool keep = o.active.empty() || o.active[static_cast<std::size_t>(i)];
        keep = keep && c.distance <= o.max_distance;
        keep = keep && !(o.reject_boundary && on_boundary[static_cast<std::size_t>(c.triangle)]);
        keep = keep && N.row(i).dot(scan_normals.row(c.triangle)) >= cos_limit;
        matched[static_cast<std::size_t>(i)] = keep;
        const double w2 = keep ? 1.0 : 0.0;
        Eigen::Vector4d v;
        v << V0.row(i).transpose(), 1.0;
        // A faint pull towards the identity (1e-6) keeps a part without any correspondence determined.
        const Eigen::Matrix4d B = w2 * v * v.transpose() + 1e-6 * Eigen::Matrix4d::Identity();
        for (int a = 0; a < 4; ++a)
          for (int b = 0; b < 4; ++b) t.emplace_back(4 * i + a, 4 * i + b, B(a, b));
        rhs.middleRows<4>(4 * i) += w2 * v * U.row(i) + 1e-6 * Eigen::Matrix<double, 4, 3>::Identity();
      }
      const double a2 = alpha * alpha;
      for (const auto& [i, j] : edges)
        for (int a = 0; a < 4; ++a) {
          const double g = a2 * (a == 3 ? g2 : 1.0);
          t.emplace_back(4 * i + a, 4 * i + a, g);
          t.emplace_back(4 * j + a, 4 * j + a, g);
          t.emplace_back(4 * i + a, 4 * j + a, -g);
          t.emplace_back(4 * j + a, 4 * i + a, -g);
        }
      Eigen::SparseMatrix<double> A(4 * n, 4 * n);
      A.setFromTriplets(t.begin(), t.end());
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
  closest = surface.closest(r.V);
  r.distance.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) r.distance(i) = closest[static_cast<std::size_t>(i)].distance;
  r.matched = std::move(matched);
  return r;
}

}  // namespace partface::registration
