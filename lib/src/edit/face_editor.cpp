#include "partface/edit/face_editor.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>

#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/blend/ring_solver.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::edit {

Mode mode_from_name(const std::string& name) {
  if (name == "local") return Mode::local;
  if (name == "paper") return Mode::paper;
  throw Error("unknown edit mode '" + name + "' (use local or paper)");
}

std::string mode_name(Mode m) {
  return m == Mode::local ? "local" : "paper";
}

Calibration calibration_from_name(const std::string& name) {
  if (name == "none") return Calibration::none;
  if (name == "parts") return Calibration::parts;
  if (name == "blended") return Calibration::blended;
  throw Error("unknown calibration '" + name + "' (use none, parts or blended)");
}

std::string calibration_name(Calibration c) {
  switch (c) {
    case Calibration::none:
      return "none";
    case Calibration::parts:
      return "parts";
    case Calibration::blended:
      break;
  }
  return "blended";
}

std::vector<int> home_parts(const std::vector<int>& measurements) {
  const auto& table = measure::measurement_table();
  std::vector<char> home(parts::kNumParts, 0);
  for (int m : measurements) {
    if (m < 0 || m >= static_cast<int>(table.size()))
      throw Error("measurement index " + std::to_string(m) + " out of range");
    for (const auto& name : table[static_cast<std::size_t>(m)].home)
      home[static_cast<std::size_t>(parts::part_from_name(name))] = 1;
  }
  std::vector<int> out;
  for (int d = 0; d < parts::kNumParts; ++d)
    if (home[static_cast<std::size_t>(d)]) out.push_back(d);
  return out;
}

std::vector<int> landmark_parts(const parts::PartMask& mask, const measure::Landmarks& lm,
                                const std::vector<int>& measurements) {
  std::vector<char> owns(parts::kNumParts, 0);
  for (int m : measurements)
    for (int v : measure::measurement_vertices(m, lm)) owns[static_cast<std::size_t>(mask.labels[v])] = 1;
  std::vector<int> out;
  for (int d = 0; d < parts::kNumParts; ++d)
    if (owns[d]) out.push_back(d);
  return out;
}

std::vector<char> part_zone(const parts::PartMask& mask, const std::vector<int>& ps) {
  std::vector<char> zone(static_cast<std::size_t>(mask.vertex_count), 0);
  for (int d : ps)
    for (int v = 0; v < mask.vertex_count; ++v)
      if (mask.zones.beta(v, d) > 0) zone[static_cast<std::size_t>(v)] = 1;
  return zone;
}

std::vector<char> home_zone(const parts::PartMask& mask, const std::vector<int>& measurements) {
  return part_zone(mask, home_parts(measurements));
}

SideEffects side_effects(const Eigen::VectorXd& before, const Eigen::VectorXd& after,
                         const Eigen::VectorXd& sd, const std::vector<int>& edited,
                         const Eigen::VectorXd& displacement, const parts::PartMask& mask, int count) {
  SideEffects s;
  for (Eigen::Index m = 0; m < before.size(); ++m) {
    if (std::find(edited.begin(), edited.end(), static_cast<int>(m)) != edited.end() || !(sd(m) > 0))
      continue;
    const double change = after(m) - before(m);
    if (change != 0) s.largest.push_back({static_cast<int>(m), change, std::abs(change) / sd(m)});
  }
  // Largest first; ties by measurement order, so the readout is the same on every run.
  std::stable_sort(s.largest.begin(), s.largest.end(),
                   [](const OtherChange& a, const OtherChange& b) { return a.sds > b.sds; });
  if (s.largest.size() > static_cast<std::size_t>(std::max(0, count)))
    s.largest.resize(static_cast<std::size_t>(std::max(0, count)));
  if (displacement.size() > 0) {
    Eigen::Index v = 0;
    s.mm = displacement.maxCoeff(&v);
    if (s.mm > 0) {
      s.vertex = static_cast<int>(v);
      s.part = mask.labels[static_cast<std::size_t>(v)];
    } else {
      s.mm = 0;
    }
  }
  return s;
}

Locality locality_of(const Eigen::VectorXd& disp, const std::vector<char>& zone) {
  Locality l;
  double outside = 0, total = 0;
  for (Eigen::Index v = 0; v < disp.size(); ++v) {
    l.max_mm = std::max(l.max_mm, disp(v));
    total += disp(v);
    if (!zone[static_cast<std::size_t>(v)]) {
      outside += disp(v);
      l.max_outside_mm = std::max(l.max_outside_mm, disp(v));
    }
  }
  l.share_outside = total > 0 ? outside / total : 0.0;
  return l;
}

