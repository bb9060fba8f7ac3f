#pragma once
// The main job (lib/README.md §10): every experiment of the paper on one model and its faces, written as a
// folder of tables (CSV), charts and figures (PNG, through a Drawing) and one page (index.md, index.html)
// with our numbers beside the paper's. A pipeline of stages, each returning its section of the page; the work
// that draws nothing runs beside the stages (partface::Background).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/report/drawing.hpp"

namespace partface::report {

struct ReportOptions {
  std::string manifest = "data/ict/manifest.csv";
  std::string model;  // empty: build_model makes one into the report folder
  std::string out = "out/report";
  int count = 1000, threads = 2, clusters = 12, splocs_components = 46;
  std::string splocs_rest = "mean";
  int selection_folds = 5;
  double landmark_noise = 1.0;  // mm
  std::uint64_t seed = 1;
  std::vector<std::string> skip;  // of skippable_work()
  // Writes the default model to the path given (`partface build` with the report's seed, threads and
  // weighting): called when `model` is empty.
  std::function<void(const std::filesystem::path&)> build_model;
  Reporter report;  // progress and notes (silent when empty)
  Reporter stages;  // one note per stage as it starts: "[report 3/13] measurements (Fig. 6, Fig. 14)"
};

// The report's work that only checks the paper's claims and this project's fidelity, and that a user may
// leave out (ReportOptions::skip): together about half the report's CPU time.
const std::vector<std::string>& skippable_work();

// Writes the report folder (replaced as a whole: staged beside it, swapped in at the end, so a failed run
// leaves the previous report as it was) and returns its index.html. Throws partface::Error, naming the file,
// for a bad manifest or model, a folder that holds something other than a report, or a Drawing with a
// renderer missing.
std::filesystem::path write_report(const ReportOptions& options, const Drawing& drawing);

}  // namespace partface::report
