#include "partface/annotate/transfer.hpp"

#include <Eigen/LU>
#include <cmath>
#include <map>

#include "partface/base/error.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/registration/nonrigid_icp.hpp"

namespace partface::annotate {
namespace {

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
  // Point-to-plane ICP with a scale (registration::similarity_icp), every correspondence kept.
  T = registration::similarity_icp(to.V, mesh::Mesh{from.V, from.F}, T, iterations, 1.0, true).T;
  std::vector<mesh::SurfacePoint> closest;
  closest = mesh::closest_surface_points(from.V, tri, registration::transform(T, to.V));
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
  const mesh::Vertices moved = registration::transform(T, to.V);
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
