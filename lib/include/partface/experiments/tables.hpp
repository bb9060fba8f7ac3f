#pragma once
// The tables the build and the experiments write (CSV, Markdown): Table 1, the selection error curve,
// Table 3 and each part's measurement-selection trajectory, and Fig. 3 / Fig. 5's blend convergence.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "partface/build/build.hpp"
#include "partface/model/model_file.hpp"

namespace partface::experiments {

std::string table1_csv(const std::array<int, parts::kNumParts>& counts);
std::string selection_csv(const model::SelectionRecord& selection);
std::string table3_csv(const mapping::AnthropometricModel& a);
std::string table3_markdown(const mapping::AnthropometricModel& a, const std::string& cohort);
std::string measurement_trajectory_csv(const mapping::AnthropometricModel& a);

// The tables `partface build` writes beside a model file: each suffix (".table1.csv", ".selection.csv",
// ".table3.csv", ".table3.md", ".measurement_selection.csv") with its text, or nullopt when the model has
// nothing for it (no selection steps, no anthropometry: an earlier build's table there is removed, as it
// does not describe this model).
std::vector<std::pair<std::string, std::optional<std::string>>> model_tables(
    const model::MorphableModel& file, const std::string& cohort);
// The lines a build prints for one cohort's model written to `out`: Table 3 and Table 1 per part, the
// transition zone's width, the selection's global error, the time per stage.
std::string build_summary(const build::BuildResult& r, const std::string& cohort, std::size_t train,
                          std::size_t validation, const std::string& out);

// One blended mesh of Fig. 3 / Fig. 5: per iteration the mean rotation change and D_GE to the unblended
// parts.
struct BlendTrace {
  std::vector<double> rotation_change, dge_mm;  // one entry per iteration
  int stop_iteration = -1;  // 0-based iteration where the model's stop rule fires (-1: it never does)
};

// From the mean parts, one random eigenvector per part (among the first 10) set to a random value in
// [-2, 2] standard deviations (lib/README.md §10); every iteration is run, the stop rule only recorded.
std::vector<BlendTrace> blend_convergence(const model::MorphableModel& file, int meshes, int iterations,
                                          std::uint64_t seed);
// Columns: mesh, iteration (1-based), rotation_change, dge_mm, stop_rule (1 where it fires).
std::string blend_convergence_csv(const std::vector<BlendTrace>& traces);

}  // namespace partface::experiments
