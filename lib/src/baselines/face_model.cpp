#include "partface/baselines/face_model.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <array>

#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/measure/measurements.hpp"

namespace partface::baselines {
namespace {

mapping::EditRequest request_for(const std::vector<int>& edited) {
  mapping::EditRequest r;
  for (int m : edited) r.changes.push_back({m, 0.0, true});
  return r;
}

class OursFaceModel final : public FaceModel {
 public:
  OursFaceModel(std::shared_ptr<const edit::FaceEditor> editor, bool global, edit::Mode mode)
      : editor_ptr_(std::move(editor)),
        editor_(*editor_ptr_),
        model_(editor_.model()),
        anth_(editor_.anthropometry()),
        global_(global),
        mode_(mode),
        name_(std::string(mode == edit::Mode::paper ? "ours-paper-" : "ours-") +
              (global ? "global" : "local")) {}
  const std::string& name() const override { return name_; }
  bool closes_own_loop() const override { return mode_ == edit::Mode::local; }
  Coefficients project(const mesh::Vertices& face) const override {
    const auto b = model::truncate(model::project_face(model_, face), model_.selected);
    return Coefficients(b.begin(), b.end());
  }
  mesh::Vertices reconstruct(const Coefficients& c) const override {
    return editor_.fast_blender().blend(weights(c), editor_.blend_options()).V;
  }
  // project and reconstruct read the editor alone.
  bool same_projection(const FaceModel& other) const override {
    const auto* o = dynamic_cast<const OursFaceModel*>(&other);
    return o && &o->editor_ == &editor_;
  }
  Coefficients edit(const Coefficients& c, const Eigen::VectorXd& dz,
                    const std::vector<int>& edited) const override {
    auto req = request_for(edited);
    req.global = global_;
    Coefficients out = c;
    for (int d : mapping::parts_to_move(anth_, req))
      out[static_cast<std::size_t>(d)] += anth_.parts[d].delta(dz);
    return out;
  }
  using FaceModel::edit_face;
  FaceEdit edit_face(const ProjectedFace& face, const EditGoal& goal, Protocol protocol) const override {
    return std::move(edit_faces(face, {goal}, protocol).front());
  }
  // A face's edits together: the local edit aligns the face once and reads a moved set's fields once for
  // all its edits; the paper's pipeline blends them together (each response column read once for all).
  std::vector<FaceEdit> edit_faces(const ProjectedFace& face, const std::vector<EditGoal>& goals,
                                   Protocol protocol) const override {
    if (mode_ != edit::Mode::paper) {
      std::vector<mapping::EditRequest> requests;
      for (const auto& goal : goals) {
        auto req = goal.request;
        req.global = global_;
        req.part.reset();
        requests.push_back(std::move(req));
      }
      // The experiments measure every method's crease the same way (from before and after): not here too.
      auto rs = editor_.edit_many(face.face, requests, {edit::Mode::local, edit::Calibration::none, false});
      std::vector<FaceEdit> out;  // the meshes moved, not copied (a dense template's are megabytes each)
      for (auto& r : rs) out.push_back({std::move(r.before), std::move(r.after), r.iterations, r.reached});
      return out;
    }
    if (protocol == Protocol::closed_loop) throw Error(name_ + ": the paper's pipeline is open loop only");
    std::vector<model::PartWeights> bs;
    for (const auto& goal : goals) bs.push_back(weights(edit(face.coefficients, goal.dz, goal.edited)));
    auto blended = editor_.fast_blender().blend_many(bs, editor_.blend_options());
    std::vector<FaceEdit> out;
    for (auto& r : blended) out.push_back({face.before, std::move(r.V)});
    return out;
  }