std::string side_effects_text(const SideEffects& s) {
  std::string out = "what else moved:";
  const auto& table = measure::measurement_table();
  char buf[160];
  for (std::size_t i = 0; i < s.largest.size(); ++i) {
    const auto& c = s.largest[i];
    const auto& def = table[static_cast<std::size_t>(c.measurement)];
    std::snprintf(buf, sizeof buf, "%s %s %+.3f %s (%.2f sd)", i ? "," : "", def.abbr.c_str(), c.change,
                  measure::unit_symbol(def.unit), c.sds);
    out += buf;
  }
  if (s.largest.empty()) out += " no other measurement";
  if (s.vertex >= 0) {
    std::snprintf(buf, sizeof buf, "; largest displacement %.3f mm on the %s (vertex %d)", s.mm,
                  parts::part_names()[static_cast<std::size_t>(s.part)].c_str(), s.vertex);
    out += buf;
  } else {
    out += "; nothing moved";
  }
  return out;
}

// The moved parts' local blend, precomputed: for every eigenvector of every moved part, the displacement
// it causes on the zone (the part's change on its core, the Laplacian blend of it on the rings).
struct FaceEditor::MovedSet {
  std::vector<int> parts;
  std::vector<Eigen::Index> offset;  // per moved part: its first column
  std::vector<int> zone;             // vertices that can move (sorted)
  Eigen::MatrixXd fields;            // (3 #zone) by k, rows [x y z] per zone vertex
  Eigen::MatrixXd frame_columns;     // (3 #frame) by k
  Eigen::VectorXd sd;                // k: sqrt of each eigenvalue
};

FaceEditor::FaceEditor(std::shared_ptr<const model::PartModel> model,
                       std::shared_ptr<const mapping::AnthropometricModel> anthropometry,
                       const blend::BlendOptions& blend)
    : model_ptr_(std::move(model)),
      anth_ptr_(std::move(anthropometry)),
      model_(*model_ptr_),
      anth_(*anth_ptr_),
      blend_(blend) {
  const auto& m = model_;
  const auto& a = anth_;
  if (a.empty()) throw Error("the model has no anthropometric mapping (rebuild it with partface build)");
  alignment_weights_ = model::alignment_weights(m);
  blender_ = std::make_unique<blend::Blender>(m.reference, m.mask);
  fast_ =
      std::make_unique<blend::FastBlender>(m, *blender_, m.selected, blend::FastBlender::Precision::float32);
  edges_ = mesh::interior_edges(mesh::triangulate(m.reference.F, m.reference.V));
  frame_ = landmark_frame(a.landmarks);
  if (a.landmarks.vertex_count != m.reference.num_vertices())
    throw Error("the landmarks are for another vertex count than the model");
}

FaceEditor::FaceEditor(const std::shared_ptr<const model::MorphableModel>& file)
    : FaceEditor(std::shared_ptr<const model::PartModel>(file, &file->model),
                 std::shared_ptr<const mapping::AnthropometricModel>(file, &file->anthropometry),
                 file->blend) {}

FaceEditor::~FaceEditor() = default;

