// pca: Kabsch, generalised Procrustes, PCA of a vertex subset.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/pca/pca.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

Eigen::Matrix3d rotation(double degrees, Eigen::Vector3d axis) {
  return Eigen::AngleAxisd(degrees * M_PI / 180.0, axis.normalized()).toRotationMatrix();
}

mesh::Vertices random_points(int n, unsigned seed) {
  std::mt19937 g(seed);
  std::normal_distribution<double> N(0.0, 10.0);
  mesh::Vertices P(n, 3);
  for (int i = 0; i < n; ++i) P.row(i) << N(g), N(g), N(g);
  return P;
}

}  // namespace

TEST(Kabsch, RecoversARigidMotionAndNeverReflects) {
  const mesh::Vertices P = random_points(50, 1);
  const Eigen::Matrix3d R = rotation(37.0, {1, 2, 3});
  const Eigen::Vector3d t(5, -2, 7);
  const mesh::Vertices Q = (P * R.transpose()).rowwise() + t.transpose();
  const mesh::Rigid T = mesh::kabsch(P, Q);
  EXPECT_LT((T.R - R).norm(), 1e-10);
  EXPECT_LT((T.t - t).norm(), 1e-9);
  EXPECT_LT((mesh::apply(T, P) - Q).norm(), 1e-9);
  // A mirrored target: the best proper rotation, det = +1, not the reflection.
  mesh::Vertices M = P;
  M.col(0) *= -1.0;
  EXPECT_NEAR(mesh::kabsch(P, M).R.determinant(), 1.0, 1e-12);
  EXPECT_THROW(mesh::kabsch(P.topRows(2), Q.topRows(2)), Error);
}

TEST(Procrustes, AlignsRigidCopiesOntoOneMean) {
  const mesh::Vertices base = random_points(40, 2);
  std::vector<mesh::Vertices> faces;
  for (int k = 0; k < 6; ++k) {
    mesh::Vertices shape = base + 0.5 * random_points(40, 10 + k);  // shape noise
    const Eigen::Matrix3d R = rotation(10.0 * k, {0, 1, 0.2 * k});
    faces.push_back((shape * R.transpose()).rowwise() + Eigen::RowVector3d(k, -k, 2.0 * k));
  }
  const auto r = mesh::generalized_procrustes(faces);
  EXPECT_LT(r.iterations, 100);
  // Each aligned face is its own best rigid fit to the mean (re-aligning changes nothing).
  for (const auto& a : r.aligned) EXPECT_LT((mesh::apply(mesh::kabsch(a, r.mean), a) - a).norm(), 1e-6);
  // The mean of the aligned faces is the mean.
  mesh::Vertices avg = mesh::Vertices::Zero(40, 3);
  for (const auto& a : r.aligned) avg += a / 6.0;
  EXPECT_LT((avg - r.mean).cwiseAbs().maxCoeff(), 1e-5);
  // Pure rigid copies collapse onto one shape.
  std::vector<mesh::Vertices> rigid;
  for (int k = 0; k < 4; ++k)
    rigid.push_back((base * rotation(20.0 * k, {1, 0, 1}).transpose()).rowwise() +
                    Eigen::RowVector3d(k, 0, 0));
  const auto rr = mesh::generalized_procrustes(rigid);
  for (const auto& a : rr.aligned) EXPECT_LT((a - rr.aligned[0]).cwiseAbs().maxCoeff(), 1e-8);
}