 private:
  static model::PartWeights weights(const Coefficients& c) {
    if (c.size() != parts::kNumParts) throw Error("ours: expected one coefficient block per part");
    model::PartWeights b;
    for (int d = 0; d < parts::kNumParts; ++d) b[d] = c[static_cast<std::size_t>(d)];
    return b;
  }
  std::shared_ptr<const edit::FaceEditor> editor_ptr_;
  const edit::FaceEditor& editor_;  // *editor_ptr_
  const model::PartModel& model_;   // the editor's
  const mapping::AnthropometricModel& anth_;
  bool global_;
  edit::Mode mode_;
  std::string name_;
};

// Coefficients of every train face in one group (k by #faces).
Eigen::MatrixXd train_coefficients(const LinearGroup& g, const std::vector<mesh::Vertices>& faces) {
  // One product for all faces (the projector read once, not once per face).
  Eigen::MatrixXd Y(g.mean.size(), static_cast<Eigen::Index>(faces.size()));
  for (std::size_t i = 0; i < faces.size(); ++i)
    Y.col(static_cast<Eigen::Index>(i)) = mesh::flatten(mesh::gather(faces[i], g.domain)) - g.mean;
  return g.projector * Y;
}

// The group's mapping and coefficient scale from the train faces' coefficients.
void set_train_fit(LinearGroup& g, const TrainingSet& t) {
  const Eigen::MatrixXd B = train_coefficients(g, *t.faces);
  g.map = regression::fit_mapping(t.Z, B, t.measurements);
  const Eigen::MatrixXd C = B.colwise() - B.rowwise().mean();
  g.sd = (C.rowwise().squaredNorm() / std::max<double>(1.0, static_cast<double>(B.cols() - 1))).cwiseSqrt();
  for (Eigen::Index j = 0; j < g.sd.size(); ++j) g.sd(j) = std::max(g.sd(j), 1e-9);
}

LinearGroup pca_group(const pca::PcaBasis& p, const TrainingSet& t) {
  LinearGroup g;
  g.domain = p.domain;
  g.mean = p.mean;
  g.basis = p.basis;
  g.projector = pca::projector(p);  // P^T W (W = I for these Euclidean fits)
  set_train_fit(g, t);
  return g;
}

void check(const TrainingSet& t) {
  if (!t.faces || t.faces->size() < 2) throw Error("baselines need at least 2 aligned train faces");
  if (t.Z.cols() != static_cast<Eigen::Index>(t.faces->size()))
    throw Error("baselines: one measurement column per train face expected");
  if (!t.landmarks) throw Error("baselines: landmarks are required");
}

}  // namespace

std::unique_ptr<FaceModel> make_ours(std::shared_ptr<const model::MorphableModel> file, bool global,
                                     edit::Mode mode) {
  if (!file) throw Error("ours: no model");
  return make_ours(std::make_shared<const edit::FaceEditor>(file), global, mode);
}

std::unique_ptr<FaceModel> make_ours(std::shared_ptr<const edit::FaceEditor> editor, bool global,
                                     edit::Mode mode) {
  if (!editor) throw Error("ours: no editor");
  return std::make_unique<OursFaceModel>(std::move(editor), global, mode);
}

EditGoal make_goal(const mapping::AnthropometricModel& a, const Eigen::VectorXd& f,
                   const mapping::EditRequest& request) {
  const auto delta = mapping::measurement_delta(a, f, request);
  EditGoal g;
  g.request = request;
  g.dz = delta.dz_applied;
  for (const auto& c : request.changes) {
    g.edited.push_back(c.measurement);
    g.change.push_back(delta.target(c.measurement) - f(c.measurement));
  }
  return g;
}

ProjectedFace FaceModel::project_face(const mesh::Vertices& aligned_face) const {
  ProjectedFace p{aligned_face, project(aligned_face), {}};
  p.before = reconstruct(p.coefficients);
  return p;
}

FaceEdit FaceModel::edit_face(const ProjectedFace& face, const EditGoal& goal, Protocol protocol) const {
  if (protocol == Protocol::closed_loop) throw Error(name() + ": no closed-loop edit");
  return {face.before, reconstruct(edit(face.coefficients, goal.dz, goal.edited))};
}

std::vector<FaceEdit> FaceModel::edit_faces(const ProjectedFace& face, const std::vector<EditGoal>& goals,
                                            Protocol protocol) const {
  std::vector<FaceEdit> out;
  for (const auto& goal : goals) out.push_back(edit_face(face, goal, protocol));
  return out;
}

LinearFaceModel::LinearFaceModel(std::string name, int num_vertices, std::vector<LinearGroup> groups,
                                 const measure::Landmarks& landmarks)
    : name_(std::move(name)),
      num_vertices_(num_vertices),
      groups_(std::move(groups)),
      frame_(edit::landmark_frame(landmarks)) {
  Eigen::VectorXd cover = Eigen::VectorXd::Zero(num_vertices);
  for (const auto& g : groups_)
    for (int v : g.domain) cover(v) += 1;
  inv_coverage_ = (cover.array() > 0).select(cover.cwiseInverse(), 0.0);
  for (const auto& g : groups_) {
    std::vector<int> row(static_cast<std::size_t>(num_vertices), -1), pos(frame_.vertices.size(), -1);
    for (std::size_t q = 0; q < g.domain.size(); ++q)
      row[static_cast<std::size_t>(g.domain[q])] = static_cast<int>(q);
    for (std::size_t f = 0; f < frame_.vertices.size(); ++f)
      pos[f] = row[static_cast<std::size_t>(frame_.vertices[f])];
    frame_pos_.push_back(std::move(pos));
  }
}

Coefficients LinearFaceModel::edit_delta(const ProjectedFace& face, const EditGoal& goal, Protocol protocol,
                                         FaceEdit& e) const {
  if (protocol == Protocol::open_loop) {
    Coefficients delta;
    for (const auto& g : groups_) delta.push_back(group_delta(g, goal.dz, goal.edited));
    return delta;
  }
  // The coefficients this method moves for the edited measurements, their displacement on the frame.
  std::vector<std::pair<std::size_t, Eigen::Index>> active;
  for (std::size_t i = 0; i < groups_.size(); ++i)
    for (Eigen::Index j = 0; j < groups_[i].basis.cols(); ++j)
      if (std::any_of(goal.edited.begin(), goal.edited.end(),
                      [&](int m) { return groups_[i].active(m, j) != 0; }))
        active.emplace_back(i, j);
  edit::ClosedLoopProblem p;
  p.frame = &frame_;
  p.base = frame_.gather(face.before);
  const auto nf = static_cast<Eigen::Index>(frame_.vertices.size()),
             k = static_cast<Eigen::Index>(active.size());
  p.columns = Eigen::MatrixXd::Zero(3 * nf, k);
  p.sd.resize(k);
  p.start.resize(k);
  std::vector<Eigen::VectorXd> open(groups_.size());
  for (std::size_t i = 0; i < groups_.size(); ++i) open[i] = group_delta(groups_[i], goal.dz, goal.edited);
  for (Eigen::Index a = 0; a < k; ++a) {
    const auto [i, j] = active[static_cast<std::size_t>(a)];
    const auto& g = groups_[i];
    for (Eigen::Index f = 0; f < nf; ++f) {
      const int q = frame_pos_[i][static_cast<std::size_t>(f)];
      if (q >= 0)
        p.columns.block<3, 1>(3 * f, a) =
            g.basis.block<3, 1>(3 * q, j) * inv_coverage_(frame_.vertices[static_cast<std::size_t>(f)]);
    }
    p.sd(a) = g.sd(j);
    p.start(a) = open[i](j);
  }
  const Eigen::VectorXd shown = measure::measure_all(p.base, frame_.landmarks);
  for (std::size_t e2 = 0; e2 < goal.edited.size(); ++e2) {
    const int m = goal.edited[e2];
    p.constraints.push_back(
        {m, shown(m) + goal.change[e2], edit::solver_tolerance(m, goal.change[e2], shown(m))});
  }
  for (int m : goal.request.locks)
    p.constraints.push_back({m, shown(m), edit::solver_tolerance(m, 0.0, shown(m))});
  const auto r = edit::solve_closed_loop(p);
  Coefficients delta;
  for (const auto& g : groups_) delta.push_back(Eigen::VectorXd::Zero(g.basis.cols()));
  for (Eigen::Index a = 0; a < k; ++a) {
    const auto [i, j] = active[static_cast<std::size_t>(a)];
    delta[i](j) += r.x(a);
  }
  e.iterations = r.iterations;
  e.converged = r.converged;
  return delta;
}

FaceEdit LinearFaceModel::edit_face(const ProjectedFace& face, const EditGoal& goal,
                                    Protocol protocol) const {
  return std::move(edit_faces(face, {goal}, protocol).front());
}

std::vector<FaceEdit> LinearFaceModel::edit_faces(const ProjectedFace& face,
                                                  const std::vector<EditGoal>& goals,
                                                  Protocol protocol) const {
  std::vector<FaceEdit> out(goals.size());
  std::vector<Coefficients> deltas;
  for (std::size_t k = 0; k < goals.size(); ++k)
    deltas.push_back(edit_delta(face, goals[k], protocol, out[k]));
  auto after = add_changes(face.before, deltas);
  for (std::size_t k = 0; k < goals.size(); ++k) {
    out[k].before = face.before;
    out[k].after = std::move(after[k]);
  }
  return out;
}

bool LinearFaceModel::same_projection(const FaceModel& other) const {
  const auto* o = dynamic_cast<const LinearFaceModel*>(&other);
  if (!o || o->num_vertices_ != num_vertices_ || o->groups_.size() != groups_.size()) return false;
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    const auto &a = groups_[i], &b = o->groups_[i];
    // Eigen's == needs equal sizes: compare them first.
    const auto same = [](const auto& x, const auto& y) {
      return x.rows() == y.rows() && x.cols() == y.cols() && x == y;
    };
    if (a.domain != b.domain || !same(a.mean, b.mean) || !same(a.basis, b.basis) ||
        !same(a.projector, b.projector))
      return false;
  }
  return true;
}

