#include "partface/experiments/comparison.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/progress.hpp"
#include "partface/base/random.hpp"
#include "partface/base/statistics.hpp"
#include "partface/experiments/differences.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/select/measurement_selection.hpp"

namespace partface::experiments {
namespace {

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

int pick(SplitMix64& rng, int n) {
  return std::min(n - 1, static_cast<int>(rng.uniform01() * n));
}

double range_of(const Context& c, int m) {
  return c.file().anthropometry.standardizer.max(m) - c.file().anthropometry.standardizer.min(m);
}

mapping::EditRequest single_change(int m, double value, bool relative, mapping::Coupling coupling) {
  mapping::EditRequest r;
  r.changes.push_back({m, value, relative});
  r.coupling = coupling;
  r.range = mapping::RangePolicy::clamp;
  return r;
}

}  // namespace

namespace {

// The models named (empty: every model built), in the order named.
std::vector<const baselines::FaceModel*> chosen(const Methods& methods,
                                                const std::vector<std::string>& names) {
  std::vector<const baselines::FaceModel*> models;
  for (const auto& m : methods.models)
    if (names.empty() || std::find(names.begin(), names.end(), m->name()) != names.end())
      models.push_back(m.get());
  if (!names.empty()) {
    for (const auto& n : names) methods.get(n);  // throws for a method that was not built
    std::sort(models.begin(), models.end(), [&](const auto* x, const auto* y) {
      return std::find(names.begin(), names.end(), x->name()) <
             std::find(names.begin(), names.end(), y->name());
    });
  }
  return models;
}

void summarise(const Context& c, RandomEditsResult& r) {
  for (std::size_t k = 0; k < r.methods.size(); ++k) {
    std::vector<double> change, value, crease;
    RandomEditSummary s;
    s.method = r.methods[k];
    for (const auto& row : r.rows) {
      const double range = range_of(c, row.measurement);
      const double prescribed = row.target - row.original, achieved = row.achieved[k] - row.start[k];
      change.push_back(range > 0 ? 100.0 * std::abs(achieved - prescribed) / range : 0.0);
      value.push_back(range > 0 ? 100.0 * std::abs(row.achieved[k] - row.target) / range : 0.0);
      crease.push_back(row.crease_deg[k]);
      s.reached += std::abs(achieved - prescribed) <=
                   edit::acceptance_tolerance(row.measurement, prescribed, row.original);
      s.mean_share_outside += row.share_outside[k];
      s.mean_max_outside_mm += row.max_outside_mm[k];
      s.max_max_outside_mm = std::max(s.max_max_outside_mm, row.max_outside_mm[k]);
      s.mean_max_mm += row.max_mm[k];
    }
    const double n = std::max<double>(1.0, static_cast<double>(r.rows.size()));
    s.mean_change_error = mean(change);
    s.median_change_error = median(change);
    s.mean_value_error = mean(value);
    s.median_value_error = median(value);
    s.reached /= n;
    s.mean_share_outside /= n;
    s.mean_max_outside_mm /= n;
    s.mean_max_mm /= n;
    s.mean_crease_deg = mean(crease);
    s.median_crease_deg = median(crease);
    std::sort(change.begin(), change.end());
    for (std::size_t i = 0; i < kChangeErrorQuantiles.size() && !change.empty(); ++i)
      s.change_error_quantiles[i] =
          change[std::min(change.size() - 1, static_cast<std::size_t>(kChangeErrorQuantiles[i] *
                                                                      static_cast<double>(change.size())))];
    r.summary.push_back(s);
  }
}

struct Run {
  baselines::Protocol protocol;
  std::vector<const baselines::FaceModel*> models;
};

// The same seeded edits under each run. Face-major: each model projects a face once for all of its edits
// (the projection and the unedited reconstruction are the same for every edit of the face), and a model
// whose edit closes its own loop is edited once per edit for every run it is in.
std::vector<RandomEditsResult> run_edits(const Context& c, const std::vector<Run>& runs,
                                         const RandomEditOptions& o, const std::string& label) {
  if (c.measurements.empty()) throw Error("random edits: the model selected no measurement");
  const auto& a = c.file().anthropometry;
  const int nf = static_cast<int>(c.data.train.size());
  // Every random choice first, in one seeded stream: the same seed gives the same table on any thread count.
  SplitMix64 rng(o.seed);
  std::vector<RandomEditRow> chosen_rows(static_cast<std::size_t>(o.count));
  for (auto& row : chosen_rows) {
    row.face = pick(rng, nf);
    row.other = (row.face + 1 + pick(rng, nf - 1)) % nf;
    row.measurement =
        c.measurements[static_cast<std::size_t>(pick(rng, static_cast<int>(c.measurements.size())))];
    row.original = c.F_train(row.measurement, row.face);
    row.target = c.F_train(row.measurement, row.other);
  }
  std::vector<RandomEditsResult> out(runs.size());
  std::vector<const baselines::FaceModel*> distinct;  // every model of every run, once
  for (std::size_t ri = 0; ri < runs.size(); ++ri) {
    out[ri].protocol = runs[ri].protocol;
    out[ri].rows = chosen_rows;
    for (const auto* m : runs[ri].models) {
      out[ri].methods.push_back(m->name());
      if (std::find(distinct.begin(), distinct.end(), m) == distinct.end()) distinct.push_back(m);
      for (auto& row : out[ri].rows) {
        for (auto* v : {&row.start, &row.achieved, &row.share_outside, &row.max_outside_mm, &row.crease_deg,
                        &row.max_mm})
          v->push_back(0.0);
        row.converged.push_back(1);
      }
    }
  }
  // Per model, the first model that projects every face as it does (itself if none): one projection each.
  std::vector<std::size_t> source(distinct.size());
  for (std::size_t at = 0; at < distinct.size(); ++at) {
    source[at] = 0;
    while (source[at] < at && !distinct[source[at]]->same_projection(*distinct[at])) ++source[at];
  }
  const auto edges = mesh::interior_edges(mesh::triangulate(c.data.reference.F, c.data.reference.V));
  Progress p(o.report, label, chosen_rows.size());
  std::mutex mu;
  std::vector<std::vector<std::size_t>> edits_of(static_cast<std::size_t>(nf));
  for (std::size_t e = 0; e < chosen_rows.size(); ++e)
    edits_of[static_cast<std::size_t>(chosen_rows[e].face)].push_back(e);
  parallel_for(nf, o.threads, [&](int i) {
    const auto& mine = edits_of[static_cast<std::size_t>(i)];
    if (mine.empty()) return;
    // Per model, its projection of this face (held by the model it shares it with: projected[source[at]]).
    std::vector<baselines::ProjectedFace> projected(distinct.size());
    for (std::size_t at = 0; at < distinct.size(); ++at)
      if (source[at] == at)
        projected[at] = distinct[at]->project_face(c.data.train[static_cast<std::size_t>(i)]);
    // Per projection, the dihedral vectors of its unedited face (the same for every edit of this face and
    // every model that shares the projection; checked).
    std::vector<std::pair<mesh::Vertices, mesh::DihedralVectors>> unedited(distinct.size());
    const auto crease = [&](std::size_t at, const baselines::FaceEdit& edit) {
      auto& [V, vectors] = unedited[source[at]];
      if (V.rows() == 0 || V != edit.before) {
        V = edit.before;
        vectors = mesh::dihedral_vectors(V, edges);
      }
      return mesh::max_dihedral_change(V, vectors, edit.after, edges);
    };
    const Eigen::VectorXd f = c.F_train.col(i);
    std::vector<baselines::EditGoal> goals;
    std::vector<std::vector<char>> zones;
    for (std::size_t e : mine) {
      const auto& choice = chosen_rows[e];
      goals.push_back(
          baselines::make_goal(a, f, single_change(choice.measurement, choice.target, false, o.coupling)));
      zones.push_back(baselines::target_zone(c.file(), {choice.measurement}));
    }
    // Per (model, protocol it runs under; a self-closing model's is open loop), this face's edits in one
    // call (a linear model reads its basis once for all), then every run's row that shows them.
    using Key = std::pair<const baselines::FaceModel*, baselines::Protocol>;
    std::vector<std::pair<Key, baselines::Protocol>> keys;  // in first use, with the protocol it was asked
    for (const auto& run : runs)
      for (const auto* m : run.models) {
        const Key key{m, m->closes_own_loop() ? baselines::Protocol::open_loop : run.protocol};
        if (std::find_if(keys.begin(), keys.end(), [&](const auto& k) { return k.first == key; }) ==
            keys.end())
          keys.emplace_back(key, run.protocol);
      }
    for (const auto& [key, asked] : keys) {
      const auto* m = key.first;
      const auto at =
          static_cast<std::size_t>(std::find(distinct.begin(), distinct.end(), m) - distinct.begin());
      const auto edits = m->edit_faces(projected[source[at]], goals, asked);
      for (std::size_t ri = 0; ri < runs.size(); ++ri) {
        const bool closed = runs[ri].protocol == baselines::Protocol::closed_loop;
        for (std::size_t k = 0; k < runs[ri].models.size(); ++k) {
          const auto* mk = runs[ri].models[k];
          if (Key{mk, mk->closes_own_loop() ? baselines::Protocol::open_loop : runs[ri].protocol} != key)
            continue;
          for (std::size_t q = 0; q < mine.size(); ++q) {
            const auto& choice = chosen_rows[mine[q]];
            const auto& edit = edits[q];
            auto& row = out[ri].rows[mine[q]];
            row.start[k] = measure::measure_one(choice.measurement, edit.before, a.landmarks);
            row.achieved[k] = measure::measure_one(choice.measurement, edit.after, a.landmarks);
            row.converged[k] = edit.converged;
            const auto l = edit::locality_of(edit.displacement(), zones[q]);
            row.share_outside[k] = l.share_outside;
            row.max_outside_mm[k] = l.max_outside_mm;
            row.max_mm[k] = l.max_mm;
            row.crease_deg[k] = closed ? crease(at, edit) : 0.0;
          }
        }
      }
    }
    std::lock_guard<std::mutex> lock(mu);
    for (std::size_t q = 0; q < mine.size(); ++q) p.step();
  });
  p.done();
  for (auto& r : out) summarise(c, r);
  return out;
}

}  // namespace

RandomEditsResult random_edits(const Context& c, const Methods& methods, const RandomEditOptions& o) {
  const bool closed = o.protocol == baselines::Protocol::closed_loop;
  return std::move(run_edits(c, {{o.protocol, chosen(methods, o.methods)}}, o,
                             closed ? "random edits (closed loop)" : "random edits (open loop)")
                       .front());
}

std::vector<std::string> closed_loop_methods(const Methods& methods) {
  std::vector<std::string> out;
  for (const auto& m : methods.models)
    if (m->name().rfind("ours-paper", 0) != 0) out.push_back(m->name());
  return out;
}

RandomEditsPair random_edits_both(const Context& c, const Methods& methods, const RandomEditOptions& o,
                                  const std::vector<std::string>& closed_methods) {
  if (closed_methods.empty()) throw Error("random edits: no closed-loop method given");
  auto r = run_edits(c,
                     {{baselines::Protocol::open_loop, chosen(methods, o.methods)},
                      {baselines::Protocol::closed_loop, chosen(methods, closed_methods)}},
                     o, "random edits (open and closed loop)");
  return {std::move(r[0]), std::move(r[1])};
}

std::string random_edits_csv(const RandomEditsResult& r) {
  std::ostringstream s;
  s << "edit,method,face,other,measurement,original,target,start,achieved,prescribed_change,achieved_"
       "change,share_outside,max_outside_mm,crease_deg,max_displacement_mm\n";
  const auto& table = measure::measurement_table();
  for (std::size_t e = 0; e < r.rows.size(); ++e) {
    const auto& row = r.rows[e];
    for (std::size_t k = 0; k < r.methods.size(); ++k) {
      s << e << "," << r.methods[k] << "," << row.face << "," << row.other << ","
        << table[static_cast<std::size_t>(row.measurement)].abbr << "," << row.original << "," << row.target
        << "," << row.start[k] << "," << row.achieved[k] << "," << row.target - row.original << ","
        << row.achieved[k] - row.start[k] << "," << row.share_outside[k] << "," << row.max_outside_mm[k]
        << "," << row.crease_deg[k] << "," << row.max_mm[k] << "\n";
    }
  }
  return s.str();
}

std::string random_edits_summary_csv(const RandomEditsResult& r) {
  std::ostringstream s;
  s << "protocol,method,edits,mean_change_error_pct,median_change_error_pct,mean_value_error_pct,median_"
       "value_"
       "error_pct,reached_share,mean_share_outside,mean_max_outside_mm,max_max_outside_mm,mean_crease_deg,"
       "median_crease_deg,mean_max_displacement_mm\n";
  for (const auto& m : r.summary)
    s << (r.protocol == baselines::Protocol::closed_loop ? "closed" : "open") << "," << m.method << ","
      << r.rows.size() << "," << m.mean_change_error << "," << m.median_change_error << ","
      << m.mean_value_error << "," << m.median_value_error << "," << m.reached << "," << m.mean_share_outside
      << "," << m.mean_max_outside_mm << "," << m.max_max_outside_mm << "," << m.mean_crease_deg << ","
      << m.median_crease_deg << "," << m.mean_max_mm << "\n";
  return s.str();
}

int nearest_mean_validation_face(const Context& c) {
  const auto& s = c.file().anthropometry.standardizer;
  const Eigen::MatrixXd Z = s.apply(c.F_validation);
  int best = 0;
  double best_norm = 1e300;
  for (Eigen::Index i = 0; i < Z.cols(); ++i) {
    double n = 0;
    for (Eigen::Index m = 0; m < Z.rows(); ++m)
      if (!s.constant[static_cast<std::size_t>(m)]) n += Z(m, i) * Z(m, i);
    if (n < best_norm) {
      best_norm = n;
      best = static_cast<int>(i);
    }
  }
  return best;
}

LocalityResult locality(const Context& c, const Methods& methods, const std::vector<std::string>& edits,
                        const LocalityOptions& o) {
  const auto& a = c.file().anthropometry;
  LocalityResult r;
  r.face = o.face < 0 ? nearest_mean_validation_face(c) : o.face;
  if (r.face >= static_cast<int>(c.data.validation.size()))
    throw Error("locality: validation face " + std::to_string(r.face) + " does not exist (" +
                std::to_string(c.data.validation.size()) + " validation faces)");
  const auto& face = c.data.validation[static_cast<std::size_t>(r.face)];
  const Eigen::VectorXd f = c.F_validation.col(r.face);
  const auto edges = mesh::interior_edges(mesh::triangulate(c.data.reference.F, c.data.reference.V));
  const auto run = [&](const mapping::MeasurementChange& change, const baselines::FaceModel& model,
                       LocalityRow& row, Eigen::VectorXd& disp, mesh::Vertices* edited,
                       std::vector<char>& zone, mesh::Vertices* unedited = nullptr,
                       Eigen::VectorXd* crease = nullptr) {
    auto req = single_change(change.measurement, change.value, change.relative, o.coupling);
    const auto delta = mapping::measurement_delta(a, f, req);
    const auto goal = baselines::make_goal(a, f, req);
    const auto e = model.edit_face(face, goal, o.protocol);
    disp = e.displacement();
    zone = baselines::target_zone(c.file(), {change.measurement});
    row.method = model.name();
    row.measurement = change.measurement;
    row.prescribed = delta.target(change.measurement) - f(change.measurement);
    row.achieved = measure::measure_all(e.after, a.landmarks)(change.measurement) -
                   measure::measure_all(e.before, a.landmarks)(change.measurement);
    row.max_mm = disp.maxCoeff();
    row.max_outside_mm = 0;
    for (Eigen::Index v = 0; v < disp.size(); ++v)
      if (!zone[static_cast<std::size_t>(v)]) row.max_outside_mm = std::max(row.max_outside_mm, disp(v));
    row.locality = baselines::locality_score(disp, zone);
    if (crease) {
      *crease = mesh::dihedral_change_field(e.before, e.after, edges);
      row.crease_deg = crease->maxCoeff();
    } else {
      row.crease_deg = mesh::max_dihedral_change(e.before, e.after, edges);
    }
    if (edited) *edited = e.after;
    if (unedited) *unedited = e.before;
  };
  for (const auto& text : edits) {
    const auto change = mapping::parse_change(text);
    for (const auto& model : methods.models) {
      LocalityRow row;
      Eigen::VectorXd disp;
      mesh::Vertices edited, unedited;
      Eigen::VectorXd crease;
      std::vector<char> zone;
      run(change, *model, row, disp, &edited, zone, &unedited, &crease);
      row.edit = text;
      r.rows.push_back(row);
      r.displacement.push_back(std::move(disp));
      r.edited.push_back(std::move(edited));
      r.unedited.push_back(std::move(unedited));
      r.crease.push_back(std::move(crease));
      r.zone.push_back(std::move(zone));
    }
  }
  if (o.average_over_all) {
    const auto face_zone = face_region(c.file());
    r.every.resize(c.measurements.size());
    for (std::size_t i = 0; i < c.measurements.size(); ++i) r.every[i].measurement = c.measurements[i];
    for (const auto& model : methods.models) {
      std::vector<double> scores(c.measurements.size()), beyond(c.measurements.size());
      parallel_for(static_cast<int>(c.measurements.size()), o.threads, [&](int i) {
        const int m = c.measurements[static_cast<std::size_t>(i)];
        LocalityRow row;
        Eigen::VectorXd disp;
        std::vector<char> zone;
        run({m, a.standardizer.sd(m), true}, *model, row, disp, nullptr, zone);
        scores[static_cast<std::size_t>(i)] = row.locality;
        beyond[static_cast<std::size_t>(i)] = baselines::locality_score(disp, face_zone);
      });
      r.mean_locality.emplace_back(model->name(), mean(scores));
      for (std::size_t i = 0; i < c.measurements.size(); ++i) {
        r.every[i].share_outside.push_back(scores[i]);
        r.every[i].share_beyond_face.push_back(beyond[i]);
      }
    }
  }
  return r;
}

std::string locality_csv(const LocalityResult& r) {
  std::ostringstream s;
  s << "edit,method,measurement,prescribed_change,achieved_change,max_displacement_mm,max_outside_mm,"
       "locality_score,crease_deg\n";
  const auto& table = measure::measurement_table();
  for (const auto& row : r.rows)
    s << row.edit << "," << row.method << "," << table[static_cast<std::size_t>(row.measurement)].abbr << ","
      << row.prescribed << "," << row.achieved << "," << row.max_mm << "," << row.max_outside_mm << ","
      << row.locality << "," << row.crease_deg << "\n";
  for (const auto& [method, score] : r.mean_locality)
    s << "every selected (+1 sd)," << method << ",,,,,," << score << ",\n";
  return s.str();
}

MeasurementExperiment measurement_experiment(const Context& c) {
  MeasurementExperiment out;
  const auto& m = c.file().model;
  const auto& anth = c.file().anthropometry;
  const Eigen::MatrixXd& Ft = c.F_train;
  const Eigen::MatrixXd& Fv = c.F_validation;
  const Eigen::MatrixXd Zt = anth.standardizer.apply(Ft);
  std::vector<int> all;
  for (int k = 0; k < static_cast<int>(Ft.rows()); ++k)
    if (!anth.standardizer.constant[static_cast<std::size_t>(k)]) all.push_back(k);

  std::array<regression::PartMapping, parts::kNumParts> all_maps;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto pd = mapping::prediction_data(m, d, c.data, anth.standardizer, Ft, Fv);
    for (int variant = 0; variant < 2; ++variant) {
      const auto& set = variant == 0 ? anth.parts[d].measurements : all;
      const auto e = select::prediction_errors(pd, set);
      double tr = 0, va = 0;
      for (std::size_t i = 0; i < e.size(); ++i) (i < c.data.train.size() ? tr : va) += e[i];
      (variant == 0 ? out.fig6_train[d].selected : out.fig6_train[d].all) =
          tr / static_cast<double>(c.data.train.size());
      (variant == 0 ? out.fig6_validation[d].selected : out.fig6_validation[d].all) =
          va / static_cast<double>(c.data.validation.size());
    }
    all_maps[d] = regression::fit_mapping(Zt, m.scores[d].topRows(m.selected[d]), all);
  }
  // Fig. 14, over the union of the selected measurements.
  const blend::Blender blender(m.reference, m.mask);
  for (int variant = 0; variant < 2; ++variant) {
    for (int split = 0; split < 2; ++split) {
      const auto& set = split == 0 ? c.data.train : c.data.validation;
      const Eigen::MatrixXd& F = split == 0 ? Ft : Fv;
      double sum = 0;
      int count = 0;
      for (std::size_t i = 0; i < set.size(); ++i) {
        const Eigen::VectorXd z = anth.standardizer.apply(F.col(static_cast<Eigen::Index>(i)));
        model::PartWeights b;
        for (int d = 0; d < parts::kNumParts; ++d)
          b[d] = (variant == 0 ? anth.parts[d] : all_maps[d]).predict(z);
        const auto r = blender.blend(model::part_positions(m, b), c.file().blend);
        const Eigen::VectorXd got = measure::measure_all(r.V, anth.landmarks);
        for (int k : c.measurements) {
          const double range = anth.standardizer.max(k) - anth.standardizer.min(k);
          if (range <= 0) continue;
          sum += 100.0 * std::abs(got(k) - F(k, static_cast<Eigen::Index>(i))) / range;
          ++count;
        }
      }
      auto& cell = split == 0 ? out.fig14_train : out.fig14_validation;
      (variant == 0 ? cell.selected : cell.all) = sum / std::max(1, count);
    }
  }
  return out;
}

