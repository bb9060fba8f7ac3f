#include "partface/mesh/patch_vertices.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"

namespace partface::mesh {
namespace {

namespace fs = std::filesystem;
using Span = std::pair<std::size_t, std::size_t>;  // [first, last) within a line

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw file_error(file.string(), "cannot be read");
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw file_error(file.string(), "cannot be read");
  return s;
}

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

std::vector<Span> tokens(const std::string& line) {
  std::vector<Span> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    if (i == line.size()) break;
    const std::size_t first = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    out.emplace_back(first, i);
  }
  return out;
}

// The fewest significant digits that read back to the same value (as a float when single).
std::string shortest(double x, bool single) {
  char buf[40];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, x);
    const double back = std::strtod(buf, nullptr);
    if (single ? static_cast<float>(back) == static_cast<float>(x) : back == x) break;
  }
  return buf;
}

// The line with the tokens at `which` (three, ascending) replaced by the vertex's coordinates.
std::string replace_coordinates(const std::string& line, const std::vector<Span>& spans,
                                const std::array<std::size_t, 3>& which, const Eigen::RowVector3d& p,
                                bool single) {
  std::string out;
  std::size_t at = 0;
  for (int c = 0; c < 3; ++c) {
    const Span& s = spans[which[c]];
    out.append(line, at, s.first - at);
    out += shortest(p(c), single);
    at = s.second;
  }
  out.append(line, at, std::string::npos);
  return out;
}

// Calls f(line) for each line of s (without its '\n'), and rebuilds s from what f returns.
template <typename F>
std::string map_lines(const std::string& s, std::size_t from, F f) {
  std::string out = s.substr(0, from);
  out.reserve(s.size() + s.size() / 8);
  std::size_t pos = from;
  while (pos < s.size()) {
    const std::size_t eol = s.find('\n', pos);
    const std::size_t end = eol == std::string::npos ? s.size() : eol;
    out += f(s.substr(pos, end - pos));
    if (eol != std::string::npos) out += '\n';
    pos = end + 1;
  }
  return out;
}

void check_count(const fs::path& file, long found, const Vertices& V, const std::vector<char>& moved) {
  if (found != V.rows() || static_cast<long>(moved.size()) != V.rows())
    throw file_error(file.string(), "has " + std::to_string(found) +
                                        " vertices, the positions given are for " + std::to_string(V.rows()) +
                                        " (and " + std::to_string(moved.size()) + " flags)");
}

std::string patch_obj(const fs::path& file, const std::string& s, const Vertices& V,
                      const std::vector<char>& moved) {
  long v = 0;
  std::string out = map_lines(s, 0, [&](const std::string& line) {
    const auto spans = tokens(line);
    if (spans.empty() || line.compare(spans[0].first, spans[0].second - spans[0].first, "v") != 0)
      return line;
    const long k = v++;
    if (k >= V.rows() || !moved[static_cast<std::size_t>(k)]) return line;
    if (spans.size() < 4)
      throw file_error(file.string(), "vertex " + std::to_string(k) + " has fewer than 3 coordinates");
    return replace_coordinates(line, spans, {1, 2, 3}, V.row(k), false);
  });
  check_count(file, v, V, moved);
  return out;
}

