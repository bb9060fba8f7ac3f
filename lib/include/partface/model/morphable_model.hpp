#pragma once
// The part-based morphable model as one value: the per-part PCA model (parts, mask, reference and each
// part's selected eigenvector count), the eigenvector selection as it ran, the blend settings and the
// anthropometric mapping. `partface build` makes it, a model file holds it (model_file.hpp: one reader, one
// writer), every later command reads it. The algorithms that make and use its pieces live in the areas above
// (blend, select, mapping); the data is here, so that the model is one type of one area.
#include <array>
#include <string>
#include <vector>

#include "partface/measure/landmarks.hpp"
#include "partface/model/part_model.hpp"
#include "partface/regression/regression.hpp"

namespace partface::model {

// The Laplacian blend's iteration (§5; blend::Blender runs it).
struct BlendOptions {
  int max_iterations = 6;
  double tolerance = 0.01;
  bool rotations = true;  // false: a single solve with R_d = I
};

// One step of the eigenvector selection (§4; select::select_eigenvectors).
struct SelectionStep {
  int step = 0;      // 0 = the start (no eigenvector)
  int part = -1;     // part that got an eigenvector at this step (-1 at step 0)
  double error = 0;  // global error after the step, mm
  double train_median = 0, validation_median = 0;
  std::array<double, parts::kNumParts> part_error{};  // mean over all faces of each part's error, mm
  std::array<int, parts::kNumParts> counts{};
};

// The eigenvector selection as it ran; the counts it chose are PartModel::selected (stored once).
struct SelectionRecord {
  std::vector<SelectionStep> steps;  // empty when the model was saved without one
  std::string stop_reason;  // "threshold", "no candidate lowers the error", "step budget", "all eigenvectors"
};

// One step of a part's measurement selection (§6.2; select::select_measurements).
struct MeasurementStep {
  int step = 0;
  int measurement = -1;  // -1: the start (intercept only)
  double mean_dge = 0;   // mean over train and validation faces (held out: over the train faces), mm
  double dni = 0;        // share of faces that improved (0-1)
  double quality = 0;
};

struct MeasurementSelection {
  std::vector<int> selected;
  std::vector<MeasurementStep> trajectory;
  std::string stop_reason;
};

// The anthropometric layer (§6; mapping/anthropometry.hpp fits and uses it): measurement standardisation,
// correlations, per-part selected measurement sets and mapping matrices.
struct AnthropometricModel {
  measure::Landmarks landmarks;
  regression::Standardizer standardizer;  // over the train faces
  Eigen::MatrixXd correlation;            // #measurements square, Pearson over the train faces
  std::array<regression::PartMapping, parts::kNumParts> parts;  // selected set and M_d per part
  std::array<MeasurementSelection, parts::kNumParts> selection;

  bool empty() const { return correlation.size() == 0; }
};

struct MorphableModel {
  PartModel model;
  SelectionRecord selection;
  BlendOptions blend;
  AnthropometricModel anthropometry;  // empty when not built
  std::string written_by;  // "partface VERSION" that wrote the file (set on load; "" for files before 0.1)
};

}  // namespace partface::model
