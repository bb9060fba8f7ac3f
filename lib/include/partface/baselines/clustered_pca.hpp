#pragma once
// Clustered PCA (Tena, De la Torre, Matthews 2011) as lib/README.md §9 specifies: spectral clustering of the
// vertices with an affinity of geodesic proximity on the mean times correlation of vertex displacements,
// regions grown by one ring to share boundaries, one PCA per region, shared vertices averaged.
//
// Affinity (documented parameters): pairs of vertices within `neighbourhood_rings` hops on the mean;
//   a_ij = exp(-d_ij^2 / (2 s^2)) * max(0, c_ij)^correlation_power,
// d_ij their Euclidean distance on the mean (close to geodesic at this range), s = sigma_factor times the
// mean edge length, c_ij the cosine similarity of their displacement sequences over the faces (the
// correlation of vertex displacements, uncentred because the faces are already centred on their mean).
// Spectral step: the k smallest eigenvectors of the normalised Laplacian I - D^-1/2 A D^-1/2 (shift-invert
// subspace iteration), rows normalised, k-means (k-means++ seeding, restarts); each cluster keeps its
// largest connected piece and smaller pieces join the neighbouring cluster they touch most.
#include <cstdint>
#include <vector>

#include "partface/mesh/mesh.hpp"
#include "partface/pca/pca.hpp"

namespace partface::baselines {

struct ClusteringOptions {
  int clusters = 12;
  int neighbourhood_rings = 2;
  double sigma_factor = 2.0;
  double correlation_power = 8.0;  // sharpens the drop in correlation between independently moving regions
  int kmeans_restarts = 10;
  std::uint64_t seed = 1;
  int threads =
      2;  // the subspace solves, the k-means restarts, the regions' PCAs (results do not depend on it)
};

struct Clustering {
  std::vector<int> labels;  // #V, in [0, clusters)
  int clusters = 0;
  // Left/right symmetry (the paper's Fig. 8 problem): the share of vertices whose mirror image lies in the
  // cluster their own cluster mirrors to most often (1 = perfectly symmetric clustering).
  double symmetry = 0;
  int subspace_iterations = 0;
};

// faces: aligned (#V by 3 each); mean: their mean with the template polygons.
Clustering spectral_clustering(const std::vector<mesh::Vertices>& faces, const mesh::Mesh& mean,
                               const ClusteringOptions& options = {});

// The symmetry score above for any labelling (mirror through x = 0 on V).
double clustering_symmetry(const std::vector<int>& labels, int clusters, const mesh::Vertices& V);

struct ClusteredPca {
  Clustering clustering;
  std::vector<pca::PcaBasis> regions;  // domain = cluster grown by one ring
  Eigen::VectorXd coverage;            // #V: how many regions cover each vertex
  // Per region: eigenvectors beyond what it holds were dropped (by a fit's cap or a budget). Empty: none.
  std::vector<char> truncated;
};

// One PCA per region with up to `components` eigenvectors each (lib/README.md §9: 46).
ClusteredPca fit_clustered_pca(const std::vector<mesh::Vertices>& faces, const mesh::Mesh& mean,
                               const ClusteringOptions& options = {}, int components = 46);

// The same regions with `total` eigenvectors in all (an equal coefficient budget): each region keeps its
// first eigenvector, the rest go to the largest variances over every region (ties to the lower region).
// The regions must hold enough eigenvectors (fit with components >= total); throws when total is below the
// region count or above what they hold.
ClusteredPca with_budget(const ClusteredPca& fitted, int total);

// Whether with_budget(fitted, total) is the budget of the same regions fitted with every eigenvector: no
// region the split fills to the last eigenvector it holds had more dropped (it might have won more).
// Lets an equal budget be cut from a default fit instead of fitting again.
bool budget_is_exact(const ClusteredPca& fitted, int total);

// Eigenvectors over every region.
int num_coefficients(const ClusteredPca& c);

}  // namespace partface::baselines
