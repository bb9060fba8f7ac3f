#pragma once
// D_GE (Eq. 2-4, lib/README.md §3): per part, rigidly align the prediction's part vertices onto the truth's
// (Kabsch), then per-vertex Euclidean distances. D_all averages over every vertex of every part, D_part is
// the mean of the five per-part means, D_GE = (D_all + D_part) / 2, in mm.
#include <array>

#include "partface/parts/mask.hpp"

namespace partface::model {

struct GeometricError {
  double all = 0, part = 0, dge = 0;
  std::array<double, parts::kNumParts> per_part{};
};

// prediction, truth: #V by 3. Each part's vertices are those labelled with it (mask.zones.members).
GeometricError geometric_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                               const parts::PartMask& mask);

// The error of one part alone (after its own rigid alignment): mean distance over its vertices.
double part_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                  const std::vector<int>& vertices);

}  // namespace partface::model
