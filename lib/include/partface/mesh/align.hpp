#pragma once
// Rigid alignment: Kabsch (rotation + translation, determinant fixed) and generalised Procrustes
// (lib/README.md §1).
#include <Eigen/Core>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::mesh {

struct Rigid {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

// The proper rotation and translation minimising sum |R p_i + t - q_i|^2 (P, Q: #n by 3, n >= 3).
Rigid kabsch(const Vertices& P, const Vertices& Q);

// The same, weighted: minimising sum w_i |R p_i + t - q_i|^2 (w: #n, non-negative, a positive sum; empty:
// every point alike, kabsch(P, Q)'s bits).
Rigid kabsch(const Vertices& P, const Vertices& Q, const Eigen::VectorXd& w);

// Rotation only, about the centroids: the R of kabsch(P, Q).
Eigen::Matrix3d kabsch_rotation(const Vertices& P, const Vertices& Q);

// Rotation from a 3x3 cross-covariance H = sum (p_i - p̄)(q_i - q̄)^T.
Eigen::Matrix3d rotation_from_covariance(const Eigen::Matrix3d& H);

Vertices apply(const Rigid& T, const Vertices& V);

// The transform that undoes T: R^T, -R^T t (R a rotation).
Rigid inverse(const Rigid& T);

// A rigid transform as the 4 by 4 matrix of homogeneous coordinates ([R t; 0 1]), and back (the matrix's
// top 3 by 4; its last row is not read).
Eigen::Matrix4d to_matrix(const Rigid& T);
Rigid rigid_of(const Eigen::Matrix4d& M);

struct ProcrustesResult {
  std::vector<Vertices> aligned;  // each face moved onto the mean
  Vertices mean;                  // #V by 3, in the frame of the first face's centroid-free pose
  int iterations = 0;
};

// Rigid generalised Procrustes of all faces to their mean, iterated until the mean moves less than
// `tolerance` (mm, max vertex displacement) or `max_iterations`. The faces are aligned on `threads` threads
// (the result does not depend on the count).
ProcrustesResult generalized_procrustes(const std::vector<Vertices>& faces, double tolerance = 1e-6,
                                        int max_iterations = 100, int threads = 2);
// The same, the faces moved in place (no second copy of them: a dense template's faces are gigabytes).
ProcrustesResult generalized_procrustes(std::vector<Vertices>&& faces, double tolerance = 1e-6,
                                        int max_iterations = 100, int threads = 2);
// Weighted: each Kabsch step minimises sum_i w_i |R p_i + t - q_i|^2 (weights: #V, non-negative, a positive
// sum; empty: every vertex alike, the functions above). The mean is the plain mean of the moved faces.
ProcrustesResult generalized_procrustes(std::vector<Vertices>&& faces, const Eigen::VectorXd& weights,
                                        double tolerance = 1e-6, int max_iterations = 100, int threads = 2);

}  // namespace partface::mesh