std::string fig6_csv(const MeasurementExperiment& r) {
  std::ostringstream o;
  o << "part,measurements,train_mean_dge_mm,validation_mean_dge_mm\n";
  for (int d = 0; d < parts::kNumParts; ++d) {
    o << parts::part_names()[d] << ",selected," << r.fig6_train[d].selected << ","
      << r.fig6_validation[d].selected << "\n";
    o << parts::part_names()[d] << ",all," << r.fig6_train[d].all << "," << r.fig6_validation[d].all << "\n";
  }
  return o.str();
}

std::string fig14_csv(const MeasurementExperiment& r) {
  std::ostringstream o;
  o << "measurements,split,mean_error_percent_of_range\n";
  o << "selected,train," << r.fig14_train.selected << "\n";
  o << "selected,validation," << r.fig14_validation.selected << "\n";
  o << "all,train," << r.fig14_train.all << "\n";
  o << "all,validation," << r.fig14_validation.all << "\n";
  return o.str();
}

std::string locality_every_csv(const LocalityResult& r) {
  std::ostringstream s;
  s << "measurement,home,method,share_outside_home,share_beyond_face\n";
  const auto& table = measure::measurement_table();
  for (const auto& row : r.every) {
    const auto& def = table[static_cast<std::size_t>(row.measurement)];
    for (std::size_t k = 0; k < r.mean_locality.size(); ++k)
      s << def.abbr << "," << measure::home_text(def) << "," << r.mean_locality[k].first << ","
        << row.share_outside[k] << "," << row.share_beyond_face[k] << "\n";
  }
  return s.str();
}

