#include "partface/io/vtp.hpp"

#include <cstdio>
#include <sstream>

#include "partface/core/atomic_file.hpp"
#include "partface/core/error.hpp"

namespace partface::io {

void write_vtp(const std::filesystem::path& file, const mesh::Mesh& m, const std::vector<PointField>& fields,
               const std::vector<PointLabels>& labels) {
  const Eigen::Index n = m.V.rows();
  for (const auto& f : fields) {
    if (f.values.rows() != n || (f.values.cols() != 1 && f.values.cols() != 3)) {
      throw file_error(file.string(), "field '" + f.name + "' must be #V by 1 or #V by 3");
    }
    if (!f.values.allFinite())
      throw file_error(file.string(), "field '" + f.name + "' has a non-finite value");
  }
  for (const auto& l : labels)
    if (static_cast<Eigen::Index>(l.values.size()) != n)
      throw file_error(file.string(), "labels '" + l.name + "' must have #V entries");
  std::ostringstream o;
  char buf[96];
  o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" "
       "byte_order=\"LittleEndian\">\n<PolyData>\n";
  o << "<Piece NumberOfPoints=\"" << n
    << "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" << m.F.size()
    << "\">\n<PointData>\n";
  for (const auto& f : fields) {
    o << "<DataArray type=\"Float64\" Name=\"" << f.name << "\" NumberOfComponents=\"" << f.values.cols()
      << "\" format=\"ascii\">\n";
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index c = 0; c < f.values.cols(); ++c) {
        std::snprintf(buf, sizeof buf, "%.9g ", f.values(i, c));
        o << buf;
      }
      o << "\n";
    }
    o << "</DataArray>\n";
  }
  for (const auto& l : labels) {
    o << "<DataArray type=\"Int32\" Name=\"" << l.name << "\" format=\"ascii\">\n";
    for (int v : l.values) o << v << "\n";
    o << "</DataArray>\n";
  }
  o << "</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (Eigen::Index i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", m.V(i, 0), m.V(i, 1), m.V(i, 2));
    o << buf;
  }
  o << "</DataArray>\n</Points>\n<Polys>\n<DataArray type=\"Int64\" Name=\"connectivity\" "
       "format=\"ascii\">\n";
  for (const auto& p : m.F) {
    for (int v : p) o << v << " ";
    o << "\n";
  }
  o << "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
  std::size_t off = 0;
  for (const auto& p : m.F) {
    off += p.size();
    o << off << "\n";
  }
  o << "</DataArray>\n</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n";
  write_text_atomically(file, o.str());
}

}  // namespace partface::io
