#pragma once
// The tables the build and the experiments write (CSV, Markdown): Table 1, the selection error curve,
// Table 3 and each part's measurement-selection trajectory, and Fig. 3 / Fig. 5's blend convergence.
#include <array>
#include <cstdint>
#include <string>

#include "partface/build/model_file.hpp"

namespace partface::experiments {

std::string table1_csv(const std::array<int, parts::kNumParts>& counts);
std::string selection_csv(const select::SelectionResult& selection);
std::string table3_csv(const mapping::AnthropometricModel& a);
std::string table3_markdown(const mapping::AnthropometricModel& a, const std::string& cohort);
std::string measurement_trajectory_csv(const mapping::AnthropometricModel& a);

// From the mean parts, one random eigenvector per part (among the first 10) set to a random value in
// [-2, 2] standard deviations (METHOD §10); every iteration is run and the one where the stop rule fires is
// marked. Columns: mesh, iteration, rotation_change, dge_mm, stop_rule.
std::string blend_convergence_csv(const build::BuiltModel& file, int meshes, int iterations,
                                  std::uint64_t seed);

}  // namespace partface::experiments
