#include "partface/pca/pca.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"

namespace partface::pca {

namespace {

// dst = a * b with b's columns dealt to `threads` threads in blocks of multiples of four: every entry is the
// same product as in one call (Eigen blocks the inner dimension by its length alone), so the bits do not
// depend on the thread count (tests/test_pca.cpp checks it).
template <typename A, typename B>
void product_by_columns(Eigen::MatrixXd& dst, const A& a, const B& b, int threads) {
  dst.resize(a.rows(), b.cols());
  const Eigen::Index n = b.cols();
  const int blocks = static_cast<int>(std::max<Eigen::Index>(1, std::min<Eigen::Index>(threads, n / 4)));
  parallel_for(blocks, blocks, [&](int t) {
    const Eigen::Index lo = n * t / blocks / 4 * 4, hi = t + 1 == blocks ? n : n * (t + 1) / blocks / 4 * 4;
    dst.middleCols(lo, hi - lo).noalias() = a * b.middleCols(lo, hi - lo);
  });
}

// dst = a * b with a's rows in blocks of 4096 dealt to `threads` threads: the same bits as one call (each
// entry's sum over the inner dimension is the same), and Eigen packs a block's rows, not all of a tall a's
// (one call on a #V * 3 by #faces matrix packs a copy of it).
template <typename A, typename B>
void product_by_rows(Eigen::MatrixXd& dst, const A& a, const B& b, int threads) {
  constexpr Eigen::Index kRows = 4096;
  dst.resize(a.rows(), b.cols());
  const auto blocks = static_cast<int>((a.rows() + kRows - 1) / kRows);
  parallel_for(blocks, threads, [&](int t) {
    const Eigen::Index lo = t * kRows, h = std::min(kRows, a.rows() - lo);
    dst.middleRows(lo, h).noalias() = a.middleRows(lo, h) * b;
  });
}

// The eigenvectors kept (variance above 1e-12 of the largest), largest first: lambda (k) and V (s by k) of
// the Gram matrix G (s by s).
struct GramEigen {
  Eigen::VectorXd lambda;
  Eigen::MatrixXd V;
};

GramEigen gram_eigen(const Eigen::MatrixXd& G) {
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G);
  if (eig.info() != Eigen::Success) throw Error("PCA: eigen-decomposition failed");
  const Eigen::Index s = G.rows();
  const Eigen::VectorXd lambda = eig.eigenvalues().reverse();
  Eigen::Index k = 0;
  while (k < s && lambda(k) > 1e-12 * std::max(lambda(0), 1e-300)) ++k;
  return {lambda.head(k), eig.eigenvectors().rowwise().reverse().leftCols(k)};
}

// Per column of the unnormalised basis X V: the normalisation and the sign rule (largest entry positive).
// Returns each column's factor (sign / norm).
Eigen::VectorXd normalise_columns(Eigen::MatrixXd& basis, int threads) {
  Eigen::VectorXd factor(basis.cols());
  parallel_for(static_cast<int>(basis.cols()), threads, [&](int j) {
    auto u = basis.col(j);
    const double norm = u.norm();
    u.normalize();
    Eigen::Index imax;
    u.cwiseAbs().maxCoeff(&imax);
    factor(j) = 1.0 / norm;
    if (u(imax) < 0) u = -u, factor(j) = -factor(j);
  });
  return factor;
}

// Per coordinate row (3n), the square root of its vertex's weight; empty for the Euclidean PCA. Throws for
// a count other than the domain's or a weight not above 0.
Eigen::VectorXd coordinate_roots(const Eigen::VectorXd& weights, std::size_t n) {
  if (weights.size() == 0) return {};
  if (static_cast<std::size_t>(weights.size()) != n)
    throw Error("PCA: " + std::to_string(weights.size()) + " vertex weights for a domain of " +
                std::to_string(n) + " vertices");
  if (!(weights.array() > 0).all() || !weights.allFinite())
    throw Error("PCA: every vertex weight must be finite and above 0");
  Eigen::VectorXd root(3 * weights.size());
  for (Eigen::Index v = 0; v < weights.size(); ++v) root.segment<3>(3 * v).setConstant(std::sqrt(weights(v)));
  return root;
}

// The weighted fit's eigenvectors come out orthonormal in the scaled coordinates (W^1/2 x); the basis is
// them scaled back (U = W^-1/2 U~, so U^T W U = I and U spans the faces' own coordinates), and the sign rule
// applied again there (largest entry of U positive, the score rows flipped with their columns): a
// displacement's sign, not a scaled one's, so another meshing of the same surface keeps each mode's sign.
void unscale(PcaBasis& m, Eigen::MatrixXd& scores, const Eigen::VectorXd& root, int threads) {
  if (root.size() == 0) return;
  parallel_for(static_cast<int>(m.basis.cols()), threads, [&](int j) {
    auto u = m.basis.col(j);
    u.array() /= root.array();
    Eigen::Index imax;
    u.cwiseAbs().maxCoeff(&imax);
    if (u(imax) < 0) {
      u = -u;
      if (scores.rows() > j) scores.row(j) = -scores.row(j);
    }
  });
}

// The data matrix copied (3n by s, centred): the products as single calls, for data up to the copy limit.
// Face: mesh::Vertices or mesh::FloatVertices (widened as read).
template <typename Face>
PcaFit fit_copied(const std::vector<Face>& faces, const std::vector<int>& domain, const Eigen::VectorXd& root,
                  bool with_scores, int threads) {
  const int s = static_cast<int>(faces.size());
  const Eigen::Index n3 = static_cast<Eigen::Index>(domain.size()) * 3;
  Eigen::MatrixXd X(n3, s);
  parallel_for(s, threads, [&](int i) {
    X.col(i) = mesh::flatten(faces[static_cast<std::size_t>(i)](domain, Eigen::all).template cast<double>());
  });
  PcaFit out;
  PcaBasis& m = out.basis;
  m.domain = domain;
  m.mean = X.rowwise().mean();
  parallel_for(s, threads, [&](int i) {
    X.col(i) -= m.mean;
    if (root.size() > 0) X.col(i).array() *= root.array();
  });
  // Eigen-decomposition of the s x s Gram matrix: cheap when s << 3n. U = X V / sqrt(lambda).
  Eigen::MatrixXd G;
  product_by_columns(G, X.transpose(), X, threads);
  const GramEigen e = gram_eigen(G);
  // One product for every eigenvector (X is read once, not once per eigenvector).
  product_by_rows(m.basis, X, e.V, threads);
  normalise_columns(m.basis, threads);
  m.variance = e.lambda / (s - 1);
  // project(m, faces) is m.basis^T times these same columns (each face gathered, flattened, less the mean;
  // weighted: the scaled basis and the scaled columns).
  if (with_scores) product_by_columns(out.scores, m.basis.transpose(), X, threads);
  unscale(m, out.scores, root, threads);
  return out;
}

// Rows [lo, lo + h) of the centred data matrix (h by s), gathered from the faces; each row times root(row)
// when weighted.
template <typename Face>
Eigen::MatrixXd centred_rows(const std::vector<Face>& faces, const std::vector<int>& domain,
                             const Eigen::VectorXd& mean, const Eigen::VectorXd& root, Eigen::Index lo,
                             Eigen::Index h) {
  Eigen::MatrixXd B(h, static_cast<Eigen::Index>(faces.size()));
  for (std::size_t i = 0; i < faces.size(); ++i) {
    double* col = B.col(static_cast<Eigen::Index>(i)).data();
    const Face& f = faces[i];
    for (Eigen::Index r = 0; r < h; ++r) {
      const Eigen::Index row = lo + r;
      col[r] = static_cast<double>(f(domain[static_cast<std::size_t>(row / 3)], row % 3)) - mean(row);
    }
  }
  if (root.size() > 0) B.array().colwise() *= root.segment(lo, h).array();
  return B;
}

// The data matrix never formed: its rows gathered in blocks as the products need them. The Gram matrix's
// lower triangle by column blocks (half the work of the full product), the weights of the train faces from
// the eigen-decomposition (U^T X = sign * lambda V^T / |X v|: no third product over the data). The same
// numbers as fit_copied to rounding; the bits do not depend on the thread count.
template <typename Face>
PcaFit fit_streamed(const std::vector<Face>& faces, const std::vector<int>& domain,
                    const Eigen::VectorXd& root, bool with_scores, int threads) {
  constexpr Eigen::Index kRows = 4096;
  const int s = static_cast<int>(faces.size());
  const Eigen::Index n3 = static_cast<Eigen::Index>(domain.size()) * 3;
  const int blocks = static_cast<int>((n3 + kRows - 1) / kRows);
  const auto rows_of = [&](int b) { return std::min(kRows, n3 - b * kRows); };
  PcaFit out;
  PcaBasis& m = out.basis;
  m.domain = domain;
  m.mean = Eigen::VectorXd::Zero(n3);
  parallel_for(blocks, threads, [&](int b) {
    const Eigen::Index lo = b * kRows, h = rows_of(b);
    for (const auto& f : faces)
      for (Eigen::Index r = 0; r < h; ++r)
        m.mean(lo + r) +=
            static_cast<double>(f(domain[static_cast<std::size_t>((lo + r) / 3)], (lo + r) % 3));
    m.mean.segment(lo, h) /= s;
  });
  // G's columns in blocks of 16, each block's rows from its first column down; a thread takes a column block
  // and runs over every row block of the data (each entry summed over the row blocks in order).
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(s, s);
  {
    constexpr int kCols = 16;
    const int col_blocks = (s + kCols - 1) / kCols;
    const int workers = std::max(1, std::min(threads, col_blocks));
    std::vector<std::vector<int>> mine(static_cast<std::size_t>(workers));
    // Column blocks dealt so each worker gets about the same share of the triangle.
    for (int c = 0; c < col_blocks; ++c)
      mine[static_cast<std::size_t>(c % (2 * workers) < workers ? c % workers
                                                                : 2 * workers - 1 - c % (2 * workers))]
          .push_back(c);
    parallel_for(workers, workers, [&](int w) {
      for (int b = 0; b < blocks; ++b) {
        const Eigen::Index lo = b * kRows, h = rows_of(b);
        const Eigen::MatrixXd B = centred_rows(faces, domain, m.mean, root, lo, h);
        for (int c : mine[static_cast<std::size_t>(w)]) {
          const Eigen::Index c0 = c * kCols, nc = std::min<Eigen::Index>(kCols, s - c0);
          G.block(c0, c0, s - c0, nc).noalias() += B.rightCols(s - c0).transpose() * B.middleCols(c0, nc);
        }
      }
    });
  }
  const GramEigen e = gram_eigen(G);  // the solver reads the lower triangle only
  const auto k = e.lambda.size();
  m.basis.resize(n3, k);
  parallel_for(blocks, threads, [&](int b) {
    const Eigen::Index lo = b * kRows, h = rows_of(b);
    m.basis.middleRows(lo, h).noalias() = centred_rows(faces, domain, m.mean, root, lo, h) * e.V;
  });
  const Eigen::VectorXd factor = normalise_columns(m.basis, threads);
  m.variance = e.lambda / (s - 1);
  // U^T X = diag(factor) V^T X^T X = diag(factor * lambda) V^T.
  if (with_scores) out.scores = (factor.cwiseProduct(e.lambda)).asDiagonal() * e.V.transpose();
  unscale(m, out.scores, root, threads);
  return out;
}

template <typename Face>
PcaFit fit(const std::vector<Face>& faces, const std::vector<int>& domain, const Eigen::VectorXd& weights,
           bool with_scores, int threads, std::size_t copy_limit) {
  const int s = static_cast<int>(faces.size());
  if (s < 2) throw Error("PCA needs at least 2 faces, got " + std::to_string(s));
  const Eigen::VectorXd root = coordinate_roots(weights, domain.size());
  const double copy = static_cast<double>(domain.size()) * 3.0 * s * sizeof(double);
  PcaFit out = copy <= static_cast<double>(copy_limit)
                   ? fit_copied(faces, domain, root, with_scores, threads)
                   : fit_streamed(faces, domain, root, with_scores, threads);
  out.basis.weights = weights;
  return out;
}

}  // namespace

