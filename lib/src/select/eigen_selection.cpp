#include "partface/select/eigen_selection.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "partface/base/error.hpp"
#include "partface/base/memory.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/random.hpp"
#include "partface/base/statistics.hpp"
#include "partface/model/geometric_error.hpp"

namespace partface::select {
namespace {

struct FaceRef {
  const mesh::Vertices* truth;
  const model::PartWeights* b;
  bool train;
};

std::vector<FaceRef> all_faces(const EvaluationSet& s) {
  std::vector<FaceRef> out;
  for (std::size_t i = 0; i < s.train_b.size(); ++i) out.push_back({s.train_truth[i], &s.train_b[i], true});
  for (std::size_t i = 0; i < s.validation_b.size(); ++i)
    out.push_back({s.validation_truth[i], &s.validation_b[i], false});
  return out;
}

GlobalError summarize(const std::vector<FaceRef>& faces, const std::vector<model::GeometricError>& e) {
  std::vector<double> tr, va;
  GlobalError g;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    (faces[i].train ? tr : va).push_back(e[i].dge);
    for (int d = 0; d < parts::kNumParts; ++d)
      g.part_error[d] += e[i].per_part[d] / static_cast<double>(faces.size());
  }
  g.train_median = median(tr);
  g.validation_median = median(va);
  g.error = 0.5 * (g.train_median + g.validation_median);
  return g;
}

struct Sampler {
  SplitMix64 rng;
  // A part with probability delta_d / total (total > 0).
  int operator()(const std::array<double, parts::kNumParts>& delta, double total) {
    double u = rng.uniform01() * total;
    int chosen = -1;
    for (int d = 0; d < parts::kNumParts; ++d) {
      if (delta[d] <= 0) continue;
      chosen = d;
      if (u <= delta[d]) break;
      u -= delta[d];
    }
    return chosen;
  }
};

SelectionStep make_step(int step, int part, const GlobalError& g,
                        const std::array<int, parts::kNumParts>& counts) {
  SelectionStep s;
  s.step = step;
  s.part = part;
  s.error = g.error;
  s.train_median = g.train_median;
  s.validation_median = g.validation_median;
  s.part_error = g.part_error;
  s.counts = counts;
  return s;
}

void report_step(const SelectionOptions& opt, const SelectionResult& result, int step, double error,
                 bool final_line) {
  if (!final_line && step % 10 != 0) return;
  opt.report.say(format("[select eigenvectors] step %d: global error %.3f mm (stops at %.3f mm)%s", step,
                        error, opt.threshold_mm, final_line ? (" - " + result.stop_reason).c_str() : ""));
}

// The greedy loop of both paths. `evaluate(cand, counts)` gives the global error with each candidate part's
// next eigenvector added (entries of `cand`); `commit(d, j)` gives part d its eigenvector j.
template <typename Evaluate, typename Commit>
SelectionResult greedy(const blend::FastBlender& fb, const SelectionOptions& opt, GlobalError current,
                       Evaluate evaluate, Commit commit) {
  SelectionResult result;
  std::array<int, parts::kNumParts> counts{};
  result.steps.push_back(make_step(0, -1, current, counts));
  Sampler sample{SplitMix64(opt.seed)};
  for (int step = 1;; ++step) {
    if (current.error <= opt.threshold_mm) {
      result.stop_reason = "threshold";
      break;
    }
    if (step > opt.max_steps) {
      result.stop_reason = "step budget";
      break;
    }
    std::vector<int> cand;
    for (int d = 0; d < parts::kNumParts; ++d)
      if (counts[d] < fb.max_components()[d]) cand.push_back(d);
    if (cand.empty()) {
      result.stop_reason = "all eigenvectors";
      break;
    }
    const std::array<GlobalError, parts::kNumParts> g = evaluate(cand, counts);
    std::array<double, parts::kNumParts> delta{};
    double total = 0;
    for (int d : cand) {
      delta[d] = std::max(0.0, current.error - g[d].error);
      total += delta[d];
    }
    if (total <= 0) {
      result.stop_reason = "no candidate lowers the error";
      break;
    }
    const int chosen = sample(delta, total);
    commit(chosen, counts[chosen]);
    counts[chosen]++;
    current = g[chosen];
    result.steps.push_back(make_step(step, chosen, current, counts));
    report_step(opt, result, step, current.error, false);
  }
  report_step(opt, result, static_cast<int>(result.steps.size()) - 1, current.error, true);
  result.counts = counts;
  return result;
}

// Face-major: each face's state (FastBlender::Face) is evaluated for every candidate while it is in cache.
template <typename S>
SelectionResult select_incrementally(const blend::FastBlender& fb, const std::vector<FaceRef>& faces,
                                     const blend::FastBlender::ErrorPoints& points,
                                     const std::vector<int>* rows, const SelectionOptions& opt) {
  const int nf = static_cast<int>(faces.size());
  using State = blend::FastBlender::BasicFace<S>;
  std::vector<std::unique_ptr<State>> state(faces.size());
  parallel_for(nf, opt.threads, [&](int i) {
    state[static_cast<std::size_t>(i)] =
        std::make_unique<State>(fb, points, *faces[i].truth, *faces[i].b, rows);
    if (opt.on_state_built) opt.on_state_built(i);
  });
  // errors[c + 1][i]: face i's error with candidate c (-1: the current counts).
  std::vector<std::vector<model::GeometricError>> errors(parts::kNumParts + 1,
                                                         std::vector<model::GeometricError>(faces.size()));
  parallel_for(nf, opt.threads, [&](int i) { errors[0][i] = state[i]->error(opt.blend); });
  const auto evaluate = [&](const std::vector<int>& cand, const std::array<int, parts::kNumParts>&) {
    parallel_for(nf, opt.threads, [&](int i) {
      for (int d : cand) errors[d + 1][i] = state[i]->error(opt.blend, d);
    });
    std::array<GlobalError, parts::kNumParts> g{};
    for (int d : cand) g[d] = summarize(faces, errors[d + 1]);
    return g;
  };
  const auto commit = [&](int d, int) { parallel_for(nf, opt.threads, [&](int i) { state[i]->add(d); }); };
  return greedy(fb, opt, summarize(faces, errors[0]), evaluate, commit);
}

}  // namespace

