#include "partface/experiments/face_figures.hpp"

#include <algorithm>
#include <cmath>

#include "partface/base/error.hpp"
#include "partface/base/random.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/measurements.hpp"

namespace partface::experiments {

namespace {

// Every part at its mean (zero weights over the selected eigenvectors).
model::PartWeights zero_weights(const model::PartModel& m) {
  model::PartWeights b;
  for (int d = 0; d < parts::kNumParts; ++d) b[d] = Eigen::VectorXd::Zero(m.selected[d]);
  return b;
}

int draw_index(SplitMix64& rng, int n) {
  return std::min(n - 1, static_cast<int>(rng.uniform01() * n));
}

}  // namespace

GeneratedParts generated_parts(const Context& c, unsigned seed) {
  const auto& m = c.file().model;
  SplitMix64 rng(seed);
  GeneratedParts g;
  model::PartWeights b = zero_weights(m);
  for (int d = 0; d < parts::kNumParts; ++d) {
    if (m.selected[d] < 1) {  // a part the selection gave no eigenvector stays at its mean
      g.eigenvector[d] = -1;
      continue;
    }
    g.eigenvector[d] = draw_index(rng, m.selected[d]);
    g.weight_sd[d] = -2.0 + 4.0 * rng.uniform01();
    b[d](g.eigenvector[d]) = g.weight_sd[d] * std::sqrt(m.parts[d].variance(g.eigenvector[d]));
  }
  g.parts = mapping::composite(m, model::part_positions(m, b));
  const blend::Blender blender(m.reference, m.mask);
  const auto r = blender.blend(model::part_positions(m, b), c.file().blend);
  g.blended = r.V;
  g.blend_iterations = static_cast<int>(r.iterations.size());
  return g;
}

std::vector<AllMeasurementsEdit> all_measurements_edits(const Context& c) {
  const auto& m = c.file().model;
  const auto& a = c.file().anthropometry;
  const int face = nearest_mean_validation_face(c);
  const Eigen::VectorXd f = c.F_validation.col(face);
  const Eigen::MatrixXd Zt = a.standardizer.apply(c.F_train);
  std::vector<int> all;
  for (int k = 0; k < static_cast<int>(f.size()); ++k)
    if (!a.standardizer.constant[static_cast<std::size_t>(k)]) all.push_back(k);
  const Eigen::VectorXd z = a.standardizer.apply(f);
  const blend::Blender blender(m.reference, m.mask);
  model::PartWeights own;
  for (int d = 0; d < parts::kNumParts; ++d) own[d] = a.parts[d].predict(z);
  const auto rebuild = [&](const model::PartWeights& b) {
    return blender.blend(model::part_positions(m, b), c.file().blend).V;
  };
  const mesh::Vertices base = rebuild(own);
  std::vector<AllMeasurementsEdit> out;
  for (const auto& [part, abbr] : {std::pair{parts::Part::nose, "NB"}, std::pair{parts::Part::mask, "BB"}}) {
    const int d = static_cast<int>(part);
    const auto& sel = a.parts[d];
    if (sel.measurements.empty()) continue;
    AllMeasurementsEdit e;
    e.part = d;
    e.measurement = measure::measurement_index(abbr);
    if (!sel.uses(e.measurement)) e.measurement = sel.measurements.front();
    e.change = a.standardizer.sd(e.measurement);
    e.selected_count = static_cast<int>(sel.measurements.size());
    e.all_count = static_cast<int>(all.size());
    Eigen::VectorXd zc = z;
    zc(e.measurement) += 1.0;
    const auto every = regression::fit_mapping(Zt, m.scores[d].topRows(m.selected[d]), all);
    model::PartWeights bs = own, ba = own;
    bs[d] = sel.predict(zc);
    ba[d] = every.predict(zc);
    e.selected = rebuild(bs);
    e.all = rebuild(ba);
    const double before = measure::measure_one(e.measurement, base, a.landmarks);
    e.achieved_selected = measure::measure_one(e.measurement, e.selected, a.landmarks) - before;
    e.achieved_all = measure::measure_one(e.measurement, e.all, a.landmarks) - before;
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<RandomFace> random_face_edits(const Context& c, unsigned seed, int count) {
  const auto& m = c.file().model;
  const auto& a = c.file().anthropometry;
  if (c.measurements.size() < 2) throw Error("Fig. 13: fewer than two selected measurements");
  SplitMix64 rng(seed);
  NormalDeviates normal(rng);
  const edit::FaceEditor editor(c.model_file);
  std::vector<RandomFace> out;
  for (int i = 0; i < count; ++i) {
    model::PartWeights b = zero_weights(m);
    for (int d = 0; d < parts::kNumParts; ++d)
      for (int j = 0; j < m.selected[d]; ++j) b[d](j) = normal() * std::sqrt(m.parts[d].variance(j));
    RandomFace face;
    face.face = editor.fast_blender().blend(b, c.file().blend).V;
    const int n = static_cast<int>(c.measurements.size());
    const int first = draw_index(rng, n);
    int second = draw_index(rng, n - 1);
    if (second >= first) ++second;
    const std::vector<int> ms = {c.measurements[static_cast<std::size_t>(std::min(first, second))],
                                 c.measurements[static_cast<std::size_t>(std::max(first, second))]};
    std::vector<mapping::EditRequest> requests;
    for (const double sign : {+1.0, -1.0}) {
      mapping::EditRequest req;
      for (int k : ms) req.changes.push_back({k, sign * a.standardizer.sd(k), true});
      req.range = mapping::RangePolicy::clamp;
      requests.push_back(std::move(req));
    }
    const auto edits = editor.edit_many(face.face, requests);
    for (std::size_t q = 0; q < edits.size(); ++q) {
      FaceEditRow row;
      for (int k : ms)
        row.label += (row.label.empty() ? "" : " ") + std::string(q == 0 ? "+" : "-") +
                     measure::measurement_table()[static_cast<std::size_t>(k)].abbr;
      row.after = edits[q].written;
      row.measurements = ms;
      for (int k : ms) {
        row.requested.push_back(edits[q].requested_change(k));
        row.achieved.push_back(edits[q].shown_change(k));
      }
      face.edits.push_back(std::move(row));
    }
    out.push_back(std::move(face));
  }
  return out;
}

}  // namespace partface::experiments
