#include "partface/annotate/from_files.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "partface/base/error.hpp"
#include "partface/io/csv.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"

namespace fs = std::filesystem;

namespace partface::annotate {
namespace {

constexpr int kUnlabelled = -1;
constexpr int kPaletteTolerance = 12;  // per channel: colour management and 8-bit rounding stay inside

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::ifstream open_text(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw file_error(file.string(), "file not found");
  std::ifstream in(file);
  if (!in) throw file_error(file.string(), "cannot read");
  return in;
}

int part_of_name(const fs::path& file, const std::string& where, const std::string& name) {
  const auto& names = parts::part_names();
  for (int d = 0; d < parts::kNumParts; ++d)
    if (lower(name) == names[d]) return d;
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  throw file_error(file.string(), where + ": unknown part '" + name + "' (parts: " + list + ")");
}

std::vector<int> labels_from_csv(const fs::path& file, int n) {
  auto in = open_text(file);
  std::vector<int> labels(static_cast<std::size_t>(n), kUnlabelled);
  std::string line;
  int row = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++row;
    const std::string t = io::trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto f = io::split_csv(t);
    const std::string where = "line " + std::to_string(row);
    if (!header) {
      if (f.size() != 2 || lower(f[0]) != "vertex" || lower(f[1]) != "part")
        throw file_error(file.string(), where + ": the header must be 'vertex,part'");
      header = true;
      continue;
    }
    if (f.size() != 2) throw file_error(file.string(), where + ": expected 'vertex,part'");
    std::size_t used = 0;
    long v = -1;
    try {
      v = std::stol(f[0], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != f[0].size() || f[0].empty())
      throw file_error(file.string(), where + ": vertex '" + f[0] + "' is not an index");
    if (v < 0 || v >= n)
      throw file_error(file.string(),
                       where + ": vertex " + f[0] + " is out of range [0, " + std::to_string(n) + ")");
    auto& slot = labels[static_cast<std::size_t>(v)];
    if (slot != kUnlabelled)
      throw file_error(file.string(), where + ": vertex " + f[0] + " is labelled twice");
    slot = part_of_name(file, where, f[1]);
  }
  if (!header) throw file_error(file.string(), "empty label file (expected the header 'vertex,part')");
  return labels;
}

std::vector<int> labels_from_ply(const fs::path& file, const mesh::Mesh& m) {
  const mesh::ColoredMesh cm = mesh::read_colored_mesh(file);
  if (cm.mesh.num_vertices() != m.num_vertices())
    throw file_error(file.string(), "has " + std::to_string(cm.mesh.num_vertices()) + " vertices, the mesh " +
                                        std::to_string(m.num_vertices()));
  std::vector<int> labels(static_cast<std::size_t>(m.num_vertices()));
  const auto& pal = label_palette();
  for (int v = 0; v < m.num_vertices(); ++v) {
    int best = -1, best_err = 1 << 30;
    for (int d = 0; d < parts::kNumParts; ++d) {
      int err = 0;
      for (int k = 0; k < 3; ++k)
        err = std::max(err, std::abs(cm.colors(v, k) - pal[d][static_cast<std::size_t>(k)]));
      if (err < best_err) {
        best_err = err;
        best = d;
      }
    }
    if (best_err > kPaletteTolerance)
      throw file_error(file.string(),
                       "vertex " + std::to_string(v) + " has colour (" + std::to_string(cm.colors(v, 0)) +
                           ", " + std::to_string(cm.colors(v, 1)) + ", " + std::to_string(cm.colors(v, 2)) +
                           "), not a part of the palette (see partface make-mask --help)");
    labels[static_cast<std::size_t>(v)] = best;
  }
  return labels;
}

std::vector<int> labels_from_obj(const fs::path& file, int n) {
  auto in = open_text(file);
  std::vector<int> labels(static_cast<std::size_t>(n), kUnlabelled);
  std::string line;
  int row = 0, vertices = 0, group = kUnlabelled;
  const int mask = static_cast<int>(parts::Part::mask);
  while (std::getline(in, line)) {
    ++row;
    std::istringstream ss(line);
    std::string tag;
    ss >> tag;
    const std::string where = "line " + std::to_string(row);
    if (tag == "v") {
      ++vertices;
    } else if (tag == "g" || tag == "o") {
      std::string name;
      ss >> name;
      group = name.empty() ? kUnlabelled : part_of_name(file, where, name);
    } else if (tag == "f") {
      if (group == kUnlabelled)
        throw file_error(file.string(), where + ": a face outside any part group (use 'g nose' and so on)");
      std::string corner;
      while (ss >> corner) {
        const long i = std::strtol(corner.c_str(), nullptr, 10);  // "12/5/7" -> 12
        const long v = i < 0 ? vertices + i : i - 1;
        if (v < 0 || v >= n) throw file_error(file.string(), where + ": face vertex out of range");
        auto& slot = labels[static_cast<std::size_t>(v)];
        if (slot == kUnlabelled || slot == mask) {
          slot = group;  // a small part wins over the mask where they meet
        } else if (group != mask && group != slot) {
          throw file_error(file.string(),
                           "vertex " + std::to_string(v) + " is where " + parts::part_names()[slot] +
                               " and " + parts::part_names()[group] + " meet; leave mask between two parts");
        }
      }
    }
  }
  if (vertices != n)
    throw file_error(file.string(),
                     "has " + std::to_string(vertices) + " vertices, the mesh " + std::to_string(n));
  return labels;
}

}  // namespace

const std::array<std::array<int, 3>, parts::kNumParts>& label_palette() {
  static const std::array<std::array<int, 3>, parts::kNumParts> p = {
      {{204, 121, 167}, {0, 158, 115}, {213, 94, 0}, {230, 159, 0}, {209, 209, 204}}};
  return p;
}

std::vector<int> read_part_labels(const fs::path& file, const mesh::Mesh& m) {
  const std::string ext = lower(file.extension().string());
  std::vector<int> labels;
  if (ext == ".csv") {
    labels = labels_from_csv(file, m.num_vertices());
  } else if (ext == ".ply") {
    labels = labels_from_ply(file, m);
  } else if (ext == ".obj") {
    labels = labels_from_obj(file, m.num_vertices());
  } else {
    throw file_error(file.string(), "unknown label file type '" + ext + "' (use .csv, .ply or .obj)");
  }
  const auto unlabelled = std::find(labels.begin(), labels.end(), kUnlabelled);
  if (unlabelled != labels.end()) {
    const auto count = std::count(labels.begin(), labels.end(), kUnlabelled);
    throw file_error(file.string(), "vertex " + std::to_string(unlabelled - labels.begin()) +
                                        " has no part (" + std::to_string(count) + " unlabelled vertices)");
  }
  for (int d = 0; d < parts::kNumParts; ++d)
    if (std::find(labels.begin(), labels.end(), d) == labels.end())
      throw file_error(file.string(), "part '" + parts::part_names()[d] + "' has no vertex");
  return labels;
}

std::vector<std::string> part_piece_warnings(const parts::PartMask& mask, const mesh::Mesh& m) {
  std::vector<std::string> out;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto p = static_cast<parts::Part>(d);
    const std::size_t expected = (p == parts::Part::eyes || p == parts::Part::ears) ? 2 : 1;
    const std::size_t pieces = parts::part_components(mask, m, p).size();
    if (pieces != expected)
      out.push_back("part '" + parts::part_names()[d] + "' falls into " + std::to_string(pieces) +
                    " pieces (expected " + std::to_string(expected) + ")");
  }
  return out;
}

