#include "partface/mesh/laplacian.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
#include <vector>

#include "partface/base/error.hpp"

namespace partface::mesh {

Laplacian cotangent_laplacian(const Vertices& V, const Triangles& T, double min_weight) {
  // Every corner's half-cotangent on its opposite edge, then the edges in ascending order, each edge's
  // halves summed in the order they came (a stable sort: the sums of a map keyed by edge, without its nodes).
  std::vector<std::pair<std::uint64_t, double>> halves;
  halves.reserve(static_cast<std::size_t>(3 * T.rows()));
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const int i = T(t, k), j = T(t, (k + 1) % 3), o = T(t, (k + 2) % 3);
      const Eigen::Vector3d a = V.row(i) - V.row(o), b = V.row(j) - V.row(o);
      const double cross = a.cross(b).norm();
      // A zero-area triangle contributes nothing rather than an infinite cotangent.
      const double cot = cross > 1e-300 ? a.dot(b) / cross : 0.0;
      const auto lo = static_cast<std::uint32_t>(std::min(i, j)),
                 hi = static_cast<std::uint32_t>(std::max(i, j));
      halves.emplace_back((std::uint64_t{lo} << 32) | hi, 0.5 * cot);
    }
  }
  std::stable_sort(halves.begin(), halves.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<std::pair<std::pair<int, int>, double>> w;
  for (std::size_t k = 0; k < halves.size();) {
    double sum = 0.0;
    std::size_t m = k;
    for (; m < halves.size() && halves[m].first == halves[k].first; ++m) sum += halves[m].second;
    w.push_back(
        {{static_cast<int>(halves[k].first >> 32), static_cast<int>(halves[k].first & 0xffffffffu)}, sum});
    k = m;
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
