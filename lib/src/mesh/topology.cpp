#include "partface/mesh/topology.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <queue>
#include <sstream>

#include "partface/base/error.hpp"

namespace partface::mesh {
namespace {

void sort_unique(Adjacency& adj) {
  for (auto& n : adj) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
}

std::string polygon_text(const Polygon& p) {
  std::ostringstream ss;
  ss << "(";
  for (std::size_t i = 0; i < p.size(); ++i) ss << (i ? " " : "") << p[i];
  ss << ")";
  return ss.str();
}

}  // namespace

Adjacency vertex_adjacency(const Polygons& F, int num_vertices) {
  Adjacency adj(static_cast<std::size_t>(num_vertices));
  for (const auto& p : F) {
    const std::size_t n = p.size();
    for (std::size_t k = 0; k < n; ++k) {
      const int a = p[k], b = p[(k + 1) % n];
      adj[a].push_back(b);
      adj[b].push_back(a);
    }
  }
  sort_unique(adj);
  return adj;
}

Adjacency polygon_adjacency(const Polygons& F, int num_vertices) {
  Adjacency adj(static_cast<std::size_t>(num_vertices));
  for (const auto& p : F) {
    for (int a : p)
      for (int b : p)
        if (a != b) adj[a].push_back(b);
  }
  sort_unique(adj);
  return adj;
}

std::vector<int> hop_distance(const Adjacency& adj, const std::vector<int>& seeds, int max_hops) {
  std::vector<int> dist(adj.size(), -1);
  std::queue<int> q;
  for (int s : seeds) {
    if (dist[s] != 0) {
      dist[s] = 0;
      q.push(s);
    }
  }
  while (!q.empty()) {
    const int v = q.front();
    q.pop();
    if (max_hops >= 0 && dist[v] >= max_hops) continue;
    for (int w : adj[v]) {
      if (dist[w] < 0) {
        dist[w] = dist[v] + 1;
        q.push(w);
      }
    }
  }
  return dist;
}

std::vector<double> edge_path_distance(const Vertices& V, const Adjacency& adj, const std::vector<int>& seeds,
                                       const std::vector<char>* allowed) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(adj.size(), inf);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  for (int s : seeds) {
    if (allowed && !(*allowed)[s]) continue;
    dist[s] = 0.0;
    pq.emplace(0.0, s);
  }
  while (!pq.empty()) {
    const auto [d, v] = pq.top();
    pq.pop();
    if (d > dist[v]) continue;
    for (int w : adj[v]) {
      if (allowed && !(*allowed)[w]) continue;
      const double nd = d + (V.row(v) - V.row(w)).norm();
      if (nd < dist[w]) {
        dist[w] = nd;
        pq.emplace(nd, w);
      }
    }
  }
  return dist;
}

std::vector<std::vector<int>> connected_components(const Adjacency& adj, const std::vector<char>& in_set) {
  std::vector<std::vector<int>> comps;
  std::vector<char> seen(adj.size(), 0);
  for (std::size_t s = 0; s < adj.size(); ++s) {
    if (!in_set[s] || seen[s]) continue;
    std::vector<int> comp;
    std::vector<int> stack{static_cast<int>(s)};
    seen[s] = 1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      comp.push_back(v);
      for (int w : adj[v]) {
        if (in_set[w] && !seen[w]) {
          seen[w] = 1;
          stack.push_back(w);
        }
      }
    }
    std::sort(comp.begin(), comp.end());
    comps.push_back(std::move(comp));
  }
  return comps;
}

std::vector<std::vector<int>> boundary_loops(const Polygons& F, int num_vertices) {
  // A directed edge a->b of a polygon is on the boundary when no polygon has b->a.
  std::map<std::pair<int, int>, int> count;
  for (const auto& p : F) {
    for (std::size_t k = 0; k < p.size(); ++k) count[{p[k], p[(k + 1) % p.size()]}]++;
  }
  std::vector<int> next(static_cast<std::size_t>(num_vertices), -1);
  for (const auto& [e, c] : count) {
    if (count.find({e.second, e.first}) == count.end()) next[e.first] = e.second;
  }
  std::vector<std::vector<int>> loops;
  std::vector<char> used(next.size(), 0);
  for (std::size_t s = 0; s < next.size(); ++s) {
    if (next[s] < 0 || used[s]) continue;
    std::vector<int> loop;
    int v = static_cast<int>(s);
    while (v >= 0 && !used[v]) {
      used[v] = 1;
      loop.push_back(v);
      v = next[v];
    }
    if (v == static_cast<int>(s)) loops.push_back(std::move(loop));
  }
  return loops;
}

