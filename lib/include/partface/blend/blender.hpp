#pragma once
// Laplacian blending of part reconstructions (Eq. 5, lib/README.md §5).
//
// For each vertex i of the blend region Omega ("inner"), the target Laplacian is
//   sum_d w_{i,d} R_d (L X_d)_i        (w = beta normalised per vertex; R_mask = I)
// and V'_I solves L_II V_I = target - L_IB V_B with the fixed zone B at the mask reconstruction. Every
// vertex outside Omega keeps the mask reconstruction. Rotations R_d alternate with the solve as in ARAP:
// R_d = Kabsch rotation of X_d's core (beta_d = 1) onto V'; stop when the mean over the four parts of
// ||R_d(k) - R_d(k-1)||_F < tolerance, or after max_iterations solves; V' of the last solve is returned.
#include <Eigen/Sparse>
#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "partface/mesh/laplacian.hpp"
#include "partface/model/morphable_model.hpp"
#include "partface/model/part_model.hpp"
#include "partface/parts/mask.hpp"

namespace partface::blend {

using model::BlendOptions;  // the model's blend settings (model/morphable_model.hpp)

struct BlendIteration {
  double rotation_change = 0;  // mean over the four parts of ||R_d(k) - R_d(k-1)||_F
};

// Called after each iteration's solve with the iteration index (0-based) and the blended face (#V by 3) of
// that iteration, for example to follow D_GE to a ground truth (Fig. 5).
using OnIteration = std::function<void(int iteration, const mesh::Vertices& V)>;

using Rotations = std::array<Eigen::Matrix3d, parts::kNumParts>;  // R_d per part (R_mask = I)

struct BlendResult {
  mesh::Vertices V;  // #V by 3
  std::vector<BlendIteration> iterations;
  Rotations R;
  bool converged = false;  // the stop rule fired before the iteration budget ran out
};

// The rotation iterations of every blend, and their stop rule: iteration k solves with the current
// rotations (solve(k, R)); with options.rotations the four blended parts' rotations are then refitted
// (refit(R) returns them all, the mask's left at I), and the iterations stop once the mean over the four
// of ||R_d(k) - R_d(k-1)||_F falls below options.tolerance, or after max_iterations solves.
struct RotationIterations {
  Rotations solve;   // the rotations of the last solve
  Rotations latest;  // refitted after it (I without rotations)
  std::vector<BlendIteration> iterations;
  bool converged = false;  // the stop rule fired before the budget ran out
};
RotationIterations iterate_rotations(const BlendOptions& options,
                                     const std::function<void(int iteration, const Rotations& R)>& solve,
                                     const std::function<Rotations(const Rotations& R)>& refit);

// Precompute once per topology and mask, blend many: builds the cotangent Laplacian of `reference`
// (quads split along their shorter diagonal on it) and factors -L_II (sparse Cholesky).
class Blender {
 public:
  Blender(const mesh::Mesh& reference, const parts::PartMask& mask);
  ~Blender();
  Blender(Blender&&) noexcept;
  Blender& operator=(Blender&&) noexcept;

  BlendResult blend(const model::PartPositions& X, const BlendOptions& options = {},
                    const OnIteration& on_iteration = {}) const;

  // Solves L_II Y = rhs for #inner by c right-hand sides (throws if the solve fails).
  Eigen::MatrixXd solve_inner(const Eigen::MatrixXd& rhs) const;

  const Eigen::SparseMatrix<double>& laplacian() const { return laplacian_.L; }
  int clamped_weights() const { return laplacian_.clamped; }
  const std::vector<int>& inner() const { return inner_; }
  const std::vector<int>& boundary() const { return boundary_; }
  const parts::PartMask& mask() const { return mask_; }
  // L_IB (#inner by #boundary) and, per part, w_d on the inner rows times the rows of L (#inner by #V).
  const Eigen::SparseMatrix<double>& inner_boundary() const { return L_IB_; }
  const Eigen::SparseMatrix<double>& weighted_laplacian(int d) const { return WL_[d]; }
  // Positions of each part's core vertices (beta = 1) in `inner()` order, for the rotation fits.
  const std::vector<int>& core_inner_rows(int d) const { return core_rows_[d]; }

 private:
  parts::PartMask mask_;
  mesh::Laplacian laplacian_;
  std::vector<int> inner_, boundary_;
  Eigen::SparseMatrix<double> L_IB_;
  std::array<Eigen::SparseMatrix<double>, parts::kNumParts> WL_;
  std::array<std::vector<int>, parts::kNumParts> core_rows_;
  struct Factor;
  std::unique_ptr<Factor> factor_;
};

// One-shot: build a Blender and blend once.
BlendResult blend_parts(const mesh::Mesh& reference, const parts::PartMask& mask,
                        const model::PartPositions& X, const BlendOptions& options = {});

}  // namespace partface::blend
