#pragma once
// The model's prior for a raw scan: the part model's shape (every part's PCA weights, Eq. 1, composed by the
// part labels) and a rigid pose fitted to the scan by iterated closest points, so that the registration
// starts from a plausible face of the scan's shape (features in place, no bias of a rigid fit between two
// shapes) and holes and the back of the head follow the prior. Per iteration: the composed face posed, each
// active vertex's closest scan point (rejected beyond max_distance, on the scan's boundary, at normals
// apart); the pose by Kabsch on the kept pairs; each part's weights by regularised least squares
//   min_b sum_kept ||mean_v + B_v b - u'_v||^2 + lambda ||b / sd||^2     (u' the target in the model's
//   frame).
#include <Eigen/Core>
#include <vector>

#include "partface/model/part_model.hpp"

namespace partface::registration {

struct ModelFitOptions {
  int iterations = 30;
  double max_distance = 10.0;  // mm
  double max_normal_angle_deg = 60.0;
  bool reject_boundary = true;
  double lambda = 1.0;       // the prior's weight (mm^2 per unit of squared sd)
  std::vector<char> active;  // #V: vertices that seek a correspondence (empty: all)
};

struct ModelFit {
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // the model's frame -> the scan's (rigid)
  model::PartWeights b;                                // per part, its selected eigenvectors' weights
  mesh::Vertices face;                                 // #V by 3, the composed face, the model's frame
  mesh::Vertices placed;                               // #V by 3, the same posed on the scan
  double rms = 0;                                      // the kept pairs' RMS distance (mm), last iteration
  double matched = 0;                                  // share of the active vertices kept, last iteration
};

// start: the model's frame -> the scan's (for instance automatic_start's pose of the reference).
ModelFit fit_model(const model::PartModel& model, const mesh::Mesh& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& options = {});

}  // namespace partface::registration
