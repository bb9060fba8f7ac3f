#pragma once
// Geodesic distance by the heat method (Crane, Weischedel, Wardetzky 2013), as SPLOCS's reference
// implementation uses it (lib/README.md §9): heat flow for time t = factor * h^2 (h the mean edge length),
// the normalised negative gradient, then a Poisson solve. Precompute once per mesh, query many sources.
#include <Eigen/Core>
#include <Eigen/SparseCholesky>
#include <memory>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

class HeatGeodesics {
 public:
  // V: #V by 3, T: #T by 3 (a triangulation of one connected surface, or several: each gets its own
  // distances; vertices unreachable from a source get the largest distance found).
  HeatGeodesics(const Vertices& V, const Triangles& T, double time_factor = 10.0);
  ~HeatGeodesics();
  HeatGeodesics(HeatGeodesics&&) noexcept;

  // Distance of every vertex to `source` (#V), in V's unit; 0 at the source.
  Eigen::VectorXd distance(int source) const;

  double mean_edge_length() const { return h_; }

 private:
  struct Solvers;
  std::unique_ptr<Solvers> solvers_;
  Vertices V_;
  Triangles T_;
  Eigen::MatrixXd grad_;        // #T by 9: N x e_i / (2 A) for i = 0, 1, 2 (gradient of the hat functions)
  Eigen::MatrixXd cot_;         // #T by 3: cotangent of the angle at corner i
  std::vector<int> component_;  // #V: connected component of each vertex
  double h_ = 0;
};

// One-shot: the distance field from one source.
Eigen::VectorXd heat_geodesic_distance(const Vertices& V, const Triangles& T, int source,
                                       double time_factor = 10.0);

}  // namespace partface::mesh
