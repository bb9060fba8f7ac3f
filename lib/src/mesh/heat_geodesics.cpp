#include "partface/mesh/heat_geodesics.hpp"

#include <Eigen/Geometry>
#include <limits>

#include "partface/base/error.hpp"
#include "partface/mesh/laplacian.hpp"

namespace partface::mesh {

struct HeatGeodesics::Solvers {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> heat, poisson;
};

HeatGeodesics::HeatGeodesics(const Vertices& V, const Triangles& T, double time_factor)
    : solvers_(std::make_unique<Solvers>()), V_(V), T_(T) {
  if (V.rows() == 0 || T.rows() == 0) throw Error("heat geodesics: empty mesh");
  const Eigen::Index n = V.rows();
  grad_.resize(T.rows(), 9);
  cot_.resize(T.rows(), 3);
  Eigen::VectorXd mass = Eigen::VectorXd::Zero(n);
  double edge_sum = 0;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3d p[3] = {V.row(T(t, 0)), V.row(T(t, 1)), V.row(T(t, 2))};
    const Eigen::Vector3d nrm = (p[1] - p[0]).cross(p[2] - p[0]);
    const double area2 = nrm.norm();  // twice the area
    const Eigen::Vector3d N = area2 > 0 ? Eigen::Vector3d(nrm / area2) : Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d e = p[(i + 2) % 3] - p[(i + 1) % 3];  // edge opposite corner i, counter-clockwise
      const Eigen::Vector3d g = area2 > 0 ? Eigen::Vector3d(N.cross(e) / area2) : Eigen::Vector3d::Zero();
      grad_.block<1, 3>(t, 3 * i) = g.transpose();
      const Eigen::Vector3d a = p[(i + 1) % 3] - p[i], b = p[(i + 2) % 3] - p[i];
      cot_(t, i) = area2 > 0 ? a.dot(b) / area2 : 0.0;
      mass(T(t, i)) += area2 / 6.0;
      edge_sum += e.norm();
    }
  }
  // Components by union-find over the triangles' edges.
  std::vector<int> root(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) root[static_cast<std::size_t>(i)] = static_cast<int>(i);
  const auto find = [&](int x) {
    while (root[x] != x) x = root[x] = root[root[x]];
    return x;
  };
  for (Eigen::Index f = 0; f < T.rows(); ++f)
    for (int i = 0; i < 3; ++i) root[find(T(f, i))] = find(T(f, (i + 1) % 3));
  component_.resize(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) component_[static_cast<std::size_t>(i)] = find(static_cast<int>(i));
  h_ = edge_sum / static_cast<double>(3 * T.rows());
  const double t = time_factor * h_ * h_;
  // The unclamped cotangent Laplacian: negative semidefinite whatever the angles.
  const auto L = mesh::cotangent_laplacian(V, T, -std::numeric_limits<double>::infinity()).L;
  Eigen::SparseMatrix<double> M(n, n);
  std::vector<Eigen::Triplet<double>> diag;
  for (Eigen::Index i = 0; i < n; ++i) diag.emplace_back(i, i, mass(i) > 0 ? mass(i) : 1e-12);
  M.setFromTriplets(diag.begin(), diag.end());
  solvers_->heat.compute(Eigen::SparseMatrix<double>(M - t * L));
  // -L is singular (constants); a tiny mass term pins the constant without changing the gradients.
  solvers_->poisson.compute(Eigen::SparseMatrix<double>(-L + 1e-8 * M));
  if (solvers_->heat.info() != Eigen::Success || solvers_->poisson.info() != Eigen::Success)
    throw Error("heat geodesics: factorisation failed (degenerate mesh?)");
}

HeatGeodesics::~HeatGeodesics() = default;
HeatGeodesics::HeatGeodesics(HeatGeodesics&&) noexcept = default;

Eigen::VectorXd HeatGeodesics::distance(int source) const {
  const Eigen::Index n = V_.rows();
  if (source < 0 || source >= n) throw Error("heat geodesics: source vertex out of range");
  Eigen::VectorXd delta = Eigen::VectorXd::Zero(n);
  delta(source) = 1.0;
  const Eigen::VectorXd u = solvers_->heat.solve(delta);
  Eigen::VectorXd div = Eigen::VectorXd::Zero(n);
  for (Eigen::Index t = 0; t < T_.rows(); ++t) {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int i = 0; i < 3; ++i) g += u(T_(t, i)) * grad_.block<1, 3>(t, 3 * i).transpose();
    const double len = g.norm();
    if (len <= 0) continue;
    const Eigen::Vector3d X = -g / len;
    // Integrated divergence at corner i: 1/2 (cot θ_j (e_ij . X) + cot θ_k (e_ik . X)), θ opposite the edge.
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3, k = (i + 2) % 3;
      const Eigen::Vector3d pi = V_.row(T_(t, i)), pj = V_.row(T_(t, j)), pk = V_.row(T_(t, k));
      div(T_(t, i)) += 0.5 * (cot_(t, k) * (pj - pi).dot(X) + cot_(t, j) * (pk - pi).dot(X));
    }
  }
  Eigen::VectorXd phi = solvers_->poisson.solve(-div);
  // Vertices of other components get the largest distance found in the source's.
  const double lo = phi(source);
  const int c = component_[static_cast<std::size_t>(source)];
  double hi = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    phi(i) = std::max(0.0, phi(i) - lo);
    if (component_[static_cast<std::size_t>(i)] == c) hi = std::max(hi, phi(i));
  }
  for (Eigen::Index i = 0; i < n; ++i)
    if (component_[static_cast<std::size_t>(i)] != c) phi(i) = hi;
  return phi;
}

Eigen::VectorXd heat_geodesic_distance(const Vertices& V, const Triangles& T, int source,
                                       double time_factor) {
  return HeatGeodesics(V, T, time_factor).distance(source);
}

}  // namespace partface::mesh
