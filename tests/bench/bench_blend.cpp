// Blend speed on the default ICT head (11,248 vertices, ~6,100 inner unknowns). Run:
//   build/tests/bench/bench_blend --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
// Needs the ICT data (../shared/ict-facekit or $PARTFACE_ICT_DIR).
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "bench_data.hpp"
#include "partface/base/kernels.hpp"
#include "partface/blend/fast_blender.hpp"
#include "partface/build/build.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/parts/mask.hpp"

using namespace partface;

namespace {

struct Setup {
  model::AlignedCohort data;
  parts::PartMask mask;
  model::PartModel model;
  std::unique_ptr<blend::Blender> blender;
  std::unique_ptr<blend::FastBlender> fast, fast32;
  std::vector<model::PartWeights> weights;  // validation faces, truncated to the counts below
};

// Counts as the selection picks them on the default data (Table 1 of the issue note).
constexpr std::array<int, parts::kNumParts> kCounts = {8, 10, 8, 18, 28};

Setup& setup() {
  static std::unique_ptr<Setup> s = [] {
    auto out = std::make_unique<Setup>();
    out->data = bench::default_cohort();
    out->mask = parts::read_mask(PARTFACE_SOURCE_DIR "/scans/ict/mask.json", out->data.reference);
    out->model = model::fit_part_model(out->data.train, out->data.reference, out->mask, "ict");
    out->model.selected = kCounts;
    out->blender = std::make_unique<blend::Blender>(out->data.reference, out->mask);
    out->fast = std::make_unique<blend::FastBlender>(out->model, *out->blender, kCounts);
    out->fast32 = std::make_unique<blend::FastBlender>(out->model, *out->blender, kCounts,
                                                       blend::FastBlender::Precision::float32);
    for (const auto& v : out->data.validation)
      out->weights.push_back(model::truncate(model::project_face(out->model, v), kCounts));
    return out;
  }();
  return *s;
}

// Arg 0: double responses (selection, reports); 1: float32 responses (the editor and the window).
void BM_FastBlend(benchmark::State& state) {
  auto& s = setup();
  const auto& fast = state.range(0) ? *s.fast32 : *s.fast;
  std::size_t i = 0, iterations = 0;
  for (auto _ : state) {
    const auto r = fast.blend(s.weights[i++ % s.weights.size()]);
    iterations += r.iterations.size();
    benchmark::DoNotOptimize(r.V.data());
  }
  state.counters["solves_per_blend"] =
      static_cast<double>(iterations) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_FastBlend)->ArgName("float32")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_DirectBlend(benchmark::State& state) {
  auto& s = setup();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto X = model::part_positions(s.model, s.weights[i++ % s.weights.size()]);
    const auto r = s.blender->blend(X);
    benchmark::DoNotOptimize(r.V.data());
  }
}
BENCHMARK(BM_DirectBlend)->Unit(benchmark::kMillisecond);

void BM_InnerSolve3(benchmark::State& state) {
  auto& s = setup();
  const Eigen::MatrixXd rhs =
      Eigen::MatrixXd::Random(static_cast<Eigen::Index>(s.blender->inner().size()), 3);
  for (auto _ : state) benchmark::DoNotOptimize(s.blender->solve_inner(rhs).data());
}
BENCHMARK(BM_InnerSolve3)->Unit(benchmark::kMillisecond);

void BM_BlenderFactor(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state) {
    blend::Blender b(s.data.reference, s.mask);
    benchmark::DoNotOptimize(&b);
  }
}
BENCHMARK(BM_BlenderFactor)->Unit(benchmark::kMillisecond);

void BM_FastBlenderPrecompute(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state) {
    blend::FastBlender f(s.model, *s.blender, kCounts);
    benchmark::DoNotOptimize(&f);
  }
}
BENCHMARK(BM_FastBlenderPrecompute)->Unit(benchmark::kMillisecond);

void BM_GeometricError(benchmark::State& state) {
  auto& s = setup();
  for (auto _ : state)
    benchmark::DoNotOptimize(model::geometric_error(s.data.validation[0], s.data.validation[1], s.mask).dge);
}
BENCHMARK(BM_GeometricError)->Unit(benchmark::kMillisecond);

// The weighted column sum (core/kernels.hpp) on synthetic data of the random edits' shapes: 7 outputs (a
// face's edits), 134 columns of 54,000 rows (the every-eigenvector model's float responses, 29 MB) or 46
// columns of 33,744 (a linear baseline's basis in double). Args: float (1) or double (0), path (0 best, 2
// sse2).
template <typename T>
void weighted_columns_bench(benchmark::State& state, std::size_t count, std::ptrdiff_t n, Isa isa) {
  const std::size_t m = 7;
  std::mt19937 rng(3);
  std::normal_distribution<T> g;
  std::vector<T> columns(count * static_cast<std::size_t>(n)), w(m * count),
      x(m * static_cast<std::size_t>(n));
  for (auto& v : columns) v = g(rng);
  for (auto& v : w) v = g(rng);
  std::vector<const T*> cols(count);
  std::vector<T*> xs(m);
  for (std::size_t k = 0; k < count; ++k) cols[k] = columns.data() + k * static_cast<std::size_t>(n);
  for (std::size_t j = 0; j < m; ++j) xs[j] = x.data() + j * static_cast<std::size_t>(n);
  for (auto _ : state) {
    add_weighted_columns(xs.data(), m, n, cols.data(), w.data(), count, isa);
    benchmark::ClobberMemory();
  }
  state.counters["Gterms/s"] = benchmark::Counter(static_cast<double>(m * count) * static_cast<double>(n),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}
void BM_WeightedColumns(benchmark::State& state) {
  const Isa isa = state.range(1) == 0 ? Isa::best : Isa::sse2;
  if (state.range(0) == 1)
    weighted_columns_bench<float>(state, 134, 54000, isa);
  else
    weighted_columns_bench<double>(state, 46, 33744, isa);
}
BENCHMARK(BM_WeightedColumns)
    ->ArgNames({"float", "path"})
    ->ArgsProduct({{0, 1}, {0, 2}})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