// In place (the faces moved, not copied) on 5,000 vertices, two of the mean's row blocks of 4,096: the
// const overload's bits, the same for one and two threads, and the mean is the aligned faces' mean.
TEST(Procrustes, InPlaceAcrossRowBlocksIsTheCopyingAlignment) {
  const mesh::Vertices base = random_points(5000, 3);
  std::vector<mesh::Vertices> faces;
  for (int k = 0; k < 5; ++k) {
    const mesh::Vertices shape = base + 0.3 * random_points(5000, 30 + k);
    faces.push_back((shape * rotation(15.0 * k, {0.3, 1, 0}).transpose()).rowwise() +
                    Eigen::RowVector3d(2.0 * k, 1, -k));
  }
  const auto copied = mesh::generalized_procrustes(faces, 1e-9, 100, 1);
  const auto two = mesh::generalized_procrustes(faces, 1e-9, 100, 2);
  const auto moved = mesh::generalized_procrustes(std::vector<mesh::Vertices>(faces), 1e-9, 100, 2);
  EXPECT_EQ(copied.mean, two.mean);
  EXPECT_EQ(copied.mean, moved.mean);
  ASSERT_EQ(moved.aligned.size(), faces.size());
  for (std::size_t k = 0; k < faces.size(); ++k) {
    EXPECT_EQ(copied.aligned[k], moved.aligned[k]) << k;
    EXPECT_EQ(copied.aligned[k], two.aligned[k]) << k;
  }
  mesh::Vertices avg = mesh::Vertices::Zero(5000, 3);
  for (const auto& a : moved.aligned) avg += a / 5.0;
  EXPECT_LT((avg - moved.mean).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_GT((moved.aligned[3] - faces[3]).cwiseAbs().maxCoeff(), 0.5) << "the faces were moved";
  faces[2].conservativeResize(4999, 3);
  EXPECT_THROW(mesh::generalized_procrustes(faces), Error);
}

TEST(Pca, OrthonormalSortedAndExactWithAllComponents) {
  std::vector<mesh::Vertices> faces;
  const mesh::Vertices base = random_points(30, 3);
  for (int k = 0; k < 12; ++k) faces.push_back(base + random_points(30, 100 + k) * (0.1 * (k % 4 + 1)));
  const std::vector<int> domain = {0, 2, 4, 5, 9, 11, 20, 29};
  const pca::PcaBasis m = pca::fit_pca(faces, domain);
  EXPECT_EQ(m.num_components(), 11);  // 12 faces: rank 11
  EXPECT_LT((m.basis.transpose() * m.basis - Eigen::MatrixXd::Identity(11, 11)).cwiseAbs().maxCoeff(), 1e-10);
  for (int j = 1; j < m.num_components(); ++j) EXPECT_GE(m.variance(j - 1), m.variance(j));
  // Variances are sigma^2 / (s - 1): they sum to the total variance of the centred data.
  double total = 0;
  for (const auto& f : faces) total += (mesh::flatten(mesh::gather(f, domain)) - m.mean).squaredNorm();
  EXPECT_NEAR(m.variance.sum(), total / 11.0, 1e-8 * total);
  for (const auto& f : faces) {
    const Eigen::VectorXd b = pca::project(m, f);
    EXPECT_LT((pca::reconstruct(m, b) - mesh::gather(f, domain)).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Fewer components: the projection is the first entries, the residual is orthogonal to the basis used.
  const Eigen::VectorXd b3 = pca::project(m, faces[0]).head(3);
  const Eigen::VectorXd r =
      mesh::flatten(mesh::gather(faces[0], domain)) - mesh::flatten(pca::reconstruct(m, b3));
  EXPECT_LT((m.basis.leftCols(3).transpose() * r).norm(), 1e-9);
  EXPECT_THROW(pca::fit_pca({faces[0]}, domain), Error);
}

// The fit with the faces' weights is the fit, and its weights are project()'s, bit for bit (the build
// takes them from the fit's own centred data).
TEST(Pca, TheFitsWeightsAreTheProjection) {
  std::vector<mesh::Vertices> faces;
  const mesh::Vertices base = random_points(300, 4);
  for (int k = 0; k < 17; ++k) faces.push_back(base + random_points(300, 200 + k) * (0.2 * (k % 5 + 1)));
  std::vector<int> domain;
  for (int v = 0; v < 300; v += 2) domain.push_back(v);
  const pca::PcaBasis m = pca::fit_pca(faces, domain);
  const pca::PcaFit fit = pca::fit_pca_and_project(faces, domain);
  EXPECT_EQ(fit.basis.basis, m.basis);
  EXPECT_EQ(fit.basis.mean, m.mean);
  EXPECT_EQ(fit.basis.variance, m.variance);
  ASSERT_EQ(fit.scores.rows(), m.num_components());
  ASSERT_EQ(fit.scores.cols(), 17);
  EXPECT_EQ(fit.scores, pca::project(m, faces));
  EXPECT_GT(fit.scores.cwiseAbs().maxCoeff(), 1.0);
}

// The products run on several threads, each on a block of columns: the same model, bit for bit, whatever
// the thread count (the build's tables do not depend on --threads).
TEST(Pca, TheFitDoesNotDependOnTheThreadCount) {
  std::vector<mesh::Vertices> faces;
  // 2,100 domain vertices: 6,300 rows, so the basis product runs in two row blocks (of 4,096).
  const mesh::Vertices base = random_points(2400, 5);
  for (int k = 0; k < 41; ++k) faces.push_back(base + random_points(2400, 400 + k) * (0.1 * (k % 7 + 1)));
  std::vector<int> domain;
  for (int v = 0; v < 2400; ++v)
    if (v % 8 != 0) domain.push_back(v);
  const pca::PcaFit one = pca::fit_pca_and_project(faces, domain, 1);
  for (int threads : {2, 3}) {
    const pca::PcaFit many = pca::fit_pca_and_project(faces, domain, threads);
    EXPECT_EQ(many.basis.basis, one.basis.basis) << threads;
    EXPECT_EQ(many.basis.mean, one.basis.mean) << threads;
    EXPECT_EQ(many.basis.variance, one.basis.variance) << threads;
    EXPECT_EQ(many.scores, one.scores) << threads;
  }
  EXPECT_EQ(one.basis.num_components(), 40);
  // And right across the row blocks: orthonormal, and every train face back from its weights.
  const Eigen::MatrixXd& U = one.basis.basis;
  EXPECT_LT((U.transpose() * U - Eigen::MatrixXd::Identity(40, 40)).cwiseAbs().maxCoeff(), 1e-10);
  for (int k : {0, 17, 40}) {
    const Eigen::VectorXd back = one.basis.mean + U * one.scores.col(k);
    EXPECT_LT((back - mesh::flatten(mesh::gather(faces[static_cast<std::size_t>(k)], domain)))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-8)
        << k;
  }
}

// Data beyond the copy limit (here a limit of 0) are fitted without a copy of the data matrix: the same
// model as the copied fit to rounding (mean, variances, each eigenvector with its sign, the train weights),
// the same bits whatever the thread count, and the weights are the projection's.
// Faces kept in float: the fit of the same values in double, bit for bit, on both paths (each value is
// widened as it is read).
TEST(Pca, FloatFacesFitAsTheirValuesInDouble) {
  std::vector<mesh::FloatVertices> narrow;
  std::vector<mesh::Vertices> wide;
  const mesh::Vertices base = random_points(2400, 6);
  for (int k = 0; k < 41; ++k) {
    narrow.push_back((base + random_points(2400, 900 + k) * (0.1 * (k % 7 + 1))).cast<float>());
    wide.push_back(narrow.back().cast<double>());
  }
  std::vector<int> domain;
  for (int v = 0; v < 2400; ++v)
    if (v % 8 != 3) domain.push_back(v);
  for (const std::size_t limit : {pca::kPcaCopyLimit, std::size_t{0}}) {
    const pca::PcaFit a = pca::fit_pca_and_project(narrow, domain, 2, limit);
    const pca::PcaFit b = pca::fit_pca_and_project(wide, domain, 2, limit);
    ASSERT_EQ(a.basis.num_components(), 40);
    EXPECT_EQ(a.basis.mean, b.basis.mean) << limit;
    EXPECT_EQ(a.basis.basis, b.basis.basis) << limit;
    EXPECT_EQ(a.basis.variance, b.basis.variance) << limit;
    EXPECT_EQ(a.scores, b.scores) << limit;
  }
}

TEST(Pca, TheStreamedFitIsTheCopiedFit) {
  std::vector<mesh::Vertices> faces;
  // 6,300 rows (two row blocks of 4,096) and 41 faces (three column blocks of 16 in the Gram matrix).
  const mesh::Vertices base = random_points(2400, 6);
  for (int k = 0; k < 41; ++k) faces.push_back(base + random_points(2400, 900 + k) * (0.1 * (k % 7 + 1)));
  std::vector<int> domain;
  for (int v = 0; v < 2400; ++v)
    if (v % 8 != 3) domain.push_back(v);
  const pca::PcaFit copied = pca::fit_pca_and_project(faces, domain, 1);
  const pca::PcaFit streamed = pca::fit_pca_and_project(faces, domain, 1, 0);
  ASSERT_EQ(streamed.basis.num_components(), 40);
  ASSERT_EQ(copied.basis.num_components(), 40);
  EXPECT_EQ(streamed.basis.domain, copied.basis.domain);
  EXPECT_LT((streamed.basis.mean - copied.basis.mean).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(((streamed.basis.variance - copied.basis.variance).array() / copied.basis.variance.array())
                .abs()
                .maxCoeff(),
            1e-10);
  // Each eigenvector (the sample's eigenvalues are distinct) to 1e-8, so with the same sign.
  EXPECT_LT((streamed.basis.basis - copied.basis.basis).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((streamed.scores - copied.scores).cwiseAbs().maxCoeff(),
            1e-8 * copied.scores.cwiseAbs().maxCoeff());
  EXPECT_LT((streamed.scores - pca::project(streamed.basis, faces)).cwiseAbs().maxCoeff(),
            1e-9 * copied.scores.cwiseAbs().maxCoeff());
  for (int threads : {2, 3}) {
    const pca::PcaFit many = pca::fit_pca_and_project(faces, domain, threads, 0);
    EXPECT_EQ(many.basis.basis, streamed.basis.basis) << threads;
    EXPECT_EQ(many.basis.mean, streamed.basis.mean) << threads;
    EXPECT_EQ(many.basis.variance, streamed.basis.variance) << threads;
    EXPECT_EQ(many.scores, streamed.scores) << threads;
  }
  EXPECT_EQ(pca::fit_pca(faces, domain, 2, 0).basis, streamed.basis.basis);
}

TEST(Pca, RestrictedRowsReconstructThoseVertices) {
  std::vector<mesh::Vertices> faces;
  for (int k = 0; k < 8; ++k) faces.push_back(random_points(20, 200 + k));
  const std::vector<int> domain = {1, 3, 4, 8, 12, 19};
  const pca::PcaBasis m = pca::fit_pca(faces, domain);
  const auto rows = pca::restrict_rows(m, {8, 3}, 4);
  const Eigen::VectorXd b = pca::project(m, faces[2]).head(4);
  const mesh::Vertices full = pca::reconstruct(m, b);  // domain order: 8 is row 3, 3 is row 1
  const mesh::Vertices part = mesh::unflatten(rows.mean + rows.basis * b);
  EXPECT_LT((part.row(0) - full.row(3)).norm(), 1e-12);
  EXPECT_LT((part.row(1) - full.row(1)).norm(), 1e-12);
  EXPECT_THROW(pca::restrict_rows(m, {5}, 2), Error);
  EXPECT_THROW(pca::restrict_rows(m, {8}, 99), Error);
}

namespace {

// Faces of `n` vertices with shape noise of several scales (#faces of them).
std::vector<mesh::Vertices> noisy_faces(int n, int count, unsigned seed) {
  std::vector<mesh::Vertices> faces;
  const mesh::Vertices base = random_points(n, seed);
  for (int k = 0; k < count; ++k)
    faces.push_back(base + random_points(n, seed * 1000 + static_cast<unsigned>(k)) * (0.1 * (k % 6 + 1)));
  return faces;
}

Eigen::VectorXd random_weights(Eigen::Index n, unsigned seed) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> U(0.2, 3.0);
  Eigen::VectorXd w(n);
  for (Eigen::Index i = 0; i < n; ++i) w(i) = U(g);
  return w;
}

// W per coordinate row (3n) from n vertex weights.
Eigen::VectorXd per_row(const Eigen::VectorXd& w) {
  Eigen::VectorXd r(3 * w.size());
  for (Eigen::Index v = 0; v < w.size(); ++v) r.segment<3>(3 * v).setConstant(w(v));
  return r;
}

}  // namespace

// The PCA in a weighted inner product: its basis orthonormal in it, its variances the weighted variance of
// the data, the fit's weights the projection's, the truncated projection's residual orthogonal (in it) to
// the basis used, and the same model copied or streamed, whatever the thread count.
TEST(Pca, AWeightedFitIsOrthonormalInItsInnerProduct) {
  const auto faces = noisy_faces(2400, 23, 7);
  std::vector<int> domain;
  for (int v = 0; v < 2400; ++v)
    if (v % 8 != 5) domain.push_back(v);
  const Eigen::VectorXd w = random_weights(static_cast<Eigen::Index>(domain.size()), 8);
  const Eigen::VectorXd W = per_row(w);
  const pca::PcaFit fit = pca::fit_pca_and_project(faces, domain, w, 1);
  const pca::PcaBasis& m = fit.basis;
  ASSERT_EQ(m.num_components(), 22);
  EXPECT_EQ(m.weights, w);
  const Eigen::MatrixXd G = m.basis.transpose() * W.asDiagonal() * m.basis;
  EXPECT_LT((G - Eigen::MatrixXd::Identity(22, 22)).cwiseAbs().maxCoeff(), 1e-10);
  // Not orthonormal in the Euclidean product (the weights are far from one).
  EXPECT_GT((m.basis.transpose() * m.basis - Eigen::MatrixXd::Identity(22, 22)).cwiseAbs().maxCoeff(), 0.05);
  double total = 0;
  for (const auto& f : faces) {
    const Eigen::VectorXd x = mesh::flatten(mesh::gather(f, domain)) - m.mean;
    total += x.dot(W.cwiseProduct(x));
  }
  EXPECT_NEAR(m.variance.sum(), total / 22.0, 1e-9 * total);
  const Eigen::MatrixXd b = pca::project(m, faces);
  EXPECT_LT((fit.scores - b).cwiseAbs().maxCoeff(), 1e-9 * b.cwiseAbs().maxCoeff());
  EXPECT_LT((pca::projector(m) * (mesh::flatten(mesh::gather(faces[3], domain)) - m.mean) - b.col(3))
                .cwiseAbs()
                .maxCoeff(),
            1e-9 * b.cwiseAbs().maxCoeff());
  for (int i : {0, 11, 22})
    EXPECT_LT((pca::reconstruct(m, b.col(i)) - mesh::gather(faces[static_cast<std::size_t>(i)], domain))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-8);
  const Eigen::VectorXd r = mesh::flatten(mesh::gather(faces[5], domain)) -
                            mesh::flatten(pca::reconstruct(m, pca::project(m, faces[5]).head(4)));
  EXPECT_LT((m.basis.leftCols(4).transpose() * W.cwiseProduct(r)).norm(), 1e-8);
  EXPECT_GT((m.basis.leftCols(4).transpose() * r).norm(), 1e-3);  // Euclidean: not orthogonal
  // The streamed fit (a copy limit of 0) is the copied one to rounding, and neither depends on the threads.
  const pca::PcaFit streamed = pca::fit_pca_and_project(faces, domain, w, 1, 0);
  EXPECT_LT((streamed.basis.basis - m.basis).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((streamed.scores - fit.scores).cwiseAbs().maxCoeff(), 1e-8 * b.cwiseAbs().maxCoeff());
  EXPECT_EQ(streamed.basis.weights, w);
  for (const std::size_t limit : {pca::kPcaCopyLimit, std::size_t{0}}) {
    const pca::PcaFit one = pca::fit_pca_and_project(faces, domain, w, 1, limit);
    const pca::PcaFit two = pca::fit_pca_and_project(faces, domain, w, 3, limit);
    EXPECT_EQ(one.basis.basis, two.basis.basis) << limit;
    EXPECT_EQ(one.scores, two.scores) << limit;
  }
  // Empty weights: the Euclidean fit, its bits.
  const pca::PcaFit plain = pca::fit_pca_and_project(faces, domain, Eigen::VectorXd(), 1);
  EXPECT_EQ(plain.basis.basis, pca::fit_pca_and_project(faces, domain, 1).basis.basis);
  EXPECT_EQ(plain.basis.weights.size(), 0);
  EXPECT_THROW(pca::fit_pca_and_project(faces, domain, w.head(10), 1), Error);
  Eigen::VectorXd zero = w;
  zero(3) = 0;
  EXPECT_THROW(pca::fit_pca_and_project(faces, domain, zero, 1), Error);
}

// The point of the weights: a vertex meshed twice (two copies, each with half the weight) is the same model
// as the vertex once: the same variances and modes on the original vertices. The Euclidean PCA counts the
// doubled vertices twice and changes.
TEST(Pca, AWeightedFitDoesNotDependOnHowDenselyARegionIsSampled) {
  const int n = 60, doubled = 20;  // vertices 0..19 appear twice in the dense version
  const auto faces = noisy_faces(n, 15, 9);
  std::vector<mesh::Vertices> dense;
  for (const auto& f : faces) {
    mesh::Vertices d(n + doubled, 3);
    d << f, f.topRows(doubled);
    dense.push_back(d);
  }
  std::vector<int> coarse_domain(n), dense_domain(n + doubled);
  for (int v = 0; v < n + doubled; ++v) {
    if (v < n) coarse_domain[static_cast<std::size_t>(v)] = v;
    dense_domain[static_cast<std::size_t>(v)] = v;
  }
  const Eigen::VectorXd w = random_weights(n, 10);
  Eigen::VectorXd wd(n + doubled);
  wd << w, w.head(doubled) / 2;
  wd.head(doubled) /= 2;
  const pca::PcaFit coarse = pca::fit_pca_and_project(faces, coarse_domain, w, 1);
  const pca::PcaFit fine = pca::fit_pca_and_project(dense, dense_domain, wd, 1);
  ASSERT_EQ(coarse.basis.num_components(), fine.basis.num_components());
  EXPECT_LT((fine.basis.variance - coarse.basis.variance).cwiseAbs().maxCoeff(),
            1e-10 * coarse.basis.variance(0));
  EXPECT_LT((fine.basis.basis.topRows(3 * n) - coarse.basis.basis).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((fine.scores - coarse.scores).cwiseAbs().maxCoeff(), 1e-9 * coarse.scores.cwiseAbs().maxCoeff());
  // The Euclidean fits of the two differ.
  const pca::PcaFit a = pca::fit_pca_and_project(faces, coarse_domain, 1);
  const pca::PcaFit b = pca::fit_pca_and_project(dense, dense_domain, 1);
  EXPECT_GT((b.basis.variance - a.basis.variance).cwiseAbs().maxCoeff(), 0.05 * a.basis.variance(0));
}

// statismo's readers want an orthonormal basis: the weighted model's first k components as the same
// Gaussian (mean, covariance) in a Euclidean-orthonormal basis; a Euclidean model's first k columns as they
// are.
TEST(Pca, TheEuclideanBasisIsTheSameGaussian) {
  const auto faces = noisy_faces(200, 14, 11);
  std::vector<int> domain;
  for (int v = 0; v < 200; v += 3) domain.push_back(v);
  const auto nd = static_cast<Eigen::Index>(domain.size());
  const pca::PcaFit fit = pca::fit_pca_and_project(faces, domain, random_weights(nd, 12), 1);
  const pca::PcaBasis& m = fit.basis;
  const int k = 6;
  const pca::EuclideanBasis e = pca::euclidean_basis(m, k);
  ASSERT_EQ(e.basis.cols(), k);
  EXPECT_LT((e.basis.transpose() * e.basis - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-12);
  for (int j = 1; j < k; ++j) EXPECT_GE(e.variance(j - 1), e.variance(j));
  const Eigen::MatrixXd Uk = m.basis.leftCols(k);
  const Eigen::MatrixXd ours = Uk * m.variance.head(k).asDiagonal() * Uk.transpose();
  const Eigen::MatrixXd theirs = e.basis * e.variance.asDiagonal() * e.basis.transpose();
  EXPECT_LT((ours - theirs).cwiseAbs().maxCoeff(), 1e-10 * ours.cwiseAbs().maxCoeff());
  // The change of weights: the same face.
  EXPECT_LT((e.basis * e.change - Uk).cwiseAbs().maxCoeff(), 1e-10);
  // The weighted basis's own columns are not orthonormal: the conversion did something.
  EXPECT_GT((Uk.transpose() * Uk - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 0.05);
  const pca::PcaBasis plain = pca::fit_pca(faces, domain);
  const pca::EuclideanBasis same = pca::euclidean_basis(plain, k);
  EXPECT_EQ(same.basis, plain.basis.leftCols(k));
  EXPECT_EQ(same.variance, plain.variance.head(k));
  EXPECT_THROW(pca::euclidean_basis(m, 99), Error);
  const pca::EuclideanBasis none = pca::euclidean_basis(m, 0);  // no component: an empty basis, no throw
  EXPECT_EQ(none.basis.rows(), m.basis.rows());
  EXPECT_EQ(none.basis.cols(), 0);
  EXPECT_EQ(none.variance.size(), 0);
}
