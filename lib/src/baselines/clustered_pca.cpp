#include "partface/baselines/clustered_pca.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/random.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/numerics/kmeans.hpp"
#include "partface/numerics/smallest_eigenvectors.hpp"

namespace partface::baselines {
namespace {

// Each cluster keeps its largest connected piece; smaller pieces join the neighbouring cluster they share
// most edges with. Labels are then renumbered 0.. in order of first vertex.
void make_connected(std::vector<int>& labels, int& clusters, const mesh::Adjacency& adj) {
  const auto n = labels.size();
  for (int round = 0; round < 20; ++round) {
    bool moved = false;
    for (int c = 0; c < clusters; ++c) {
      std::vector<char> in(n, 0);
      for (std::size_t v = 0; v < n; ++v) in[v] = labels[v] == c;
      auto pieces = mesh::connected_components(adj, in);
      if (pieces.size() < 2) continue;
      std::sort(pieces.begin(), pieces.end(),
                [](const auto& a, const auto& b) { return a.size() > b.size(); });
      for (std::size_t p = 1; p < pieces.size(); ++p) {
        std::map<int, int> touching;
        for (int v : pieces[p])
          for (int w : adj[static_cast<std::size_t>(v)])
            if (labels[static_cast<std::size_t>(w)] != c) ++touching[labels[static_cast<std::size_t>(w)]];
        if (touching.empty()) continue;  // an isolated mesh piece: leave it
        const auto best = std::max_element(touching.begin(), touching.end(),
                                           [](const auto& a, const auto& b) { return a.second < b.second; });
        for (int v : pieces[p]) labels[static_cast<std::size_t>(v)] = best->first;
        moved = true;
      }
    }
    if (!moved) break;
  }
  std::map<int, int> renumber;
  for (auto& l : labels) {
    auto it = renumber.find(l);
    if (it == renumber.end()) it = renumber.emplace(l, static_cast<int>(renumber.size())).first;
    l = it->second;
  }
  clusters = static_cast<int>(renumber.size());
}

}  // namespace

double clustering_symmetry(const std::vector<int>& labels, int clusters, const mesh::Vertices& V) {
  const auto mirror = mesh::mirror_map(V);
  Eigen::MatrixXi count = Eigen::MatrixXi::Zero(clusters, clusters);
  for (std::size_t v = 0; v < labels.size(); ++v)
    count(labels[v], labels[static_cast<std::size_t>(mirror[v])]) += 1;
  int agree = 0;
  for (int c = 0; c < clusters; ++c) agree += count.row(c).maxCoeff();
  return labels.empty() ? 0.0 : static_cast<double>(agree) / static_cast<double>(labels.size());
}

Clustering spectral_clustering(const std::vector<mesh::Vertices>& faces, const mesh::Mesh& mean,
                               const ClusteringOptions& o) {
  const Eigen::Index n = mean.V.rows();
  if (faces.size() < 2) throw Error("clustered PCA needs at least 2 faces");
  if (o.clusters < 2 || o.clusters > n)
    throw Error("clustered PCA: the number of clusters must be in [2, #V]");
  const auto adj = mesh::vertex_adjacency(mean.F, static_cast<int>(n));
  // Displacement sequences (3 #faces per vertex) and their norms.
  Eigen::MatrixXd D(3 * static_cast<Eigen::Index>(faces.size()), n);
  for (std::size_t f = 0; f < faces.size(); ++f)
    D.middleRows(3 * static_cast<Eigen::Index>(f), 3) = (faces[f] - mean.V).transpose();
  const Eigen::VectorXd norms = D.colwise().norm().transpose();
  double edge = 0;
  std::size_t edges = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (int j : adj[static_cast<std::size_t>(i)]) {
      edge += (mean.V.row(i) - mean.V.row(j)).norm();
      ++edges;
    }
  const double s = o.sigma_factor * edge / static_cast<double>(std::max<std::size_t>(edges, 1));
  std::vector<Eigen::Triplet<double>> trip;
  Eigen::VectorXd degree = Eigen::VectorXd::Zero(n);
  const auto hop_ring = [&](int v) {
    std::vector<int> ring = {v}, frontier = {v};
    for (int r = 0; r < o.neighbourhood_rings; ++r) {
      std::vector<int> next;
      for (int a : frontier)
        for (int b : adj[static_cast<std::size_t>(a)])
          if (std::find(ring.begin(), ring.end(), b) == ring.end()) {
            ring.push_back(b);
            next.push_back(b);
          }
      frontier = std::move(next);
    }
    return ring;
  };
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int j : hop_ring(static_cast<int>(i))) {
      if (j <= i) continue;
      const double d2 = (mean.V.row(i) - mean.V.row(j)).squaredNorm();
      const double c = norms(i) > 0 && norms(j) > 0 ? D.col(i).dot(D.col(j)) / (norms(i) * norms(j)) : 1.0;
      // A floor keeps the graph connected where the mesh is (no isolated vertex, no singular degree).
      const double a =
          std::max(1e-9, std::exp(-d2 / (2 * s * s)) * std::pow(std::max(0.0, c), o.correlation_power));
      trip.emplace_back(i, j, a);
      trip.emplace_back(j, i, a);
      degree(i) += a;
      degree(j) += a;
    }
  }
  // Normalised Laplacian I - D^-1/2 A D^-1/2.
  std::vector<Eigen::Triplet<double>> lt;
  lt.reserve(trip.size() + static_cast<std::size_t>(n));
  for (const auto& t : trip)
    lt.emplace_back(
        t.row(), t.col(),
        -t.value() / std::sqrt(std::max(degree(t.row()), 1e-300) * std::max(degree(t.col()), 1e-300)));
  for (Eigen::Index i = 0; i < n; ++i) lt.emplace_back(i, i, 1.0);
  Eigen::SparseMatrix<double> L(n, n);
  L.setFromTriplets(lt.begin(), lt.end());

  Clustering out;
  Eigen::MatrixXd Y =
      numerics::smallest_eigenvectors(L, o.clusters, o.seed, o.threads, &out.subspace_iterations);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double len = Y.row(i).norm();
    if (len > 0) Y.row(i) /= len;
  }
  out.labels = numerics::kmeans(Y, o.clusters, o.kmeans_restarts, o.seed, o.threads).labels;
  out.clusters = o.clusters;
  make_connected(out.labels, out.clusters, adj);
  out.symmetry = clustering_symmetry(out.labels, out.clusters, mean.V);
  return out;
}

