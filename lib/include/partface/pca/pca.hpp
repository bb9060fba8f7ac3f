#pragma once
// PCA of a vertex subset over a set of aligned faces (lib/README.md §3): mean and orthonormal eigenvectors of
// the centred 3n-vectors, sorted by eigenvalue sigma^2 / (s - 1). Optionally in a weighted inner product
// <x, y> = sum_v w_v x_v . y_v (vertex areas: the same model whatever the meshing): the eigenvectors are then
// orthonormal in it (U^T W U = I) and a projection is b = U^T W (S - mean).
#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::pca {

struct PcaBasis {
  std::vector<int> domain;   // vertex indices the model covers (n of them)
  Eigen::VectorXd mean;      // 3n, flat [x0 y0 z0 x1 ...]
  Eigen::MatrixXd basis;     // 3n by k, orthonormal columns (in the weighted inner product when weighted)
  Eigen::VectorXd variance;  // k eigenvalues, descending (mm^2)
  Eigen::VectorXd weights;   // n vertex weights of the inner product (mean about 1), or empty: Euclidean

  int num_components() const { return static_cast<int>(basis.cols()); }
};

// Data matrices (3n by #faces doubles) up to this size are copied and each product is one call; larger ones
// are never formed (their rows gathered in blocks as the products need them, the Gram matrix's lower
// triangle only, the train weights from the eigen-decomposition): the same model to rounding, without a
// second copy of the faces and in about half the time. 64 MB: the ICT template's faces (11,248 vertices,
// 100 train faces: 27 MB) keep the products, and the bits, of the paper's tables.
constexpr std::size_t kPcaCopyLimit = std::size_t{64} << 20;

// PCA over `faces` restricted to `domain`. Components with a variance below 1e-12 of the largest are
// dropped (a sample of s faces has at most s - 1). Signs are fixed so each column's largest entry is
// positive. The products run on `threads` threads; the result does not depend on the count.
PcaBasis fit_pca(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain, int threads = 1,
                 std::size_t copy_limit = kPcaCopyLimit);

// fit_pca and the faces' full weights, project(basis, faces) (k by #faces): up to the copy limit the
// projection's bits, from the centred data the fit holds; beyond it from the eigen-decomposition (the same
// numbers to rounding).
struct PcaFit {
  PcaBasis basis;
  Eigen::MatrixXd scores;
};
PcaFit fit_pca_and_project(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain,
                           int threads = 1, std::size_t copy_limit = kPcaCopyLimit);
// The PCA in the inner product weighted by `weights` (n, one per domain vertex, each above 0; empty: the
// Euclidean fit above, its bits). The scores are the weighted projections.
PcaFit fit_pca_and_project(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain,
                           const Eigen::VectorXd& weights, int threads = 1,
                           std::size_t copy_limit = kPcaCopyLimit);
// The same over faces kept in float (widened as read; the model in double).
PcaFit fit_pca_and_project(const std::vector<mesh::FloatVertices>& faces, const std::vector<int>& domain,
                           int threads = 1, std::size_t copy_limit = kPcaCopyLimit);
PcaFit fit_pca_and_project(const std::vector<mesh::FloatVertices>& faces, const std::vector<int>& domain,
                           const Eigen::VectorXd& weights, int threads = 1,
                           std::size_t copy_limit = kPcaCopyLimit);

// b = P^T W (S - mean) over all components (#k; W = I for a Euclidean model); the first k entries are the
// projection with k eigenvectors (the closest reconstruction with k in the model's inner product).
Eigen::VectorXd project(const PcaBasis& model, const mesh::Vertices& face);
// The same for many faces in one product: k by #faces, column i the projection of faces[i].
Eigen::MatrixXd project(const PcaBasis& model, const std::vector<mesh::Vertices>& faces);
// The projection as a matrix, P^T W (k by 3n): b = projector(model) * (flat(S) - mean).
Eigen::MatrixXd projector(const PcaBasis& model);

// The first k components' Gaussian (mean + U b, b ~ N(0, diag(variance))) with a Euclidean-orthonormal basis:
// the same covariance U L U^T = Q S Q^T, Q orthonormal (3n by k), S descending; what statismo's readers
// expect. For a Euclidean model, the first k columns as they are. `change` (k by k) takes the model's weights
// to Q's: Q (change b) = U b.
struct EuclideanBasis {
  Eigen::MatrixXd basis;
  Eigen::VectorXd variance;
  Eigen::MatrixXd change;
};
EuclideanBasis euclidean_basis(const PcaBasis& model, int k);

// The domain's vertices (#domain by 3) for weights b (b.size() <= k: the first b.size() components).
mesh::Vertices reconstruct(const PcaBasis& model, const Eigen::VectorXd& b);

// The model on some of its domain's vertices: the mean (3m) and the first k eigenvectors (3m by k) on those
// rows. Throws if a vertex is not in the domain.
struct PcaRows {
  Eigen::VectorXd mean;
  Eigen::MatrixXd basis;
};
PcaRows restrict_rows(const PcaBasis& model, const std::vector<int>& vertices, int k);

// Writes the reconstruction into the domain's rows of a full #V by 3 matrix.
void scatter(const PcaBasis& model, const mesh::Vertices& domain_rows, mesh::Vertices& full);

}  // namespace partface::pca