int LinearFaceModel::num_coefficients() const {
  int n = 0;
  for (const auto& g : groups_) n += static_cast<int>(g.basis.cols());
  return n;
}

Coefficients LinearFaceModel::project(const mesh::Vertices& face) const {
  if (face.rows() != num_vertices_) throw Error(name_ + ": the face has another vertex count");
  Coefficients c;
  for (const auto& g : groups_)
    c.push_back(g.projector * (mesh::flatten(mesh::gather(face, g.domain)) - g.mean));
  return c;
}

mesh::Vertices LinearFaceModel::reconstruct(const Coefficients& c) const {
  if (c.size() != groups_.size()) throw Error(name_ + ": one coefficient block per group expected");
  mesh::Vertices V = mesh::Vertices::Zero(num_vertices_, 3);
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    const auto& g = groups_[i];
    const Eigen::VectorXd x = g.mean + weighted_column_sum(g.basis, c[i]);
    for (std::size_t j = 0; j < g.domain.size(); ++j)
      V.row(g.domain[j]) += x.segment<3>(3 * static_cast<Eigen::Index>(j)).transpose();
  }
  return inv_coverage_.asDiagonal() * V;
}

std::vector<mesh::Vertices> LinearFaceModel::add_changes(const mesh::Vertices& before,
                                                         const std::vector<Coefficients>& deltas) const {
  const std::size_t m = deltas.size();
  std::vector<mesh::Vertices> V(m, before);
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    const auto& g = groups_[i];
    // The columns any edit moves, in order; an edit's weight is 0 (skipped) on the others.
    std::vector<Eigen::Index> moved;
    for (Eigen::Index j = 0; j < g.basis.cols(); ++j)
      if (std::any_of(deltas.begin(), deltas.end(), [&](const Coefficients& d) { return d[i](j) != 0; }))
        moved.push_back(j);
    if (moved.empty()) continue;
    const std::size_t count = moved.size();
    std::vector<double> w(m * count);
    for (std::size_t e = 0; e < m; ++e)
      for (std::size_t k = 0; k < count; ++k) w[e * count + k] = deltas[e][i](moved[k]);
    // x_e = sum_j d_ej basis_j over a block of rows at a time (the block stays in cache while the columns
    // stream by, read once for every edit; each entry is summed in column order, as one axpy per column
    // would), then added to its vertex.
    constexpr Eigen::Index kBlock = 480;
    std::vector<double> x(m * kBlock);
    std::vector<double*> xs(m);
    for (std::size_t e = 0; e < m; ++e) xs[e] = x.data() + e * kBlock;
    std::vector<const double*> cols(count);
    const Eigen::Index n = g.basis.rows();
    for (Eigen::Index r0 = 0; r0 < n; r0 += kBlock) {
      const Eigen::Index len = std::min(kBlock, n - r0);
      std::fill(x.begin(), x.end(), 0.0);
      for (std::size_t k = 0; k < count; ++k) cols[k] = g.basis.col(moved[k]).data() + r0;
      add_weighted_columns(xs.data(), m, len, cols.data(), w.data(), count);
      for (std::size_t e = 0; e < m; ++e)
        for (Eigen::Index r = 0; r < len; ++r) {
          const int v = g.domain[static_cast<std::size_t>((r0 + r) / 3)];
          V[e](v, (r0 + r) % 3) += inv_coverage_(v) * xs[e][r];
        }
    }
  }
  return V;
}

