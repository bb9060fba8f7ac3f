#pragma once
// What the model commands do with a built model, as functions: a face reconstructed by the model
// (`partface reconstruct`), a part's eigenvectors swept into meshes (`export-modes`), the model described
// (`info`).
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/blend/blender.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/model/morphable_model.hpp"

namespace partface::build {

struct Reconstruction {
  mesh::Vertices V;                            // #V by 3, in the input face's frame
  std::array<int, parts::kNumParts> counts{};  // eigenvectors used per part
  blend::BlendResult blend;                    // in the model's frame
  Eigen::VectorXd error_mm;                    // #V: each vertex's distance to the (aligned) face
  model::GeometricError error;                 // D_GE, weighted as the model's tables are
};
// face: #V by 3 in the model's topology, any rigid frame: aligned to the model (Kabsch), projected, the
// first model.selected (all: every) eigenvectors blended (the file's blend settings), moved back.
Reconstruction reconstruct(const model::MorphableModel& model, const mesh::Vertices& face, bool all = false);

// Part `part`'s eigenvectors `modes` (empty: the selected ones) each at `steps` weights from -sd to +sd
// standard deviations, every other weight 0, blended: <folder>/<part>_modeJJ_<+k.kk>sd.obj; beside them
// <part>_eigenvalues.csv (mode, eigenvalue mm^2, sd mm, selected) and <part>_weights.csv (each train face's
// weights, when the file has them). Throws for steps < 2 or a mode the part lacks. Returns the meshes'
// count.
int export_modes(const model::MorphableModel& model, int part, std::vector<int> modes, double sd, int steps,
                 const std::filesystem::path& folder, const Reporter& reporter = {});

// The text of `partface info` for the model read from `name`: one block per topic, the numbers as the file
// stores them.
std::string model_summary(const model::MorphableModel& model, const std::string& name);

}  // namespace partface::build
