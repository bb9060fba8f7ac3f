#include "partface/registration/register_scan.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "partface/base/error.hpp"
#include "partface/base/statistics.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::registration {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Vertices that repeat an earlier vertex's position exactly (scanners and OBJ exporters leave them at
// seams).
Eigen::Index duplicate_vertices(const mesh::Vertices& V) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index i = 0; i < V.rows(); ++i) order[static_cast<std::size_t>(i)] = i;
  const auto less = [&](Eigen::Index a, Eigen::Index b) {
    for (int k = 0; k < 3; ++k)
      if (V(a, k) != V(b, k)) return V(a, k) < V(b, k);
    return false;
  };
  std::sort(order.begin(), order.end(), less);
  Eigen::Index count = 0;
  for (std::size_t i = 1; i < order.size(); ++i) count += !less(order[i - 1], order[i]);
  return count;
}

// Share of the placed face vertices near the scan whose closest scan triangle faces the other way.
double opposed_share(const mesh::Vertices& placed, const mesh::Polygons& F, const std::vector<char>& face,
                     const ScanSurface& scan, double max_distance) {
  const mesh::Vertices N = mesh::vertex_normals(mesh::Mesh{placed, F});
  const auto closest = scan.tree->closest(placed);
  int near = 0, opposed = 0;
  for (Eigen::Index v = 0; v < placed.rows(); ++v) {
    if (!face[static_cast<std::size_t>(v)] || closest[static_cast<std::size_t>(v)].distance > max_distance)
      continue;
    ++near;
    opposed += N.row(v).dot(scan.normals.row(closest[static_cast<std::size_t>(v)].triangle)) < 0;
  }
  return near == 0 ? 0.0 : static_cast<double>(opposed) / near;
}

// The face's heights in the model's frame (y, mm): the gnathion - 5 mm to the trichion + 5 mm; unbounded
// without those landmarks.
std::pair<double, double> face_heights(const mesh::Vertices& V, const measure::Landmarks* landmarks) {
  if (!landmarks || !landmarks->has("gn") || !landmarks->has("tr"))
    return {-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  return {landmarks->position(V, "gn")(1) - 5.0, landmarks->position(V, "tr")(1) + 5.0};
}

}  // namespace

std::vector<char> face_region(const model::PartModel& m, const measure::Landmarks* landmarks) {
  const mesh::Vertices& V = m.reference.V;
  const auto n = V.rows();
  if (static_cast<Eigen::Index>(m.mask.labels.size()) != n)
    throw Error("registration: the model's mask is for another vertex count than its reference");
  double z_min = V.col(2).mean();
  if (landmarks && landmarks->has("t_r") && landmarks->has("t_l"))
    z_min = 0.5 * (landmarks->position(V, "t_r")(2) + landmarks->position(V, "t_l")(2)) + 10.0;
  const auto [y_min, y_max] = face_heights(V, landmarks);
  std::vector<char> face(static_cast<std::size_t>(n), 0);
  for (Eigen::Index v = 0; v < n; ++v) {
    const int label = m.mask.labels[static_cast<std::size_t>(v)];
    if (label == static_cast<int>(parts::Part::ears)) continue;
    face[static_cast<std::size_t>(v)] = label != static_cast<int>(parts::Part::mask) ||
                                        (V(v, 2) > z_min && V(v, 1) > y_min && V(v, 1) < y_max);
  }
  return face;
}

Eigen::Matrix4d registration_pose(const model::PartModel& m, const measure::Landmarks* landmarks,
                                  const mesh::Mesh& scan, const mesh::Mesh& registered,
                                  const std::string& name) {
  if (auto diff = mesh::topology_difference(m.reference, registered))
    throw file_error(name, *diff + " (model topology; partface register writes it)");
  const std::vector<char> face = face_region(m, landmarks);
  std::vector<int> face_vertices;
  for (std::size_t v = 0; v < face.size(); ++v)
    if (face[v]) face_vertices.push_back(static_cast<int>(v));
  // It must overlay the scan (the scan's frame, not --frame model's).
  std::vector<double> d;
  for (const auto& p : mesh::closest_surface_points(scan.V, mesh::triangulate(scan.F, scan.V),
                                                    mesh::gather(registered.V, face_vertices)))
    d.push_back(p.distance);
  if (const double median = quantile(d, 0.5); !(median < 2.0)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f", median);
    throw file_error(name, "lies " + std::string(buf) +
                               " mm from the scan (median over the face): not its registration in the "
                               "scan's frame (partface register without --frame model)");
  }
  return mesh::to_matrix(
      mesh::kabsch(mesh::gather(m.reference.V, face_vertices), mesh::gather(registered.V, face_vertices)));
}

