#include "partface/model/part_model.hpp"

#include <algorithm>

#include "partface/core/error.hpp"
#include "partface/pca/align.hpp"

namespace partface::model {

PartModel fit_part_model(const std::vector<mesh::Vertices>& train, const mesh::Mesh& reference,
                         const parts::PartMask& mask, const std::string& cohort) {
  PartModel m;
  m.cohort = cohort;
  m.reference = reference;
  m.mask = mask;
  m.train_count = static_cast<int>(train.size());
  for (int d = 0; d < parts::kNumParts; ++d) {
    m.parts[d] = pca::fit_pca(train, mask.zones.pca_domain[d]);
    m.selected[d] = m.parts[d].num_components();
    m.scores[d].resize(m.parts[d].num_components(), static_cast<Eigen::Index>(train.size()));
    for (std::size_t i = 0; i < train.size(); ++i)
      m.scores[d].col(static_cast<Eigen::Index>(i)) = pca::project(m.parts[d], train[i]);
  }
  return m;
}

PartWeights project_face(const PartModel& m, const mesh::Vertices& face) {
  PartWeights b;
  for (int d = 0; d < parts::kNumParts; ++d) b[d] = pca::project(m.parts[d], face);
  return b;
}

PartWeights truncate(const PartWeights& b, const std::array<int, parts::kNumParts>& counts) {
  PartWeights out;
  for (int d = 0; d < parts::kNumParts; ++d) out[d] = b[d].head(std::min<Eigen::Index>(counts[d], b[d].size()));
  return out;
}

blend::PartPositions part_positions(const PartModel& m, const PartWeights& b) {
  blend::PartPositions X;
  for (int d = 0; d < parts::kNumParts; ++d) {
    X[d] = m.reference.V;
    pca::scatter(m.parts[d], pca::reconstruct(m.parts[d], b[d]), X[d]);
  }
  return X;
}

// ---- FastBlender ----

FastBlender::FastBlender(const PartModel& model, const blend::Blender& blender,
                         const std::array<int, parts::kNumParts>& max_components)
    : model_(model), blender_(blender) {
  const int mask_id = static_cast<int>(parts::Part::mask);
  const auto ni = static_cast<Eigen::Index>(blender.inner().size());
  const Eigen::Index n = model.reference.V.rows();
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto& P = model.parts[d];
    max_[d] = std::clamp(max_components[d], 0, P.num_components());
    // Right-hand sides: the part's mean and each eigenvector as full #V x 3 fields (zero off the domain;
    // w_d ∘ L reads only the domain), stacked as #inner x (3 * (1 + k)).
    Eigen::MatrixXd rhs(ni, 3 * (1 + max_[d]));
    for (int j = -1; j < max_[d]; ++j) {
      const Eigen::VectorXd flat = j < 0 ? P.mean : Eigen::VectorXd(P.basis.col(j));
      mesh::Vertices field = mesh::Vertices::Zero(n, 3);
      pca::scatter(P, mesh::unflatten(flat), field);
      Eigen::MatrixXd t = blender.weighted_laplacian(d) * field;
      if (d == mask_id) t -= blender.inner_boundary() * mesh::gather(field, blender.boundary());
      rhs.middleCols(3 * (j + 1), 3) = t;
    }
    const Eigen::MatrixXd sol = blender.solve_inner(rhs);
    G_[d].resize(ni * 3, 1 + max_[d]);
    for (int j = 0; j <= max_[d]; ++j) {
      G_[d].col(j) = Eigen::Map<const Eigen::VectorXd>(sol.middleCols(3 * j, 3).data(), ni * 3);
    }
    // Core vertices (beta_d = 1) of the part, as rows of its PCA domain.
    std::vector<int> pos;
    const auto& core = model.mask.zones.members[d];
    for (int v : core) {
      const auto it = std::lower_bound(P.domain.begin(), P.domain.end(), v);
      pos.push_back(static_cast<int>(it - P.domain.begin()));
    }
    core_mean_[d].resize(static_cast<Eigen::Index>(pos.size()) * 3);
    core_basis_[d].resize(static_cast<Eigen::Index>(pos.size()) * 3, max_[d]);
    for (std::size_t k = 0; k < pos.size(); ++k) {
      const auto r = static_cast<Eigen::Index>(k) * 3, s = static_cast<Eigen::Index>(pos[k]) * 3;
      core_mean_[d].segment<3>(r) = P.mean.segment<3>(s);
      core_basis_[d].middleRows(r, 3) = P.basis.block(s, 0, 3, max_[d]);
    }
  }
}