std::vector<int> FaceEditor::part_choices(int m) const {
  std::vector<int> out = home_parts({m});
  for (int d : landmark_parts(model_.mask, anth_.landmarks, {m})) out.push_back(d);
  for (int d = 0; d < parts::kNumParts; ++d)
    if (anth_.parts[d].uses(m)) out.push_back(d);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

namespace {

// The parts one change of a local request moves.
std::vector<int> change_parts(const FaceEditor& editor, const mapping::EditRequest& req, int m) {
  if (req.part) return {static_cast<int>(*req.part)};
  if (req.global) return editor.part_choices(m);
  return home_parts({m});
}

}  // namespace

std::vector<int> FaceEditor::moved_parts(const mapping::EditRequest& req, Mode mode) const {
  if (mode == Mode::paper) return mapping::parts_to_move(anth_, req);
  if (req.part) {
    const int d = static_cast<int>(*req.part);
    for (const auto& c : req.changes) {
      const auto choices = part_choices(c.measurement);
      if (std::find(choices.begin(), choices.end(), d) == choices.end()) {
        std::string names;
        for (int o : choices) names += (names.empty() ? "" : ", ") + parts::part_names()[o];
        throw Error(
            "edit: part " + parts::part_names()[d] + " cannot move " +
            measure::measurement_table()[static_cast<std::size_t>(c.measurement)].abbr +
            " (not its home part, no landmark of it, not in its selected set; --part can be: " + names + ")");
      }
    }
    return {d};
  }
  std::vector<char> moves(parts::kNumParts, 0);
  for (const auto& c : req.changes)
    for (int d : change_parts(*this, req, c.measurement)) moves[static_cast<std::size_t>(d)] = 1;
  std::vector<int> out;
  for (int d = 0; d < parts::kNumParts; ++d)
    if (moves[static_cast<std::size_t>(d)]) out.push_back(d);
  return out;
}

std::vector<FaceEditor::EditGroup> FaceEditor::edit_groups(const mapping::EditRequest& req) const {
  // Merge changes whose parts overlap until no two groups share a part (at most 5 parts: a few passes).
  std::vector<EditGroup> groups;
  for (std::size_t i = 0; i < req.changes.size(); ++i)
    groups.push_back({change_parts(*this, req, req.changes[i].measurement), {i}});
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t a = 0; a < groups.size() && !merged; ++a)
      for (std::size_t b = a + 1; b < groups.size() && !merged; ++b) {
        const auto& pa = groups[a].parts;
        const bool share = std::any_of(groups[b].parts.begin(), groups[b].parts.end(),
                                       [&](int d) { return std::find(pa.begin(), pa.end(), d) != pa.end(); });
        if (!share) continue;
        auto& g = groups[a];
        g.parts.insert(g.parts.end(), groups[b].parts.begin(), groups[b].parts.end());
        std::sort(g.parts.begin(), g.parts.end());
        g.parts.erase(std::unique(g.parts.begin(), g.parts.end()), g.parts.end());
        g.changes.insert(g.changes.end(), groups[b].changes.begin(), groups[b].changes.end());
        std::sort(g.changes.begin(), g.changes.end());
        groups.erase(groups.begin() + static_cast<std::ptrdiff_t>(b));
        merged = true;
      }
  }
  return groups;
}

const FaceEditor::MovedSet& FaceEditor::moved_set(const std::vector<int>& ps) const {
  int key = 0;
  for (int d : ps) key |= 1 << d;
  std::shared_ptr<SetSlot> slot;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& at = sets_[key];
    if (!at) at = std::make_shared<SetSlot>();
    slot = at;
  }
  // A set takes up to a few hundred ms (a factorisation and a solve per eigenvector): made by the first
  // thread that asks, the others wait for it. A throw leaves the slot to the next caller.
  std::call_once(slot->made, [&] { slot->set = make_moved_set(ps); });
  return *slot->set;
}

