// Registration of the default template to a raw scan (issue 33 target: <= 15 s for a 150k-vertex scan on two
// cores). The scan: validation face 9 of the default data remeshed at 1 mm (another topology), the back of
// the head cut away (behind the ears' plane), turned 30 degrees about y; the truth is the same face on the
// ICT topology, so the counters give the correspondence error over the template's vertices the scan covers.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>

#include "bench_data.hpp"
#include "partface/build/model_file.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/registration/model_fit.hpp"
#include "partface/registration/nonrigid_icp.hpp"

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
  const auto file = build::load_part_model(path);
  const auto& d = bench::default_faces();
  // The face in the model's frame (the truth), and the template: the model's mean.
  const mesh::Mesh raw_face{d.faces.validation[9], d.F};
  const mesh::Mesh face{mesh::apply(mesh::kabsch(raw_face.V, file.model.reference.V), raw_face.V), d.F};
  const mesh::Mesh& tmpl = file.model.reference;
  const bool with_model = state.range(1) != 0;
  const double front = face.V.col(2).mean();  // the cut: the front of the head
  const mesh::Mesh remeshed = mesh::isotropic_remesh(face, state.range(0) / 10.0);
  std::vector<char> keep(static_cast<std::size_t>(remeshed.num_vertices()));
  for (Eigen::Index v = 0; v < remeshed.V.rows(); ++v)
    keep[static_cast<std::size_t>(v)] = remeshed.V(v, 2) > front;
  mesh::Mesh scan = mesh::submesh(remeshed, keep);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.5236, Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.topRightCorner<3, 1>() << 20, -10, 30;
  scan.V = registration::transform(pose, scan.V);
  const mesh::Vertices truth = registration::transform(pose, face.V);
  std::vector<char> front_of(static_cast<std::size_t>(tmpl.V.rows()));
  mesh::Vertices moving;
  std::vector<Eigen::RowVector3d> m;
  for (Eigen::Index v = 0; v < tmpl.V.rows(); ++v) {
    front_of[static_cast<std::size_t>(v)] = tmpl.V(v, 2) > front + 5;
    if (front_of[static_cast<std::size_t>(v)]) m.push_back(tmpl.V.row(v));
  }
  moving.resize(static_cast<Eigen::Index>(m.size()), 3);
  for (std::size_t k = 0; k < m.size(); ++k) moving.row(static_cast<Eigen::Index>(k)) = m[k];
  registration::NicpResult r;
  double start_s = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto start = registration::automatic_start(moving, scan);
    start_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    mesh::Vertices placed = registration::transform(start.T, tmpl.V);
    if (with_model) {
      registration::ModelFitOptions mo;
      mo.active = front_of;
      const auto fit = registration::fit_model(file.model, scan, start.T, mo);
      placed = fit.placed;
      std::vector<double> e;
      for (Eigen::Index v = 0; v < tmpl.V.rows(); ++v)
        if (front_of[static_cast<std::size_t>(v)] && face.V(v, 2) > front + 10)
          e.push_back((placed.row(v) - truth.row(v)).norm());
      state.counters["model_fit_median_mm"] = quantile(e, 0.5);
      state.counters["model_fit_p95_mm"] = quantile(e, 0.95);
    }
    registration::NicpOptions o;
    o.active = front_of;
    r = registration::nonrigid_icp(mesh::Mesh{placed, tmpl.F}, scan, o);
  }
  std::vector<double> err;
  for (Eigen::Index v = 0; v < tmpl.V.rows(); ++v)
    if (front_of[static_cast<std::size_t>(v)] && face.V(v, 2) > front + 10)
      err.push_back((r.V.row(v) - truth.row(v)).norm());
  state.counters["scan_vertices"] = static_cast<double>(scan.num_vertices());
  state.counters["start_s"] = start_s;
  state.counters["iterations"] = r.iterations;
  state.counters["median_mm"] = quantile(err, 0.5);
  state.counters["p95_mm"] = quantile(err, 0.95);
}
// Args: the scan's edge length in tenths of a mm; 1: the model's fit first (fit_model), 0: NICP from the
// start.
BENCHMARK(BM_RegisterRawScan)
    ->ArgsProduct({{10, 15}, {0, 1}})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
