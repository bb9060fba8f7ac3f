#include "partface/mesh/mesh.hpp"

#include <cassert>

namespace partface::mesh {

Eigen::VectorXd flatten(const Vertices& V) {
  Eigen::VectorXd x(V.rows() * 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i) x.segment<3>(3 * i) = V.row(i).transpose();
  return x;
}

Vertices unflatten(const Eigen::VectorXd& x) {
  assert(x.size() % 3 == 0);
  Vertices V(x.size() / 3, 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i) V.row(i) = x.segment<3>(3 * i).transpose();
  return V;
}

Vertices gather(const Vertices& V, const std::vector<int>& indices) {
  Vertices out(static_cast<Eigen::Index>(indices.size()), 3);
  for (std::size_t k = 0; k < indices.size(); ++k) out.row(static_cast<Eigen::Index>(k)) = V.row(indices[k]);
  return out;
}

}  // namespace partface::mesh
