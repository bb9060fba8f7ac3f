#pragma once
// Registration of a template to a raw scan (another topology, holes, a cut neck, any pose): a similarity
// start by trimmed point-to-plane ICP, then optimal-step non-rigid ICP (Amberg, Romdhani and Vetter 2007,
// the paper's reference [2]): one affine transform per template vertex, stiff to soft.
//
// NICP, per stiffness alpha of the schedule: minimise over X (#V blocks of 4 by 3)
//   alpha^2 sum_edges ||G (X_i - X_j)||^2 + sum_i w_i^2 ||[v_i; 1]^T X_i - u_i||^2
// (G = diag(1, 1, 1, gamma); u_i the closest scan point of the deformed vertex i; w_i 0 where the
// correspondence is rejected: farther than max_distance, on the scan's boundary, or with normals more than
// max_normal_angle_deg apart, so holes and a cut neck pull nothing). The normal equations (#V 4 square,
// sparse) are factored once per iteration, their pattern analysed once.
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "partface/mesh/mesh.hpp"
#include "partface/mesh/surface.hpp"

namespace partface::registration {

struct NicpOptions {
  std::vector<double> stiffness = {50, 20, 10, 5, 2, 1};  // alpha, stiff to soft
  // Per stiffness, iterations (correspondences found again each), fewer once no vertex moves more than
  // tolerance (3 at each of 6 stiffnesses: 19.8 s and a median error of 1.12 mm on BM_RegisterRawScan, 10:
  // 59 s and 1.06 mm).
  int max_iterations_per_step = 3;
  double tolerance = 0.02;     // mm
  double gamma = 1.0;          // weight of the translation in the stiffness term
  double max_distance = 10.0;  // mm
  double max_normal_angle_deg = 60.0;
  bool reject_boundary = true;
  std::vector<char> active;  // #V of the template: vertices that seek a correspondence (empty: all)
  // The unknowns: the vertices within this many edges of an active one; the others keep their place.
  int free_rings = 3;
  int threads = 2;  // for the closest-point queries (the result does not depend on it)
  // The landmark term: beta^2 ||sum_k w_k [v_k; 1]^T X_k - l||^2 per landmark, beta = landmark_weight times
  // alpha / the first alpha (strong while stiff, fading as the surface softens, Amberg et al.'s schedule).
  struct Landmark {
    std::vector<int> vertices;
    std::vector<double> weights;  // one per vertex, summing to 1
    Eigen::Vector3d target;       // on the scan, mm
  };
  std::vector<Landmark> landmarks;
  double landmark_weight = 10.0;
};

// A scan prepared once for every step of a registration: its triangles, their closest-point tree, unit
// normals and the triangles touching its boundary. Throws for a scan without a surface.
struct ScanSurface {
  explicit ScanSurface(const mesh::Mesh& scan);
  // The other winding: the normals negated (the triangles stay as the tree and its barycentric
  // coordinates have them).
  void flip();
  // Closest points of the rows of `points` with which[i] (empty: all); the others get triangle 0 and an
  // infinite distance, so that no test keeps them.
  // hints: #points surface points near the answers (an iterated fit's previous round), or empty.
  std::vector<mesh::SurfacePoint> closest(const mesh::Vertices& points, const std::vector<char>& which,
                                          int threads,
                                          const std::vector<mesh::SurfacePoint>& hints = {}) const;
  mesh::Vertices V;               // #S by 3, mm
  mesh::Triangles triangles;      // #T by 3
  Eigen::MatrixXd normals;        // #T by 3
  std::vector<char> on_boundary;  // #T
  std::shared_ptr<const mesh::ClosestPoints> tree;
};

struct NicpResult {
  mesh::Vertices V;           // #V by 3: the deformed template
  Eigen::VectorXd distance;   // #V: to the closest scan point at the end (mm)
  std::vector<char> matched;  // #V: kept a correspondence in the last iteration
  int iterations = 0;
};

// source: the template, already placed on the scan (a similarity start); scan: a triangle mesh (mm).
NicpResult nonrigid_icp(const mesh::Mesh& source, const mesh::Mesh& scan, const NicpOptions& options = {});
NicpResult nonrigid_icp(const mesh::Mesh& source, const ScanSurface& scan, const NicpOptions& options = {});

// A similarity (4 by 4: uniform scale times rotation, translation; rigid when !scale) that moves the points
// `moving` (#P by 3) onto the surface of `target`: `iterations` rounds of point-to-plane ICP from `start`,
// each keeping the `keep` share of the correspondences that are nearest (the scan covers only part of the
// template).
// rms: the kept correspondences' RMS distance at the end (mm).
struct SimilarityFit {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  double rms = 0;
};
SimilarityFit similarity_icp(const mesh::Vertices& moving, const mesh::Mesh& target,
                             const Eigen::Matrix4d& start, int iterations = 30, double keep = 0.8,
                             bool scale = true);

// The automatic start (both in mm): the template's points `moving` turned about their up (y) axis by every
// yaw in [-90, 90] degrees (steps of 30), pitch and roll in {-20, 0, 20} (63 rotations), centred on the scan,
// each refined by a coarse rigid ICP on a subsample (the rotations shared by `threads`); the best by trimmed
// RMS (the first of equals), refined on every point.
SimilarityFit automatic_start(const mesh::Vertices& moving, const mesh::Mesh& scan, int threads = 2);
SimilarityFit automatic_start(const mesh::Vertices& moving, const ScanSurface& scan, int threads = 2);

// Applies a 4 by 4 similarity to points.
mesh::Vertices transform(const Eigen::Matrix4d& T, const mesh::Vertices& V);
// Applies the inverse of a rigid 4 by 4 (R^T (x - t)): a registration's scan-frame points in the model's
// frame.
mesh::Vertices inverse_rigid_transform(const Eigen::Matrix4d& T, const mesh::Vertices& V);

// Unit normal of every triangle (#T by 3; zero rows for degenerate ones), and per triangle whether a corner
// lies on the surface's boundary (the correspondences a registration rejects there).
Eigen::MatrixXd triangle_normals(const mesh::Vertices& V, const mesh::Triangles& T);
std::vector<char> boundary_triangles(const mesh::Triangles& T, Eigen::Index num_vertices);

}  // namespace partface::registration
