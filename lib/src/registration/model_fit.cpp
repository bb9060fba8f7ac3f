#include "partface/registration/model_fit.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>

#include "partface/core/error.hpp"
#include "partface/core/parallel.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/registration/nonrigid_icp.hpp"

namespace partface::registration {

ModelFit fit_model(const model::PartModel& m, const mesh::Mesh& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& o) {
  return fit_model(m, ScanSurface(scan), start, o);
}

ModelFit fit_model(const model::PartModel& m, const ScanSurface& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& o) {
  const auto n = m.reference.V.rows();
  if (!o.active.empty() && static_cast<Eigen::Index>(o.active.size()) != n)
    throw Error("registration: the active flags are for another vertex count than the model");
  const mesh::Triangles& tri = scan.triangles;
  const Eigen::MatrixXd& scan_normals = scan.normals;
  const std::vector<char>& on_boundary = scan.on_boundary;
  const double cos_limit = std::cos(o.max_normal_angle_deg * 3.14159265358979323846 / 180.0);
  // Each vertex's row in its own part's PCA domain (the composed face takes vertex v from part labels[v]).
  std::vector<int> row(static_cast<std::size_t>(n), -1);
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto& dom = m.parts[d].domain;
    for (std::size_t r = 0; r < dom.size(); ++r)
      if (m.mask.labels[static_cast<std::size_t>(dom[r])] == d)
        row[static_cast<std::size_t>(dom[r])] = static_cast<int>(r);
  }
  ModelFit fit;
  for (const auto& l : o.landmarks)
    if (l.vertices.empty() || l.vertices.size() != l.weights.size() ||
        std::any_of(l.vertices.begin(), l.vertices.end(), [&](int v) { return v < 0 || v >= n; }))
      throw Error("registration: a landmark needs template vertices and one weight per vertex");
  fit.pose = start;
  std::array<int, parts::kNumParts> count{};
  for (int d = 0; d < parts::kNumParts; ++d) {
    count[d] = o.every_eigenvector ? m.parts[d].num_components() : m.selected[d];
    fit.b[d] = Eigen::VectorXd::Zero(count[d]);
  }
  // Per part, the point-to-point Gram matrix sum_v B_v^T B_v over every active vertex of the part, once: an
  // iteration subtracts its rejected vertices' terms (few) instead of summing its kept ones (many).
  std::array<std::vector<int>, parts::kNumParts> part_active;
  std::array<Eigen::MatrixXd, parts::kNumParts> gram;
  for (Eigen::Index v = 0; v < n; ++v)
    if ((o.active.empty() || o.active[static_cast<std::size_t>(v)]) && row[static_cast<std::size_t>(v)] >= 0)
      part_active[static_cast<std::size_t>(m.mask.labels[static_cast<std::size_t>(v)])].push_back(
          static_cast<int>(v));
  for (int d = 0; d < parts::kNumParts; ++d) {
    const int k = count[d];
    Eigen::MatrixXd G(3 * static_cast<Eigen::Index>(part_active[d].size()), k);
    for (std::size_t q = 0; q < part_active[d].size(); ++q)
      G.middleRows<3>(3 * static_cast<Eigen::Index>(q)) =
          m.parts[d].basis.block(3 * row[static_cast<std::size_t>(part_active[d][q])], 0, 3, k);
    gram[d] = G.transpose() * G;
  }
  if (!(o.lambda > 0) || !(o.lambda_start >= o.lambda) || o.anneal_iterations < 0 || o.iterations < 0)
    throw Error("registration: the model fit needs 0 < lambda <= lambda_start and non-negative rounds");
  std::vector<char> kept_flag(static_cast<std::size_t>(n), 0);
  for (int it = 0; it <= o.iterations; ++it) {
    // Eq.: lambda_it = lambda_start (lambda / lambda_start)^(it / anneal), then lambda.
    const double lambda =
        it >= o.anneal_iterations
            ? o.lambda
            : o.lambda_start * std::pow(o.lambda / o.lambda_start,
                                        static_cast<double>(it) / std::max(1, o.anneal_iterations));
    fit.face = mapping::composite(m, model::part_positions(m, fit.b));
    fit.placed = transform(fit.pose, fit.face);
    if (it == o.iterations) break;
    const auto closest = scan.closest(fit.placed, o.active, o.threads);
    const mesh::Vertices U = mesh::interpolate(tri, scan.V, closest);
    const mesh::Vertices N = mesh::vertex_normals(mesh::Mesh{fit.placed, m.reference.F});
    std::vector<int> kept;
    std::fill(kept_flag.begin(), kept_flag.end(), 0);
    double sum = 0;
    int active = 0;
    for (Eigen::Index v = 0; v < n; ++v) {
      if (!o.active.empty() && !o.active[static_cast<std::size_t>(v)]) continue;
      ++active;
      const auto& c = closest[static_cast<std::size_t>(v)];
      if (c.distance > o.max_distance) continue;
      if (o.reject_boundary && on_boundary[static_cast<std::size_t>(c.triangle)]) continue;
      if (N.row(v).dot(scan_normals.row(c.triangle)) < cos_limit) continue;
      kept.push_back(static_cast<int>(v));
      kept_flag[static_cast<std::size_t>(v)] = 1;
      sum += c.distance * c.distance;
    }
    if (kept.size() < 10)
      throw Error(
          "registration: fewer than 10 of the template's face vertices found the scan: it holds too little "
          "of a "
          "face, or none");
    fit.rms = std::sqrt(sum / static_cast<double>(kept.size()));
    fit.matched = static_cast<double>(kept.size()) / std::max(1, active);
    // Point-to-plane with a little point-to-point (mu): the pairs may slide along the surface, so the fit
    // converges in a few rounds where point-to-point alone creeps (closest points pull only along the normal
    // at first); the shape's features, not the pairs, then decide where each vertex goes along the surface.
    constexpr double mu = 0.1;
    // The pose: one linearised rigid step (small rotation w about the pairs' centroid, translation t).
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    for (int v : kept) c += fit.placed.row(v);
    c /= static_cast<double>(kept.size());
    Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> Atb = Eigen::Matrix<double, 6, 1>::Zero();
    for (int v : kept) {
      const Eigen::Vector3d p = (fit.placed.row(v) - c).transpose();
      const Eigen::Vector3d nrm = scan_normals.row(closest[static_cast<std::size_t>(v)].triangle).transpose();
      const Eigen::Vector3d e = (U.row(v) - fit.placed.row(v)).transpose();
      Eigen::Matrix<double, 6, 1> j;
      j << p.cross(nrm), nrm;
      AtA += j * j.transpose();
      Atb += j * nrm.dot(e);
      Eigen::Matrix<double, 3, 6> J;
      J << 0, p(2), -p(1), 1, 0, 0, -p(2), 0, p(0), 0, 1, 0, p(1), -p(0), 0, 0, 0, 1;  // [-[p]x, I]
      AtA += mu * J.transpose() * J;
      Atb += mu * J.transpose() * e;
    }
    const double beta2 = o.landmark_weight * o.landmark_weight;
    for (const auto& l : o.landmarks) {
      Eigen::Vector3d at = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < l.vertices.size(); ++k)
        at += l.weights[k] * fit.placed.row(l.vertices[k]).transpose();
      const Eigen::Vector3d p = at - c.transpose();
      Eigen::Matrix<double, 3, 6> J;
      J << 0, p(2), -p(1), 1, 0, 0, -p(2), 0, p(0), 0, 1, 0, p(1), -p(0), 0, 0, 0, 1;  // [-[p]x, I]
      AtA += beta2 * J.transpose() * J;
      Atb += beta2 * J.transpose() * (l.target - at);
    }
    const Eigen::Matrix<double, 6, 1> x = AtA.ldlt().solve(Atb);
    const Eigen::Vector3d w = x.head<3>();
    Eigen::Matrix3d dR = Eigen::Matrix3d::Identity();
    if (w.norm() > 0) dR = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    step.topLeftCorner<3, 3>() = dR;
    step.topRightCorner<3, 1>() = c.transpose() - dR * c.transpose() + x.tail<3>();
    fit.pose = step * fit.pose;
    const Eigen::Matrix3d R = fit.pose.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = fit.pose.topRightCorner<3, 1>();
    // The shape: each part's weights from its kept vertices, targets and normals in the model's frame.
    // The parts are independent given the pose: solved on the threads, the largest (the mask) first.
    parallel_for(parts::kNumParts, o.threads, [&](int i) {
      const int d = (i + static_cast<int>(parts::Part::mask)) % parts::kNumParts;
      const auto& P_d = m.parts[d];
      const int k = count[d];
      if (k == 0) return;
      // The part's kept vertices stacked: G (3 rows each: point-to-point) and C (one row each: B_v^T n,
      // point-to-plane), so the normal equations are two dense products, mu G^T G + C^T C.
      std::vector<int> mine;
      for (int v : kept)
        if (m.mask.labels[static_cast<std::size_t>(v)] == d && row[static_cast<std::size_t>(v)] >= 0)
          mine.push_back(v);
      const auto rows = static_cast<Eigen::Index>(mine.size());
      Eigen::MatrixXd G(3 * rows, k), C(rows, k);
      Eigen::VectorXd g(3 * rows), c(rows);
      for (Eigen::Index q = 0; q < rows; ++q) {
        const int v = mine[static_cast<std::size_t>(q)];
        const Eigen::Index r = row[static_cast<std::size_t>(v)];
        const Eigen::Vector3d nm =
            R.transpose() * scan_normals.row(closest[static_cast<std::size_t>(v)].triangle).transpose();
        const Eigen::Vector3d e = R.transpose() * (U.row(v).transpose() - t) - P_d.mean.segment<3>(3 * r);
        G.middleRows<3>(3 * q) = P_d.basis.block(3 * r, 0, 3, k);
        g.segment<3>(3 * q) = e;
        C.row(q) = nm.transpose() * G.middleRows<3>(3 * q);
        c(q) = nm.dot(e);
      }
      // mu G^T G: the part's Gram less its rejected vertices' terms.
      Eigen::MatrixXd A = gram[d];
      for (int v : part_active[d])
        if (!kept_flag[static_cast<std::size_t>(v)]) {
          const auto Bv = P_d.basis.block(3 * row[static_cast<std::size_t>(v)], 0, 3, k);
          A.noalias() -= Bv.transpose() * Bv;
        }
      A *= mu;
      // + C^T C, the lower half (LDLT reads it); Eigen's blocking divides by zero on an empty product.
      if (rows > 0) A.selfadjointView<Eigen::Lower>().rankUpdate(C.transpose());
      Eigen::VectorXd rhs = mu * G.transpose() * g;
      rhs.noalias() += C.transpose() * c;
      for (const auto& l : o.landmarks) {
        const bool here = std::all_of(l.vertices.begin(), l.vertices.end(), [&](int v) {
          return m.mask.labels[static_cast<std::size_t>(v)] == d && row[static_cast<std::size_t>(v)] >= 0;
        });
        if (!here) continue;
        Eigen::MatrixXd Bl = Eigen::MatrixXd::Zero(3, k);
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (std::size_t q = 0; q < l.vertices.size(); ++q) {
          const Eigen::Index r = row[static_cast<std::size_t>(l.vertices[q])];
          Bl += l.weights[q] * P_d.basis.block(3 * r, 0, 3, k);
          mean += l.weights[q] * P_d.mean.segment<3>(3 * r);
        }
        const Eigen::Vector3d target = R.transpose() * (l.target - t);
        A.noalias() += beta2 * Bl.transpose() * Bl;
        rhs.noalias() += beta2 * Bl.transpose() * (target - mean);
      }
      for (int j = 0; j < k; ++j) A(j, j) += lambda / std::max(P_d.variance(j), 1e-12);
      fit.b[d] = A.ldlt().solve(rhs);
    });
  }
  double sum = 0;
  int components = 0;
  for (int d = 0; d < parts::kNumParts; ++d)
    for (Eigen::Index j = 0; j < fit.b[d].size(); ++j) {
      sum += fit.b[d](j) * fit.b[d](j) / std::max(m.parts[d].variance(j), 1e-12);
      ++components;
    }
  fit.shape_sd = components ? std::sqrt(sum / components) : 0.0;
  return fit;
}

}  // namespace partface::registration