std::string patch_off(const fs::path& file, const std::string& s, const Vertices& V,
                      const std::vector<char>& moved) {
  enum class Stage { keyword, counts, vertices, rest } stage = Stage::keyword;
  long count = -1, v = 0;
  std::string out = map_lines(s, 0, [&](const std::string& line) {
    const auto spans = tokens(line);
    if (stage == Stage::rest || spans.empty() || line[spans[0].first] == '#') return line;
    const auto token = [&](std::size_t k) {
      return line.substr(spans[k].first, spans[k].second - spans[k].first);
    };
    if (stage == Stage::keyword) {
      const std::string key = token(0);
      if (key.size() < 3 || key.compare(key.size() - 3, 3, "OFF") != 0)
        throw file_error(file.string(), "does not start with an OFF keyword");
      if (key.find('4') != std::string::npos || key.find('n') != std::string::npos ||
          (spans.size() > 1 && token(1) == "BINARY"))
        throw file_error(file.string(), "is a binary or non-3D OFF: rewrite it as ASCII OFF, PLY or OBJ");
      stage = Stage::counts;
      if (spans.size() < 3) return line;
      count = std::strtol(token(1).c_str(), nullptr, 10);
      stage = count > 0 ? Stage::vertices : Stage::rest;
      return line;
    }
    if (stage == Stage::counts) {
      count = std::strtol(token(0).c_str(), nullptr, 10);
      stage = count > 0 ? Stage::vertices : Stage::rest;
      return line;
    }
    const long k = v++;
    if (v == count) stage = Stage::rest;
    if (k >= V.rows() || !moved[static_cast<std::size_t>(k)]) return line;
    if (spans.size() < 3)
      throw file_error(file.string(), "vertex " + std::to_string(k) + " has fewer than 3 coordinates");
    return replace_coordinates(line, spans, {0, 1, 2}, V.row(k), false);
  });
  check_count(file, v, V, moved);
  return out;
}

int type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

struct PlyProperty {
  std::string name, type;
  bool list = false;
};
struct PlyElement {
  std::string name;
  long count = 0;
  std::vector<PlyProperty> properties;
};