Coefficients LinearFaceModel::edit(const Coefficients& c, const Eigen::VectorXd& dz,
                                   const std::vector<int>& edited) const {
  Coefficients out = c;
  for (std::size_t i = 0; i < groups_.size(); ++i) out[i] += group_delta(groups_[i], dz, edited);
  return out;
}

std::unique_ptr<LinearFaceModel> make_global_pca(const TrainingSet& t, int components) {
  check(t);
  std::vector<int> all(static_cast<std::size_t>(t.mean.num_vertices()));
  for (std::size_t v = 0; v < all.size(); ++v) all[v] = static_cast<int>(v);
  pca::PcaBasis p = pca::fit_pca(*t.faces, all);
  const int k = std::min(components, p.num_components());
  p.basis.conservativeResize(Eigen::NoChange, k);
  p.variance.conservativeResize(k);
  std::vector<LinearGroup> groups{pca_group(p, t)};
  groups[0].active.setOnes(static_cast<Eigen::Index>(measure::measurement_table().size()), k);
  return std::make_unique<LinearFaceModel>("global", t.mean.num_vertices(), std::move(groups), *t.landmarks);
}

Eigen::VectorXd group_delta(const LinearGroup& g, const Eigen::VectorXd& dz, const std::vector<int>& edited) {
  const Eigen::Index k = g.basis.cols();
  std::vector<Eigen::Index> moving;
  for (Eigen::Index j = 0; j < k; ++j)
    if (std::any_of(edited.begin(), edited.end(), [&](int m) { return g.active(m, j) != 0; }))
      moving.push_back(j);
  Eigen::VectorXd out = Eigen::VectorXd::Zero(k);
  if (moving.empty()) return out;
  if (!g.refit) {
    const Eigen::VectorXd all = g.map.delta(dz);
    for (Eigen::Index j : moving) out(j) = all(j);
    return out;
  }
  // The moving components' least-squares weights of the train faces on their own span, then their mapping.
  const auto& r = *g.refit;
  std::shared_ptr<const regression::PartMapping> map;
  {
    std::lock_guard<std::mutex> lock(r.mu);
    if (const auto it = r.mappings.find(moving); it != r.mappings.end()) map = it->second;
  }
  if (!map) {
    const Eigen::MatrixXd B =
        regression::pseudo_inverse(r.gram(moving, moving)) * r.inner(moving, Eigen::all);
    map = std::make_shared<const regression::PartMapping>(regression::fit_mapping(r.Z, B, r.measurements));
    std::lock_guard<std::mutex> lock(r.mu);
    r.mappings.emplace(moving, map);  // another thread's equal mapping may have come first: either is it
  }
  const Eigen::VectorXd d = map->delta(dz);
  for (std::size_t a = 0; a < moving.size(); ++a) out(moving[a]) = d(static_cast<Eigen::Index>(a));
  return out;
}

