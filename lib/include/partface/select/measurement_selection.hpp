#pragma once
// Measurement selection (§6.2, lib/README.md §8), per part and cohort: greedy forward from the intercept-only
// mapping. For each candidate, fit M_d with the set plus the candidate, predict part d of every train and
// validation face from its measurements, and take D_GE per face after a rigid alignment of the part (no
// blending). D_GE(candidate) = mean over faces; D_NI = share of faces whose error dropped against the current
// set. quality = norm(D_NI) + 1 - norm(D_GE) (min-max over candidates). Stop when the best candidate raises
// the mean D_GE and its D_NI is below 50%. Constant measurements are never candidates.
// Held out (options.folds = k): the train faces are dealt into k folds (seeded); each fold's faces are
// predicted by the mapping fitted on the other folds, so D_GE and D_NI are taken over train faces the
// mapping did not see, and the validation faces take no part in the choice. The formula and the stop rule
// are the same. In-sample, adding a predictor never raises the train error, so the rule rarely fires.
#include <cstdint>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"
#include "partface/model/morphable_model.hpp"
#include "partface/regression/regression.hpp"

namespace partface::select {

struct PartPredictionData {
  Eigen::VectorXd mean;                   // 3c: the part's core vertices (labelled with it) in the PCA mean
  Eigen::MatrixXd basis;                  // 3c by k: the same rows of its first k eigenvectors
  Eigen::MatrixXd B_train;                // k by #train: the train faces' weights
  Eigen::MatrixXd Z_train, Z_validation;  // #measurements by #faces, z-scores
  std::vector<mesh::Vertices> truth;      // train then validation faces' core vertices (c by 3 each)
  // c: each core vertex's weight in the part's error (model::error_weights there), or empty (1 each).
  Eigen::VectorXd weights;
  // Filled by prepare(), for the error loop: mean and basis with the coordinates split (the c x's, then the
  // y's, then the z's; 3c and 3c by k) and each truth centred (c by 3; about its weighted centroid).
  Eigen::VectorXd mean_xyz;
  Eigen::MatrixXd basis_xyz;
  std::vector<mesh::Vertices> truth_centred;
  double total_weight = 0;  // the weights' sum (c without weights)
  // Per face, k by 9: row j holds sum_v w_v basis_j(v) q_v^T (column-major 3 x 3), q the centred truth.
  std::vector<Eigen::MatrixXd> basis_moments;
  void prepare();
  std::vector<char> constant;  // #measurements: constant on the train faces
};

using model::MeasurementSelection;  // the model's record of it (model/morphable_model.hpp)
using model::MeasurementStep;

struct MeasurementSelectionOptions {
  int threads = 2;
  // Evaluate a candidate as a rank-one update of the current set's reconstructions (the same least-squares
  // fit; false: refit and reconstruct every candidate, the reference path the tests compare against).
  bool incremental = true;
  // 0: in-sample, the paper's (fit on the train faces, evaluate train and validation faces); k >= 2: k-fold
  // over the train faces (at most one fold per train face).
  int folds = 0;
  std::uint64_t seed = 1;  // the fold assignment
};

MeasurementSelection select_measurements(const PartPredictionData& data,
                                         const MeasurementSelectionOptions& options = {});

// Per-face errors (mm, train then validation) of the mapping with `measurements`.
std::vector<double> prediction_errors(const PartPredictionData& data, const std::vector<int>& measurements);

// Per train face (mm, in train order): the error of its prediction by the mapping with `measurements`
// fitted on the other folds (the fold assignment of select_measurements with the same folds and seed).
std::vector<double> held_out_errors(const PartPredictionData& data, const std::vector<int>& measurements,
                                    int folds, std::uint64_t seed = 1);

}  // namespace partface::select
