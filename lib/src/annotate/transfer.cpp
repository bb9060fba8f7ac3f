#include "partface/annotate/transfer.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <map>

#include "partface/core/error.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::annotate {
namespace {

mesh::Vertices transform(const Eigen::Matrix4d& T, const mesh::Vertices& V) {
  return ((V * T.topLeftCorner<3, 3>().transpose()).rowwise() + T.topRightCorner<3, 1>().transpose()).eval();
}

double rms_size(const mesh::Vertices& V) {
  return std::sqrt((V.rowwise() - V.colwise().mean()).rowwise().squaredNorm().mean());
}

}  // namespace

TransferResult transfer_annotations(const mesh::Mesh& from, const std::vector<int>& from_labels,
                                    const measure::Landmarks& from_landmarks, const mesh::Mesh& to,
                                    int iterations) {
  if (static_cast<int>(from_labels.size()) != from.num_vertices())
    throw Error("transfer: the labels are for " + std::to_string(from_labels.size()) +
                " vertices, the mesh has " + std::to_string(from.num_vertices()));
  if (from_landmarks.vertex_count != from.num_vertices())
    throw Error("transfer: the landmarks are for another vertex count than the annotated mesh");
  if (to.num_vertices() < 3) throw Error("transfer: the new mesh has fewer than 3 vertices");
  const mesh::Triangles tri = mesh::triangulate(from.F, from.V);
  TransferResult r;
  // Start: centroids on each other, sizes matched.
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  const double s0 = rms_size(from.V) / rms_size(to.V);
  T.topLeftCorner<3, 3>() *= s0;
  T.topRightCorner<3, 1>() = from.V.colwise().mean().transpose() - s0 * to.V.colwise().mean().transpose();
  // Point-to-plane ICP with a scale: each round linearises sum_i ((x_i - q_i) . n_i)^2 over a small rotation
  // w, scale change sigma and translation t about the moved points' centroid c (x_i -> x_i + w x (x_i - c) +
  // sigma (x_i - c) + t), q_i the closest point on the annotated surface and n_i its triangle's normal. It
  // converges in a few rounds where point-to-point ICP slides for hundreds on a smooth face.
  Eigen::MatrixXd normals(tri.rows(), 3);
  for (Eigen::Index f = 0; f < tri.rows(); ++f) {
    const Eigen::Vector3d e0 = from.V.row(tri(f, 1)) - from.V.row(tri(f, 0)),
                          e1 = from.V.row(tri(f, 2)) - from.V.row(tri(f, 0));
    const Eigen::Vector3d n = e0.cross(e1);
    normals.row(f) =
        n.norm() > 0 ? Eigen::RowVector3d(n.normalized().transpose()) : Eigen::RowVector3d::Zero();
  }
  std::vector<mesh::SurfacePoint> closest;
  for (int it = 0; it < iterations; ++it) {
    const mesh::Vertices moved = transform(T, to.V);
    closest = mesh::closest_surface_points(from.V, tri, moved);
    const mesh::Vertices target = mesh::interpolate(tri, from.V, closest);
    const Eigen::RowVector3d c = moved.colwise().mean();
    Eigen::Matrix<double, 7, 7> AtA = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> Atb = Eigen::Matrix<double, 7, 1>::Zero();
    for (Eigen::Index i = 0; i < moved.rows(); ++i) {
      const Eigen::Vector3d n = normals.row(closest[static_cast<std::size_t>(i)].triangle).transpose();
      const Eigen::Vector3d p = (moved.row(i) - c).transpose();
      Eigen::Matrix<double, 7, 1> row;
      row << p.cross(n), p.dot(n), n;
      const double res = -(moved.row(i) - target.row(i)).dot(n.transpose());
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
    T = step * T;
    if (w.norm() < 1e-9 && std::abs(x(3)) < 1e-9 && x.tail<3>().norm() < 1e-7) break;
  }
  closest = mesh::closest_surface_points(from.V, tri, transform(T, to.V));
  double sum = 0;
  for (const auto& c : closest) sum += c.distance * c.distance;
  r.rms_mm = std::sqrt(sum / static_cast<double>(closest.size()));
  r.alignment = T;
  r.scale = std::cbrt(T.topLeftCorner<3, 3>().determinant());
  // Labels: the closest triangle's label where its corners agree, else its corner of largest weight.
  r.labels.resize(static_cast<std::size_t>(to.num_vertices()));
  int mixed = 0;
  for (std::size_t v = 0; v < closest.size(); ++v) {
    const auto& c = closest[v];
    int best = 0;
    c.bary.maxCoeff(&best);
    const int a = from_labels[static_cast<std::size_t>(tri(c.triangle, 0))],
              b = from_labels[static_cast<std::size_t>(tri(c.triangle, 1))],
              d = from_labels[static_cast<std::size_t>(tri(c.triangle, 2))];
    mixed += !(a == b && b == d);
    r.labels[v] = from_labels[static_cast<std::size_t>(tri(c.triangle, best))];
  }
  r.mixed_share = static_cast<double>(mixed) / static_cast<double>(to.num_vertices());
  // Landmarks: each vertex a landmark is made of goes to its closest point on the new surface (a triangle and
  // barycentric weights), so a landmark keeps its place between the new vertices, and a centroid (the pupil
  // over the eye opening's rim) stays the centroid of the same rim.
  const mesh::Vertices moved = transform(T, to.V);
  const mesh::Triangles to_tri = mesh::triangulate(to.F, moved);
  r.landmarks.vertex_count = to.num_vertices();
  r.landmarks.topology = mesh::topology_fingerprint(to.F);
  for (const auto& l : from_landmarks.items) {
    mesh::Vertices members(static_cast<Eigen::Index>(l.vertices.size()), 3);
    for (std::size_t k = 0; k < l.vertices.size(); ++k)
      members.row(static_cast<Eigen::Index>(k)) = from.V.row(l.vertices[k]);
    const auto at = mesh::closest_surface_points(moved, to_tri, members);
    std::map<int, double> weight;
    for (std::size_t k = 0; k < at.size(); ++k) {
      const double wk = l.weights.empty() ? 1.0 / static_cast<double>(l.vertices.size()) : l.weights[k];
      for (int c = 0; c < 3; ++c) weight[to_tri(at[k].triangle, c)] += wk * at[k].bary(c);
    }
    measure::Landmark out{l.name, {}, "transferred from the annotated template", {}};
    for (const auto& [v, w] : weight)
      if (w > 1e-12) {
        out.vertices.push_back(v);
        out.weights.push_back(w);
      }
    double sum = 0;
    for (double w : out.weights) sum += w;
    for (double& w : out.weights) w /= sum;
    r.landmarks.items.push_back(std::move(out));
    r.landmark_mm.push_back(
        (r.landmarks.position(moved, l.name) - from_landmarks.position(from.V, l.name)).norm());
  }
  return r;
}

}  // namespace partface::annotate
