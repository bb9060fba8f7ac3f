#include "partface/io/units.hpp"

#include <cstdio>

#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"

namespace partface::io {

std::optional<double> head_unit_to_mm(const mesh::Vertices& V) {
  if (V.rows() == 0) return std::nullopt;
  const double diag = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  for (const double to_mm : {1.0, 10.0, 1000.0})
    if (diag * to_mm >= kHeadMinMm && diag * to_mm <= kHeadMaxMm) return to_mm;
  return std::nullopt;
}

double detect_head_unit(const mesh::Vertices& V, const std::string& file) {
  if (const auto u = head_unit_to_mm(V)) return *u;
  const double diag = V.rows() ? (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm() : 0.0;
  throw file_error(file,
                   format("bounding box %.4g units across is no head's size in mm, cm or m (%.0f-%.0f mm); "
                          "give --unit",
                          diag, kHeadMinMm, kHeadMaxMm));
}

const char* unit_name(double to_mm) {
  return to_mm == 1.0 ? "mm" : to_mm == 10.0 ? "cm" : to_mm == 1000.0 ? "m" : "given";
}

}  // namespace partface::io
