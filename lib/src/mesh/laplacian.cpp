#include "partface/mesh/laplacian.hpp"

#include <Eigen/Geometry>
#include <map>

#include "partface/core/error.hpp"

namespace partface::mesh {

Laplacian cotangent_laplacian(const Vertices& V, const Triangles& T, double min_weight) {
  std::map<std::pair<int, int>, double> w;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int i = T(t, k), j = T(t, (k + 1) % 3), o = T(t, (k + 2) % 3);
      const Eigen::Vector3d a = V.row(i) - V.row(o), b = V.row(j) - V.row(o);
      const double cross = a.cross(b).norm();
      // A zero-area triangle contributes nothing rather than an infinite cotangent.
      const double cot = cross > 1e-300 ? a.dot(b) / cross : 0.0;
      w[{std::min(i, j), std::max(i, j)}] += 0.5 * cot;
    }
  }
  Laplacian out;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(w.size() * 4);
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(V.rows());
  for (auto [e, value] : w) {
    if (!(value >= min_weight)) {  // also catches NaN
      value = min_weight;
      ++out.clamped;
    }
    trip.emplace_back(e.first, e.second, value);
    trip.emplace_back(e.second, e.first, value);
    diag(e.first) -= value;
    diag(e.second) -= value;
  }
  for (Eigen::Index i = 0; i < V.rows(); ++i) trip.emplace_back(i, i, diag(i));
  out.L.resize(V.rows(), V.rows());
  out.L.setFromTriplets(trip.begin(), trip.end());
  return out;
}

}  // namespace partface::mesh
