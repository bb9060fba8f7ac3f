// partface-view's drag loop on the default head: a slider dragged across its track, every mouse move
// re-runs the edit (edit::FaceEditor, closed loop), recolours and redraws. Targets: frame median <= 16 ms,
// edit alone <= 5 ms median (the counter edit_blend_median_ms and BM_LocalEdit); on a 1.5 mm remesh's model
// (PARTFACE_BENCH_MODEL, 215k polygons) frame median <= 33 ms (40.5 ms with half the triangles while
// dragging, 25.7 ms with ViewOptions::drag_max_triangles, 40,000).
// Needs a display (xvfb-run -a) and the main job's model ($PARTFACE_BENCH_MODEL, default
// out/report/model.h5):
//   xvfb-run -a build/tests/bench/bench_view
#include <benchmark/benchmark.h>
#include <vtkCommand.h>
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkRendererCollection.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>

#include "bench_data.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/model/model_file.hpp"
#include "partface/viewer/view_app.hpp"

using namespace partface;

namespace {

// The main job's model, or null after marking the benchmark skipped.
std::shared_ptr<const model::MorphableModel> main_job_file(benchmark::State& state) {
  const std::string path = bench::main_job_model();
  if (path.empty()) {
    state.SkipWithError("run scripts/run first (needs out/report/model.h5)");
    return nullptr;
  }
  return std::make_shared<const model::MorphableModel>(model::load_part_model(path));
}

void BM_SliderDrag(benchmark::State& state) {
  const auto file = main_job_file(state);
  if (!file) return;
  viewer::EditSession session(file, {});
  viewer::ViewOptions o;
  o.multisamples = static_cast<int>(state.range(0));
  viewer::ViewApp app(session, o);
  const auto track = app.slider_track_pixels(0);
  const int y = static_cast<int>(track[1]);
  auto* iren = app.interactor();
  const auto event = [&](int x, unsigned long id) {
    iren->SetEventInformation(x, y, 0, 0);
    iren->InvokeEvent(id);
  };
  // A frame is the whole handling of one mouse move, as the user waits for it: the edit, the app's redraw
  // and whatever VTK's slider widget draws after it.
  std::vector<double> frames;
  for (auto _ : state) {
    const int x0 = static_cast<int>(0.5 * (track[0] + track[2]));
    event(x0, vtkCommand::MouseMoveEvent);
    event(x0, vtkCommand::LeftButtonPressEvent);
    for (int x = x0; x <= static_cast<int>(track[2]); x += 2) {
      const auto t0 = std::chrono::steady_clock::now();
      event(x, vtkCommand::MouseMoveEvent);
      frames.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    event(static_cast<int>(track[2]), vtkCommand::LeftButtonReleaseEvent);
    app.key("n");
  }
  const auto median = [](std::vector<double> v, double at) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : 1e3 * v[static_cast<std::size_t>(at * static_cast<double>(v.size()))];
  };
  state.counters["edit_blend_median_ms"] = median(app.session_edit_times(), 0.5);
  state.counters["in_handler_median_ms"] = median(app.edit_times(), 0.5);  // the slider callback alone
  state.counters["moves"] = static_cast<double>(frames.size());
  state.counters["median_ms"] = median(frames, 0.5);
  state.counters["p90_ms"] = median(frames, 0.9);
}
BENCHMARK(BM_SliderDrag)->Arg(0)->Arg(8)->Iterations(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// One edit through edit::FaceEditor, closed loop included (target: edit + blend <= 5 ms median):
// the showcase edits on the mean face, each after its moved set was prepared once; NH (the nasion its
// anchor) and NB with LL (two parts, solved apart and composed).
void BM_LocalEdit(benchmark::State& state) {
  const auto file = main_job_file(state);
  if (!file) return;
  const edit::FaceEditor editor(file);
  static const std::vector<std::vector<const char*>> kEdits = {
      {"LL=+5mm"}, {"NB=+3mm"}, {"EH=+3mm"}, {"BB=+6mm"}, {"NH=+3mm"}, {"NB=+3mm", "LL=+4mm"}};
  const auto& edits = kEdits[static_cast<std::size_t>(state.range(0))];
  mapping::EditRequest req;
  std::string label;
  for (const char* e : edits) {
    req.changes.push_back(mapping::parse_change(e));
    label += (label.empty() ? "" : " ") + std::string(e);
  }
  req.range = mapping::RangePolicy::clamp;
  const auto mode = state.range(1) ? edit::Mode::paper : edit::Mode::local;
  (void)editor.edit(file->model.reference.V, req, {mode, edit::Calibration::none});  // the set's precompute
  for (auto _ : state)
    benchmark::DoNotOptimize(editor.edit(file->model.reference.V, req, {mode, edit::Calibration::none}));
  state.SetLabel(label + (state.range(1) ? " paper" : " local"));
}
BENCHMARK(BM_LocalEdit)->ArgsProduct({{0, 1, 2, 3, 4, 5}, {0, 1}})->Unit(benchmark::kMillisecond);

// The redraw alone (nothing changed): what software rendering costs per frame at the default window size.
void BM_Redraw(benchmark::State& state) {
  const auto file = main_job_file(state);
  if (!file) return;
  viewer::EditSession session(file, {});
  viewer::ViewOptions o;
  o.width = static_cast<int>(state.range(0));
  o.height = static_cast<int>(state.range(0) * 860 / 1400);
  viewer::ViewApp app(session, o);
  for (auto _ : state) app.window()->Render();
}
BENCHMARK(BM_Redraw)->Arg(1400)->Arg(1000)->Unit(benchmark::kMillisecond);

// Where the redraw goes: arg 0 everything, 1 without the slider panel, 2 without the head's renderer, 3 with
// neither (what is left is the backdrop's clear of the window and VTK's per-frame copies: render framebuffer
// -> display framebuffer -> window).
void BM_RedrawSplit(benchmark::State& state) {
  const auto file = main_job_file(state);
  if (!file) return;
  viewer::EditSession session(file, {});
  viewer::ViewApp app(session, viewer::ViewOptions{});
  auto* renderers = app.window()->GetRenderers();
  renderers->InitTraversal();
  (void)renderers->GetNextItem();  // the backdrop: the window's clear and the panel's grey
  vtkRenderer* scene = renderers->GetNextItem();
  vtkRenderer* panel = renderers->GetNextItem();
  const auto what = state.range(0);
  if (what == 1 || what == 3) panel->DrawOff();
  if (what == 2 || what == 3) scene->DrawOff();
  for (auto _ : state) app.window()->Render();
  static const char* kLabels[] = {"everything", "no panel", "no head", "nothing drawn"};
  state.SetLabel(kLabels[what]);
}
BENCHMARK(BM_RedrawSplit)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