std::string topology_fingerprint(const Polygons& F) {
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&](std::uint64_t x) {
    for (int b = 0; b < 8; ++b) {
      h ^= (x >> (8 * b)) & 0xff;
      h *= 1099511628211ull;
    }
  };
  for (const auto& p : F) {
    mix(p.size());
    for (int v : p) mix(static_cast<std::uint64_t>(v));
  }
  char buf[80];
  std::snprintf(buf, sizeof buf, "%zu polygons, fnv1a64 %016llx", F.size(),
                static_cast<unsigned long long>(h));
  return buf;
}

Triangles triangulate(const Polygons& F, const Vertices& V) {
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(F.size() * 2);
  for (const auto& p : F) {
    if (p.size() == 3) {
      tris.emplace_back(p[0], p[1], p[2]);
    } else if (p.size() == 4) {
      const double d02 = (V.row(p[0]) - V.row(p[2])).squaredNorm();
      const double d13 = (V.row(p[1]) - V.row(p[3])).squaredNorm();
      if (d02 <= d13) {
        tris.emplace_back(p[0], p[1], p[2]);
        tris.emplace_back(p[0], p[2], p[3]);
      } else {
        tris.emplace_back(p[0], p[1], p[3]);
        tris.emplace_back(p[1], p[2], p[3]);
      }
    } else {
      for (std::size_t k = 1; k + 1 < p.size(); ++k) tris.emplace_back(p[0], p[k], p[k + 1]);
    }
  }
  Triangles T(static_cast<Eigen::Index>(tris.size()), 3);
  for (std::size_t t = 0; t < tris.size(); ++t) T.row(static_cast<Eigen::Index>(t)) = tris[t].transpose();
  return T;
}

std::optional<std::string> topology_difference(const Mesh& reference, const Mesh& other) {
  if (other.num_vertices() != reference.num_vertices()) {
    return "vertex count " + std::to_string(other.num_vertices()) + ", expected " +
           std::to_string(reference.num_vertices());
  }
  if (other.num_polygons() != reference.num_polygons()) {
    return "polygon count " + std::to_string(other.num_polygons()) + ", expected " +
           std::to_string(reference.num_polygons());
  }
  for (std::size_t f = 0; f < reference.F.size(); ++f) {
    if (reference.F[f] != other.F[f]) {
      return "polygon " + std::to_string(f) + " is " + polygon_text(other.F[f]) + ", expected " +
             polygon_text(reference.F[f]);
    }
  }
  return std::nullopt;
}

std::vector<int> degenerate_polygons(const Mesh& mesh, double eps) {
  std::vector<int> out;
  for (std::size_t f = 0; f < mesh.F.size(); ++f) {
    const auto& p = mesh.F[f];
    double area = 0.0;
    for (std::size_t k = 1; k + 1 < p.size(); ++k) {
      const Eigen::Vector3d a = mesh.V.row(p[0]), b = mesh.V.row(p[k]), c = mesh.V.row(p[k + 1]);
      area += 0.5 * (b - a).cross(c - a).norm();
    }
    if (area <= eps) out.push_back(static_cast<int>(f));
  }
  return out;
}

Mesh submesh(const Mesh& m, const std::vector<char>& keep) {
  if (static_cast<int>(keep.size()) != m.num_vertices())
    throw Error("submesh: " + std::to_string(keep.size()) + " flags for " + std::to_string(m.num_vertices()) +
                " vertices");
  std::vector<int> index(keep.size(), -1);
  int n = 0;
  for (std::size_t v = 0; v < keep.size(); ++v)
    if (keep[v]) index[v] = n++;
  Mesh out;
  out.V.resize(n, 3);
  for (std::size_t v = 0; v < keep.size(); ++v)
    if (index[v] >= 0) out.V.row(index[v]) = m.V.row(static_cast<Eigen::Index>(v));
  for (const auto& f : m.F) {
    std::vector<int> g;
    for (int v : f) g.push_back(index[static_cast<std::size_t>(v)]);
    if (std::all_of(g.begin(), g.end(), [](int v) { return v >= 0; })) out.F.push_back(std::move(g));
  }
  return out;
}

}  // namespace partface::mesh
