#include "partface/mapping/anthropometry.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "partface/base/error.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/model/cohort.hpp"

namespace partface::mapping {
namespace {

Eigen::MatrixXd train_weights(const model::PartModel& m, int d) {
  const int k = m.selected[d];
  if (m.scores[d].rows() < k) throw Error("model has no train weights for part " + parts::part_names()[d]);
  return m.scores[d].topRows(k);
}

}  // namespace

Eigen::MatrixXd measure_faces(const std::vector<mesh::Vertices>& faces, const measure::Landmarks& lm) {
  Eigen::MatrixXd F(static_cast<Eigen::Index>(measure::measurement_table().size()),
                    static_cast<Eigen::Index>(faces.size()));
  for (std::size_t i = 0; i < faces.size(); ++i)
    F.col(static_cast<Eigen::Index>(i)) = measure::measure_all(faces[i], lm);
  return F;
}

namespace {

// Part d's points and weights (no positions).
FaceSamples::Part part_points(const model::PartModel& m, int d, int max_points) {
  FaceSamples::Part p;
  std::vector<int> core = m.mask.zones.members[d];
  const Eigen::VectorXd w = model::error_weights(m);
  Eigen::VectorXd wc;  // the core's weights (empty: 1 each)
  if (w.size()) {
    wc.resize(static_cast<Eigen::Index>(core.size()));
    for (std::size_t k = 0; k < core.size(); ++k) wc(static_cast<Eigen::Index>(k)) = w(core[k]);
  }
  if (max_points > 0 && static_cast<int>(core.size()) > max_points) {
    const auto q = mesh::grid_quadrature(
        m.reference.V, core, wc.size() ? wc : Eigen::VectorXd::Ones(static_cast<Eigen::Index>(core.size())),
        max_points);
    std::vector<int> points;
    for (int k : q.at) points.push_back(core[static_cast<std::size_t>(k)]);
    core = std::move(points);
    wc = q.weights;
  }
  p.points = std::move(core);
  p.weights = std::move(wc);
  return p;
}

FaceSamples::Part sample_part(const model::PartModel& m, int d, const model::AlignedCohort& data,
                              int max_points) {
  FaceSamples::Part p = part_points(m, d, max_points);
  for (const auto& f : data.train) p.truth.push_back(mesh::gather(f, p.points));
  for (const auto& f : data.validation) p.truth.push_back(mesh::gather(f, p.points));
  return p;
}

}  // namespace

select::PartPredictionData prediction_data(const model::PartModel& m, int d, const model::AlignedCohort& data,
                                           const regression::Standardizer& s, const Eigen::MatrixXd& F_train,
                                           const Eigen::MatrixXd& F_validation, int max_points) {
  return prediction_data(m, d, sample_part(m, d, data, max_points), s, F_train, F_validation);
}

select::PartPredictionData prediction_data(const model::PartModel& m, int d, FaceSamples::Part samples,
                                           const regression::Standardizer& s, const Eigen::MatrixXd& F_train,
                                           const Eigen::MatrixXd& F_validation) {
  select::PartPredictionData p;
  auto rows = pca::restrict_rows(m.parts[d], samples.points, m.selected[d]);
  p.mean = std::move(rows.mean);
  p.basis = std::move(rows.basis);
  p.B_train = train_weights(m, d);
  p.Z_train = s.apply(F_train);
  p.Z_validation = s.apply(F_validation);
  p.truth = std::move(samples.truth);
  for (std::size_t i = 0; i < samples.truth32.size() && i < p.truth.size(); ++i)
    if (samples.truth32[i].rows() > 0) {
      p.truth[i] = samples.truth32[i].cast<double>();
      mesh::FloatVertices().swap(samples.truth32[i]);
    }
  p.weights = std::move(samples.weights);
  p.constant = s.constant;
  p.prepare();
  return p;
}

FaceSamples sample_points(const model::PartModel& m, int train, int validation, int max_points) {
  FaceSamples s;
  const auto nm = static_cast<Eigen::Index>(measure::measurement_table().size());
  s.F_train.resize(nm, train);
  s.F_validation.resize(nm, validation);
  for (int d = 0; d < parts::kNumParts; ++d) {
    s.part[d] = part_points(m, d, max_points);
    s.part[d].truth.resize(static_cast<std::size_t>(train + validation));
    s.part[d].truth32.resize(static_cast<std::size_t>(train + validation));
  }
  return s;
}

void sample_face(FaceSamples& s, int i, const mesh::Vertices& face, const measure::Landmarks& lm) {
  const auto nt = static_cast<int>(s.F_train.cols());
  (i < nt ? s.F_train.col(i) : s.F_validation.col(i - nt)) = measure::measure_all(face, lm);
  for (auto& p : s.part) p.truth[static_cast<std::size_t>(i)] = mesh::gather(face, p.points);
}

void sample_face(FaceSamples& s, int i, const mesh::FloatVertices& face, const measure::Landmarks& lm) {
  const auto nt = static_cast<int>(s.F_train.cols());
  (i < nt ? s.F_train.col(i) : s.F_validation.col(i - nt)) = measure::measure_all(face.cast<double>(), lm);
  for (auto& p : s.part) p.truth32[static_cast<std::size_t>(i)] = face(p.points, Eigen::all);
}

FaceSamples sample_faces(const model::PartModel& m, const model::AlignedCohort& data,
                         const measure::Landmarks& lm, int max_points) {
  const auto nt = static_cast<int>(data.train.size()), nv = static_cast<int>(data.validation.size());
  FaceSamples s = sample_points(m, nt, nv, max_points);
  for (int i = 0; i < nt + nv; ++i)
    sample_face(
        s, i,
        i < nt ? data.train[static_cast<std::size_t>(i)] : data.validation[static_cast<std::size_t>(i - nt)],
        lm);
  return s;
}

AnthropometricModel fit_anthropometry(const model::PartModel& m, const model::AlignedCohort& data,
                                      const measure::Landmarks& lm, const AnthropometryOptions& opt) {
  return fit_anthropometry(m, sample_faces(m, data, lm, opt.max_error_points), lm, opt);
}

AnthropometricModel fit_anthropometry(const model::PartModel& m, FaceSamples samples,
                                      const measure::Landmarks& lm, const AnthropometryOptions& opt) {
  AnthropometricModel a;
  a.landmarks = lm;
  const Eigen::MatrixXd& Ft = samples.F_train;
  const Eigen::MatrixXd& Fv = samples.F_validation;
  a.standardizer = regression::fit_standardizer(Ft);
  a.correlation = regression::correlation(Ft);
  const Eigen::MatrixXd Zt = a.standardizer.apply(Ft);
  for (int d = 0; d < parts::kNumParts; ++d) {
    std::vector<int> set;
    if (opt.select) {
      a.selection[d] = select::select_measurements(
          prediction_data(m, d, std::move(samples.part[d]), a.standardizer, Ft, Fv),
          {opt.threads, opt.incremental});
      set = a.selection[d].selected;
      opt.report.say(format("[measurements] %s: %zu selected (%s)", parts::part_names()[d].c_str(),
                            set.size(), a.selection[d].stop_reason.c_str()));
    } else {
      for (int k = 0; k < static_cast<int>(Ft.rows()); ++k)
        if (!a.standardizer.constant[static_cast<std::size_t>(k)]) set.push_back(k);
      a.selection[d].selected = set;
      a.selection[d].stop_reason = "not run (all measurements)";
    }
    a.parts[d] = regression::fit_mapping(Zt, train_weights(m, d), set);
    if (a.parts[d].rank < static_cast<int>(set.size()) + 1) {
      opt.report.say(
          format("[measurements] %s: the measurement matrix has rank %d of %zu (collinear measurements; the "
                 "pseudo-inverse drops the rest)",
                 parts::part_names()[d].c_str(), a.parts[d].rank, set.size() + 1));
    }
  }
  return a;
}

Coupling coupling_from_name(const std::string& name) {
  if (name == "dependent") return Coupling::dependent;
  if (name == "hold") return Coupling::hold;
  if (name == "correlated") return Coupling::correlated;
  throw Error("unknown coupling '" + name + "' (use dependent, hold or correlated)");
}

std::string coupling_name(Coupling c) {
  switch (c) {
    case Coupling::dependent:
      return "dependent";
    case Coupling::hold:
      return "hold";
    case Coupling::correlated:
      break;
  }
  return "correlated";
}

bool share_landmarks(int a, int b, const measure::Landmarks& lm) {
  auto va = measure::measurement_vertices(a, lm), vb = measure::measurement_vertices(b, lm);
  std::sort(va.begin(), va.end());
  std::sort(vb.begin(), vb.end());
  std::vector<int> common;
  std::set_intersection(va.begin(), va.end(), vb.begin(), vb.end(), std::back_inserter(common));
  return !common.empty();
}

MeasurementChange parse_change(const std::string& text) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= text.size()) {
    throw Error("edit '" + text + "': use ABBR=+3mm (a change), ABBR=52mm (a value) or ABBR=-0.1 for ratios");
  }
  MeasurementChange c;
  c.measurement = measure::measurement_index(text.substr(0, eq));
  std::string v = text.substr(eq + 1);
  c.relative = v[0] == '+' || v[0] == '-';
  const auto& def = measure::measurement_table()[static_cast<std::size_t>(c.measurement)];
  if (v.size() > 2 && v.substr(v.size() - 2) == "mm") {
    if (def.unit != measure::Unit::mm)
      throw Error("edit '" + text + "': " + def.abbr + " is a " + measure::unit_symbol(def.unit) +
                  ", not a distance in mm");
    v = v.substr(0, v.size() - 2);
  }
  char* end = nullptr;
  // Decimal numbers only (strtod would also take hexadecimal, "0x1p3").
  if (v.find_first_of("xXpP") != std::string::npos)
    throw Error("edit '" + text + "': '" + v + "' is not a decimal number");
  c.value = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end != '\0' || !std::isfinite(c.value))
    throw Error("edit '" + text + "': '" + v + "' is not a number");
  return c;
}

