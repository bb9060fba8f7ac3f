#pragma once
// The part mask (lib/README.md §2): one label per vertex, and what follows from the labels alone — transition
// rings 1-3 with their beta weights, the blend region Omega, its fixed (Dirichlet) zone, and each part's PCA
// domain. Stored as versioned JSON; the derived sets are stored too and checked against the labels on load.
#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::parts {

enum class Part : int { eyes = 0, nose = 1, mouth = 2, ears = 3, mask = 4 };
inline constexpr int kNumParts = 5;
inline constexpr int kNumBlendParts = 4;  // eyes, nose, mouth, ears: the parts blended into the mask
inline constexpr std::array<double, 3> kRingBeta = {0.75, 0.5, 0.25};
inline constexpr double kMaxTransitionMm = 100.0;  // a wider band is a typo, not a transition

const std::array<std::string, kNumParts>& part_names();
const std::string& part_name(Part p);
Part part_from_name(const std::string& name);  // throws partface::Error listing the known names

struct Zones {
  std::array<std::vector<int>, kNumParts> members;               // vertices labelled d, sorted
  std::array<std::array<std::vector<int>, 3>, kNumParts> rings;  // rings[d][r-1], outside d, sorted
  Eigen::MatrixXd beta;           // #V by 5: 1 in d, 0.75/0.5/0.25 on rings 1-3, else 0
  Eigen::MatrixXd weights;        // #V by 5: beta normalised to sum 1 per vertex
  std::vector<int> blend_region;  // Omega: parts 0-3 with their rings
  std::vector<int> fixed_zone;    // vertices outside Omega sharing a polygon with Omega
  std::array<std::vector<int>, kNumParts> pca_domain;
};

// Derives everything from the labels and the polygons. Ring r of d: hop distance r over polygon edges from d,
// outside d. The fixed zone uses polygon neighbours (edges and quad diagonals), a superset of what the
// cotangent Laplacian of any split of the quads reaches, so it does not depend on the triangulation.
Zones compute_zones(const std::vector<int>& labels, const mesh::Polygons& F);

// The same with the transition zone as a width in mm instead of three rings, so that a densely meshed
// template gets the band a coarse one has: every vertex outside d within transition_mm of it (edge-path
// distance over polygon neighbours on reference.V) has beta_d = 1 - 0.75 dist / transition_mm, the paper's
// 0.75, 0.5, 0.25 at a third, two thirds and all of the width (rings[d][r] holds the vertices of the r-th
// third). transition_mm <= 0: the three rings above.
Zones compute_zones(const std::vector<int>& labels, const mesh::Mesh& reference, double transition_mm);

struct PartMask {
  int vertex_count = 0;
  int polygon_count = 0;
  std::vector<int> labels;  // #V, values of Part
  Zones zones;
  std::string generator;     // how the labels were made (free text)
  double transition_mm = 0;  // the transition zone's width (mm); 0: three rings (the paper)
};

// Version 1: three rings; version 2 adds "transition_mm" (written only when it is set, so a ring mask keeps
// version 1's layout). The reader reads both.
inline constexpr int kMaskFormatVersion = 2;

PartMask make_mask(std::vector<int> labels, const mesh::Polygons& F, std::string generator);
// With the transition zone as a width in mm (compute_zones above; <= 0: three rings).
PartMask make_mask(std::vector<int> labels, const mesh::Mesh& reference, std::string generator,
                   double transition_mm);

// How wide the transition zone is in mm on `reference`: the median edge-path distance (as compute_zones
// measures it) of the outermost ring's vertices of the four blended parts from their part. For a width
// mask about its transition_mm; for three rings what --transition-mm would reproduce on this template.
double transition_width_mm(const PartMask& mask, const mesh::Mesh& reference);

// Reads a mask and checks it against `reference` (its topology): format and version, vertex and polygon
// counts, label values, every part present, and for a ring mask the stored rings, blend region and fixed
// zone equal to the ones the labels give. A width mask's zones are computed on `reference` (they follow its
// distances, so the same file serves every face of a topology). Throws "FILE: problem".
PartMask read_mask(const std::filesystem::path& file, const mesh::Mesh& reference);
PartMask parse_mask(const std::string& json_text, const std::string& source_name,
                    const mesh::Mesh& reference);
void write_mask(const std::filesystem::path& file, const PartMask& mask);

// Connected components of part d's vertices over polygon edges, sorted by mean x (right side first).
std::vector<std::vector<int>> part_components(const PartMask& mask, const mesh::Mesh& reference, Part d);

}  // namespace partface::parts
