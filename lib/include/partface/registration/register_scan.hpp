#pragma once
// A raw scan registered to the model's template (lib/README.md, "Registration"): the steps of `partface
// register` as one function. The scan in mm (any pose, topology, holes, a cut neck); a similarity start from
// landmarks when given (at least 5), else automatic_start over the face region; the part model fitted to it
// (pose and per-part weights: where the scan has no data, the face follows the model's prior); then
// non-rigid ICP from that fit, the landmarks pulling during the stiff steps. The result is checked: the
// share of the face region that found a match and its 95th-percentile surface distance, and whether the
// scan is a face at all.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/model/part_model.hpp"
#include "partface/registration/model_fit.hpp"
#include "partface/registration/nonrigid_icp.hpp"

namespace partface::registration {

// The template's face region (#V flags): every part but the ears, and the mask in front of the ears (z
// above the tragions' plane plus 10 mm) between the chin (gnathion - 5 mm) and the hairline (trichion + 5
// mm), in the model's frame (y up, z forward). Without those landmarks: the non-ear parts and the mask in
// front of the template's middle.
std::vector<char> face_region(const model::PartModel& model, const measure::Landmarks* landmarks);

// The region that pairs with the scan (#V flags): the face region, the ears, and the mask between them (z
// in front of the ears' back minus 5 mm, the face region's heights). The ears and the sides of the head
// follow the scan where it has them (rejected pairs pull nothing where it does not) and are the model's
// prediction elsewhere; the gate and the readout stay on the face region.
std::vector<char> fit_region(const model::PartModel& model, const measure::Landmarks* landmarks);

// The pose (model -> scan, 4x4 rigid) of a registration made before (`partface register`, the scan's frame,
// mm): the rigid fit of the template's face region onto it. Throws partface::Error naming `name` when
// `registered` is not in the model's topology or does not overlay the scan (median distance over the face
// region 2 mm or more: a registration in the model's frame, or another scan's).
Eigen::Matrix4d registration_pose(const model::PartModel& model, const measure::Landmarks* landmarks,
                                  const mesh::Mesh& scan, const mesh::Mesh& registered,
                                  const std::string& name);

struct NamedPoint {
  std::string name;       // a landmark name of the model's landmarks (landmark_names())
  Eigen::Vector3d point;  // in the scan's frame, mm
};

struct RegisterOptions {
  std::vector<NamedPoint> landmarks;  // empty: the automatic start; else at least 5
  // A known pose (the model's frame -> the scan's, rigid), used as the start instead of landmarks or the
  // automatic search (a study's start from the truth).
  std::optional<Eigen::Matrix4d> start_pose;
  bool model_fit = true;  // false: NICP from the start's rigid placement of the mean
  bool nonrigid = true;   // false: the model fit alone (a test's control)
  ModelFitOptions fit;    // its active flags are set to the fit region (the face region without fit_ears)
  NicpOptions nicp;       // its active flags are set as the fit's
  bool fit_ears = true;   // false: only the face region pairs (the ears are the model's prediction)
  // After the model's fit, NICP starts at this stiffness (the schedule's stiffer steps dropped): the prior is
  // in place and they move nothing (on six hard scans of sample-ict --raw the correspondence error's median
  // 0.948 mm from 50, 0.953 from 5, at half the time).
  double stiffness_after_fit = 5.0;
  double landmark_weight = 10.0;  // per landmark, relative to one correspondence, at the stiffest step
  int threads = 2;                // for every step (the start's rotations, the closest points)
  // The quality gate: at least this share of the face region matched, at most this 95th percentile of the
  // matched face vertices' surface distance (mm) after the model fit (after NICP without one).
  double min_matched = 0.70;
  double max_p95_mm = 2.0;
  // A scan is no face when the model's fit to it lies farther than this from the mean face (shape_sd).
  // With the joint prior: sample-ict --raw's 19 validation scans 0.90-1.20 with the default model, up to
  // 1.71 with a model of 40 faces; a sphere 3.33 and a box 3.72 with the default model, 5.9 and 5.3 with 40
  // faces, 5.4 and 4.6 with 10. With the parts' own priors only (ModelFit::joint false): faces 0.47-0.60,
  // a sphere 1.48 (the default model) to 4.9 (10 faces), a box 1.89 to 4.2, so that gate cannot be as
  // wide and still lets a sphere through with the default model.
  double max_shape_sd = 2.5;
  double max_shape_sd_part_prior = 1.5;
};

struct RegisterResult {
  mesh::Vertices V;                  // #V by 3: the template fitted to the scan, the scan's frame, mm
  Eigen::Matrix4d pose;              // the model's frame -> the scan's (rigid, the model fit's)
  Eigen::Matrix4d start;             // the start's pose (rigid)
  mesh::Vertices prior;              // #V by 3: the model fit placed on the scan (the start without a fit)
  Eigen::VectorXd distance;          // #V: to the scan's surface (mm)
  std::vector<char> matched;         // #V: kept a correspondence at the end
  std::vector<char> face;            // #V: the face region
  double median_mm = 0, p95_mm = 0;  // surface distance over the matched face-region vertices
  double matched_share = 0;          // of the face region
  double model_fit_median_mm = 0, model_fit_p95_mm = 0;  // the model fit's, over the same vertices
  double shape_sd = 0;  // the model fit's distance from the mean face (ModelFit::shape_sd)
  std::vector<std::pair<std::string, double>> landmark_mm;  // given landmarks: distance to the registered
  double start_s = 0, fit_s = 0, nicp_s = 0;
  std::vector<std::string> warnings;  // flipped normals, duplicate vertices, ...
  // Empty when the registration passes the gate; else one line saying which test failed and by how much.
  std::string refusal;
};

// Throws partface::Error for a scan that cannot be registered at all (no surface, too few vertices, fewer
// than 5 known landmarks, a landmark name the model lacks), with one line naming the problem.
RegisterResult register_scan(const model::PartModel& model, const measure::Landmarks* landmarks,
                             const mesh::Mesh& scan, const RegisterOptions& options = {},
                             const Reporter& reporter = {});

}  // namespace partface::registration