MeasurementDelta measurement_delta(const AnthropometricModel& a, const Eigen::VectorXd& f,
                                   const EditRequest& req) {
  if (a.empty()) throw Error("the model has no anthropometric mapping (rebuild it with partface build)");
  if (req.changes.empty()) throw Error("edit: give at least one --set ABBR=VALUE");
  const auto& table = measure::measurement_table();
  MeasurementDelta plan;
  const auto nm = static_cast<Eigen::Index>(table.size());
  std::vector<int> fixed;
  Eigen::VectorXd dz_fixed(static_cast<Eigen::Index>(req.changes.size() + req.locks.size()));
  for (std::size_t k = 0; k < req.changes.size(); ++k) {
    const auto& c = req.changes[k];
    const auto& def = table[static_cast<std::size_t>(c.measurement)];
    for (std::size_t j = 0; j < k; ++j)
      if (req.changes[j].measurement == c.measurement)
        throw Error("edit: " + def.abbr + " is set twice; give one --set per measurement");
    double target = c.relative ? f(c.measurement) + c.value : c.value;
    const double lo = a.standardizer.min(c.measurement), hi = a.standardizer.max(c.measurement);
    if (target < lo || target > hi) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "%s target %.3f %s is outside the train range [%.3f, %.3f]",
                    def.abbr.c_str(), target, measure::unit_symbol(def.unit), lo, hi);
      if (req.range == RangePolicy::refuse) throw Error(std::string(buf) + " (use --clamp to clamp it)");
      target = std::clamp(target, lo, hi);
      plan.warnings.push_back(std::string(buf) + ", clamped to " + std::to_string(target));
    }
    if (std::find(req.locks.begin(), req.locks.end(), c.measurement) != req.locks.end()) {
      throw Error("edit: " + def.abbr + " is both edited and locked");
    }
    fixed.push_back(c.measurement);
    dz_fixed(static_cast<Eigen::Index>(k)) = (target - f(c.measurement)) / a.standardizer.sd(c.measurement);
  }
  for (std::size_t k = 0; k < req.locks.size(); ++k) {
    fixed.push_back(req.locks[k]);
    dz_fixed(static_cast<Eigen::Index>(req.changes.size() + k)) = 0.0;
  }
  // Fixed measurements take their Δz; the followers move by the Gaussian conditional mean given them.
  plan.follows.assign(static_cast<std::size_t>(nm), 0);
  if (req.coupling == Coupling::hold) {
    plan.dz = Eigen::VectorXd::Zero(nm);
    for (std::size_t k = 0; k < fixed.size(); ++k) plan.dz(fixed[k]) = dz_fixed(static_cast<Eigen::Index>(k));
    plan.dz_applied = plan.dz;
    for (std::size_t k = 0; k < req.scale.size() && k < req.changes.size(); ++k)
      plan.dz_applied(fixed[k]) *= req.scale[k];
  } else {
    std::vector<char> is_fixed(static_cast<std::size_t>(nm), 0);
    for (int k : fixed) is_fixed[static_cast<std::size_t>(k)] = 1;
    std::vector<int> held = fixed;
    Eigen::VectorXd dz_held = dz_fixed;
    for (int j = 0; j < nm; ++j) {
      if (is_fixed[static_cast<std::size_t>(j)] || a.standardizer.constant[static_cast<std::size_t>(j)])
        continue;
      bool follows = req.coupling == Coupling::correlated;
      for (std::size_t k = 0; k < req.changes.size() && !follows; ++k)
        follows = share_landmarks(j, req.changes[k].measurement, a.landmarks);
      if (follows) {
        plan.follows[static_cast<std::size_t>(j)] = 1;
      } else {
        held.push_back(j);
        dz_held.conservativeResize(dz_held.size() + 1);
        dz_held(dz_held.size() - 1) = 0.0;
      }
    }
    plan.dz = regression::correlated_delta(a.correlation, held, dz_held);
    for (std::size_t k = 0; k < req.scale.size() && k < req.changes.size(); ++k)
      dz_held(static_cast<Eigen::Index>(k)) *= req.scale[k];
    plan.dz_applied =
        req.scale.empty() ? plan.dz : regression::correlated_delta(a.correlation, held, dz_held);
  }
  plan.target = f + plan.dz.cwiseProduct(a.standardizer.sd);

  return plan;
}

