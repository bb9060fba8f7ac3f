#pragma once
// Evidence for the report's "Where this differs from the paper": numbers that test a cause
// rather than restate a result. The paper's facial mask is the face; this template's mask part is the rest
// of the head (scalp, back of the head, neck), so the split of the error between the face in front of the
// ears and the rest is measured here.
#include <array>
#include <string>
#include <vector>

#include "partface/experiments/context.hpp"

namespace partface::experiments {

// The face in front of the ears on the model's reference (#V flags): ahead of the plane through the
// tragions (t_r, t_l) that faces the pronasale, between the gnathion and trichion levels along n - gn.
std::vector<char> face_region(const model::MorphableModel& file);

struct RegionStudy {
  int vertices = 0, region_vertices = 0;
  // D_GE of the train mean (every part at 0 eigenvectors) to each train face, mean over the train faces:
  // as the selection takes it, and with the mask part restricted to its vertices in the face region.
  double error_at_zero = 0, error_at_zero_face_mask = 0;
  double mask_error_at_zero = 0, mask_error_at_zero_face = 0;  // the mask part's own mean distance, mm
  int mask_vertices = 0, mask_outside = 0;  // the mask part's vertices, and those outside the face region
  // Share of the mask's summed distance (the train mean to each train face, the mask aligned as a whole)
  // that lies outside the face region.
  double mask_error_share_outside = 0;
};

RegionStudy region_study(const Context& context);

// The eigenvector selection (Table 1) of the model's faces under both D_GE weightings (lib/README.md §3);
// index 0 per vertex (the paper's), 1 by area. The model's own weighting is its stored selection; the other
// is run with this threshold and seed (both only when the model has no selection steps, a --all build).
struct WeightingStudy {
  model::ErrorWeighting used = model::ErrorWeighting::vertex;  // the model's
  std::array<std::array<int, parts::kNumParts>, 2> counts{};
  std::array<double, 2> error_at_zero{}, final_error{};
  std::array<std::string, 2> stop_reason;
};
WeightingStudy weighting_study(const Context& context, double threshold_mm, std::uint64_t seed, int threads);

}  // namespace partface::experiments