std::shared_ptr<const FaceEditor::MovedSet> FaceEditor::make_moved_set(const std::vector<int>& ps) const {
  auto s = std::make_shared<MovedSet>();
  s->parts = ps;
  const auto& z = model_.mask.zones;
  const int n = model_.reference.num_vertices();
  std::vector<char> moved(parts::kNumParts, 0);
  for (int d : ps) moved[d] = 1;
  // pinned[v]: the moved part whose core v is, -1 otherwise. A blended part's core is pinned even where
  // another moved part's rings reach it (so that edits on several parts compose: each core moves as its own
  // edit moves it); the mask's core yields to the rings of the parts blended into it, as in §5.
  std::vector<int> pinned(static_cast<std::size_t>(n), -1), unknown_row(static_cast<std::size_t>(n), -1),
      zone_row(static_cast<std::size_t>(n), -1);
  std::vector<int> unknown;
  for (int v = 0; v < n; ++v) {
    int reach = 0, core = -1;
    for (int d : ps) {
      if (z.beta(v, d) > 0) ++reach;
      if (z.beta(v, d) >= 1.0) core = d;
    }
    if (reach == 0) continue;
    zone_row[static_cast<std::size_t>(v)] = static_cast<int>(s->zone.size());
    s->zone.push_back(v);
    if (core >= 0 && (reach == 1 || core != static_cast<int>(parts::Part::mask))) {
      pinned[static_cast<std::size_t>(v)] = core;
    } else {
      unknown_row[static_cast<std::size_t>(v)] = static_cast<int>(unknown.size());
      unknown.push_back(v);
    }
  }
  Eigen::Index k = 0;
  for (int d : ps) {
    s->offset.push_back(k);
    k += model_.selected[d];
  }
  const auto nz = static_cast<Eigen::Index>(s->zone.size()), nu = static_cast<Eigen::Index>(unknown.size());
  s->fields = Eigen::MatrixXd::Zero(3 * nz, k);
  s->sd.resize(k);
  const auto& L = blender_->laplacian();
  // The unknowns' least squares over every Laplacian row they reach (Eq. 5), factored once for the set.
  const blend::RingSolver ring(L, unknown);
  const std::vector<int>& rows = ring.rows();  // R
  // L by rows, for the right-hand sides at R (the same entries in the same order within a row).
  const Eigen::SparseMatrix<double, Eigen::RowMajor> L_rows =
      nu > 0 ? Eigen::SparseMatrix<double, Eigen::RowMajor>(L)
             : Eigen::SparseMatrix<double, Eigen::RowMajor>();
  std::vector<int> domain_row(static_cast<std::size_t>(n), -1);
  for (std::size_t p = 0; p < ps.size(); ++p) {
    const int d = ps[p];
    const auto& P = model_.parts[d];
    const int kd = model_.selected[d];
    for (int j = 0; j < kd; ++j) s->sd(s->offset[p] + j) = std::sqrt(std::max(P.variance(j), 1e-12));
    // dX(u): vertex u's row of the eigenvectors (3 kd: coordinate c of eigenvector j at 3 j + c), zero
    // outside the part's domain; read only at the zone and the Laplacian rows the unknowns reach, so no
    // #V by 3 kd field is formed.
    std::fill(domain_row.begin(), domain_row.end(), -1);
    for (std::size_t r = 0; r < P.domain.size(); ++r)
      domain_row[static_cast<std::size_t>(P.domain[r])] = int(r);
    const auto dX = [&](int u, int col) {
      const int r = domain_row[static_cast<std::size_t>(u)];
      return r < 0 ? 0.0 : P.basis(3 * static_cast<Eigen::Index>(r) + col % 3, col / 3);
    };
    Eigen::MatrixXd D_U;
    if (nu > 0) {
      // Per row v: target (w_d L dX on unknowns, L dX on d's pinned core, 0 elsewhere) minus the known part
      // L Y (Y: dX on the vertices pinned to d). Each row's sums run over its entries by ascending column,
      // as the sparse products L dX and L Y did.
      Eigen::MatrixXd rhs(static_cast<Eigen::Index>(rows.size()), 3 * kd);
      for (std::size_t q = 0; q < rows.size(); ++q) {
        const int v = rows[q];
        double w = 0;
        if (unknown_row[static_cast<std::size_t>(v)] >= 0)
          w = z.weights(v, d);
        else if (pinned[static_cast<std::size_t>(v)] == d)
          w = 1.0;
        for (int col = 0; col < 3 * kd; ++col) {
          double LdX = 0, LY = 0;
          for (Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator it(L_rows, v); it; ++it) {
            const int u = static_cast<int>(it.col());
            const double x = dX(u, col);
            LdX += it.value() * x;
            LY += it.value() * (pinned[static_cast<std::size_t>(u)] == d ? x : 0.0);
          }
          rhs(static_cast<Eigen::Index>(q), col) = w * LdX - LY;
        }
      }
      D_U = ring.solve(rhs);
    }
    for (Eigen::Index r = 0; r < nz; ++r) {
      const int v = s->zone[static_cast<std::size_t>(r)];
      const int u = unknown_row[static_cast<std::size_t>(v)];
      for (int j = 0; j < kd; ++j)
        for (int c = 0; c < 3; ++c) {
          double value = 0;
          if (u >= 0)
            value = D_U(u, 3 * j + c);
          else if (pinned[static_cast<std::size_t>(v)] == d)
            value = dX(v, 3 * j + c);
          s->fields(3 * r + c, s->offset[p] + j) = value;
        }
    }
  }
  s->frame_columns = Eigen::MatrixXd::Zero(3 * static_cast<Eigen::Index>(frame_.vertices.size()), k);
  for (std::size_t f = 0; f < frame_.vertices.size(); ++f) {
    const int r = zone_row[static_cast<std::size_t>(frame_.vertices[f])];
    if (r >= 0)
      s->frame_columns.middleRows(3 * static_cast<Eigen::Index>(f), 3) = s->fields.middleRows(3 * r, 3);
  }
  return s;
}

