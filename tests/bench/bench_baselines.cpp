// Baseline speed on the 135 default train faces (ICT-FaceKit light model, 11,248 vertices). Run:
//   build/tests/bench/bench_baselines --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
// Needs the ICT data (../shared/ict-facekit or $PARTFACE_ICT_DIR). Target: SPLOCS K = 46 with
// the reference defaults <= 20 s wall on 2 cores.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "bench_data.hpp"
#include "partface/baselines/clustered_pca.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/build/build.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/mesh/heat_geodesics.hpp"
#include "partface/mesh/topology.hpp"

using namespace partface;

namespace {

const model::AlignedCohort& data() {
  return bench::default_cohort();
}

void BM_HeatGeodesicQuery(benchmark::State& state) {
  const auto& d = data();
  const mesh::HeatGeodesics geo(d.reference.V, mesh::triangulate(d.reference.F, d.reference.V));
  int v = 0;
  for (auto _ : state) {
    auto phi = geo.distance(v);
    v = (v + 997) % static_cast<int>(d.reference.V.rows());
    benchmark::DoNotOptimize(phi.data());
  }
}
BENCHMARK(BM_HeatGeodesicQuery)->Unit(benchmark::kMillisecond);

void BM_SplocsDefault(benchmark::State& state) {
  const auto& d = data();
  baselines::SplocsOptions o;
  for (auto _ : state) {
    const auto m = baselines::fit_splocs(d.train, d.reference.F, o);
    double per_iteration = 0;
    for (const auto& h : m.history) per_iteration += h.seconds;
    state.counters["data_term"] = m.history.back().data;
    state.counters["sparsity_term"] = m.history.back().sparsity;
    state.counters["s_per_outer_iteration"] = per_iteration / static_cast<double>(m.history.size());
  }
}
BENCHMARK(BM_SplocsDefault)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_ClusteredPca(benchmark::State& state) {
  const auto& d = data();
  baselines::ClusteringOptions o;
  o.clusters = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const auto m = baselines::fit_clustered_pca(d.train, d.reference, o, 46);
    state.counters["symmetry"] = m.clustering.symmetry;
    state.counters["clusters"] = m.clustering.clusters;
    state.counters["subspace_iterations"] = m.clustering.subspace_iterations;
  }
}
BENCHMARK(BM_ClusteredPca)->Arg(12)->Arg(13)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

// Fig. 15's 1,000 random edits through every method, blending included (methods built outside the timing).
// Uses the main job's model and data: $PARTFACE_BENCH_MODEL (default out/report/model.h5) and
// $PARTFACE_BENCH_MANIFEST (default data/ict/manifest.csv), run from the source folder. Target <= 60 s.
void BM_RandomEdits(benchmark::State& state) {
  const char* f = std::getenv("PARTFACE_BENCH_MANIFEST");
  const std::string model = bench::main_job_model(), manifest = f ? f : "data/ict/manifest.csv";
  if (model.empty() || !std::filesystem::exists(manifest)) {
    state.SkipWithError("run scripts/run first (needs out/report/model.h5 and data/ict/manifest.csv)");
    return;
  }
  const auto ctx = experiments::load_context(model, manifest);
  experiments::MethodOptions mo;
  const auto methods = experiments::build_methods(ctx, experiments::method_names(), mo);
  experiments::RandomEditOptions o;
  for (auto _ : state) {
    const auto r = experiments::random_edits(ctx, methods, o);
    benchmark::DoNotOptimize(r.rows.data());
  }
  state.counters["methods"] = static_cast<double>(methods.models.size());
}
BENCHMARK(BM_RandomEdits)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