std::vector<int> parts_to_move(const AnthropometricModel& a, const EditRequest& req) {
  const auto& table = measure::measurement_table();
  std::vector<char> moves(parts::kNumParts, 0);
  for (const auto& c : req.changes) {
    const auto& def = table[static_cast<std::size_t>(c.measurement)];
    std::vector<int> holders;
    for (int d = 0; d < parts::kNumParts; ++d)
      if (a.parts[d].uses(c.measurement)) holders.push_back(d);
    std::string held;
    for (int d : holders) held += (held.empty() ? "" : ", ") + parts::part_names()[d];
    if (holders.empty()) throw Error("edit: " + def.abbr + " is in no part's selected measurements");
    if (req.global) {
      for (int d : holders) moves[d] = 1;
    } else if (req.part) {
      const int d = static_cast<int>(*req.part);
      if (!a.parts[d].uses(c.measurement)) {
        throw Error("edit: " + def.abbr + " is not among part " + parts::part_names()[d] +
                    "'s selected measurements (parts that have it: " + held + ")");
      }
      moves[d] = 1;
    } else {
      const int own = static_cast<int>(parts::part_from_name(def.part));
      moves[a.parts[own].uses(c.measurement) ? own : holders.front()] = 1;
    }
  }
  std::vector<int> out;
  for (int d = 0; d < parts::kNumParts; ++d)
    if (moves[d]) out.push_back(d);
  return out;
}