PcaBasis fit_pca(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain, int threads,
                 std::size_t copy_limit) {
  return fit(faces, domain, Eigen::VectorXd(), false, threads, copy_limit).basis;
}

PcaFit fit_pca_and_project(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain,
                           int threads, std::size_t copy_limit) {
  return fit(faces, domain, Eigen::VectorXd(), true, threads, copy_limit);
}

PcaFit fit_pca_and_project(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain,
                           const Eigen::VectorXd& weights, int threads, std::size_t copy_limit) {
  return fit(faces, domain, weights, true, threads, copy_limit);
}

PcaFit fit_pca_and_project(const std::vector<mesh::FloatVertices>& faces, const std::vector<int>& domain,
                           int threads, std::size_t copy_limit) {
  return fit(faces, domain, Eigen::VectorXd(), true, threads, copy_limit);
}

PcaFit fit_pca_and_project(const std::vector<mesh::FloatVertices>& faces, const std::vector<int>& domain,
                           const Eigen::VectorXd& weights, int threads, std::size_t copy_limit) {
  return fit(faces, domain, weights, true, threads, copy_limit);
}

namespace {
// (S - mean), weighted per coordinate by its vertex's weight when the model is (the W of b = U^T W (S -
// mean)).
Eigen::VectorXd weighted_offset(const PcaBasis& m, const mesh::Vertices& face) {
  Eigen::VectorXd x = mesh::flatten(mesh::gather(face, m.domain)) - m.mean;
  if (m.weights.size() > 0)
    for (Eigen::Index v = 0; v < m.weights.size(); ++v) x.segment<3>(3 * v) *= m.weights(v);
  return x;
}
}  // namespace

