#pragma once
// An edit of a registered face carried to the raw scan it was registered to (partface edit --scan).
#include <Eigen/Core>

#include "partface/mesh/mesh.hpp"

namespace partface::registration {

// Each point's displacement (#P by 3): `displacement` (#V by 3, per vertex of `registered`, the template's
// topology placed on the scan) interpolated at the point's closest point on the registered surface. A row
// is exactly zero where the corners of that closest triangle do not move, so the scan's vertices outside an
// edit keep their bits.
Eigen::MatrixXd carry_displacement(const mesh::Mesh& registered, const mesh::Vertices& displacement,
                                   const mesh::Vertices& points, int threads = 2);

}  // namespace partface::registration