std::vector<char> fit_region(const model::PartModel& m, const measure::Landmarks* landmarks) {
  std::vector<char> fit = face_region(m, landmarks);
  const mesh::Vertices& V = m.reference.V;
  constexpr int ears = static_cast<int>(parts::Part::ears), mask = static_cast<int>(parts::Part::mask);
  double z_back = std::numeric_limits<double>::infinity();
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    if (m.mask.labels[static_cast<std::size_t>(v)] == ears) z_back = std::min(z_back, V(v, 2) - 5.0);
  const auto [y_min, y_max] = face_heights(V, landmarks);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const int label = m.mask.labels[static_cast<std::size_t>(v)];
    if (label == ears || (label == mask && V(v, 2) > z_back && V(v, 1) > y_min && V(v, 1) < y_max))
      fit[static_cast<std::size_t>(v)] = 1;
  }
  return fit;
}

RegisterResult register_scan(const model::PartModel& m, const measure::Landmarks* landmarks,
                             const mesh::Mesh& scan_in, const RegisterOptions& o, const Reporter& reporter) {
  if (scan_in.F.empty() || scan_in.num_vertices() < 100)
    throw Error("the scan has " + std::to_string(scan_in.num_vertices()) + " vertices and " +
                std::to_string(scan_in.F.size()) + " polygons: too few to hold a face");
  if (!scan_in.V.allFinite()) throw Error("the scan has a vertex with a coordinate that is not a number");
  RegisterResult r;
  const mesh::Mesh& scan = scan_in;
  ScanSurface surface(scan);
  if (const auto dup = duplicate_vertices(scan.V))
    r.warnings.push_back(format("%ld of the scan's %d vertices repeat another's position (seams); kept",
                                static_cast<long>(dup), scan.num_vertices()));
  const mesh::Vertices& ref = m.reference.V;
  r.face = face_region(m, landmarks);
  const std::vector<char> fit = o.fit_ears ? fit_region(m, landmarks) : r.face;
  std::vector<int> face_vertices;
  for (Eigen::Index v = 0; v < ref.rows(); ++v)
    if (r.face[static_cast<std::size_t>(v)]) face_vertices.push_back(static_cast<int>(v));
  Progress progress(reporter, "register", 3);

  // 1. The start: rigid, model's frame -> the scan's.
  auto t0 = Clock::now();
  Eigen::Matrix4d start = Eigen::Matrix4d::Identity();
  std::vector<NicpOptions::Landmark> nicp_landmarks;
  if (o.start_pose) {
    start = *o.start_pose;
  } else if (!o.landmarks.empty()) {
    if (!landmarks) throw Error("landmarks were given but the model has none (build it with measurements)");
    if (o.landmarks.size() < 5)
      throw Error("a landmark start needs at least 5 landmarks; " + std::to_string(o.landmarks.size()) +
                  " given");
    Eigen::Matrix3Xd P(3, static_cast<Eigen::Index>(o.landmarks.size())), Q(3, P.cols());
    for (std::size_t k = 0; k < o.landmarks.size(); ++k) {
      const auto& named = o.landmarks[k];
      if (!landmarks->has(named.name))
        throw Error("landmark '" + named.name + "' is not among the model's landmarks");
      const auto& l = landmarks->at(named.name);
      P.col(static_cast<Eigen::Index>(k)) = landmarks->position(ref, named.name);
      Q.col(static_cast<Eigen::Index>(k)) = named.point;
      NicpOptions::Landmark nl{l.vertices, l.weights, named.point};
      if (nl.weights.empty())
        nl.weights.assign(l.vertices.size(), 1.0 / static_cast<double>(l.vertices.size()));
      nicp_landmarks.push_back(std::move(nl));
    }
    const Eigen::Matrix4d similar = Eigen::umeyama(P, Q, true);
    const double scale = std::cbrt(similar.topLeftCorner<3, 3>().determinant());
    if (!(scale > 0.6 && scale < 1.6))
      throw Error(
          format("the landmarks put the scan at %.3g times the template's size: a wrong unit "
                 "(--unit) or misnamed landmarks",
                 scale));
    start = mesh::to_matrix(mesh::kabsch(P.transpose(), Q.transpose()));
  } else {
    start = automatic_start(mesh::gather(ref, face_vertices), surface, o.threads).T;
  }
  // Inward-facing normals (a reversed winding): every correspondence would be rejected at its normal.
  if (opposed_share(transform(start, ref), m.reference.F, r.face, surface, o.nicp.max_distance) > 0.5) {
    surface.flip();
    r.warnings.push_back("the scan's normals point inwards (its polygons wind the other way); reversed");
  }
  r.start_s = seconds_since(t0);
  progress.step();

  // 2. The model's prior: pose and shape.
  t0 = Clock::now();
  mesh::Vertices placed = transform(start, ref);
  r.pose = start;
  bool joint_fit = false;
  if (o.model_fit) {
    ModelFitOptions fo = o.fit;
    fo.active = fit;
    fo.threads = o.threads;
    fo.landmarks = nicp_landmarks;
    fo.landmark_weight = o.landmark_weight;
    const ModelFit fit = fit_model(m, surface, start, fo);
    placed = fit.placed;
    r.pose = fit.pose;
    r.shape_sd = fit.shape_sd;
    joint_fit = fit.joint;
  }
  r.fit_s = seconds_since(t0);
  r.start = start;
  r.prior = placed;
  progress.step();

  // 3. Non-rigid ICP from the prior.
  t0 = Clock::now();
  NicpOptions no = o.nicp;
  no.active = fit;
  no.threads = o.threads;
  // After the model's fit the given landmarks have placed the face; the non-rigid step follows the pairs
  // alone. Their term there pulled each landmark's vertices onto its given point, noise and all (19
  // validation scans, 8 landmarks with 1 mm noise: landmarks 0.71 -> 0.60 mm, measurements 0.49 -> 0.35 mm
  // without it, the median and the 95th percentile unchanged). From a rigid start (no fit) NICP keeps them.
  if (!o.model_fit) no.landmarks = nicp_landmarks;
  no.landmark_weight = o.landmark_weight;
  if (o.model_fit) {
    std::vector<double> softer;
    for (const double alpha : no.stiffness)
      if (alpha <= o.stiffness_after_fit) softer.push_back(alpha);
    if (!softer.empty()) no.stiffness = softer;
  }
  if (o.nonrigid) {
    NicpResult nicp = nonrigid_icp(mesh::Mesh{placed, m.reference.F}, surface, no);
    r.V = std::move(nicp.V);
    r.distance = std::move(nicp.distance);
    r.matched = std::move(nicp.matched);
  } else {
    // The prior alone: its distances and matches as NICP would judge them (no iteration).
    no.stiffness.clear();
    NicpResult none = nonrigid_icp(mesh::Mesh{placed, m.reference.F}, surface, no);
    r.V = placed;
    r.distance = std::move(none.distance);
    r.matched.assign(static_cast<std::size_t>(ref.rows()), 0);
    for (Eigen::Index v = 0; v < ref.rows(); ++v)
      r.matched[static_cast<std::size_t>(v)] = r.distance(v) <= no.max_distance;
  }
  r.nicp_s = seconds_since(t0);
  progress.step();
  progress.done();

  // The readout and the gate.
  std::vector<double> d, prior;
  const auto prior_closest = surface.tree->closest(mesh::gather(placed, face_vertices), o.threads);
  for (std::size_t k = 0; k < face_vertices.size(); ++k) {
    const auto v = static_cast<std::size_t>(face_vertices[k]);
    if (!r.matched[v]) continue;
    d.push_back(r.distance(static_cast<Eigen::Index>(v)));
    prior.push_back(prior_closest[k].distance);
  }
  r.matched_share = face_vertices.empty() ? 0.0 : static_cast<double>(d.size()) / face_vertices.size();
  r.median_mm = quantile(d, 0.5);
  r.p95_mm = quantile(d, 0.95);
  r.model_fit_median_mm = quantile(prior, 0.5);
  r.model_fit_p95_mm = quantile(prior, 0.95);
  for (std::size_t k = 0; k < o.landmarks.size(); ++k)
    r.landmark_mm.emplace_back(o.landmarks[k].name,
                               (landmarks->position(r.V, o.landmarks[k].name) - o.landmarks[k].point).norm());
  // The non-rigid step lands every matched vertex on the scan by construction (its last stiffness is soft),
  // so its surface distance says little; the model's fit says whether the face model explains the scan.
  const double gate_p95 = o.model_fit ? r.model_fit_p95_mm : r.p95_mm;
  const double shape_sd_limit = joint_fit ? o.max_shape_sd : o.max_shape_sd_part_prior;
  if (r.matched_share < 0.2)
    r.refusal = format(
        "only %.0f%% of the template's face region found the scan (a fifth at least, %.0f%% for a "
        "good registration): too little of a face, or none",
        100 * r.matched_share, 100 * o.min_matched);
  else if (o.model_fit && r.shape_sd > shape_sd_limit)
    r.refusal = format(
        "does not look like a face: the model's best fit lies %.2f sd per eigenvector from the "
        "mean face (faces lie under %.2f)",
        r.shape_sd, shape_sd_limit);
  else if (r.matched_share < o.min_matched)
    r.refusal = format("%.0f%% of the template's face region found a match, under the %.0f%% needed",
                       100 * r.matched_share, 100 * o.min_matched);
  else if (gate_p95 > o.max_p95_mm)
    r.refusal =
        format("the face's 95th-percentile surface distance (%s) is %.2f mm, over the %.2f mm allowed",
               o.model_fit ? "the model's fit" : "registered", gate_p95, o.max_p95_mm);
  return r;
}

}  // namespace partface::registration
