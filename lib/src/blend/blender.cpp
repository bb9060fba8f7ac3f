#include "partface/blend/blender.hpp"

#include <Eigen/SparseCholesky>

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::blend {

struct Blender::Factor {
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>> llt;  // of -L_II (symmetric positive definite)
};

Blender::Blender(const mesh::Mesh& reference, const parts::PartMask& mask)
    : mask_(mask), factor_(std::make_unique<Factor>()) {
  if (reference.num_vertices() != mask.vertex_count)
    throw Error("blender: mask and reference mesh differ in size");
  const mesh::Triangles T = mesh::triangulate(reference.F, reference.V);
  laplacian_ = mesh::cotangent_laplacian(reference.V, T);
  const auto& L = laplacian_.L;
  inner_ = mask.zones.blend_region;
  boundary_ = mask.zones.fixed_zone;
  const int n = reference.num_vertices();
  std::vector<int> inner_row(static_cast<std::size_t>(n), -1), boundary_col(static_cast<std::size_t>(n), -1);
  for (std::size_t k = 0; k < inner_.size(); ++k) inner_row[inner_[k]] = static_cast<int>(k);
  for (std::size_t k = 0; k < boundary_.size(); ++k) boundary_col[boundary_[k]] = static_cast<int>(k);

  std::vector<Eigen::Triplet<double>> tii, tib;
  std::array<std::vector<Eigen::Triplet<double>>, parts::kNumParts> twl;
  const auto& W = mask.zones.weights;
  for (int col = 0; col < L.outerSize(); ++col) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(L, col); it; ++it) {
      const int i = static_cast<int>(it.row()), j = static_cast<int>(it.col());
      const int ri = inner_row[i];
      if (ri < 0) continue;
      if (inner_row[j] >= 0) {
        tii.emplace_back(ri, inner_row[j], -it.value());
      } else if (boundary_col[j] >= 0) {
        tib.emplace_back(ri, boundary_col[j], it.value());
      } else {
        // The Laplacian of an inner vertex reaches only inner and fixed-zone vertices by construction.
        throw Error("blender: vertex " + std::to_string(j) +
                    " next to the blend region is not in the fixed zone");
      }
      for (int d = 0; d < parts::kNumParts; ++d)
        if (W(i, d) > 0) twl[d].emplace_back(ri, j, W(i, d) * it.value());
    }
  }
  const auto ni = static_cast<Eigen::Index>(inner_.size());
  Eigen::SparseMatrix<double> A(ni, ni);
  A.setFromTriplets(tii.begin(), tii.end());
  L_IB_.resize(ni, static_cast<Eigen::Index>(boundary_.size()));
  L_IB_.setFromTriplets(tib.begin(), tib.end());
  for (int d = 0; d < parts::kNumParts; ++d) {
    WL_[d].resize(ni, n);
    WL_[d].setFromTriplets(twl[d].begin(), twl[d].end());
    for (int v : mask.zones.members[d])
      if (inner_row[v] >= 0) core_rows_[d].push_back(inner_row[v]);
  }
  factor_->llt.compute(A);
  if (factor_->llt.info() != Eigen::Success) {
    throw Error(
        "blender: the Dirichlet Laplacian of the blend region is not positive definite (degenerate mesh?)");
  }
}

Blender::~Blender() = default;
Blender::Blender(Blender&&) noexcept = default;
Blender& Blender::operator=(Blender&&) noexcept = default;

Eigen::MatrixXd Blender::solve_inner(const Eigen::MatrixXd& rhs) const {
  Eigen::MatrixXd y = factor_->llt.solve(-rhs);
  if (factor_->llt.info() != Eigen::Success) throw Error("blender: sparse solve failed");
  return y;
}

RotationIterations iterate_rotations(const BlendOptions& opt,
                                     const std::function<void(int, const Rotations&)>& solve,
                                     const std::function<Rotations(const Rotations&)>& refit) {
  RotationIterations f;
  for (auto& R : f.latest) R.setIdentity();
  f.solve = f.latest;
  const int budget = std::max(1, opt.rotations ? opt.max_iterations : 1);
  for (int it = 0; it < budget; ++it) {
    f.solve = f.latest;  // this iteration's solve uses the current rotations
    solve(it, f.solve);
    BlendIteration info;
    if (opt.rotations) {
      const Rotations next = refit(f.solve);
      double change = 0;
      for (int d = 0; d < parts::kNumBlendParts; ++d)
        change += (next[d] - f.solve[d]).norm() / parts::kNumBlendParts;
      f.latest = next;
      info.rotation_change = change;
    }
    f.iterations.push_back(info);
    if (!opt.rotations || info.rotation_change < opt.tolerance) {
      f.converged = true;
      break;
    }
  }
  return f;
}

BlendResult Blender::blend(const model::PartPositions& X, const BlendOptions& opt,
                           const OnIteration& on_iteration) const {
  const int mask_id = static_cast<int>(parts::Part::mask);
  const Eigen::Index n = X[mask_id].rows();
  for (const auto& x : X)
    if (x.rows() != n) throw Error("blend: every part reconstruction must have #V rows");
  // Per part: w_d ∘ (L X_d) on the inner rows; the boundary term from the mask reconstruction.
  std::array<Eigen::MatrixXd, parts::kNumParts> delta;
  for (int d = 0; d < parts::kNumParts; ++d) delta[d] = WL_[d] * X[d];
  const Eigen::MatrixXd boundary_term = L_IB_ * mesh::gather(X[mask_id], boundary_);

  BlendResult r;
  r.V = X[mask_id];
  const RotationIterations fit = iterate_rotations(
      opt,
      [&](int it, const Rotations& R) {
        Eigen::MatrixXd target = -boundary_term;
        for (int d = 0; d < parts::kNumParts; ++d) target += delta[d] * R[d].transpose();
        const Eigen::MatrixXd VI = solve_inner(target);
        for (std::size_t k = 0; k < inner_.size(); ++k)
          r.V.row(inner_[k]) = VI.row(static_cast<Eigen::Index>(k));
        if (on_iteration) on_iteration(it, r.V);
      },
      [&](const Rotations& R) {
        Rotations next = R;
        for (int d = 0; d < parts::kNumBlendParts; ++d) {
          const auto& core = mask_.zones.members[d];
          next[d] = mesh::kabsch_rotation(mesh::gather(X[d], core), mesh::gather(r.V, core));
        }
        return next;
      });
  r.R = fit.latest;
  r.iterations = fit.iterations;
  r.converged = fit.converged;
  if (!r.V.allFinite()) throw Error("blend produced a non-finite vertex (check the part reconstructions)");
  return r;
}

BlendResult blend_parts(const mesh::Mesh& reference, const parts::PartMask& mask,
                        const model::PartPositions& X, const BlendOptions& options) {
  return Blender(reference, mask).blend(X, options);
}

}  // namespace partface::blend
