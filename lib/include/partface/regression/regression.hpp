#pragma once
// The regression pieces under the anthropometric mapping (§6.1, Eq. 6-9, lib/README.md §7), which both the
// measurement selection (select/) and the mapping (mapping/) fit: the measurements' standardisation, the
// linear map from measurements to part weights and its fit, pseudo-inverses, and the Pearson correlations
// of correlated edits (§6.3, Eq. 11).
#include <Eigen/Core>
#include <vector>

namespace partface::regression {

// Per-measurement standardisation from the train faces: z = (f - mean) / sd. A constant measurement
// (sd below 1e-12 of its magnitude) gets sd = 1 and is flagged: it carries no information.
struct Standardizer {
  Eigen::VectorXd mean, sd;    // #measurements
  std::vector<char> constant;  // #measurements
  Eigen::VectorXd min, max;    // train range (for range checks and % of range)

  Eigen::MatrixXd apply(const Eigen::MatrixXd& F) const;  // #measurements by #faces -> z-scores
};
Standardizer fit_standardizer(const Eigen::MatrixXd& F_train);

// M_d = B_d F_d^+ with F_d = [z_S; 1] (|S| + 1 by #faces), B_d = weights (k by #faces): k by (|S| + 1).
struct PartMapping {
  std::vector<int> measurements;  // S, indices into the measurement table
  Eigen::MatrixXd M;
  int rank = 0;  // of [z_S; 1] over the train faces; below |S| + 1 the measurements are collinear

  // b = M [z_S; 1] (Eq. 6) from a full z vector (#measurements).
  Eigen::VectorXd predict(const Eigen::VectorXd& z) const;
  // Δb = M [Δz_S; 0] (Eq. 9).
  Eigen::VectorXd delta(const Eigen::VectorXd& dz) const;
  bool uses(int measurement) const;
};

// SVD pseudo-inverse with singular values below rcond * max dropped.
PartMapping fit_mapping(const Eigen::MatrixXd& Z, const Eigen::MatrixXd& B,
                        const std::vector<int>& measurements, double rcond = 1e-10);

Eigen::MatrixXd pseudo_inverse(const Eigen::MatrixXd& A, double rcond = 1e-10);
// The same for a symmetric matrix, through its eigen-decomposition (several times faster than the SVD).
Eigen::MatrixXd symmetric_pseudo_inverse(const Eigen::MatrixXd& A, double rcond = 1e-10);

// Pearson correlation of the rows of F (#measurements by #faces); constant rows correlate 0 with the rest.
Eigen::MatrixXd correlation(const Eigen::MatrixXd& F);

// Correlated edit in z-scores (lib/README.md §7): the measurements in `fixed` take dz_fixed (locks take 0),
// every other measurement moves by the Gaussian conditional mean Cor_UK Cor_KK^+ dz_K. Returns the full Δz.
Eigen::VectorXd correlated_delta(const Eigen::MatrixXd& cor, const std::vector<int>& fixed,
                                 const Eigen::VectorXd& dz_fixed);

}  // namespace partface::regression
