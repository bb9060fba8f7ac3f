#include "partface/data/raw_scan.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"
#include "partface/base/random.hpp"
#include "partface/io/csv.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::data {
namespace {

constexpr double kPi = 3.14159265358979323846;
// What every scan keeps of the head (ICT frame, mm: the tragions at z 15.7, the ears' backs at z -20, the
// gnathion at y -75.7): the region the scan topology is remeshed on.
constexpr double kFrontZ = -32.0, kBottomY = -130.0;

double uniform(SplitMix64& rng, double lo, double hi) {
  return lo + (hi - lo) * rng.uniform01();
}

struct Bump {
  Eigen::RowVector3d centre;
  double radius, height;
};

// Sum of the bumps at each point (positions on the neutral, #P by 3), along the given unit normals.
mesh::Vertices detail(const std::vector<Bump>& bumps, const mesh::Vertices& at,
                      const mesh::Vertices& normals) {
  mesh::Vertices d = mesh::Vertices::Zero(at.rows(), 3);
  for (Eigen::Index i = 0; i < at.rows(); ++i) {
    double h = 0;
    for (const auto& b : bumps)
      h += b.height * std::exp(-(at.row(i) - b.centre).squaredNorm() / (2 * b.radius * b.radius));
    d.row(i) = h * normals.row(i);
  }
  return d;
}

}  // namespace

ScanTopology make_scan_topology(const mesh::Mesh& ict_neutral, double edge_mm) {
  if (!(edge_mm > 0)) throw Error("raw scans: the scan topology's edge length must be positive");
  std::vector<char> keep(static_cast<std::size_t>(ict_neutral.num_vertices()));
  for (Eigen::Index v = 0; v < ict_neutral.V.rows(); ++v)
    keep[static_cast<std::size_t>(v)] = ict_neutral.V(v, 2) > kFrontZ && ict_neutral.V(v, 1) > kBottomY;
  ScanTopology t;
  t.neutral = mesh::isotropic_remesh(mesh::submesh(ict_neutral, keep), edge_mm);
  t.ict_triangles = mesh::triangulate(ict_neutral.F, ict_neutral.V);
  t.on_ict = mesh::closest_surface_points(ict_neutral.V, t.ict_triangles, t.neutral.V);
  return t;
}

