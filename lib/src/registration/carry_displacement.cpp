#include "partface/registration/carry_displacement.hpp"

#include "partface/base/error.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::registration {

Eigen::MatrixXd carry_displacement(const mesh::Mesh& registered, const mesh::Vertices& displacement,
                                   const mesh::Vertices& points, int threads) {
  if (displacement.rows() != registered.V.rows())
    throw Error("carry displacement: one displacement per registered vertex is needed");
  const mesh::Triangles tri = mesh::triangulate(registered.F, registered.V);
  const auto at = mesh::ClosestPoints(registered.V, tri).closest(points, threads);
  return mesh::interpolate(tri, displacement, at);
}

}  // namespace partface::registration