std::unique_ptr<LinearFaceModel> make_splocs(const TrainingSet& t, const SplocsModel& s,
                                             SplocsVariant variant, double threshold) {
  check(t);
  const bool local = variant != SplocsVariant::global;
  const Eigen::Index nv = s.mean.rows();
  LinearGroup g;
  g.domain.resize(static_cast<std::size_t>(nv));
  for (Eigen::Index v = 0; v < nv; ++v) g.domain[static_cast<std::size_t>(v)] = static_cast<int>(v);
  g.mean = mesh::flatten(s.mean);
  g.basis = s.components.transpose();
  // Least squares on components that need not be orthogonal: (C C^T)^+ C.
  g.projector = regression::pseudo_inverse(s.components * s.components.transpose()) * s.components;
  set_train_fit(g, t);
  const auto nm = static_cast<Eigen::Index>(measure::measurement_table().size());
  const int K = s.num_components();
  g.active.setOnes(nm, K);
  if (local) {
    for (int k = 0; k < K; ++k) {
      const Eigen::VectorXd mag = s.component(k).rowwise().norm();
      const double limit = threshold * mag.maxCoeff();
      for (Eigen::Index m = 0; m < nm; ++m) {
        const auto verts = measure::measurement_vertices(static_cast<int>(m), *t.landmarks);
        g.active(m, k) = std::any_of(verts.begin(), verts.end(), [&](int v) { return mag(v) > limit; });
      }
    }
  }
  if (variant == SplocsVariant::local_refit) {
    auto r = std::make_shared<LinearGroup::Refit>();
    r->gram = s.components * s.components.transpose();
    r->inner.resize(K, static_cast<Eigen::Index>(t.faces->size()));
    for (std::size_t i = 0; i < t.faces->size(); ++i)
      r->inner.col(static_cast<Eigen::Index>(i)) = s.components * (mesh::flatten((*t.faces)[i]) - g.mean);
    r->Z = t.Z;
    r->measurements = t.measurements;
    g.refit = std::move(r);
  }
  const char* name = variant == SplocsVariant::global  ? "splocs-global"
                     : variant == SplocsVariant::local ? "splocs-local"
                                                       : "splocs-local-refit";
  std::vector<LinearGroup> groups{std::move(g)};
  return std::make_unique<LinearFaceModel>(name, static_cast<int>(nv), std::move(groups), *t.landmarks);
}

