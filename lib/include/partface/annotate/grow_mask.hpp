#pragma once
// Part labels grown from landmark seeds (lib/README.md §2 extents), reproducibly: each part is the connected
// set, from its seed, of vertices inside a landmark-built outline in the frontal (x, y) projection and in
// front of a depth limit; the ears come from ear_region(). Parts are then made mirror-symmetric and kept at
// least `gap_rings` mask rings apart (priority nose, eyes, mouth, ears: a later part yields).
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::annotate {

struct GrowOptions {
  int gap_rings = 4;  // mask rings between any two parts
};

// Per-vertex labels (values of parts::Part). `neutral_mm`: the template in mm, x = 0 its mirror plane.
std::vector<int> grow_part_labels(const mesh::Mesh& neutral_mm, const measure::Landmarks& landmarks,
                                  const GrowOptions& options = {});

// One line describing the rule and its parameters, stored in the mask file.
std::string grow_rule_description(const GrowOptions& options);

}  // namespace partface::annotate