NoseHeightResult nose_height(const Context& c, double target) {
  const auto& m = c.file().model;
  const auto& a = c.file().anthropometry;
  const int nh = measure::measurement_index("NH");
  if (!a.parts[static_cast<int>(parts::Part::nose)].uses(nh))
    throw Error("Fig. 16 needs NH among the nose's selected measurements (this model did not select it)");
  NoseHeightResult r;
  const mesh::Vertices& face = m.reference.V;
  const Eigen::VectorXd f = measure::measure_all(face, a.landmarks);
  r.mean_value = f(nh);
  r.target = target > 0 ? target : a.standardizer.max(nh);
  auto req = single_change(nh, r.target, false, mapping::Coupling::dependent);
  req.part = parts::Part::nose;
  const auto b = model::project_face(m, face);
  const blend::Blender blender(m.reference, m.mask);
  const auto measure_nh = [&](const mesh::Vertices& V) { return measure::measure_all(V, a.landmarks)(nh); };
  const auto parts_face = [&](const model::PartWeights& w) {
    return mapping::composite(m, model::part_positions(m, w));
  };
  const auto plan = mapping::plan_edit(m, a, b, f, req);
  r.synthesized = measure_nh(parts_face(plan.after));
  const mesh::Vertices blended_after = blender.blend(model::part_positions(m, plan.after), c.file().blend).V;
  r.blended = measure_nh(blended_after);
  const auto zone = edit::home_zone(m.mask, {nh});
  r.blended_share_outside =
      edit::locality_of(
          (blended_after - blender.blend(model::part_positions(m, plan.before), c.file().blend).V)
              .rowwise()
              .norm(),
          zone)
          .share_outside;
  const auto cal = mapping::calibrate_edit(m, a, b, f, req, parts_face);
  r.synthesized_calibrated = measure_nh(parts_face(cal.plan.after));
  r.blended_calibrated =
      measure_nh(blender.blend(model::part_positions(m, cal.plan.after), c.file().blend).V);
  const edit::FaceEditor editor(c.model_file);
  const auto local = editor.edit(face, req);
  r.local = measure_nh(local.written);
  r.local_share_outside = local.locality;
  return r;
}