Eigen::VectorXd project(const PcaBasis& m, const mesh::Vertices& face) {
  return m.basis.transpose() * weighted_offset(m, face);
}

Eigen::MatrixXd project(const PcaBasis& m, const std::vector<mesh::Vertices>& faces) {
  Eigen::MatrixXd X(m.mean.size(), static_cast<Eigen::Index>(faces.size()));
  for (std::size_t i = 0; i < faces.size(); ++i)
    X.col(static_cast<Eigen::Index>(i)) = weighted_offset(m, faces[i]);
  return m.basis.transpose() * X;
}

Eigen::MatrixXd projector(const PcaBasis& m) {
  Eigen::MatrixXd P = m.basis.transpose();
  if (m.weights.size() > 0)
    for (Eigen::Index v = 0; v < m.weights.size(); ++v) P.middleCols<3>(3 * v) *= m.weights(v);
  return P;
}

EuclideanBasis euclidean_basis(const PcaBasis& m, int k) {
  if (k < 0 || k > m.num_components()) throw Error("euclidean_basis: k out of range");
  EuclideanBasis out;
  if (m.weights.size() == 0 || k == 0) {
    out.basis = m.basis.leftCols(k);
    out.variance = m.variance.head(k);
    out.change = Eigen::MatrixXd::Identity(k, k);
    return out;
  }
  // C = U L U^T = A A^T with A = U L^1/2; A = Q R (thin), R R^T = E S E^T: C = (Q E) S (Q E)^T.
  const Eigen::MatrixXd A = m.basis.leftCols(k) * m.variance.head(k).cwiseMax(0).cwiseSqrt().asDiagonal();
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(A.rows(), k);
  const Eigen::MatrixXd R = Q.transpose() * A;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(R * R.transpose());
  if (eig.info() != Eigen::Success) throw Error("euclidean_basis: eigen-decomposition failed");
  out.basis = Q * eig.eigenvectors().rowwise().reverse();
  out.variance = eig.eigenvalues().reverse();
  normalise_columns(out.basis, 1);  // unit already; the sign rule
  out.change = out.basis.transpose() * m.basis.leftCols(k);
  return out;
}

