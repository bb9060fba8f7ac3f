#pragma once
// The tables the build and the experiments write (CSV, Markdown): Table 1, the selection error curve,
// Table 3 and each part's measurement-selection trajectory, and Fig. 3 / Fig. 5's blend convergence.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "partface/build/model_file.hpp"

namespace partface::experiments {

std::string table1_csv(const std::array<int, parts::kNumParts>& counts);
std::string selection_csv(const select::SelectionResult& selection);
std::string table3_csv(const mapping::AnthropometricModel& a);
std::string table3_markdown(const mapping::AnthropometricModel& a, const std::string& cohort);
std::string measurement_trajectory_csv(const mapping::AnthropometricModel& a);

// One blended mesh of Fig. 3 / Fig. 5: per iteration the mean rotation change and D_GE to the unblended
// parts.
struct BlendTrace {
  std::vector<double> rotation_change, dge_mm;  // one entry per iteration
  int stop_iteration = -1;  // 0-based iteration where the model's stop rule fires (-1: it never does)
};

// From the mean parts, one random eigenvector per part (among the first 10) set to a random value in
// [-2, 2] standard deviations (lib/README.md §10); every iteration is run, the stop rule only recorded.
std::vector<BlendTrace> blend_convergence(const build::BuiltModel& file, int meshes, int iterations,
                                          std::uint64_t seed);
// Columns: mesh, iteration (1-based), rotation_change, dge_mm, stop_rule (1 where it fires).
std::string blend_convergence_csv(const std::vector<BlendTrace>& traces);

}  // namespace partface::experiments