std::string nose_height_csv(const NoseHeightResult& r) {
  std::ostringstream s;
  s << "stage,nose_height_mm\nmean face," << r.mean_value << "\ntarget," << r.target << "\nsynthesized,"
    << r.synthesized << "\nblended," << r.blended << "\nsynthesized (calibrated)," << r.synthesized_calibrated
    << "\nblended (calibrated)," << r.blended_calibrated << "\nlocal edit (written mesh)," << r.local << "\n";
  return s.str();
}

void write_locality_fields(const Context& c, const LocalityResult& r, const std::filesystem::path& folder) {
  const auto label = [](const std::string& edit) {
    std::string s;
    for (char ch : edit)
      if (std::isalnum(static_cast<unsigned char>(ch)) || ch == '+' || ch == '-' || ch == '.') s += ch;
    return s;
  };
  ensure_writable_dir(folder);
  const auto& m = c.file().model;
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    std::vector<int> zone(r.zone[i].begin(), r.zone[i].end());
    io::write_vtp(folder / (label(r.rows[i].edit) + "_" + r.rows[i].method + ".vtp"),
                  mesh::Mesh{r.edited[i], m.reference.F}, {{"displacement_mm", r.displacement[i]}},
                  {{"part", m.mask.labels}, {"target_zone", zone}});
  }
}

}  // namespace partface::experiments
