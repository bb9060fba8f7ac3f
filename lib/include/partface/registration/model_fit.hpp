#pragma once
// The model's prior for a raw scan: the part model's shape (every part's PCA weights, Eq. 1, composed by the
// part labels) and a rigid pose fitted to the scan by iterated closest points, so that the registration
// starts from a plausible face of the scan's shape (features in place, no bias of a rigid fit between two
// shapes) and holes and the back of the head follow the prior. Per iteration: the composed face posed, each
// active vertex's closest scan point (rejected beyond max_distance, on the scan's boundary, at normals
// apart); then one Gauss-Newton step in the pose (linearised rigid) and the shape's weights together, of
//   min sum_kept (x_v - u_v)^T (n n^T + mu I) (x_v - u_v) + lambda ||(w - w0) / sd||^2,
//   x_v = R (mean_v + B_v w) + t
// (u, n: the pair's scan point and its triangle's normal; point-to-plane with a little point-to-point,
// mu = 0.1), so that pairs may slide along the surface and the shape's features decide where each vertex
// goes. The weights w: first the parts' joint weights c (b_d = W_d c, the train faces' part weights'
// principal directions, sd 1, w0 = 0), so the parts move together as in a face and what the scan does
// not show follows from what it does; then every part's own b_d (sd the part's, w0 the joint fit).
#include <Eigen/Core>
#include <vector>

#include "partface/model/part_model.hpp"
#include "partface/registration/nonrigid_icp.hpp"

namespace partface::registration {

struct ModelFitOptions {
  // Rounds of pairs, pose and shape. The prior's weight falls geometrically from lambda_start to lambda over
  // the first anneal_iterations (stiff to soft: the pose and the large modes settle before the small ones
  // can bend the face along the surface), then stays. On six hard scans of sample-ict --raw (starts 3-10 mm
  // off), the correspondence error's median: 2.48 mm at a constant lambda and 60 rounds, 1.21 annealed over
  // 40 of 60, 0.92 over 150 of 200, 0.83 over 300 of 400 (the fit creeps along the surface). On the 19
  // validation scans, annealed over 110 of 150 to lambda 1: median 0.780 mm, p95 3.00, landmarks 1.91,
  // measurements 1.28; to lambda 0.1: 0.715, 2.84, 1.87, 1.23. With the joint step (pose and shape
  // together), 150 rounds: 0.576, 1.42, 1.40, 1.02; 250 rounds, the annealing ones coarse (stride 4):
  // 0.542, 1.31, 1.36, 1.00 at about the same cost. With the joint prior the fit's RMS settles about 40
  // rounds after the annealing (0.1576 mm at round 150, 0.1571 at 250, moving 0.01 mm a round): 170
  // rounds and 20 part rounds instead of 250 and 40, 0.366 (0.495) / 1.10 (1.81) / 0.61 / 0.36 ->
  // 0.366 (0.498) / 1.08 (1.78) / 0.60 / 0.35 (the figures below), the fit 10.2 -> 4.8 s.
  int iterations = 170;
  int anneal_iterations = 110;
  double lambda_start = 1e5;
  // The annealing rounds pair every coarse_stride-th active vertex only (the pose and the large modes need
  // few pairs; the prior and the landmarks weigh 1 / stride as much there), the rounds after them every one.
  int coarse_stride = 4;
  double max_distance = 10.0;  // mm
  double max_normal_angle_deg = 60.0;
  bool reject_boundary = true;
  double lambda = 0.1;  // the prior's weight at the end (mm^2 per unit of squared sd)
  // ModelFit::shape_sd is taken when the annealed weight first reaches this, so the face-or-not gate does
  // not move with the final weight (RegisterOptions::max_shape_sd has the figures).
  double shape_sd_lambda = 1.0;
  // The annealed rounds in the joint space of the parts' weights over the train faces (the model's scores,
  // sum_d k_d by #train: the parts move together as in a face, at most #train - 1 weights), then
  // part_iterations rounds of every part's weights on its own (as the model edits), their prior centred on
  // the joint fit at weight part_lambda, so that a face outside the train faces' span is still reached. Start
  // weights start the joint rounds at the joint weights nearest them. Off, or a model without scores: every
  // round per part, the prior centred on the mean.
  // The 19 validation scans of sample-ict --raw (seed 1), median (worst scan) / p95 (worst) / landmarks /
  // measurements, mm: parts only 0.542 (0.785) / 1.31 (1.82) / 1.36 / 1.00; joint only 0.359 (0.469) /
  // 1.11 (1.81) / 0.61 / 0.36; joint then 40 part rounds at part_lambda 0.1: 0.427 (0.532) / 1.03 (1.38) /
  // 0.62 / 0.37, at 10: 0.369 (0.512) / 1.08 (1.77) / 0.61 / 0.36, at 30: 0.366 (0.495) / 1.10 (1.81) /
  // 0.61 / 0.36. With a model of 40 train faces (the validation faces outside its span, as real faces are):
  // parts only 1.093 (1.93) / 3.61 / 2.03 / 1.40; joint only 1.035 (1.40) / 3.57 / 1.90 / 1.15, and a
  // 10-face model's joint fit leaves a 95th percentile surface distance over 2 mm; joint then 40 at 10:
  // 0.965 (1.41) / 3.43 / 1.76 / 1.00.
  bool joint_prior = true;
  int part_iterations = 20;
  double part_lambda = 30.0;
  // Every eigenvector of each part's PCA (the selection serves editing; the prior of a registration is the
  // whole per-part PCA), or only the selected ones.
  bool every_eigenvector = true;
  // The weights the rounds start from, per part (an empty vector: that part's mean).
  model::PartWeights start_weights;
  std::vector<char> active;  // #V: vertices that seek a correspondence (empty: all)
  int threads = 2;           // for the closest-point queries (the result does not depend on it)
  // Landmarks on the scan (mm): each pulls its weighted template vertices, point to point, with weight
  // landmark_weight^2 against 1 for a pair at the start, in the pose and in the shape of the part that holds
  // all its vertices.
  std::vector<NicpOptions::Landmark> landmarks;
  double landmark_weight = 10.0;
  // ... times (lambda_it / lambda_start)^landmark_fade, so that 1 mm of landmark noise does not outweigh
  // the pairs at the end (19 validation scans, 8 landmarks with 1 mm noise, median / p95 / landmarks /
  // measurements: 0.622 / 1.50 / 1.50 / 1.10 mm at a constant weight, 0.558 / 1.35 / 1.47 / 1.09 at 1/3).
  double landmark_fade = 1.0 / 3.0;
};

struct ModelFit {
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // the model's frame -> the scan's (rigid)
  model::PartWeights b;                                // per part, its eigenvectors' weights
  mesh::Vertices face;                                 // #V by 3, the composed face, the model's frame
  mesh::Vertices placed;                               // #V by 3, the same posed on the scan
  double rms = 0;                                      // the kept pairs' RMS distance (mm), last iteration
  double matched = 0;                                  // share of the active vertices kept, last iteration
  // sqrt(mean over every part's eigenvectors of (b_j / sd_j)^2) when the prior's weight reached
  // shape_sd_lambda: about 1 for a face like the train faces, far more for a surface that is no face (the
  // PCA bends it at great cost).
  double shape_sd = 0;
  bool joint = false;  // the rounds began in the joint prior (else each part's own prior throughout)
};

// start: the model's frame -> the scan's (for instance automatic_start's pose of the reference).
ModelFit fit_model(const model::PartModel& model, const mesh::Mesh& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& options = {});
ModelFit fit_model(const model::PartModel& model, const ScanSurface& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& options = {});

}  // namespace partface::registration