GlobalError global_error(const blend::FastBlender& fb, const EvaluationSet& set,
                         const std::array<int, parts::kNumParts>& counts, const blend::BlendOptions& options,
                         int threads, const Eigen::VectorXd& vertex_weights) {
  if (!set.truth_rows.empty())
    throw Error(
        "global error: the faces hold only the face states' rows, a blend's error needs every vertex");
  const auto faces = all_faces(set);
  std::vector<model::GeometricError> e(faces.size());
  parallel_for(static_cast<int>(faces.size()), threads, [&](int i) {
    const auto b = model::truncate(*faces[i].b, counts);
    e[i] = model::geometric_error(fb.blend(b, options).V, *faces[i].truth, fb.mask(), vertex_weights);
  });
  return summarize(faces, e);
}

SelectionResult select_eigenvectors(const blend::FastBlender& fb, const EvaluationSet& set,
                                    const SelectionOptions& opt) {
  const auto faces = all_faces(set);
  if (set.train_b.empty() || set.validation_b.empty())
    throw Error("selection needs train and validation faces");
  if (!set.truth_rows.empty() && !opt.incremental)
    throw Error("selection: faces that hold only the face states' rows need the incremental path");
  if (opt.incremental) {
    const blend::FastBlender::ErrorPoints points = fb.error_points(opt.vertex_weights, opt.max_error_points);
    using P = SelectionOptions::Precision;
    const std::size_t bytes = fb.face_state_bytes(points) * faces.size();
    const bool compact = opt.state_precision == P::float32 ||
                         (opt.state_precision == P::automatic && bytes > kDoubleStateLimit);
    if (compact)
      opt.report.say(format("[select eigenvectors] the face states in single precision (%s; %s in double)",
                            format_bytes(bytes / 2).c_str(), format_bytes(bytes).c_str()));
    const std::vector<int>* rows = set.truth_rows.empty() ? nullptr : &set.truth_rows;
    return compact ? select_incrementally<float>(fb, faces, points, rows, opt)
                   : select_incrementally<double>(fb, faces, points, rows, opt);
  }
  const int nf = static_cast<int>(faces.size());
  const auto& mask = fb.mask();
  // Per face, the current response of each part (updated when a part gains an eigenvector).
  std::vector<std::array<Eigen::MatrixXd, parts::kNumParts>> H(faces.size());
  parallel_for(nf, opt.threads, [&](int i) {
    for (int d = 0; d < parts::kNumParts; ++d) H[i][d] = fb.response(d, Eigen::VectorXd());
  });
  auto evaluate = [&](const std::array<int, parts::kNumParts>& c, int changed) {
    std::vector<model::GeometricError> e(faces.size());
    parallel_for(nf, opt.threads, [&](int i) {
      std::array<const Eigen::MatrixXd*, parts::kNumParts> ptr;
      Eigen::MatrixXd candidate;
      for (int d = 0; d < parts::kNumParts; ++d) ptr[d] = &H[i][d];
      if (changed >= 0) {
        candidate = H[i][changed];
        const int j = c[changed] - 1;
        fb.add_component(changed, j, (*faces[i].b)[changed](j), candidate);
        ptr[changed] = &candidate;
      }
      const auto b = model::truncate(*faces[i].b, c);
      e[i] = model::geometric_error(fb.blend_responses(ptr, b, opt.blend).V, *faces[i].truth, mask,
                                    opt.vertex_weights);
    });
    return summarize(faces, e);
  };

  const auto evaluate_candidates = [&](const std::vector<int>& cand,
                                       const std::array<int, parts::kNumParts>& c) {
    std::array<GlobalError, parts::kNumParts> g{};
    for (int d : cand) {
      auto next = c;
      next[d]++;
      g[d] = evaluate(next, d);
    }
    return g;
  };
  const auto commit = [&](int d, int j) {
    parallel_for(nf, opt.threads, [&](int i) { fb.add_component(d, j, (*faces[i].b)[d](j), H[i][d]); });
  };
  return greedy(fb, opt, evaluate(std::array<int, parts::kNumParts>{}, -1), evaluate_candidates, commit);
}

}  // namespace partface::select
