// Registration of a raw scan to the default template as `partface register` does it (register_scan: the
// automatic start, the part model's fit, non-rigid ICP). Target: <= 15 s for a 150k-vertex scan on two
// cores. The scan: validation face 9 of the default data as `sample-ict --raw` makes it (data/raw_scan.hpp:
// the front of the head to behind the ears remeshed, cut, holed, noisy, posed, with detail), at an edge
// length that gives about 137k (1.0 mm) or 150k (0.94 mm) vertices; the truth gives the correspondence
// error as counters.
#include <benchmark/benchmark.h>

#include <algorithm>

#include "bench_data.hpp"
#include "partface/data/raw_scan.hpp"
#include "partface/mesh/align.hpp"
#include "partface/model/model_file.hpp"
#include "partface/registration/register_scan.hpp"

using namespace partface;

namespace {

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

void BM_RegisterRawScan(benchmark::State& state) {
  const auto path = bench::main_job_model();
  if (path.empty()) {
    state.SkipWithError("run scripts/run first (needs out/report/model.h5)");
    return;
  }
  const auto built = model::load_part_model(path);
  const data::IctModel ict = data::load_ict(data::locate_ict(std::nullopt));
  const data::ScanTopology topology = data::make_scan_topology(ict.neutral, state.range(0) / 100.0);
  const auto& d = bench::default_faces();
  data::RawScanOptions ro;
  ro.random_unit = false;
  const data::RawScan raw = data::make_raw_scan(ict.neutral, topology, d.faces.validation[9], 9, ro);
  const mesh::Vertices truth = mesh::apply(mesh::rigid_of(raw.pose), raw.truth);
  registration::RegisterResult r;
  for (auto _ : state) r = registration::register_scan(built.model, &built.anthropometry.landmarks, raw.scan);
  std::vector<double> err;
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    if (r.face[static_cast<std::size_t>(v)]) err.push_back((r.V.row(v) - truth.row(v)).norm());
  state.counters["scan_vertices"] = static_cast<double>(raw.scan.num_vertices());
  state.counters["start_s"] = r.start_s;
  state.counters["fit_s"] = r.fit_s;
  state.counters["nicp_s"] = r.nicp_s;
  state.counters["median_mm"] = quantile(err, 0.5);
  state.counters["p95_mm"] = quantile(err, 0.95);
}
// Arg: the scan's edge length in hundredths of a mm.
BENCHMARK(BM_RegisterRawScan)->Arg(100)->Arg(94)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