EditPlan plan_edit(const model::PartModel& m, const AnthropometricModel& a, const model::PartWeights& b,
                   const Eigen::VectorXd& f, const EditRequest& req) {
  MeasurementDelta delta = measurement_delta(a, f, req);
  EditPlan plan;
  plan.before = model::truncate(b, m.selected);
  plan.after = plan.before;
  plan.measured = f;
  plan.target = std::move(delta.target);
  plan.dz = std::move(delta.dz);
  plan.dz_applied = std::move(delta.dz_applied);
  plan.follows = std::move(delta.follows);
  plan.warnings = std::move(delta.warnings);
  plan.moved_parts = parts_to_move(a, req);
  for (int d : plan.moved_parts) plan.after[d] = plan.before[d] + a.parts[d].delta(plan.dz_applied);
  return plan;
}

CalibratedEdit calibrate_edit(const model::PartModel& m, const AnthropometricModel& a,
                              const model::PartWeights& b, const Eigen::VectorXd& f, EditRequest req,
                              const FaceOf& face_of, int max_iterations, double tolerance) {
  CalibratedEdit out;
  req.scale.assign(req.changes.size(), 1.0);
  out.plan = plan_edit(m, a, b, f, req);
  out.achieved_before = measure::measure_all(face_of(out.plan.before), a.landmarks);
  constexpr double lo = 0.25, hi = 4.0;
  for (int it = 0;; ++it) {
    out.achieved_after = measure::measure_all(face_of(out.plan.after), a.landmarks);
    out.iterations = it;
    bool done = true;
    std::vector<double> next = req.scale;
    for (std::size_t k = 0; k < req.changes.size(); ++k) {
      const int i = req.changes[k].measurement;
      const double wanted = out.plan.target(i) - f(i);
      const double got = out.achieved_after(i) - out.achieved_before(i);
      if (std::abs(wanted - got) <= std::max(tolerance * std::abs(wanted), 1e-3 * a.standardizer.sd(i)))
        continue;
      done = false;
      // Secant through the origin: the achieved change is close to linear in the scale.
      const double s = got * wanted > 0 ? req.scale[k] * wanted / got : hi;
      next[k] = std::clamp(s, lo, hi);
    }
    if (done || it >= max_iterations || next == req.scale) {
      for (std::size_t k = 0; k < req.changes.size() && !done; ++k) {
        const int i = req.changes[k].measurement;
        const double wanted = out.plan.target(i) - f(i);
        const double got = out.achieved_after(i) - out.achieved_before(i);
        if (std::abs(wanted - got) <= std::max(tolerance * std::abs(wanted), 1e-3 * a.standardizer.sd(i)))
          continue;
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      "%s changed by %+.3f of the requested %+.3f %s (calibration scale %.2f%s)",
                      measure::measurement_table()[static_cast<std::size_t>(i)].abbr.c_str(), got, wanted,
                      measure::unit_symbol(measure::measurement_table()[static_cast<std::size_t>(i)].unit),
                      req.scale[k], req.scale[k] >= hi || req.scale[k] <= lo ? ", at its limit" : "");
        out.plan.warnings.push_back(buf);
      }
      return out;
    }
    req.scale = next;
    auto warnings = std::move(out.plan.warnings);
    out.plan = plan_edit(m, a, b, f, req);
    out.plan.warnings = std::move(warnings);
  }
}

mesh::Vertices composite(const model::PartModel& m, const model::PartPositions& X) {
  mesh::Vertices V = X[static_cast<int>(parts::Part::mask)];
  for (int v = 0; v < m.reference.num_vertices(); ++v) V.row(v) = X[m.mask.labels[v]].row(v);
  return V;
}

}  // namespace partface::mapping