FaceEditor::Reaching FaceEditor::what_reaches(const mesh::Vertices& face, const mapping::EditRequest& req,
                                              int m, const EditResult& r, const EditOptions& options) const {
  mapping::EditRequest one = req;
  one.changes.clear();
  one.scale.clear();
  for (const auto& c : req.changes)
    if (c.measurement == m) one.changes.push_back(c);
  Reaching out;
  for (int d : part_choices(m)) {
    if (std::find(r.moved_parts.begin(), r.moved_parts.end(), d) != r.moved_parts.end()) continue;
    one.part = static_cast<parts::Part>(d);
    one.global = false;
    try {
      if (edit(face, one, options).reached) out.parts.push_back(d);
    } catch (const Error&) {  // this part cannot serve the request (range, a part that cannot move m)
    }
  }
  if (out.parts.empty() && !req.global) {
    one.part.reset();
    one.global = true;
    out.global = edit(face, one, options).reached;
  }
  return out;
}

EditResult FaceEditor::edit(const mesh::Vertices& face, const mapping::EditRequest& req,
                            const EditOptions& options) const {
  return std::move(edit_many(face, {req}, options).front());
}

std::vector<EditResult> FaceEditor::edit_many(const mesh::Vertices& face,
                                              const std::vector<mapping::EditRequest>& requests,
                                              const EditOptions& options) const {
  if (face.rows() != model_.reference.V.rows())
    throw Error("edit: the face has " + std::to_string(face.rows()) + " vertices, the model " +
                std::to_string(model_.reference.V.rows()));
  for (const auto& req : requests)
    if (req.part && req.global) throw Error("edit: a part and a global edit exclude each other");
  const mesh::Rigid to_model = model::align_to_model(model_, face, alignment_weights_);
  const mesh::Vertices aligned = mesh::apply(to_model, face);
  const Eigen::VectorXd measured = measure::measure_all(aligned, anth_.landmarks);
  std::vector<EditResult> out(requests.size());
  std::vector<LocalSolve> local(requests.size());
  for (std::size_t e = 0; e < requests.size(); ++e) {
    EditResult& r = out[e];
    r.mode = options.mode;
    for (const auto& c : requests[e].changes) r.edited.push_back(c.measurement);
    r.measured = measured;
    r.home = home_parts(r.edited);
    r.zone = part_zone(model_.mask, r.home);
    if (options.mode == Mode::local)
      local[e] = solve_local(aligned, requests[e], r);
    else
      edit_paper(aligned, requests[e], options.calibration, r);
  }
  if (options.mode == Mode::local) {
    // The displacements of the edits that move one set in one pass over its fields (each entry summed as
    // weighted_column_sum sums it: the same bits as one edit at a time).
    std::vector<bool> done(requests.size(), false);
    for (std::size_t e = 0; e < requests.size(); ++e) {
      if (done[e]) continue;
      const MovedSet& s = *local[e].set;
      std::vector<std::size_t> same;
      for (std::size_t f = e; f < requests.size(); ++f)
        if (!done[f] && local[f].set == local[e].set) {
          same.push_back(f);
          done[f] = true;
        }
      Eigen::MatrixXd X(s.fields.cols(), static_cast<Eigen::Index>(same.size()));
      for (std::size_t q = 0; q < same.size(); ++q) {
        assert(local[same[q]].x.size() == X.rows());  // the solve's weights are the set's columns
        X.col(static_cast<Eigen::Index>(q)) = local[same[q]].x;
      }
      const Eigen::MatrixXd D = weighted_column_sums(s.fields, X);
      for (std::size_t q = 0; q < same.size(); ++q) {
        EditResult& r = out[same[q]];
        r.before = aligned;
        r.after = aligned;
        for (std::size_t i = 0; i < s.zone.size(); ++i)
          r.after.row(s.zone[i]) +=
              D.col(static_cast<Eigen::Index>(q)).segment<3>(3 * static_cast<Eigen::Index>(i)).transpose();
      }
    }
  }
  for (auto& r : out) finish(face, to_model, options, r);
  return out;
}