std::vector<std::pair<std::string, Eigen::RowVector3d>> read_landmark_points(const fs::path& csv,
                                                                             double scale) {
  auto in = open_text(csv);
  const auto& known = measure::landmark_names();
  std::vector<std::pair<std::string, Eigen::RowVector3d>> points;
  std::string line;
  int row = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++row;
    const std::string t = io::trim(line);
    if (t.empty() || t[0] == '#') continue;
    const auto f = io::split_csv(t);
    const std::string where = "line " + std::to_string(row);
    if (!header) {
      if (f.size() != 4 || lower(f[0]) != "name" || lower(f[1]) != "x" || lower(f[2]) != "y" ||
          lower(f[3]) != "z")
        throw file_error(csv.string(), where + ": the header must be 'name,x,y,z'");
      header = true;
      continue;
    }
    if (f.size() != 4) throw file_error(csv.string(), where + ": expected 'name,x,y,z'");
    if (std::find(known.begin(), known.end(), f[0]) == known.end())
      throw file_error(csv.string(),
                       where + ": unknown landmark '" + f[0] + "' (Farkas names such as al_r, sn)");
    if (std::any_of(points.begin(), points.end(), [&](const auto& q) { return q.first == f[0]; }))
      throw file_error(csv.string(), where + ": landmark '" + f[0] + "' is given twice");
    Eigen::RowVector3d p;
    for (int k = 0; k < 3; ++k) {
      std::size_t used = 0;
      double x = 0;
      try {
        x = std::stod(f[static_cast<std::size_t>(k + 1)], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != f[static_cast<std::size_t>(k + 1)].size() || !std::isfinite(x))
        throw file_error(csv.string(),
                         where + ": coordinate '" + f[static_cast<std::size_t>(k + 1)] + "' is not a number");
      p(k) = x * scale;
    }
    points.emplace_back(f[0], p);
  }
  if (!header) throw file_error(csv.string(), "empty point file (expected the header 'name,x,y,z')");
  return points;
}

SnappedLandmarks landmarks_from_points(const fs::path& csv, const mesh::Mesh& m, double tolerance_mm,
                                       double scale) {
  const auto& known = measure::landmark_names();
  const auto list = read_landmark_points(csv, scale);
  const std::map<std::string, Eigen::RowVector3d> points(list.begin(), list.end());
  // Missing landmarks, each with the measurements that need it.
  std::string missing;
  for (const auto& name : known) {
    if (points.count(name)) continue;
    std::string needs;
    for (int k = 0; k < static_cast<int>(measure::measurement_table().size()); ++k) {
      const auto& used = measure::measurement_landmark_names(k);
      if (std::find(used.begin(), used.end(), name) != used.end())
        needs += (needs.empty() ? "" : " ") + measure::measurement_table()[static_cast<std::size_t>(k)].abbr;
    }
    missing += (missing.empty() ? "" : "; ") + name + (needs.empty() ? "" : " (needed by " + needs + ")");
  }
  if (!missing.empty()) throw file_error(csv.string(), "missing landmarks: " + missing);
  SnappedLandmarks out;
  out.landmarks.vertex_count = m.num_vertices();
  out.landmarks.topology = mesh::topology_fingerprint(m.F);
  for (const auto& name : known) {
    const Eigen::RowVector3d& p = points.at(name);
    Eigen::Index best = 0;
    const double d2 = (m.V.rowwise() - p).rowwise().squaredNorm().minCoeff(&best);
    const double d = std::sqrt(d2);
    if (d > tolerance_mm) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "landmark '%s' is %.2f mm from the nearest vertex (tolerance %.2f mm)",
                    name.c_str(), d, tolerance_mm);
      throw file_error(csv.string(), buf);
    }
    out.landmarks.items.push_back(
        {name, {static_cast<int>(best)}, "snapped from " + csv.filename().string(), {}});
    out.snap_mm.push_back(d);
  }
  return out;
}

}  // namespace partface::annotate
