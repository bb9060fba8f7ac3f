#include "partface/mesh/surface.hpp"

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <iterator>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::mesh {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SM = CGAL::Surface_mesh<K::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

SM to_surface_mesh(const Vertices& V, const Triangles& triangles) {
  SM sm;
  std::vector<SM::Vertex_index> vi;
  vi.reserve(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    vi.push_back(sm.add_vertex(K::Point_3(V(v, 0), V(v, 1), V(v, 2))));
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    const auto at = [&](int k) { return vi[static_cast<std::size_t>(triangles(f, k))]; };
    if (sm.add_face(at(0), at(1), at(2)) == SM::null_face())
      throw Error("surface: triangle " + std::to_string(f) + " is non-manifold (CGAL cannot take it)");
  }
  return sm;
}

}  // namespace

Mesh isotropic_remesh(const Mesh& m, double edge_mm, int iterations) {
  if (!(edge_mm > 0)) throw Error("remesh: the edge length must be positive");
  if (m.F.empty()) throw Error("remesh: the mesh has no polygon");
  SM sm = to_surface_mesh(m.V, triangulate(m.F, m.V));
  // The border (the neck, the eye and mouth openings) is kept as it is: its edges are split to the target
  // length, then held fixed, so an opening keeps its shape (its original vertices stay where they are).
  std::vector<SM::Edge_index> border;
  const auto collect_border = [&] {
    border.clear();
    PMP::border_halfedges(faces(sm), sm, boost::make_function_output_iterator([&](SM::Halfedge_index h) {
                            border.push_back(sm.edge(h));
                          }));
  };
  collect_border();
  PMP::split_long_edges(border, edge_mm, sm);
  collect_border();
  auto constrained = sm.add_property_map<SM::Edge_index, bool>("e:partface_border", false).first;
  for (const auto e : border) constrained[e] = true;
  PMP::isotropic_remeshing(faces(sm), edge_mm, sm,
                           CGAL::parameters::number_of_iterations(static_cast<unsigned>(iterations))
                               .edge_is_constrained_map(constrained)
                               .protect_constraints(true));
  sm.collect_garbage();
  Mesh out;
  out.V.resize(static_cast<Eigen::Index>(sm.number_of_vertices()), 3);
  for (const auto v : sm.vertices()) {
    const auto& p = sm.point(v);
    out.V.row(static_cast<Eigen::Index>(v.idx())) << p.x(), p.y(), p.z();
  }
  for (const auto f : sm.faces()) {
    Polygon poly;
    for (const auto v : CGAL::vertices_around_face(sm.halfedge(f), sm))
      poly.push_back(static_cast<int>(v.idx()));
    out.F.push_back(std::move(poly));
  }
  return out;
}

struct ClosestPoints::Tree {
  using Primitive = CGAL::AABB_face_graph_triangle_primitive<SM>;
  using AabbTree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
  SM sm;
  AabbTree tree;
  explicit Tree(SM m) : sm(std::move(m)), tree(faces(sm).first, faces(sm).second, sm) {
    tree.accelerate_distance_queries();
    // Both trees are built on the first query: make it here, so that later queries only read them.
    if (!tree.empty()) tree.closest_point(K::Point_3(0, 0, 0));
  }
};

ClosestPoints::ClosestPoints(const Vertices& V, const Triangles& triangles)
    : tree_(std::make_unique<Tree>(to_surface_mesh(V, triangles))), V_(V), triangles_(triangles) {}

ClosestPoints::~ClosestPoints() = default;

std::vector<SurfacePoint> ClosestPoints::closest(const Vertices& points, int threads) const {
  return closest(points, {}, threads);
}

std::vector<SurfacePoint> ClosestPoints::closest(const Vertices& points,
                                                 const std::vector<SurfacePoint>& hints, int threads) const {
  if (!hints.empty() && hints.size() != static_cast<std::size_t>(points.rows()))
    throw Error("closest points: " + std::to_string(hints.size()) + " hints for " +
                std::to_string(points.rows()) + " points");
  std::vector<SurfacePoint> out(static_cast<std::size_t>(points.rows()));
  constexpr Eigen::Index kBlock = 512;
  const auto blocks = static_cast<int>((points.rows() + kBlock - 1) / kBlock);
  const auto num_triangles = static_cast<int>(triangles_.rows());
  parallel_for(blocks, threads, [&](int block) {
    for (Eigen::Index i = block * kBlock; i < std::min(points.rows(), (block + 1) * kBlock); ++i) {
      const K::Point_3 q(points(i, 0), points(i, 1), points(i, 2));
      const int h = hints.empty() ? -1 : hints[static_cast<std::size_t>(i)].triangle;
      const auto hit = [&] {
        if (h < 0 || h >= num_triangles) return tree_->tree.closest_point_and_primitive(q);
        const Eigen::Vector3d& w = hints[static_cast<std::size_t>(i)].bary;
        const Eigen::RowVector3d at = w(0) * V_.row(triangles_(h, 0)) + w(1) * V_.row(triangles_(h, 1)) +
                                      w(2) * V_.row(triangles_(h, 2));
        const Tree::AabbTree::Point_and_primitive_id start(K::Point_3(at(0), at(1), at(2)),
                                                           SM::Face_index(static_cast<SM::size_type>(h)));
        return tree_->tree.closest_point_and_primitive(q, start);
      }();
      const int f = static_cast<int>(hit.second.idx());  // faces were added in order: the triangle index
      const Eigen::Vector3d a = V_.row(triangles_(f, 0)).transpose(),
                            b = V_.row(triangles_(f, 1)).transpose(),
                            c = V_.row(triangles_(f, 2)).transpose();
      const Eigen::Vector3d p(hit.first.x(), hit.first.y(), hit.first.z());
      // Barycentric coordinates of p in (a, b, c) by the normal equations of p - a = u (b - a) + v (c - a).
      const Eigen::Vector3d e0 = b - a, e1 = c - a, d = p - a;
      const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), det = d00 * d11 - d01 * d01;
      Eigen::Vector3d bary(1, 0, 0);
      if (det > 0) {
        const double u = (d11 * e0.dot(d) - d01 * e1.dot(d)) / det,
                     v = (d00 * e1.dot(d) - d01 * e0.dot(d)) / det;
        bary << 1 - u - v, u, v;
      }
      auto& s = out[static_cast<std::size_t>(i)];
      s.triangle = f;
      s.bary = bary;
      s.distance = (p - points.row(i).transpose()).norm();
    }
  });
  return out;
}

std::vector<SurfacePoint> closest_surface_points(const Vertices& V, const Triangles& triangles,
                                                 const Vertices& points) {
  return ClosestPoints(V, triangles).closest(points);
}

Eigen::MatrixXd interpolate(const Triangles& triangles, const Eigen::MatrixXd& field,
                            const std::vector<SurfacePoint>& at) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(at.size()), field.cols());
  for (std::size_t i = 0; i < at.size(); ++i) {
    const Eigen::Index f = at[i].triangle;
    out.row(static_cast<Eigen::Index>(i)) = at[i].bary(0) * field.row(triangles(f, 0)) +
                                            at[i].bary(1) * field.row(triangles(f, 1)) +
                                            at[i].bary(2) * field.row(triangles(f, 2));
  }
  return out;
}

}  // namespace partface::mesh