mesh::Vertices reconstruct(const PcaBasis& m, const Eigen::VectorXd& b) {
  if (b.size() > m.basis.cols()) throw Error("reconstruct: more weights than eigenvectors");
  return mesh::unflatten(m.mean + m.basis.leftCols(b.size()) * b);
}

PcaRows restrict_rows(const PcaBasis& m, const std::vector<int>& vertices, int k) {
  if (k < 0 || k > m.num_components()) throw Error("restrict_rows: k out of range");
  PcaRows r;
  r.mean.resize(static_cast<Eigen::Index>(vertices.size()) * 3);
  r.basis.resize(static_cast<Eigen::Index>(vertices.size()) * 3, k);
  std::vector<Eigen::Index> from(vertices.size());  // each listed vertex's first row in the model
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const auto it = std::lower_bound(m.domain.begin(), m.domain.end(), vertices[i]);
    if (it == m.domain.end() || *it != vertices[i]) {
      throw Error("vertex " + std::to_string(vertices[i]) + " is not in the PCA model's domain");
    }
    from[i] = 3 * static_cast<Eigen::Index>(it - m.domain.begin());
    r.mean.segment<3>(3 * static_cast<Eigen::Index>(i)) = m.mean.segment<3>(from[i]);
  }
  // Column by column (the matrices are column-major): each column read and written in order.
  for (int j = 0; j < k; ++j) {
    const double* src = m.basis.col(j).data();
    double* dst = r.basis.col(j).data();
    for (std::size_t i = 0; i < vertices.size(); ++i)
      for (int a = 0; a < 3; ++a) dst[3 * i + static_cast<std::size_t>(a)] = src[from[i] + a];
  }
  return r;
}

void scatter(const PcaBasis& m, const mesh::Vertices& rows, mesh::Vertices& full) {
  for (std::size_t k = 0; k < m.domain.size(); ++k)
    full.row(m.domain[k]) = rows.row(static_cast<Eigen::Index>(k));
}

}  // namespace partface::pca