std::unique_ptr<LinearFaceModel> make_clustered_pca(const TrainingSet& t, const ClusteredPca& c) {
  check(t);
  const auto nm = static_cast<Eigen::Index>(measure::measurement_table().size());
  std::vector<LinearGroup> groups;
  for (const auto& region : c.regions) {
    LinearGroup g = pca_group(region, t);
    std::vector<char> in(static_cast<std::size_t>(t.mean.num_vertices()), 0);
    for (int v : region.domain) in[static_cast<std::size_t>(v)] = 1;
    g.active.resize(nm, region.num_components());
    for (Eigen::Index m = 0; m < nm; ++m) {
      const auto verts = measure::measurement_vertices(static_cast<int>(m), *t.landmarks);
      const bool holds = std::any_of(verts.begin(), verts.end(),
                                     [&](int v) { return in[static_cast<std::size_t>(v)] != 0; });
      g.active.row(m).setConstant(holds ? 1 : 0);
    }
    groups.push_back(std::move(g));
  }
  return std::make_unique<LinearFaceModel>("cpca", t.mean.num_vertices(), std::move(groups), *t.landmarks);
}

double locality_score(const Eigen::VectorXd& displacement, const std::vector<char>& zone) {
  return edit::locality_of(displacement, zone).share_outside;
}

std::vector<char> target_zone(const model::MorphableModel& file, const std::vector<int>& edited) {
  return edit::home_zone(file.model.mask, edited);
}

}  // namespace partface::baselines
