#include "partface/experiments/differences.hpp"

#include "partface/base/error.hpp"
#include "partface/blend/blender.hpp"
#include "partface/blend/fast_blender.hpp"
#include "partface/build/build.hpp"
#include "partface/mesh/align.hpp"
#include "partface/model/geometric_error.hpp"

namespace partface::experiments {

std::vector<char> face_region(const model::MorphableModel& file) {
  const auto& V = file.model.reference.V;
  const auto& lm = file.anthropometry.landmarks;
  for (const char* name : {"t_r", "t_l", "prn", "n", "gn", "tr"})
    if (!lm.has(name)) throw Error(std::string("face region: the landmarks have no ") + name);
  const Eigen::Vector3d tragion = 0.5 * (lm.position(V, "t_r") + lm.position(V, "t_l"));
  const Eigen::Vector3d forward = (lm.position(V, "prn") - tragion).normalized();
  Eigen::Vector3d up = lm.position(V, "n") - lm.position(V, "gn");
  up = (up - up.dot(forward) * forward).normalized();
  const double low = lm.position(V, "gn").dot(up), high = lm.position(V, "tr").dot(up);
  std::vector<char> in(static_cast<std::size_t>(V.rows()));
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    const Eigen::Vector3d p = V.row(v).transpose();
    const double h = p.dot(up);
    in[static_cast<std::size_t>(v)] = (p - tragion).dot(forward) > 0 && h >= low && h <= high;
  }
  return in;
}

RegionStudy region_study(const Context& c) {
  const auto& file = c.file();
  const auto& mask = file.model.mask;
  const auto& mean = file.model.reference.V;
  const auto region = face_region(file);
  RegionStudy r;
  r.vertices = static_cast<int>(region.size());
  for (char x : region) r.region_vertices += x;
  const auto& members = mask.zones.members[static_cast<int>(parts::Part::mask)];
  std::vector<int> face_members;
  for (int v : members)
    if (region[static_cast<std::size_t>(v)]) face_members.push_back(v);
  r.mask_vertices = static_cast<int>(members.size());
  r.mask_outside = r.mask_vertices - static_cast<int>(face_members.size());
  if (face_members.size() < 3)
    throw Error("face region: the mask part has fewer than 3 vertices in front of the ears");
  parts::PartMask restricted = mask;
  restricted.zones.members[static_cast<int>(parts::Part::mask)] = face_members;
  const mesh::Vertices P = mesh::gather(mean, members);
  double outside = 0, total = 0;
  const auto n = static_cast<double>(c.data.train.size());
  const Eigen::VectorXd weights = model::error_weights(file.model);
  for (const auto& face : c.data.train) {
    r.error_at_zero += model::geometric_error(mean, face, mask, weights).dge / n;
    const auto e = model::geometric_error(mean, face, restricted, weights);
    r.error_at_zero_face_mask += e.dge / n;
    r.mask_error_at_zero_face += e.per_part[static_cast<int>(parts::Part::mask)] / n;
    const mesh::Vertices Q = mesh::gather(face, members);
    const Eigen::VectorXd d = (mesh::apply(mesh::kabsch(P, Q), P) - Q).rowwise().norm();
    for (std::size_t k = 0; k < members.size(); ++k) {
      total += d(static_cast<Eigen::Index>(k));
      if (!region[static_cast<std::size_t>(members[k])]) outside += d(static_cast<Eigen::Index>(k));
    }
    r.mask_error_at_zero += d.mean() / n;
  }
  r.mask_error_share_outside = total > 0 ? outside / total : 0.0;
  return r;
}

WeightingStudy weighting_study(const Context& c, double threshold_mm, std::uint64_t seed, int threads) {
  const auto& m = c.file().model;
  WeightingStudy w;
  w.used = m.error_weighting;
  std::array<int, parts::kNumParts> all{};
  for (int d = 0; d < parts::kNumParts; ++d) all[d] = m.parts[d].num_components();
  const blend::Blender blender(m.reference, m.mask);
  const blend::FastBlender fast(m, blender, all);
  const auto set = build::evaluation_set(m, c.data);
  const auto& own = c.file().selection;
  for (const auto weighting : {model::ErrorWeighting::vertex, model::ErrorWeighting::area}) {
    const auto k = static_cast<std::size_t>(weighting == model::ErrorWeighting::area);
    if (weighting == w.used && !own.steps.empty()) {  // the model's own selection: its Table 1
      w.counts[k] = m.selected;
      w.error_at_zero[k] = own.steps.front().error;
      w.final_error[k] = own.steps.back().error;
      w.stop_reason[k] = own.stop_reason;
      continue;
    }
    select::SelectionOptions o;
    o.threshold_mm = threshold_mm;
    o.seed = seed;
    o.threads = threads;
    o.blend = c.file().blend;
    o.vertex_weights = model::error_weights(m.reference, weighting);
    const auto r = select::select_eigenvectors(fast, set, o);
    w.counts[k] = r.counts;
    w.error_at_zero[k] = r.steps.front().error;
    w.final_error[k] = r.steps.back().error;
    w.stop_reason[k] = r.stop_reason;
  }
  return w;
}

}  // namespace partface::experiments