Eigen::MatrixXd FastBlender::response(int d, const Eigen::VectorXd& b) const {
  if (b.size() > max_[d]) throw Error("fast blend: part " + parts::part_names()[d] + " has responses for " +
                                      std::to_string(max_[d]) + " eigenvectors, asked for " + std::to_string(b.size()));
  Eigen::VectorXd flat = G_[d].col(0);
  if (b.size() > 0) flat.noalias() += G_[d].middleCols(1, b.size()) * b;
  const auto ni = static_cast<Eigen::Index>(blender_.inner().size());
  return Eigen::Map<const Eigen::MatrixXd>(flat.data(), ni, 3);
}

void FastBlender::add_component(int d, int j, double w, Eigen::MatrixXd& H) const {
  const auto ni = static_cast<Eigen::Index>(blender_.inner().size());
  H += w * Eigen::Map<const Eigen::MatrixXd>(G_[d].col(1 + j).data(), ni, 3);
}

blend::BlendResult FastBlender::blend(const PartWeights& b, const blend::BlendOptions& options,
                                      const mesh::Vertices* gt) const {
  std::array<Eigen::MatrixXd, parts::kNumParts> H;
  std::array<const Eigen::MatrixXd*, parts::kNumParts> ptr;
  for (int d = 0; d < parts::kNumParts; ++d) {
    H[d] = response(d, b[d]);
    ptr[d] = &H[d];
  }
  return blend_responses(ptr, b, options, gt);
}

mesh::Vertices FastBlender::assemble(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                     const std::array<Eigen::Matrix3d, parts::kNumParts>& R,
                                     const PartWeights& b) const {
  const int mask_id = static_cast<int>(parts::Part::mask);
  const auto& M = model_.parts[mask_id];
  mesh::Vertices V = model_.reference.V;
  pca::scatter(M, pca::reconstruct(M, b[mask_id]), V);
  Eigen::MatrixXd VI = *H[mask_id];
  for (int d = 0; d < parts::kNumBlendParts; ++d) VI.noalias() += *H[d] * R[d].transpose();
  const auto& inner = blender_.inner();
  for (std::size_t k = 0; k < inner.size(); ++k) V.row(inner[k]) = VI.row(static_cast<Eigen::Index>(k));
  return V;
}

blend::BlendResult FastBlender::blend_responses(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                                const PartWeights& b, const blend::BlendOptions& opt,
                                                const mesh::Vertices* gt) const {
  // C[d][e] = sum over part d's core of (x_i - x̄)(h_e,i - h̄_e)^T: then the cross-covariance of X_d's core
  // with V' for rotations R is sum_e C[d][e] R_e^T, with no V' assembled.
  std::array<std::array<Eigen::Matrix3d, parts::kNumParts>, parts::kNumBlendParts> C;
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    const auto& rows = blender_.core_inner_rows(d);
    Eigen::VectorXd xc = core_mean_[d];
    if (b[d].size() > 0) xc.noalias() += core_basis_[d].leftCols(b[d].size()) * b[d];
    mesh::Vertices P = mesh::unflatten(xc);
    P.rowwise() -= P.colwise().mean();
    for (int e = 0; e < parts::kNumParts; ++e) {
      mesh::Vertices Q(static_cast<Eigen::Index>(rows.size()), 3);
      for (std::size_t k = 0; k < rows.size(); ++k) Q.row(static_cast<Eigen::Index>(k)) = H[e]->row(rows[k]);
      C[d][e] = P.transpose() * (Q.rowwise() - Q.colwise().mean());
    }
  }
  blend::BlendResult r;
  for (auto& R : r.R) R.setIdentity();
  const int budget = std::max(1, opt.rotations ? opt.max_iterations : 1);
  std::array<Eigen::Matrix3d, parts::kNumParts> used = r.R;
  for (int it = 0; it < budget; ++it) {
    used = r.R;  // this iteration's solve uses the current rotations
    blend::BlendIteration info;
    if (opt.rotations) {
      double change = 0;
      std::array<Eigen::Matrix3d, parts::kNumParts> next = r.R;
      for (int d = 0; d < parts::kNumBlendParts; ++d) {
        Eigen::Matrix3d cov = C[d][static_cast<int>(parts::Part::mask)];
        for (int e = 0; e < parts::kNumBlendParts; ++e) cov += C[d][e] * used[e].transpose();
        next[d] = pca::rotation_from_covariance(cov);
        change += (next[d] - used[d]).norm() / parts::kNumBlendParts;
      }
      r.R = next;
      info.rotation_change = change;
    }
    if (gt) info.dge = geometric_error(assemble(H, used, b), *gt, model_.mask).dge;
    r.iterations.push_back(info);
    if (!opt.rotations || info.rotation_change < opt.tolerance) {
      r.converged = true;
      break;
    }
  }
  r.V = assemble(H, used, b);
  if (!r.V.allFinite()) throw Error("blend produced a non-finite vertex (check the part weights)");
  return r;
}

}  // namespace partface::model
