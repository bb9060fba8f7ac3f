#include "partface/mesh/io.hpp"

// OpenMesh's property containers trip a false -Wmaybe-uninitialized in GCC 12.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"

namespace fs = std::filesystem;

namespace partface::mesh {
namespace {

struct DoubleTraits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using OmMesh = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;

std::string lower_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

// OpenMesh reports problems (e.g. a dropped non-manifold face) on its own log streams. Route them, once, into
// one buffer (connecting per call leaks in OpenMesh 9), and read that buffer under a lock per IO call, so
// they become part of our error instead of stray console noise.
class OmLogCapture {
 public:
  OmLogCapture() : lock_(mutex()) {
    buffer().str("");
    buffer().clear();
    out_was_enabled_ = omout().is_enabled();
    omout().disable();  // the OBJ writer announces every file on stdout
  }
  ~OmLogCapture() {
    if (out_was_enabled_) omout().enable();
  }
  std::string text() const {
    omerr().flush();
    omlog().flush();
    return buffer().str();
  }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  static std::ostringstream& buffer() {
    static std::ostringstream* b = [] {
      auto* s = new std::ostringstream;  // lives for the process, like OpenMesh's own streams
      omerr().disconnect(std::cerr);
      omlog().disconnect(std::cerr);
      omlog().disconnect(std::clog);  // where OpenMesh connects its log (the OBJ writer announces every file)
      omerr().disconnect(std::clog);
      omerr().connect(*s);
      omlog().connect(*s);
      return s;
    }();
    return *b;
  }
  std::lock_guard<std::mutex> lock_;
  bool out_was_enabled_ = true;
};

// OpenMesh's OBJ reader silently drops lines it cannot parse (e.g. "v nan 0 0" reads as zeros on some
// builds). Scan OBJ vertex lines ourselves for non-finite values so the message names the vertex.
void check_obj_vertex_lines(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  int vertex = 0;
  while (std::getline(in, line)) {
    if (line.size() < 2 || line[0] != 'v' || !std::isspace(static_cast<unsigned char>(line[1]))) continue;
    std::istringstream ss(line.substr(2));
    std::string token;
    for (int c = 0; c < 3; ++c) {
      if (!(ss >> token))
        throw file_error(file.string(), "vertex " + std::to_string(vertex) + " has fewer than 3 coordinates");
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        throw file_error(file.string(),
                         "vertex " + std::to_string(vertex) + " has a malformed coordinate '" + token + "'");
      }
      if (!std::isfinite(value)) {
        throw file_error(file.string(), "NaN or Inf coordinate at vertex " + std::to_string(vertex));
      }
    }
    ++vertex;
  }
}

// A PLY header's element counts against the file's size, before OpenMesh allocates them: a header claiming
// 4e9 vertices in a small file is a bad file, not an out-of-memory crash.
void check_ply_counts(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  std::uintmax_t header = 0;
  bool ascii = false;
  struct Element {
    std::string name;
    double count = 0;
    std::uintmax_t bytes = 0;  // smallest size of one element (ascii: one character and a separator each)
  };
  std::vector<Element> elements;
  const auto type_size = [](const std::string& t) -> std::uintmax_t {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;
  };
  while (std::getline(in, line)) {
    header += line.size() + 1;
    std::istringstream ss(line);
    std::string word;
    ss >> word;
    if (word == "format") {
      std::string f;
      ss >> f;
      ascii = f == "ascii";
    } else if (word == "element") {
      Element e;
      ss >> e.name >> e.count;
      elements.push_back(e);
    } else if (word == "property" && !elements.empty()) {
      std::string type;
      ss >> type;
      if (type == "list") {
        std::string count_type;
        ss >> count_type;
        elements.back().bytes += ascii ? 2 : type_size(count_type);
      } else {
        elements.back().bytes += ascii ? 2 : type_size(type);
      }
    } else if (word == "end_header") {
      break;
    }
    if (header > (1u << 20)) break;  // not a header
  }
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  double needed = 0;
  for (const auto& e : elements) needed += e.count * static_cast<double>(e.bytes);
  const Element* worst = nullptr;
  for (const auto& e : elements)
    if (!worst || !(e.count >= 0) ||
        e.count * static_cast<double>(e.bytes) > worst->count * static_cast<double>(worst->bytes))
      worst = &e;
  if (worst && (!(worst->count >= 0) || needed > static_cast<double>(size))) {
    throw file_error(file.string(), "the header declares " +
                                        std::to_string(static_cast<long long>(worst->count)) + " " +
                                        worst->name + " elements, more than its " + std::to_string(size) +
                                        " bytes can hold (a truncated or corrupt file)");
  }
}

}  // namespace

