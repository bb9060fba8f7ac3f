// A dense template: the default faces drawn on the 1.5 mm remeshing of the ICT surface (108,126
// vertices, 9.6 times ICT's skin), made once by
//   partface sample-ict --remesh 1.5 --out data/ict_r15
//   partface transfer-annotations --to-mesh data/ict_r15/template.obj --rings --out data/ict_r15/annot
// (mask.json, landmarks.json; README; --rings: three rings of the remesh, as the figures in the notes were
// taken; without it the mask has the ICT band in mm, a larger blend region, a slower build)
// and read from $PARTFACE_BENCH_DENSE (default data/ict_r15, run from the repository root). Measured:
//   BM_DenseLoad   the 154 faces read and checked (io::load_faces, two threads)
//   BM_DenseBuild  the build of those faces, by stage (the counters; without the file's writing)
//   BM_DenseEdit   NB +3 mm on validation face 1 as `partface edit` runs it: the model file read with its
//                  selected eigenvectors, the editor made, the edit (without the process and the PLY IO)
// Targets: build <= 15 s wall and <= 1.2 GB on two cores; the edit command <= 1.5 s. Run it
// on huge pages as `partface` runs those commands (without, the build's stages take up to twice as long):
//   GLIBC_TUNABLES=glibc.malloc.hugetlb=1 build/tests/bench/bench_dense
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "partface/build/build.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/manifest.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/mesh/io.hpp"
#include "partface/model/cohort.hpp"
#include "partface/model/model_file.hpp"
#include "partface/parts/mask.hpp"

using namespace partface;
namespace fs = std::filesystem;

namespace {

fs::path dense_dir() {
  const char* env = std::getenv("PARTFACE_BENCH_DENSE");
  return env ? fs::path(env) : fs::path("data/ict_r15");
}

struct Dense {
  io::Manifest manifest;
  mesh::Mesh reference;
  parts::PartMask mask;
  measure::Landmarks landmarks;
};

// Null (the benchmarks skip) when the dense data are not there.
const Dense* dense() {
  static const std::unique_ptr<Dense> d = []() -> std::unique_ptr<Dense> {
    const fs::path dir = dense_dir();
    if (!fs::exists(dir / "manifest.csv") || !fs::exists(dir / "annot/mask.json")) return nullptr;
    auto out = std::make_unique<Dense>();
    out->manifest = io::read_manifest(dir / "manifest.csv");
    out->reference = io::read_reference(out->manifest);
    out->mask = parts::read_mask(dir / "annot/mask.json", out->reference);
    out->landmarks = measure::read_landmarks(dir / "annot/landmarks.json");
    return out;
  }();
  return d.get();
}

build::BuildResult build_dense(const Dense& d) {
  auto cohorts = model::split_by_cohort(d.manifest, io::load_faces(d.manifest, d.reference));
  build::BuildOptions opt;
  opt.landmarks = &d.landmarks;
  opt.keep_aligned = false;  // as `partface build` runs it
  return build::build_part_model(std::move(cohorts.front()), d.reference.F, d.mask, opt);
}

void BM_DenseLoad(benchmark::State& state) {
  const Dense* d = dense();
  if (!d) return state.SkipWithError(("no dense data at " + dense_dir().string()).c_str());
  for (auto _ : state) benchmark::DoNotOptimize(io::load_faces(d->manifest, d->reference).size());
}
BENCHMARK(BM_DenseLoad)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_DenseBuild(benchmark::State& state) {
  const Dense* d = dense();
  if (!d) return state.SkipWithError(("no dense data at " + dense_dir().string()).c_str());
  for (auto _ : state) {
    const auto r = build_dense(*d);
    benchmark::DoNotOptimize(r.file.model.selected.data());
    for (const auto& [name, seconds] : r.stage_seconds) state.counters[name] = seconds;
  }
}
BENCHMARK(BM_DenseBuild)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

void BM_DenseEdit(benchmark::State& state) {
  const Dense* d = dense();
  if (!d) return state.SkipWithError(("no dense data at " + dense_dir().string()).c_str());
  static const fs::path model = [&] {
    const fs::path file = fs::temp_directory_path() / "partface_bench_dense.h5";
    model::save_part_model(file, build_dense(*d).file);
    return file;
  }();
  const auto& entry = d->manifest.entries.at(136);  // validation face 1
  mesh::Vertices face = mesh::read_polygon_soup(entry.file).V;
  face *= d->manifest.mesh_to_mm(face, entry.file);
  mapping::EditRequest req;
  req.changes.push_back(mapping::parse_change("NB=+3mm"));
  for (auto _ : state) {
    const auto file = std::make_shared<const model::MorphableModel>(
        model::load_part_model(model, model::Components::selected));
    const edit::FaceEditor editor(file);
    benchmark::DoNotOptimize(editor.edit(face, req).max_mm);
  }
}
BENCHMARK(BM_DenseEdit)->Unit(benchmark::kSecond)->Iterations(2)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
