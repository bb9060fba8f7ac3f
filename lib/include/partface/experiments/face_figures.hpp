#pragma once
// The paper's figures that show faces as faces (drawn shaded by the viewer): Fig. 4 (parts generated with
// one random eigenvector each, and their blend), Fig. 7 (a part rebuilt from edited measurements through
// the selected set and through every measurement) and Fig. 13 (random faces edited up and down by a few
// measurements). Each returns the meshes (#V by 3, the model's frame, mm) and the numbers behind them.
#include <array>
#include <string>
#include <vector>

#include "partface/experiments/context.hpp"

namespace partface::experiments {

// ---- Fig. 4 ----
struct GeneratedParts {
  std::array<int, parts::kNumParts>
      eigenvector{};  // per part, the eigenvector changed (< its selected count)
  std::array<double, parts::kNumParts> weight_sd{};  // its weight, in standard deviations
  mesh::Vertices parts;                              // every part's reconstruction, side by side (unblended)
  mesh::Vertices blended;                            // the blend of §5
  int blend_iterations = 0;
};
// Per part an eigenvector drawn uniformly among the selected ones and a weight uniform in [-2, 2] sd
// (seeded); the rest of the weights 0 (the mean part).
GeneratedParts generated_parts(const Context& context, unsigned seed);

// ---- Fig. 7 ----
struct AllMeasurementsEdit {
  int part = 0, measurement = 0;
  double change = 0;  // requested, the measurement's unit
  int selected_count = 0, all_count = 0;
  mesh::Vertices selected, all;  // the face rebuilt through each mapping (Eq. 6, then the blend)
  double achieved_selected = 0, achieved_all = 0;  // the change each shows, against the face's own rebuild
};
// For the nose (NB +1 sd) and the mask (BB +1 sd; the first selected measurement of the part when these
// are not selected) on the validation face nearest the mean: the part's weights predicted from the face's
// measurements with the edited one changed (b_d = M_d [z; 1]), through the part's selected measurements
// and through every measurement; the other parts keep the face's own prediction.
std::vector<AllMeasurementsEdit> all_measurements_edits(const Context& context);

// ---- Fig. 13 ----
struct FaceEditRow {
  std::string label;  // "+NB +LL"
  mesh::Vertices after;
  std::vector<int> measurements;
  std::vector<double> requested, achieved;  // on the edited face
};
struct RandomFace {
  mesh::Vertices face;             // drawn from the model and blended
  std::vector<FaceEditRow> edits;  // increasing, then decreasing
};
// `count` faces with every selected weight drawn from N(0, its variance) (seeded), each edited by the local
// edit: two measurements drawn from the selected union, both increased by 1 sd, then both decreased by 1 sd
// (clamped to the train range).
std::vector<RandomFace> random_face_edits(const Context& context, unsigned seed, int count = 4);

}  // namespace partface::experiments
