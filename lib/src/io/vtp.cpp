#include "partface/io/vtp.hpp"

#include <cstdint>
#include <sstream>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"

namespace partface::io {
namespace {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "the .vtp writer stores little-endian raw data");

// The appended section: each array as a UInt64 byte count, then its bytes; offsets from its first byte.
class Appended {
 public:
  // Starts an array; returns its offset for the DataArray's `offset` attribute.
  template <typename T>
  std::uint64_t add(const std::vector<T>& values) {
    const std::uint64_t at = bytes_.size(), size = values.size() * sizeof(T);
    append(&size, sizeof size);
    append(values.data(), size);
    return at;
  }
  const std::string& bytes() const { return bytes_; }

 private:
  void append(const void* p, std::size_t n) {
    const auto* c = static_cast<const char*>(p);
    bytes_.append(c, c + n);
  }
  std::string bytes_;
};

}  // namespace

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
  // Row-major tuples (a point's components together), as the format stores them.
  const auto tuples = [n](const auto& M) {
    std::vector<double> out(static_cast<std::size_t>(n * M.cols()));
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index c = 0; c < M.cols(); ++c) out[static_cast<std::size_t>(i * M.cols() + c)] = M(i, c);
    return out;
  };
  Appended data;
  std::ostringstream o;
  o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
       "header_type=\"UInt64\">\n<PolyData>\n";
  o << "<Piece NumberOfPoints=\"" << n
    << "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" << m.F.size()
    << "\">\n<PointData>\n";
  for (const auto& f : fields)
    o << "<DataArray type=\"Float64\" Name=\"" << f.name << "\" NumberOfComponents=\"" << f.values.cols()
      << "\" format=\"appended\" offset=\"" << data.add(tuples(f.values)) << "\"/>\n";
  for (const auto& l : labels) {
    const std::vector<std::int32_t> values(l.values.begin(), l.values.end());
    o << "<DataArray type=\"Int32\" Name=\"" << l.name << "\" format=\"appended\" offset=\""
      << data.add(values) << "\"/>\n";
  }
  o << "</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" "
       "offset=\""
    << data.add(tuples(m.V)) << "\"/>\n</Points>\n<Polys>\n";
  std::vector<std::int64_t> connectivity, offsets;
  for (const auto& p : m.F) {
    connectivity.insert(connectivity.end(), p.begin(), p.end());
    offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
  }
  o << "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\""
    << data.add(connectivity) << "\"/>\n";
  o << "<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"" << data.add(offsets)
    << "\"/>\n";
  o << "</Polys>\n</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_";
  std::string text = o.str();
  text += data.bytes();
  text += "\n</AppendedData>\n</VTKFile>\n";
  write_text_atomically(file, text);
}

}  // namespace partface::io
