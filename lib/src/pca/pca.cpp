#include "partface/pca/pca.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>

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

PcaFit fit(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain, bool with_scores,
           int threads) {
  const int s = static_cast<int>(faces.size());
  if (s < 2) throw Error("PCA needs at least 2 faces, got " + std::to_string(s));
  const Eigen::Index n3 = static_cast<Eigen::Index>(domain.size()) * 3;
  Eigen::MatrixXd X(n3, s);
  parallel_for(s, threads, [&](int i) {
    X.col(i) = mesh::flatten(mesh::gather(faces[static_cast<std::size_t>(i)], domain));
  });
  PcaFit out;
  PcaBasis& m = out.basis;
  m.domain = domain;
  m.mean = X.rowwise().mean();
  parallel_for(s, threads, [&](int i) { X.col(i) -= m.mean; });
  // Eigen-decomposition of the s x s Gram matrix: cheap when s << 3n. U = X V / sqrt(lambda).
  Eigen::MatrixXd G;
  product_by_columns(G, X.transpose(), X, threads);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(G);
  if (eig.info() != Eigen::Success) throw Error("PCA: eigen-decomposition failed");
  const Eigen::VectorXd lambda = eig.eigenvalues().reverse();
  const Eigen::MatrixXd V = eig.eigenvectors().rowwise().reverse();
  int k = 0;
  while (k < s && lambda(k) > 1e-12 * std::max(lambda(0), 1e-300)) ++k;
  // One product for every eigenvector (X is read once, not once per eigenvector), then per column the
  // normalisation and the sign rule (largest entry positive).
  product_by_rows(m.basis, X, V.leftCols(k), threads);
  m.variance.resize(k);
  parallel_for(k, threads, [&](int j) {
    auto u = m.basis.col(j);
    u.normalize();
    Eigen::Index imax;
    u.cwiseAbs().maxCoeff(&imax);
    if (u(imax) < 0) u = -u;
    m.variance(j) = lambda(j) / (s - 1);
  });
  // project(m, faces) is m.basis^T times these same columns (each face gathered, flattened, less the mean).
  if (with_scores) product_by_columns(out.scores, m.basis.transpose(), X, threads);
  return out;
}

}  // namespace

PcaBasis fit_pca(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain, int threads) {
  return fit(faces, domain, false, threads).basis;
}

PcaFit fit_pca_and_project(const std::vector<mesh::Vertices>& faces, const std::vector<int>& domain,
                           int threads) {
  return fit(faces, domain, true, threads);
}

Eigen::VectorXd project(const PcaBasis& m, const mesh::Vertices& face) {
  return m.basis.transpose() * (mesh::flatten(mesh::gather(face, m.domain)) - m.mean);
}

Eigen::MatrixXd project(const PcaBasis& m, const std::vector<mesh::Vertices>& faces) {
  Eigen::MatrixXd X(m.mean.size(), static_cast<Eigen::Index>(faces.size()));
  for (std::size_t i = 0; i < faces.size(); ++i)
    X.col(static_cast<Eigen::Index>(i)) = mesh::flatten(mesh::gather(faces[i], m.domain)) - m.mean;
  return m.basis.transpose() * X;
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
