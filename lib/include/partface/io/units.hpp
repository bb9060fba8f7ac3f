#pragma once
// The unit of a head or face mesh from its size (scanners write mm, cm or m without saying which).
#include <optional>
#include <string>

#include "partface/mesh/mesh.hpp"

namespace partface::io {

inline constexpr double kHeadMinMm = 100.0, kHeadMaxMm = 800.0;  // bounding-box diagonal of a head or face

// mm per unit: the first of mm, cm, m that puts the bounding box's diagonal at a head's 100-800 mm; none
// when no unit does.
std::optional<double> head_unit_to_mm(const mesh::Vertices& V);

// The same, or throws "FILE: bounding box N units across is no head's size in mm, cm or m ...; give --unit".
double detect_head_unit(const mesh::Vertices& V, const std::string& file);

// "mm", "cm", "m" for 1, 10, 1000; "given" otherwise.
const char* unit_name(double to_mm);

}  // namespace partface::io
