#include "partface/build/build.hpp"

#include <chrono>
#include <cstdio>

#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"
#include "partface/mesh/align.hpp"

namespace partface::build {

using namespace model;
namespace {

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace

std::uint64_t build_memory_estimate(std::size_t faces, std::size_t vertices) {
  const double own = static_cast<double>(faces) * static_cast<double>(vertices) * 3.0 * sizeof(double);
  return static_cast<std::uint64_t>(4.2 * own + 0.3e9);
}

select::EvaluationSet evaluation_set(const PartModel& model, const AlignedCohort& data) {
  select::EvaluationSet s;
  for (const auto& f : data.train) {
    s.train_truth.push_back(&f);
    s.train_b.push_back(project_face(model, f));
  }
  for (const auto& f : data.validation) {
    s.validation_truth.push_back(&f);
    s.validation_b.push_back(project_face(model, f));
  }
  return s;
}

BuildResult build_part_model(const CohortFaces& faces, const mesh::Polygons& F, const parts::PartMask& mask,
                             const BuildOptions& opt) {
  return build_part_model(CohortFaces(faces), F, mask, opt);
}

BuildResult build_part_model(CohortFaces&& faces, const mesh::Polygons& F, const parts::PartMask& mask,
                             const BuildOptions& opt) {
  if (faces.train.size() < 2) {
    throw Error("cohort '" + faces.cohort + "' has " + std::to_string(faces.train.size()) +
                " train faces; a model needs at least 2");
  }
  if (faces.validation.empty()) throw Error("cohort '" + faces.cohort + "' has no validation faces");
  const std::string cohort = faces.cohort;
  BuildResult r;
  Stopwatch clock;
  auto stage = [&](const char* name) {
    r.stage_seconds.emplace_back(name, clock.lap());
    opt.report.say(format("[%s] %s done (%.2f s)", cohort.c_str(), name, r.stage_seconds.back().second));
  };
  r.data = align_cohort(std::move(faces), F);
  stage("align (Procrustes)");
  PartModel m = fit_part_model(r.data.train, r.data.reference, mask, cohort);
  m.error_weighting = opt.error_weighting;
  stage("part PCA");
  const blend::Blender blender(r.data.reference, mask);
  stage("blender (Laplacian, factor)");
  r.file.blend = opt.selection.blend;
  if (opt.run_selection) {
    std::array<int, parts::kNumParts> all{};
    for (int d = 0; d < parts::kNumParts; ++d) all[d] = m.parts[d].num_components();
    // A view of m's mask basis (m outlives it): a dense template's outside rows are not copied.
    const FastBlender fast(m, blender, all, FastBlender::Precision::float64, FastBlender::kBilinearBudget,
                           FastBlender::Storage::view);
    stage("blend responses");
    const auto set = evaluation_set(m, r.data);
    auto sel_opt = opt.selection;
    sel_opt.report = opt.report;
    sel_opt.vertex_weights = error_weights(m);
    r.file.selection = select::select_eigenvectors(fast, set, sel_opt);
    m.selected = r.file.selection.counts;
    stage("eigenvector selection");
  } else {
    r.file.selection.counts = m.selected;
    r.file.selection.stop_reason = "not run (all eigenvectors)";
  }
  if (opt.landmarks) {
    mapping::AnthropometryOptions aopt;
    aopt.select = opt.select_measurements;
    aopt.threads = opt.selection.threads;
    aopt.report = opt.report;
    r.file.anthropometry = mapping::fit_anthropometry(m, r.data, *opt.landmarks, aopt);
    stage("measurement selection and mapping");
  }
  r.file.model = std::move(m);
  return r;
}

}  // namespace partface::build