namespace {

// Records what a reader reports, as the file lists it, without OpenMesh's connectivity (which costs half of
// a read): read_polygon_soup's importer. Polygons with fewer than three vertices are kept, as listed.
class SoupImporter : public OpenMesh::IO::BaseImporter {
 public:
  using VertexHandle = OpenMesh::VertexHandle;
  using FaceHandle = OpenMesh::FaceHandle;
  using HalfedgeHandle = OpenMesh::HalfedgeHandle;
  using EdgeHandle = OpenMesh::EdgeHandle;
  using Vec3f = OpenMesh::Vec3f;
  using Vec3d = OpenMesh::Vec3d;

  std::vector<Vec3d> points;
  Polygons polygons;
  bool bad_index = false;  // a polygon named a vertex the file does not have (OpenMesh would drop it)

  VertexHandle add_vertex(const Vec3f& p) override { return add_vertex(Vec3d(p[0], p[1], p[2])); }
  VertexHandle add_vertex(const Vec3d& p) override {
    points.push_back(p);
    return VertexHandle(static_cast<int>(points.size()) - 1);
  }
  VertexHandle add_vertex() override { return add_vertex(Vec3d(0, 0, 0)); }
  void set_point(VertexHandle v, const Vec3f& p) override {
    if (v.idx() >= 0 && static_cast<std::size_t>(v.idx()) < points.size())
      points[static_cast<std::size_t>(v.idx())] = Vec3d(p[0], p[1], p[2]);
  }
  FaceHandle add_face(const VHandles& vs) override {
    Polygon poly;
    poly.reserve(vs.size());
    for (const auto& v : vs) {
      bad_index = bad_index || v.idx() < 0 || static_cast<std::size_t>(v.idx()) >= points.size();
      poly.push_back(v.idx());
    }
    polygons.push_back(std::move(poly));
    return FaceHandle(static_cast<int>(polygons.size()) - 1);
  }
  void reserve(unsigned int nv, unsigned int, unsigned int nf) override {
    points.reserve(nv);
    polygons.reserve(nf);
  }
  std::size_t n_vertices() const override { return points.size(); }
  std::size_t n_faces() const override { return polygons.size(); }
  std::size_t n_edges() const override { return 0; }

