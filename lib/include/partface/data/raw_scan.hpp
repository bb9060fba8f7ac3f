#pragma once
// Synthetic raw scans with the truth known (`partface sample-ict --raw`, lib/README.md §1): a face of the ICT
// model drawn on another topology (the front of the neutral isotropically remeshed), the back of the head and
// the neck cut away, holes, noise along the normal, a random pose and unit, and detail the model cannot
// express (smooth bumps, the same on the truth), so that a model-based registration is not exact by
// construction. The truth is the same face on the ICT topology with the same detail.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"
#include "partface/mesh/surface.hpp"

namespace partface::data {

struct RawScanOptions {
  double noise_mm = 0.1;   // sd of the noise along the normal
  int holes = 3;           // discs cut out of the front, radius 3-8 mm
  int detail_bumps = 40;   // Gaussian bumps along the normal, radius 4-10 mm, on the front of the face
  double detail_mm = 0.5;  // sd of a bump's height
  double max_yaw_deg = 90, max_pitch_deg = 25, max_roll_deg = 25;  // the pose: uniform in +-these
  double max_offset_mm = 300;                                      // and a translation in +-this cube
  bool random_unit = true;                                         // mm, cm or m at random; else mm
};

// The scan topology: the front of the ICT neutral (mm; in front of z = -32 mm and above y = -130 mm, which
// every cut keeps) remeshed at about edge_mm, and each of its vertices' place on the neutral (to carry a
// face of the ICT topology onto it).
struct ScanTopology {
  mesh::Mesh neutral;                      // the remeshed front, mm
  mesh::Triangles ict_triangles;           // the ICT neutral's triangles
  std::vector<mesh::SurfacePoint> on_ict;  // per remeshed vertex: its closest point on the ICT neutral
};
ScanTopology make_scan_topology(const mesh::Mesh& ict_neutral, double edge_mm);

struct RawScan {
  mesh::Mesh scan;          // the raw scan, in `unit`, posed
  std::string unit = "mm";  // mm, cm or m
  double to_mm = 1.0;       // mm per scan unit
  Eigen::Matrix4d pose;     // the ICT frame (mm) -> the scan's frame (mm), rigid
  mesh::Vertices truth;     // #V of the ICT topology by 3: the face with the detail, ICT frame, mm
  double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;
};

// One raw scan of `face` (#V of the ICT neutral by 3, mm, in the neutral's frame: y up, z forward), seeded.
RawScan make_raw_scan(const mesh::Mesh& ict_neutral, const ScanTopology& topology, const mesh::Vertices& face,
                      std::uint64_t seed, const RawScanOptions& options = {});

// The list `sample-ict --raw` writes beside the scans (raw/scans.csv): a version line
// "# partface-raw-scans 1", a header, then per scan its file and its truth's (relative to the list's folder),
// its unit and the pose (ICT frame, mm -> the scan's frame, mm; 16 numbers, row-major).
inline constexpr int kRawScanListVersion = 1;
struct RawScanEntry {
  std::filesystem::path scan, truth;  // as resolved against the list's folder
  std::string unit;
  double to_mm = 1.0;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  double yaw_deg = 0, pitch_deg = 0, roll_deg = 0;
};
std::string raw_scan_list_header();
std::string raw_scan_list_row(const std::string& scan, const std::string& truth, const RawScan& raw);
// Throws "FILE: line N: problem" for another format or version, a malformed row or an unknown unit.
std::vector<RawScanEntry> read_raw_scan_list(const std::filesystem::path& csv);

}  // namespace partface::data