RawScan make_raw_scan(const mesh::Mesh& ict_neutral, const ScanTopology& topology, const mesh::Vertices& face,
                      std::uint64_t seed, const RawScanOptions& o) {
  if (face.rows() != ict_neutral.V.rows())
    throw Error("raw scans: the face has " + std::to_string(face.rows()) + " vertices, the neutral " +
                std::to_string(ict_neutral.V.rows()));
  SplitMix64 rng(seed);
  NormalDeviates normal(rng);
  // The detail: bumps on the front of the face (in front of the cheeks, between chin and hairline).
  std::vector<int> front;
  for (Eigen::Index v = 0; v < ict_neutral.V.rows(); ++v)
    if (ict_neutral.V(v, 2) > 40 && ict_neutral.V(v, 1) > -80 && ict_neutral.V(v, 1) < 95)
      front.push_back(static_cast<int>(v));
  if (front.empty())
    throw Error("raw scans: the neutral has no front (expected the ICT frame: y up, z forward)");
  const auto pick = [&](const std::vector<int>& from) {
    return from[static_cast<std::size_t>(rng.next() % from.size())];
  };
  std::vector<Bump> bumps;
  for (int k = 0; k < o.detail_bumps; ++k) {
    Bump b;
    b.centre = ict_neutral.V.row(pick(front));
    b.radius = uniform(rng, 4, 10);
    b.height = o.detail_mm * normal();
    bumps.push_back(b);
  }
  RawScan r;
  const mesh::Mesh face_mesh{face, ict_neutral.F};
  r.truth = face + detail(bumps, ict_neutral.V, mesh::vertex_normals(face_mesh));

  // The same face on the scan topology (carried by each remeshed vertex's place on the neutral), the same
  // detail at the same places of the neutral.
  mesh::Mesh scan{mesh::interpolate(topology.ict_triangles, face, topology.on_ict), topology.neutral.F};
  scan.V += detail(bumps, topology.neutral.V, mesh::vertex_normals(scan));
  // The cut (the back of the head behind a plane behind the ears, as an ear-to-ear scanner sees a head; the
  // neck below the chin) and the holes, by place on the neutral.
  const double z_cut = uniform(rng, -30, -22), y_cut = uniform(rng, -120, -95);
  std::vector<int> scan_front;
  for (Eigen::Index v = 0; v < topology.neutral.V.rows(); ++v)
    if (topology.neutral.V(v, 2) > 40) scan_front.push_back(static_cast<int>(v));
  if (scan_front.empty()) throw Error("raw scans: the scan topology has no front");
  std::vector<Bump> holes;
  for (int k = 0; k < o.holes; ++k) {
    const Eigen::RowVector3d centre = topology.neutral.V.row(pick(scan_front));
    holes.push_back({centre, uniform(rng, 3, 8), 0});
  }
  std::vector<char> keep(static_cast<std::size_t>(scan.num_vertices()));
  for (Eigen::Index v = 0; v < scan.V.rows(); ++v) {
    const Eigen::RowVector3d p = topology.neutral.V.row(v);
    bool k = p(2) > z_cut && p(1) > y_cut;
    for (const auto& h : holes) k = k && (p - h.centre).norm() > h.radius;
    keep[static_cast<std::size_t>(v)] = k;
  }
  scan = mesh::submesh(scan, keep);
  // Noise along the normal.
  const mesh::Vertices N = mesh::vertex_normals(scan);
  for (Eigen::Index v = 0; v < scan.V.rows(); ++v) scan.V.row(v) += o.noise_mm * normal() * N.row(v);
  // The pose and the unit.
  r.yaw_deg = uniform(rng, -o.max_yaw_deg, o.max_yaw_deg);
  r.pitch_deg = uniform(rng, -o.max_pitch_deg, o.max_pitch_deg);
  r.roll_deg = uniform(rng, -o.max_roll_deg, o.max_roll_deg);
  mesh::Rigid pose;
  pose.R = (Eigen::AngleAxisd(r.yaw_deg * kPi / 180, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(r.pitch_deg * kPi / 180, Eigen::Vector3d::UnitX()) *
            Eigen::AngleAxisd(r.roll_deg * kPi / 180, Eigen::Vector3d::UnitZ()))
               .toRotationMatrix();
  for (int k = 0; k < 3; ++k) pose.t(k) = uniform(rng, -o.max_offset_mm, o.max_offset_mm);
  r.pose = mesh::to_matrix(pose);
  scan.V = mesh::apply(pose, scan.V);
  if (o.random_unit) {
    const char* units[] = {"mm", "cm", "m"};
    const double to_mm[] = {1.0, 10.0, 1000.0};
    const auto u = static_cast<std::size_t>(rng.next() % 3);
    r.unit = units[u];
    r.to_mm = to_mm[u];
    scan.V /= r.to_mm;
  }
  r.scan = std::move(scan);
  return r;
}

std::string raw_scan_list_header() {
  return "# partface-raw-scans " + std::to_string(kRawScanListVersion) +
         "\nscan,truth,unit,to_mm,yaw_deg,pitch_deg,roll_deg,pose\n";
}

std::string raw_scan_list_row(const std::string& scan, const std::string& truth, const RawScan& raw) {
  std::string row = format("%s,%s,%s,%g,%.6f,%.6f,%.6f,", scan.c_str(), truth.c_str(), raw.unit.c_str(),
                           raw.to_mm, raw.yaw_deg, raw.pitch_deg, raw.roll_deg);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) row += format("%s%.17g", r + c == 0 ? "" : " ", raw.pose(r, c));
  return row + "\n";
}

std::vector<RawScanEntry> read_raw_scan_list(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  if (!in) throw file_error(csv.string(), "cannot open the raw scan list");
  const std::string expected = "# partface-raw-scans " + std::to_string(kRawScanListVersion);
  std::string line;
  int row = 0;
  if (!std::getline(in, line) || io::trim(line) != expected)
    throw file_error(csv.string(),
                     "line 1: expected '" + expected + "' (a list written by sample-ict --raw)");
  ++row;
  if (!std::getline(in, line) || io::trim(line) != "scan,truth,unit,to_mm,yaw_deg,pitch_deg,roll_deg,pose")
    throw file_error(csv.string(),
                     "line 2: expected the header 'scan,truth,unit,to_mm,yaw_deg,pitch_deg,roll_deg,pose'");
  ++row;
  std::vector<RawScanEntry> out;
  const auto folder = csv.parent_path();
  while (std::getline(in, line)) {
    ++row;
    const std::string t = io::trim(line);
    if (t.empty()) continue;
    const auto f = io::split_csv(t);
    const std::string where = "line " + std::to_string(row) + ": ";
    if (f.size() != 8) throw file_error(csv.string(), where + "expected 8 fields");
    RawScanEntry e;
    e.scan = folder / f[0];
    e.truth = folder / f[1];
    e.unit = f[2];
    try {
      e.to_mm = std::stod(f[3]);
      e.yaw_deg = std::stod(f[4]);
      e.pitch_deg = std::stod(f[5]);
      e.roll_deg = std::stod(f[6]);
      std::istringstream pose(f[7]);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
          if (!(pose >> e.pose(r, c))) throw std::invalid_argument("pose");
    } catch (const std::exception&) {
      throw file_error(csv.string(),
                       where + "a number field is not a number (to_mm, angles, 16 pose numbers)");
    }
    const bool known = (e.unit == "mm" && e.to_mm == 1.0) || (e.unit == "cm" && e.to_mm == 10.0) ||
                       (e.unit == "m" && e.to_mm == 1000.0);
    if (!known)
      throw file_error(csv.string(),
                       where + "unit '" + e.unit + "' with to_mm " + f[3] + " (mm 1, cm 10, m 1000)");
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace partface::data