  // What a soup does not keep.
  HalfedgeHandle add_edge(VertexHandle, VertexHandle) override { return HalfedgeHandle(); }
  FaceHandle add_face(HalfedgeHandle) override { return FaceHandle(); }
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<OpenMesh::Vec2f>&) override {}
  void add_face_texcoords(FaceHandle, VertexHandle, const std::vector<Vec3f>&) override {}
  void set_face_texindex(FaceHandle, int) override {}
  void set_halfedge(VertexHandle, HalfedgeHandle) override {}
  void set_normal(VertexHandle, const Vec3f&) override {}
  void set_normal(VertexHandle, const Vec3d&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(VertexHandle, const Vec3f&) override {}
  void set_color(VertexHandle, const OpenMesh::Vec4f&) override {}
  void set_texcoord(VertexHandle, const OpenMesh::Vec2f&) override {}
  void set_status(VertexHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_next(HalfedgeHandle, HalfedgeHandle) override {}
  void set_face(HalfedgeHandle, FaceHandle) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HalfedgeHandle, const OpenMesh::Vec2f&) override {}
  void set_texcoord(VertexHandle, const Vec3f&) override {}
  void set_texcoord(HalfedgeHandle, const Vec3f&) override {}
  void set_status(HalfedgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(EdgeHandle, const Vec3f&) override {}
  void set_color(EdgeHandle, const OpenMesh::Vec4f&) override {}
  void set_status(EdgeHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void set_normal(FaceHandle, const Vec3f&) override {}
  void set_normal(FaceHandle, const Vec3d&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec3uc&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec4uc&) override {}
  void set_color(FaceHandle, const Vec3f&) override {}
  void set_color(FaceHandle, const OpenMesh::Vec4f&) override {}
  void set_status(FaceHandle, const OpenMesh::Attributes::StatusInfo&) override {}
  void add_texture_information(int, std::string) override {}
};

// The checks every read makes before OpenMesh sees the file.
void check_before_reading(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw file_error(file.string(), "file not found");
  if (fs::is_directory(file, ec)) throw file_error(file.string(), "is a folder, not a mesh file");
  const std::string ext = lower_extension(file);
  if (ext != ".obj" && ext != ".ply" && ext != ".off") {
    throw file_error(file.string(), "unsupported mesh format '" + ext + "' (use .obj, .ply or .off)");
  }
  if (fs::file_size(file, ec) == 0) throw file_error(file.string(), "empty file");
  if (ext == ".obj") check_obj_vertex_lines(file);
  if (ext == ".ply") check_ply_counts(file);
}

template <typename Point>
void store_point(const fs::path& file, Mesh& mesh, int v, const Point& p) {
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(p[c]))
      throw file_error(file.string(), "NaN or Inf coordinate at vertex " + std::to_string(v));
    mesh.V(v, c) = p[c];
  }
}

Mesh read_checked(const fs::path& file, Eigen::MatrixXi* colors) {
  check_before_reading(file);
  OmMesh om;
  OpenMesh::IO::Options opt;
  if (colors) {
    om.request_vertex_colors();
    opt += OpenMesh::IO::Options::VertexColor;
  }
  std::string log;
  bool ok = false;
  {
    OmLogCapture capture;
    ok = OpenMesh::IO::read_mesh(om, file.string(), opt);
    log = capture.text();
  }
  if (!ok) throw file_error(file.string(), "cannot parse mesh");
  if (om.n_vertices() == 0) throw file_error(file.string(), "mesh has no vertices");
  if (log.find("complex") != std::string::npos || log.find("add_face") != std::string::npos) {
    throw file_error(file.string(), "non-manifold polygons were dropped while reading (OpenMesh: " +
                                        log.substr(0, log.find('\n')) + ")");
  }

  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(om.n_vertices()), 3);
  for (const auto vh : om.vertices()) store_point(file, mesh, vh.idx(), om.point(vh));
  mesh.F.reserve(om.n_faces());
  for (const auto fh : om.faces()) {
    Polygon poly;
    for (const auto vh : om.fv_range(fh)) poly.push_back(vh.idx());
    mesh.F.push_back(std::move(poly));
  }
  if (colors) {
    if (!opt.check(OpenMesh::IO::Options::VertexColor))
      throw file_error(file.string(), "has no vertex colours (a PLY with red, green and blue properties)");
    colors->resize(mesh.V.rows(), 3);
    for (const auto vh : om.vertices()) {
      const auto c = om.color(vh);
      for (int k = 0; k < 3; ++k) (*colors)(vh.idx(), k) = static_cast<int>(c[k]);
    }
  }
  return mesh;
}

}  // namespace

Mesh read_mesh(const fs::path& file) {
  return read_checked(file, nullptr);
}

// The binary PLY PartFace writes (little-endian; vertex x, y, z floats; face a uchar-counted int list;
// comments allowed, nothing else), read directly: a dense face's read is then the file's bytes, not
// OpenMesh's per-value stream calls under its global lock. Empty when the file is anything else (another
// layout, a size that disagrees with the header, a polygon of fewer than three vertices): OpenMesh reads
// those, with its own errors. The values are the same (each float widened to double).
std::optional<Mesh> read_own_ply(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  const auto next = [&] { return static_cast<bool>(std::getline(in, line)); };
  const auto expect = [&](const char* text) { return next() && line == text; };
  if (!expect("ply") || !expect("format binary_little_endian 1.0")) return std::nullopt;
  do {
    if (!next()) return std::nullopt;
  } while (line.rfind("comment", 0) == 0);
  long long nv = -1, nf = -1;
  const auto count = [&](const char* element, long long& n) {
    std::istringstream ss(line);
    std::string word, name;
    if (!(ss >> word >> name >> n) || word != "element" || name != element || n < 0 || !ss.eof()) n = -1;
    return n >= 0;
  };
  if (!count("vertex", nv) || !expect("property float x") || !expect("property float y") ||
      !expect("property float z") || !next() || !count("face", nf) || !next() ||
      (line != "property list uchar int vertex_indices" && line != "property list uchar int vertex_index") ||
      !expect("end_header"))
    return std::nullopt;
  const auto start = static_cast<std::uintmax_t>(in.tellg());
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(file, ec);
  const auto vertex_bytes = static_cast<std::uintmax_t>(nv) * 12;
  if (ec || size < start + vertex_bytes) return std::nullopt;
  std::vector<char> body(static_cast<std::size_t>(size - start));
  if (!in.read(body.data(), static_cast<std::streamsize>(body.size()))) return std::nullopt;
  const char* p = body.data() + vertex_bytes;
  const char* const end = body.data() + body.size();
  Mesh mesh;
  mesh.F.reserve(static_cast<std::size_t>(nf));
  bool bad_index = false;
  for (long long f = 0; f < nf; ++f) {
    if (p >= end) return std::nullopt;
    const auto n = static_cast<unsigned char>(*p++);
    if (n < 3 || end - p < 4 * static_cast<std::ptrdiff_t>(n)) return std::nullopt;
    Polygon poly(n);
    std::memcpy(poly.data(), p, 4 * static_cast<std::size_t>(n));
    p += 4 * static_cast<std::ptrdiff_t>(n);
    for (int v : poly) bad_index = bad_index || v < 0 || v >= nv;
    mesh.F.push_back(std::move(poly));
  }
  if (p != end) return std::nullopt;
  // The soup path's checks, in its order.
  if (nv == 0) throw file_error(file.string(), "mesh has no vertices");
  if (bad_index) throw file_error(file.string(), "a polygon names a vertex the file does not have");
  mesh.V.resize(static_cast<Eigen::Index>(nv), 3);
  for (long long v = 0; v < nv; ++v) {
    float x[3];
    std::memcpy(x, body.data() + 12 * v, sizeof x);
    store_point(file, mesh, static_cast<int>(v), Eigen::Vector3d(x[0], x[1], x[2]));
  }
  return mesh;
}

