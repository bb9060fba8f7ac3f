// The build pipeline on the default data (135 train + 19 validation faces of the ICT-FaceKit light model,
// seed 1, as scripts/run makes them), whole and by stage. Run:
//   build/tests/bench/bench_build
// Needs the ICT data (../shared/ict-facekit or $PARTFACE_ICT_DIR). Target: the whole build,
// both selections included, <= 8 s wall on 2 cores. The `reference` variants run the same selection by
// the direct path (a blend per candidate and face; a refit per measurement candidate), measured in the
// same run for the before/after figures.
#include <benchmark/benchmark.h>

#include <memory>

#include "bench_data.hpp"
#include "partface/blend/fast_blender.hpp"
#include "partface/build/build.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/parts/mask.hpp"

using namespace partface;

namespace {

struct Setup {
  parts::PartMask mask;
  measure::Landmarks landmarks;
  model::PartModel model;  // every eigenvector
  std::unique_ptr<blend::Blender> blender;
  std::unique_ptr<blend::FastBlender> fast;
  select::EvaluationSet set;
};

Setup& setup() {
  static std::unique_ptr<Setup> s = [] {
    const auto& data = bench::default_cohort();
    auto out = std::make_unique<Setup>();
    out->mask = parts::read_mask(PARTFACE_SOURCE_DIR "/scans/ict/mask.json", data.reference);
    out->landmarks = measure::read_landmarks(PARTFACE_SOURCE_DIR "/scans/ict/landmarks.json");
    out->model = model::fit_part_model(data.train, data.reference, out->mask, "ict");
    out->blender = std::make_unique<blend::Blender>(data.reference, out->mask);
    std::array<int, parts::kNumParts> all{};
    for (int d = 0; d < parts::kNumParts; ++d) all[d] = out->model.parts[d].num_components();
    out->fast = std::make_unique<blend::FastBlender>(out->model, *out->blender, all);
    out->set = build::evaluation_set(out->model, data);
    return out;
  }();
  return *s;
}

// A selection by the reference path (incremental:0) and the default one (incremental:1), once each.
void both_paths(benchmark::internal::Benchmark* b) {
  b->ArgName("incremental")->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
}

void BM_BuildPipeline(benchmark::State& state) {
  const auto& d = bench::default_faces();
  const auto& s = setup();
  build::BuildOptions opt;
  opt.landmarks = &s.landmarks;
  for (auto _ : state) {
    const auto r = build::build_part_model(d.faces, d.F, s.mask, opt);
    benchmark::DoNotOptimize(r.file.model.selected.data());
    for (const auto& [name, seconds] : r.stage_seconds) state.counters[name] = seconds;
  }
}
BENCHMARK(BM_BuildPipeline)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_EigenvectorSelection(benchmark::State& state) {
  const auto& s = setup();
  select::SelectionOptions opt;
  opt.incremental = state.range(0) != 0;
  for (auto _ : state) {
    const auto r = select::select_eigenvectors(*s.fast, s.set, opt);
    state.counters["steps"] = static_cast<double>(r.steps.size() - 1);
  }
}
BENCHMARK(BM_EigenvectorSelection)->Apply(both_paths);

// One candidate of the eigenvector selection for one face (counts at the default selection's).
void BM_SelectionCandidate(benchmark::State& state) {
  const auto& s = setup();
  blend::FastBlender::Face face(*s.fast, *s.set.validation_truth[0], s.set.validation_b[0]);
  const std::array<int, parts::kNumParts> counts = {8, 10, 8, 18, 28};
  for (int d = 0; d < parts::kNumParts; ++d)
    for (int j = 0; j < counts[d]; ++j) face.add(d);
  const int candidate = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(face.error({}, candidate).dge);
}
BENCHMARK(BM_SelectionCandidate)->ArgName("part")->DenseRange(-1, 4)->Unit(benchmark::kMicrosecond);

void BM_MeasurementSelection(benchmark::State& state) {
  const auto& s = setup();
  const auto& data = bench::default_cohort();
  model::PartModel m = s.model;
  m.selected = {8, 10, 8, 18, 28};  // the default selection (Table 1)
  mapping::AnthropometryOptions opt;
  for (auto _ : state) {
    opt.select = true;
    opt.incremental = state.range(0) != 0;
    const auto a = mapping::fit_anthropometry(m, data, s.landmarks, opt);
    benchmark::DoNotOptimize(a.parts.data());
  }
}
BENCHMARK(BM_MeasurementSelection)->Apply(both_paths);

}  // namespace

BENCHMARK_MAIN();