void FaceEditor::finish(const mesh::Vertices& face, const mesh::Rigid& to_model, const EditOptions& options,
                        EditResult& r) const {
  if (options.mode == Mode::local) {
    // The input plus the displacement rotated back: untouched vertices stay bit-for-bit the input.
    r.written = face;
    const mesh::Vertices D = r.after - r.before;
    for (Eigen::Index v = 0; v < D.rows(); ++v)
      if (D.row(v).squaredNorm() > 0) r.written.row(v) += D.row(v) * to_model.R;
  } else {
    r.written = mesh::apply(mesh::inverse(to_model), r.after);
  }
  r.shown_before = measure::measure_all(r.before, anth_.landmarks);
  r.shown_after = measure::measure_all(r.after, anth_.landmarks);
  r.displacement = (r.after - r.before).rowwise().norm();
  const Locality l = locality_of(r.displacement, r.zone);
  r.max_mm = l.max_mm;
  r.max_outside_mm = l.max_outside_mm;
  r.locality = l.share_outside;
  if (options.crease) {
    const auto crease = mesh::largest_dihedral_change(r.before, r.after, edges_);
    r.crease_deg = crease.degrees;
    if (crease.edge >= 0 && r.crease_deg > 0) r.crease_vertex = edges_(crease.edge, 0);
  }
  Eigen::VectorXd sd = anth_.standardizer.sd;
  for (Eigen::Index m = 0; m < sd.size(); ++m)
    if (anth_.standardizer.constant[static_cast<std::size_t>(m)]) sd(m) = 0;  // not a measurement to rank
  r.side = side_effects(r.shown_before, r.shown_after, sd, r.edited, r.displacement, model_.mask);
  for (int m : r.edited) {
    const double wanted = r.requested_change(m), got = r.shown_change(m);
    if (std::abs(got - wanted) > acceptance_tolerance(m, wanted, r.measured(m))) {
      r.reached = false;
      r.unreached.push_back(m);
      const auto& def = measure::measurement_table()[static_cast<std::size_t>(m)];
      char buf[256];
      std::snprintf(buf, sizeof buf, "%s changed by %+.3f of the requested %+.3f %s on the written mesh",
                    def.abbr.c_str(), got, wanted, measure::unit_symbol(def.unit));
      r.warnings.push_back(buf);
    }
  }
}

