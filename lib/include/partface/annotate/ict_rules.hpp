#pragma once
// Reproducible annotation of a face template: landmarks by documented rules (lib/README.md §6) and the ear
// regions by protrusion from a fitted head surface. Rules use the ICT 68-point markup where it has the point.
#include <array>
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::annotate {

// The Multi-PIE 68-point markup published with the ICT-FaceKit light model (0-based vertex indices).
const std::array<int, 68>& ict_markup68();

// Side of the head: right = -x (the subject's right), left = +x.
enum class Side { right = 0, left = 1 };
inline double side_sign(Side s) {
  return s == Side::right ? -1.0 : 1.0;
}

// The auricle of one side: the connected set of vertices, grown from the most lateral vertex above the
// chin, that stand more than `tau_mm` out of a quadratic head surface x = q(y, z) fitted to the surrounding
// skin (an annulus 45-70 mm from that vertex in the y-z plane).
std::vector<int> ear_region(const mesh::Mesh& neutral_mm, Side side, double tau_mm = 3.0);

// Every landmark of measure::landmark_names() on the neutral ICT mesh (mm), each with its rule.
measure::Landmarks find_ict_landmarks(const mesh::Mesh& neutral_mm);

}  // namespace partface::annotate