std::string patch_ply(const fs::path& file, std::string s, const Vertices& V,
                      const std::vector<char>& moved) {
  const auto bad = [&](const std::string& why) { return file_error(file.string(), why); };
  std::size_t body = std::string::npos, pos = 0;
  std::string format;
  std::vector<PlyElement> elements;
  while (pos < s.size()) {
    const std::size_t eol = s.find('\n', pos);
    if (eol == std::string::npos) break;
    const std::string line = s.substr(pos, eol - pos);
    pos = eol + 1;
    const auto spans = tokens(line);
    if (spans.empty()) continue;
    std::vector<std::string> t;
    for (const auto& sp : spans) t.push_back(line.substr(sp.first, sp.second - sp.first));
    if (t[0] == "end_header") {
      body = pos;
      break;
    }
    if (t[0] == "format" && t.size() >= 2) format = t[1];
    if (t[0] == "element" && t.size() >= 3)
      elements.push_back({t[1], std::strtol(t[2].c_str(), nullptr, 10), {}});
    if (t[0] == "property" && !elements.empty()) {
      if (t.size() >= 5 && t[1] == "list")
        elements.back().properties.push_back({t[4], t[3], true});
      else if (t.size() >= 3)
        elements.back().properties.push_back({t[2], t[1], false});
    }
  }
  if (body == std::string::npos) throw bad("has no end_header line: not a PLY file");
  std::size_t e = 0;
  while (e < elements.size() && elements[e].name != "vertex") ++e;
  if (e == elements.size()) throw bad("declares no vertex element");
  const PlyElement& vertex = elements[e];
  std::array<std::size_t, 3> which{};
  std::array<bool, 3> single{};
  const char* names[3] = {"x", "y", "z"};
  for (int c = 0; c < 3; ++c) {
    const auto it = std::find_if(vertex.properties.begin(), vertex.properties.end(),
                                 [&](const PlyProperty& p) { return p.name == names[c]; });
    if (it == vertex.properties.end()) throw bad(std::string("its vertices have no '") + names[c] + "'");
    if (it->list || (type_size(it->type) != 4 && type_size(it->type) != 8) || it->type.rfind("int", 0) == 0 ||
        it->type.rfind("uint", 0) == 0)
      throw bad("its vertex coordinates are not float or double");
    which[c] = static_cast<std::size_t>(it - vertex.properties.begin());
    single[c] = type_size(it->type) == 4;
  }
  if (std::any_of(vertex.properties.begin(), vertex.properties.end(),
                  [](const PlyProperty& p) { return p.list; }))
    throw bad("its vertex element has a list property (not supported for moving vertices)");
  check_count(file, vertex.count, V, moved);

  if (format == "ascii") {
    long row = 0, skip = 0;
    for (std::size_t k = 0; k < e; ++k) skip += elements[k].count;
    long line_index = 0;
    return map_lines(s, body, [&](const std::string& line) {
      if (tokens(line).empty()) return line;
      const long at = line_index++;
      if (at < skip || at >= skip + vertex.count) return line;
      const long k = row++;
      if (!moved[static_cast<std::size_t>(k)]) return line;
      const auto spans = tokens(line);
      if (spans.size() < vertex.properties.size())
        throw bad("vertex " + std::to_string(k) + " has fewer values than its properties");
      if (single[0] != single[1] || single[1] != single[2]) throw bad("its x, y and z have different types");
      return replace_coordinates(line, spans, which, V.row(k), single[0]);
    });
  }
  bool big;
  if (format == "binary_little_endian")
    big = false;
  else if (format == "binary_big_endian")
    big = true;
  else
    throw bad("has the unknown PLY format '" + format + "'");
  std::size_t start = body;
  for (std::size_t k = 0; k < e; ++k) {
    std::size_t size = 0;
    for (const auto& p : elements[k].properties) {
      if (p.list || type_size(p.type) == 0)
        throw bad("has a list or unknown property before its vertices (not supported for moving vertices)");
      size += static_cast<std::size_t>(type_size(p.type));
    }
    start += size * static_cast<std::size_t>(elements[k].count);
  }
  std::size_t row_size = 0;
  std::array<std::size_t, 3> offset{};
  for (std::size_t k = 0; k < vertex.properties.size(); ++k) {
    const int size = type_size(vertex.properties[k].type);
    if (size == 0) throw bad("has the unknown property type '" + vertex.properties[k].type + "'");
    for (int c = 0; c < 3; ++c)
      if (which[c] == k) offset[c] = row_size;
    row_size += static_cast<std::size_t>(size);
  }
  if (start + row_size * static_cast<std::size_t>(vertex.count) > s.size())
    throw bad("is shorter than its header says (truncated)");
  const std::uint16_t probe = 1;
  unsigned char first_byte;
  std::memcpy(&first_byte, &probe, 1);
  const bool swap = big == (first_byte == 1);
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    if (!moved[static_cast<std::size_t>(v)]) continue;
    for (int c = 0; c < 3; ++c) {
      char bytes[8];
      std::size_t n = 8;
      if (single[c]) {
        const float f = static_cast<float>(V(v, c));
        std::memcpy(bytes, &f, 4);
        n = 4;
      } else {
        const double d = V(v, c);
        std::memcpy(bytes, &d, 8);
      }
      if (swap) std::reverse(bytes, bytes + n);
      std::memcpy(&s[start + static_cast<std::size_t>(v) * row_size + offset[c]], bytes, n);
    }
  }
  return s;
}

}  // namespace

void write_with_moved_vertices(const fs::path& source, const fs::path& target, const Vertices& V,
                               const std::vector<char>& moved) {
  if (!V.allFinite())
    throw file_error(target.string(), "a moved vertex has a coordinate that is not a number");
  std::string ext = source.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  std::string target_ext = target.extension().string();
  std::transform(target_ext.begin(), target_ext.end(), target_ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (target_ext != ext)
    throw file_error(target.string(),
                     "must have the source's format (" + ext + "): the bytes are the source's");
  const std::string s = read_bytes(source);
  std::string out;
  if (ext == ".obj")
    out = patch_obj(source, s, V, moved);
  else if (ext == ".ply")
    out = patch_ply(source, s, V, moved);
  else if (ext == ".off")
    out = patch_off(source, s, V, moved);
  else
    throw file_error(source.string(), "unsupported mesh format '" + ext + "' (use .obj, .ply or .off)");
  write_atomically(target, [&](const fs::path& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
    f.close();
    if (!f) throw file_error(target.string(), "cannot be written");
  });
}

}  // namespace partface::mesh
