#pragma once
// The parts picture: the head coloured by part, transition rings shaded toward the
// mask colour by their weights, the fixed zone dark blue, landmarks as dots; front and side views. And the
// region picture of a labelling (the clustered PCA baseline's clusters).
#include <filesystem>
#include <string>
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/parts/mask.hpp"

namespace partface::viewer {

// RGB (0-1) per part: eyes, nose, mouth, ears, mask.
const std::array<Eigen::Vector3d, parts::kNumParts>& part_colors();

// #V by 3 colours: sum_d weights(v, d) * colour_d, the fixed zone in dark blue.
Eigen::MatrixXd part_vertex_colors(const parts::PartMask& mask, bool show_fixed_zone = true);

void render_parts_png(const mesh::Mesh& mesh, const parts::PartMask& mask,
                      const measure::Landmarks* landmarks, int width, int height,
                      const std::filesystem::path& png);

// A region picture (clustered PCA's clusters): one well-separated hue per label (golden-ratio steps),
// front and side views, the title in the corner. labels: #V entries >= 0.
void render_labels_png(const mesh::Mesh& mesh, const std::vector<int>& labels, const std::string& title,
                       int width, int height, const std::filesystem::path& png);

}  // namespace partface::viewer