FaceEditor::LocalSolve FaceEditor::solve_local(const mesh::Vertices& aligned, const mapping::EditRequest& req,
                                               EditResult& r) const {
  const auto delta = mapping::measurement_delta(anth_, r.measured, req);
  r.target = delta.target;
  r.warnings = delta.warnings;
  r.moved_parts = moved_parts(req, Mode::local);
  const MovedSet& all = moved_set(r.moved_parts);
  const auto groups = edit_groups(req);
  const mesh::Vertices base = frame_.gather(aligned);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(all.sd.size());
  std::vector<std::vector<Constraint>> group_constraints;
  std::vector<std::vector<Eigen::Index>> group_columns;  // each group's columns of the whole set
  for (const auto& g : groups) {
    // A group alone: its own changes (their targets, coupling and start as if edited alone) and every
    // lock, solved on its own moved set; one group is the whole request.
    mapping::EditRequest sub = req;
    if (groups.size() > 1) {
      sub.changes.clear();
      sub.scale.clear();
      for (std::size_t i : g.changes) {
        sub.changes.push_back(req.changes[i]);
        if (i < req.scale.size()) sub.scale.push_back(req.scale[i]);
      }
    }
    const auto gdelta = groups.size() > 1 ? mapping::measurement_delta(anth_, r.measured, sub) : delta;
    const MovedSet& s = groups.size() > 1 ? moved_set(g.parts) : all;
    ClosedLoopProblem p;
    p.frame = &frame_;
    p.base = base;
    p.columns = s.frame_columns;
    p.sd = s.sd;
    p.start = Eigen::VectorXd::Zero(s.sd.size());
    for (std::size_t i = 0; i < s.parts.size(); ++i) {
      const int d = s.parts[i];
      const Eigen::VectorXd db = anth_.parts[d].delta(gdelta.dz_applied);
      const Eigen::Index kd = std::min<Eigen::Index>(db.size(), model_.selected[d]);
      p.start.segment(s.offset[i], kd) = db.head(kd);
    }
    for (const auto& c : sub.changes) {
      const int m = c.measurement;
      r.target(m) = gdelta.target(m);
      const double change = r.target(m) - r.measured(m);
      p.constraints.push_back({m, r.target(m), solver_tolerance(m, change, r.target(m))});
    }
    for (int m : req.locks)
      p.constraints.push_back({m, r.measured(m), solver_tolerance(m, 0.0, r.measured(m))});
    ClosedLoopResult cl = solve_closed_loop(p);
    r.iterations += cl.iterations;
    // The group's weights into the whole set's columns (each moved part is in one group).
    std::vector<Eigen::Index> columns;
    for (std::size_t i = 0; i < s.parts.size(); ++i) {
      const auto at = std::find(all.parts.begin(), all.parts.end(), s.parts[i]) - all.parts.begin();
      const Eigen::Index k = model_.selected[s.parts[i]];
      x.segment(all.offset[static_cast<std::size_t>(at)], k) = cl.x.segment(s.offset[i], k);
      for (Eigen::Index j = 0; j < k; ++j) columns.push_back(all.offset[static_cast<std::size_t>(at)] + j);
    }
    group_constraints.push_back(std::move(p.constraints));
    group_columns.push_back(std::move(columns));
  }
  if (groups.size() > 1) {
    // Where two moved parts' rings meet, the composed blend differs from each group's own: a landmark there
    // (the nasion in the nose's rings, for a face-height edit beside a nose edit) may miss its target. Each
    // group whose targets the composed mesh misses corrects its own weights alone, the others held (two
    // Gauss-Seidel passes); a group that is met takes no step, so its cores stay as its edit alone.
    for (int pass = 0; pass < 2; ++pass)
      for (std::size_t gi = 0; gi < groups.size(); ++gi) {
        const auto& cols = group_columns[gi];
        ClosedLoopProblem p;
        p.frame = &frame_;
        p.columns.resize(all.frame_columns.rows(), static_cast<Eigen::Index>(cols.size()));
        p.sd.resize(static_cast<Eigen::Index>(cols.size()));
        p.start.resize(static_cast<Eigen::Index>(cols.size()));
        Eigen::VectorXd others = x;
        for (std::size_t j = 0; j < cols.size(); ++j) {
          const auto q = static_cast<Eigen::Index>(j);
          p.columns.col(q) = all.frame_columns.col(cols[j]);
          p.sd(q) = all.sd(cols[j]);
          p.start(q) = x(cols[j]);
          others(cols[j]) = 0;
        }
        const Eigen::VectorXd d = all.frame_columns * others;
        p.base = base;
        for (Eigen::Index v = 0; v < p.base.rows(); ++v) p.base.row(v) += d.segment<3>(3 * v).transpose();
        p.constraints = group_constraints[gi];
        const ClosedLoopResult cl = solve_closed_loop(p);
        r.iterations += cl.iterations;
        for (std::size_t j = 0; j < cols.size(); ++j) x(cols[j]) = cl.x(static_cast<Eigen::Index>(j));
      }
  }
  r.mahalanobis = (x.array() / all.sd.array()).matrix().norm();
  return {&all, std::move(x)};
}

void FaceEditor::edit_paper(const mesh::Vertices& aligned, const mapping::EditRequest& req, Calibration cal,
                            EditResult& r) const {
  const model::PartWeights b = model::truncate(model::project_face(model_, aligned), model_.selected);
  mapping::EditPlan plan;
  if (cal == Calibration::none) {
    plan = mapping::plan_edit(model_, anth_, b, r.measured, req);
  } else {
    const bool on_parts = cal == Calibration::parts;
    const auto c =
        mapping::calibrate_edit(model_, anth_, b, r.measured, req, [&](const model::PartWeights& w) {
          if (on_parts) return mapping::composite(model_, model::part_positions(model_, w));
          return fast_->blend(w, blend_).V;
        });
    plan = c.plan;
    r.iterations = c.iterations;
  }
  r.target = plan.target;
  r.warnings = plan.warnings;
  r.moved_parts = plan.moved_parts;
  r.before = fast_->blend(plan.before, blend_).V;
  const auto after = fast_->blend(plan.after, blend_);
  r.after = after.V;
  if (!after.converged)
    r.warnings.push_back("the blend did not converge in " + std::to_string(after.iterations.size()) +
                         " iterations");
}

}  // namespace partface::edit
