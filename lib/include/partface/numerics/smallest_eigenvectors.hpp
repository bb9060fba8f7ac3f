#pragma once
// The k eigenvectors of smallest eigenvalue of a sparse symmetric positive semi-definite matrix (a graph
// Laplacian), by subspace iteration on (L + 1e-6 I)^-1 with a Rayleigh-Ritz step each round (k + 8 vectors,
// at most 300 rounds, until the k eigenvalues move less than 1e-10 relative). Seeded start; the solves in
// column blocks on `threads` (each column on its own: the result does not depend on the thread count).
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <cstdint>

namespace partface::numerics {

// L: #n by #n. Returns #n by k, orthonormal columns in ascending eigenvalue order; `iterations` (when not
// null) receives the rounds taken. Throws partface::Error when L cannot be factored.
Eigen::MatrixXd smallest_eigenvectors(const Eigen::SparseMatrix<double>& L, int k, std::uint64_t seed,
                                      int threads, int* iterations);

}  // namespace partface::numerics
