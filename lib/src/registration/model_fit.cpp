#include "partface/registration/model_fit.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "partface/core/error.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/registration/nonrigid_icp.hpp"

namespace partface::registration {

ModelFit fit_model(const model::PartModel& m, const mesh::Mesh& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& o) {
  const auto n = m.reference.V.rows();
  if (!o.active.empty() && static_cast<Eigen::Index>(o.active.size()) != n)
    throw Error("registration: the active flags are for another vertex count than the model");
  if (scan.num_vertices() < 3 || scan.F.empty()) throw Error("registration: the scan has no surface");
  const mesh::Triangles tri = mesh::triangulate(scan.F, scan.V);
  const mesh::ClosestPoints surface(scan.V, tri);
  const Eigen::MatrixXd scan_normals = triangle_normals(scan.V, tri);
  const std::vector<char> on_boundary = boundary_triangles(tri, scan.V.rows());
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
  fit.pose = start;
  for (int d = 0; d < parts::kNumParts; ++d) fit.b[d] = Eigen::VectorXd::Zero(m.selected[d]);
  for (int it = 0; it <= o.iterations; ++it) {
    fit.face = mapping::composite(m, model::part_positions(m, fit.b));
    fit.placed = transform(fit.pose, fit.face);
    if (it == o.iterations) break;
    const auto closest = surface.closest(fit.placed);
    const mesh::Vertices U = mesh::interpolate(tri, scan.V, closest);
    const mesh::Vertices N = mesh::vertex_normals(mesh::Mesh{fit.placed, m.reference.F});
    std::vector<int> kept;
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
      sum += c.distance * c.distance;
    }
    if (kept.size() < 10)
      throw Error("registration: the scan and the model do not overlap (fewer than 10 matches)");
    fit.rms = std::sqrt(sum / static_cast<double>(kept.size()));
    fit.matched = static_cast<double>(kept.size()) / std::max(1, active);
    // The pose: the composed face's kept vertices onto their targets.
    const mesh::Vertices P = mesh::gather(fit.face, kept), Q = mesh::gather(U, kept);
    const mesh::Rigid R = mesh::kabsch(P, Q);
    fit.pose.setIdentity();
    fit.pose.topLeftCorner<3, 3>() = R.R;
    fit.pose.topRightCorner<3, 1>() = R.t;
    // The shape: each part's weights from its kept vertices, the targets back in the model's frame.
    const mesh::Vertices Um = (Q.rowwise() - R.t.transpose()) * R.R;  // R^T (q - t), row-wise
    for (int d = 0; d < parts::kNumParts; ++d) {
      const auto& P_d = m.parts[d];
      const int k = m.selected[d];
      if (k == 0) continue;
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(k, k);
      Eigen::VectorXd rhs = Eigen::VectorXd::Zero(k);
      for (std::size_t q = 0; q < kept.size(); ++q) {
        const int v = kept[q];
        if (m.mask.labels[static_cast<std::size_t>(v)] != d) continue;
        const Eigen::Index r = row[static_cast<std::size_t>(v)];
        if (r < 0) continue;
        const auto B = P_d.basis.block(3 * r, 0, 3, k);
        A.noalias() += B.transpose() * B;
        rhs.noalias() +=
            B.transpose() * (Um.row(static_cast<Eigen::Index>(q)).transpose() - P_d.mean.segment<3>(3 * r));
      }
      for (int j = 0; j < k; ++j) A(j, j) += o.lambda / std::max(P_d.variance(j), 1e-12);
      fit.b[d] = A.ldlt().solve(rhs);
    }
  }
  return fit;
}

}  // namespace partface::registration
