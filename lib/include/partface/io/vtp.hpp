#pragma once
// VTK XML PolyData (.vtp) writer for per-vertex fields, without linking VTK (ParaView opens these).
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::io {

struct PointField {
  std::string name;
  Eigen::MatrixXd values;  // #V by 1 (scalar) or #V by 3 (vector)
};
struct PointLabels {
  std::string name;
  std::vector<int> values;  // #V
};

// Writes atomically: version 1.0 of the format (UInt64 headers), the values little-endian in an appended
// raw section: exact doubles, and a tenth of the ASCII form's time to write and to read back.
void write_vtp(const std::filesystem::path& file, const mesh::Mesh& mesh,
               const std::vector<PointField>& fields, const std::vector<PointLabels>& labels = {});

}  // namespace partface::io