Mesh read_polygon_soup(const fs::path& file) {
  check_before_reading(file);
  if (lower_extension(file) == ".ply")
    if (auto own = read_own_ply(file)) return std::move(*own);
  SoupImporter soup;
  OpenMesh::IO::Options opt;
  bool ok = false;
  {
    OmLogCapture capture;
    ok = OpenMesh::IO::IOManager().read(file.string(), soup, opt);
  }
  if (!ok) throw file_error(file.string(), "cannot parse mesh");
  if (soup.points.empty()) throw file_error(file.string(), "mesh has no vertices");
  if (soup.bad_index) throw file_error(file.string(), "a polygon names a vertex the file does not have");
  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(soup.points.size()), 3);
  for (std::size_t v = 0; v < soup.points.size(); ++v)
    store_point(file, mesh, static_cast<int>(v), soup.points[v]);
  mesh.F = std::move(soup.polygons);
  return mesh;
}

ColoredMesh read_colored_mesh(const fs::path& file) {
  ColoredMesh out;
  out.mesh = read_checked(file, &out.colors);
  return out;
}

void write_mesh(const fs::path& file, const Mesh& mesh) {
  const std::string ext = lower_extension(file);
  if (ext != ".obj" && ext != ".ply") {
    throw file_error(file.string(), "unsupported output format '" + ext + "' (use .obj or .ply)");
  }
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    if (!mesh.V.row(i).allFinite())  // never a NaN in an output
      throw file_error(file.string(),
                       "refusing to write a NaN or Inf coordinate (vertex " + std::to_string(i) + ")");
  OmMesh om;
  std::vector<OmMesh::VertexHandle> handles;
  handles.reserve(static_cast<std::size_t>(mesh.V.rows()));
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    handles.push_back(om.add_vertex(OmMesh::Point(mesh.V(i, 0), mesh.V(i, 1), mesh.V(i, 2))));
  }
  {
    OmLogCapture capture;
    std::vector<OmMesh::VertexHandle> fv;
    for (std::size_t f = 0; f < mesh.F.size(); ++f) {
      fv.clear();
      for (int v : mesh.F[f]) {
        if (v < 0 || v >= mesh.num_vertices()) {
          throw file_error(file.string(), "polygon " + std::to_string(f) + " has an out-of-range vertex");
        }
        fv.push_back(handles[static_cast<std::size_t>(v)]);
      }
      if (!om.add_face(fv).is_valid()) {
        throw file_error(file.string(), "polygon " + std::to_string(f) + " is non-manifold; cannot write it");
      }
    }
  }
  // Into memory first, then through the checked text writer: OpenMesh's own file writer does not report a
  // failed write or close (a full disk left a truncated mesh under the final name).
  std::ostringstream bytes(std::ios::binary);
  OpenMesh::IO::Options opt;
  if (ext == ".ply") opt += OpenMesh::IO::Options::Binary;
  bool ok = false;
  {
    OmLogCapture capture;
    ok = OpenMesh::IO::write_mesh(om, bytes, ext.substr(1), opt, 10);
  }
  if (!ok || !bytes) throw file_error(file.string(), "cannot write mesh");
  partface::write_text_atomically(file, bytes.str());
}

}  // namespace partface::mesh
