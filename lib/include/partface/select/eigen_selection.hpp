#pragma once
// Incremental eigenvector selection (§4, lib/README.md §4): from 0 eigenvectors per part, each step tries
// adding each part's next eigenvector, evaluates the global error (median D_GE over train + median over
// validation, halved) with blending, and picks a part by seeded sampling with probability proportional to the
// error decrease. Stops at the threshold, when no candidate lowers the error, or at the step budget.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/blend/fast_blender.hpp"
#include "partface/model/part_model.hpp"

namespace partface::select {

struct SelectionOptions {
  double threshold_mm = 1.0;
  int max_steps = 500;
  std::uint64_t seed = 1;
  int threads = 2;
  Reporter report;  // progress and notes (silent when empty)
  blend::BlendOptions blend;
  // Evaluate candidates with one FastBlender::Face per face (responses updated in place, the face assembled
  // in part order); false: a fast blend and geometric_error per candidate and face, the reference path.
  bool incremental = true;
  // D_GE's vertex weights (#V, model::error_weights): the template's vertex areas, or empty for the paper's
  // per-vertex means.
  Eigen::VectorXd vertex_weights;
  // The incremental path takes a part's D_GE at most at this many vertices (model::kMaxErrorPoints: a
  // grid quadrature of a larger part); <= 0 or the reference path: every vertex.
  int max_error_points = model::kMaxErrorPoints;
  // The incremental path calls this with each face's index (the train faces, then the validation faces) once
  // the face's state is built, from the thread that built it: that truth is not read after it, so a caller
  // may release it. The reference path reads the truths to the end and never calls it.
  std::function<void(int)> on_state_built;
  // The incremental path's face states (blend::FastBlender::BasicFace) in double or in float; automatic:
  // float when the states in double would take more than kDoubleStateLimit (the ICT template's 119 faces
  // take 60 MB, the 1.5 mm remesh's 154 faces 0.37 GB, its 1,019 faces 2.4 GB).
  enum class Precision { automatic, float64, float32 };
  Precision state_precision = Precision::automatic;
};
inline constexpr std::size_t kDoubleStateLimit = std::size_t(256) << 20;

using model::SelectionStep;

// The counts chosen (a model keeps them as PartModel::selected, its record the steps and the stop reason).
struct SelectionResult {
  std::array<int, parts::kNumParts> counts{};
  std::vector<SelectionStep> steps;
  std::string stop_reason;  // "threshold", "no candidate lowers the error", "step budget", "all eigenvectors"
};

// Faces: aligned to the model's frame; b: their full projections (model::project_face).
struct EvaluationSet {
  std::vector<const mesh::Vertices*> train_truth, validation_truth;
  std::vector<model::PartWeights> train_b, validation_b;
  // When the truths hold only the rows the face states read (blend::error_point_vertices, the incremental
  // path only): vertex v's row, -1 for those left out. Empty: every vertex, v's at v.
  std::vector<int> truth_rows;
};

SelectionResult select_eigenvectors(const blend::FastBlender& blender, const EvaluationSet& faces,
                                    const SelectionOptions& options);

// The global error and its two medians for fixed counts (used by selection and reports).
struct GlobalError {
  double error = 0, train_median = 0, validation_median = 0;
  std::array<double, parts::kNumParts> part_error{};
};
GlobalError global_error(const blend::FastBlender& blender, const EvaluationSet& faces,
                         const std::array<int, parts::kNumParts>& counts, const blend::BlendOptions& options,
                         int threads = 2, const Eigen::VectorXd& vertex_weights = {});

}  // namespace partface::select