ClusteredPca fit_clustered_pca(const std::vector<mesh::Vertices>& faces, const mesh::Mesh& mean,
                               const ClusteringOptions& o, int components) {
  ClusteredPca out;
  out.clustering = spectral_clustering(faces, mean, o);
  const Eigen::Index n = mean.V.rows();
  const auto adj = mesh::vertex_adjacency(mean.F, static_cast<int>(n));
  out.coverage = Eigen::VectorXd::Zero(n);
  const int clusters = out.clustering.clusters;
  std::vector<std::vector<int>> domains(static_cast<std::size_t>(clusters));
  for (int c = 0; c < clusters; ++c) {
    std::vector<char> in(static_cast<std::size_t>(n), 0);
    for (Eigen::Index v = 0; v < n; ++v)
      if (out.clustering.labels[static_cast<std::size_t>(v)] == c) {
        in[static_cast<std::size_t>(v)] = 1;
        for (int w : adj[static_cast<std::size_t>(v)]) in[static_cast<std::size_t>(w)] = 1;
      }
    for (Eigen::Index v = 0; v < n; ++v)
      if (in[static_cast<std::size_t>(v)]) {
        domains[static_cast<std::size_t>(c)].push_back(static_cast<int>(v));
        out.coverage(v) += 1;
      }
  }
  out.regions.resize(static_cast<std::size_t>(clusters));
  out.truncated.resize(static_cast<std::size_t>(clusters));
  parallel_for(clusters, o.threads, [&](int c) {  // one PCA per region, each on its own
    const auto r = static_cast<std::size_t>(c);
    pca::PcaBasis p = pca::fit_pca(faces, domains[r]);
    const int k = std::min(components, p.num_components());
    out.truncated[r] = k < p.num_components();
    p.basis.conservativeResize(Eigen::NoChange, k);
    p.variance.conservativeResize(k);
    out.regions[r] = std::move(p);
  });
  return out;
}

namespace {

// Eigenvectors per region under a budget of `total` (with_budget's split).
std::vector<int> budget_split(const ClusteredPca& fitted, int total) {
  const int regions = static_cast<int>(fitted.regions.size());
  if (total < regions || total > num_coefficients(fitted)) {
    throw Error("clustered PCA budget of " + std::to_string(total) + " eigenvectors for " +
                std::to_string(regions) + " regions holding " + std::to_string(num_coefficients(fitted)) +
                " (use " + std::to_string(regions) + " to " + std::to_string(num_coefficients(fitted)) + ")");
  }
  std::vector<int> keep(static_cast<std::size_t>(regions), 1);
  for (int given = regions; given < total; ++given) {
    int best = -1;
    double best_var = -1;
    for (int r = 0; r < regions; ++r) {
      const auto& p = fitted.regions[static_cast<std::size_t>(r)];
      const int next = keep[static_cast<std::size_t>(r)];
      if (next < p.num_components() && p.variance(next) > best_var) {
        best_var = p.variance(next);
        best = r;
      }
    }
    ++keep[static_cast<std::size_t>(best)];
  }
  return keep;
}

bool is_truncated(const ClusteredPca& c, std::size_t r) {
  return r < c.truncated.size() && c.truncated[r];
}

}  // namespace

ClusteredPca with_budget(const ClusteredPca& fitted, int total) {
  const auto keep = budget_split(fitted, total);
  ClusteredPca out = fitted;
  out.truncated.resize(out.regions.size(), 0);
  for (std::size_t r = 0; r < out.regions.size(); ++r) {
    auto& p = out.regions[r];
    const int k = keep[r];
    out.truncated[r] = is_truncated(fitted, r) || k < p.num_components();
    p.basis.conservativeResize(Eigen::NoChange, k);
    p.variance.conservativeResize(k);
  }
  return out;
}

bool budget_is_exact(const ClusteredPca& fitted, int total) {
  const auto keep = budget_split(fitted, total);
  for (std::size_t r = 0; r < keep.size(); ++r)
    if (is_truncated(fitted, r) && keep[r] == fitted.regions[r].num_components()) return false;
  return true;
}

int num_coefficients(const ClusteredPca& c) {
  int n = 0;
  for (const auto& p : c.regions) n += p.num_components();
  return n;
}

}  // namespace partface::baselines
