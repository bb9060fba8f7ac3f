#pragma once
// D_GE (Eq. 2-4, lib/README.md §3): per part, rigidly align the prediction's part vertices onto the truth's
// (Kabsch), then per-vertex Euclidean distances. D_all averages over every vertex of every part, D_part is
// the mean of the five per-part means, D_GE = (D_all + D_part) / 2, in mm.
//
// The means (and the alignments) weigh each vertex by its share of the template's surface (`area`, the
// default of a build: the same faces on another meshing give the same error) or equally (`vertex`, the
// paper's per-vertex means).
#include <Eigen/Core>
#include <array>
#include <string>

#include "partface/parts/mask.hpp"

namespace partface::model {

struct GeometricError {
  double all = 0, part = 0, dge = 0;
  std::array<double, parts::kNumParts> per_part{};
};

enum class ErrorWeighting { vertex, area };
std::string to_string(ErrorWeighting weighting);             // "vertex", "area"
ErrorWeighting parse_error_weighting(const std::string& s);  // throws for another word

// The per-vertex weights of `weighting` on the template (#V): mesh::vertex_areas (mm^2) for area, empty for
// vertex (every vertex weighs 1).
Eigen::VectorXd error_weights(const mesh::Mesh& reference, ErrorWeighting weighting);

// prediction, truth: #V by 3. Each part's vertices are those labelled with it (mask.zones.members).
// weights: #V (error_weights), or empty for the per-vertex means.
GeometricError geometric_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                               const parts::PartMask& mask, const Eigen::VectorXd& weights = {});

// The error of one part alone (after its own rigid alignment): mean distance over its vertices (weighted
// by weights[v] when given, #V).
double part_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                  const std::vector<int>& vertices, const Eigen::VectorXd& weights = {});

}  // namespace partface::model
