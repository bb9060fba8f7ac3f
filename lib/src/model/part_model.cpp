#include "partface/model/part_model.hpp"

#include <algorithm>

#include "partface/core/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/topology.hpp"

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
  for (int d = 0; d < parts::kNumParts; ++d)
    out[d] = b[d].head(std::min<Eigen::Index>(counts[d], b[d].size()));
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
    : mask_(model.mask), num_vertices_(model.reference.num_vertices()), inner_(blender.inner()) {
  const int mask_id = static_cast<int>(parts::Part::mask);
  const auto& inner = blender.inner();
  const auto ni = static_cast<Eigen::Index>(inner.size());
  const Eigen::Index n = model.reference.V.rows();

  // Connected components of the blend region: the Dirichlet solve decouples across them.
  const auto adj = mesh::vertex_adjacency(model.reference.F, static_cast<int>(n));
  std::vector<char> in_omega(static_cast<std::size_t>(n), 0);
  for (int v : inner) in_omega[v] = 1;
  std::vector<int> component_of_row(inner.size(), -1);
  {
    const auto comps = mesh::connected_components(adj, in_omega);
    std::vector<int> comp_of(static_cast<std::size_t>(n), -1);
    for (std::size_t c = 0; c < comps.size(); ++c)
      for (int v : comps[c]) comp_of[v] = static_cast<int>(c);
    for (std::size_t k = 0; k < inner.size(); ++k) component_of_row[k] = comp_of[inner[k]];
  }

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
    // The components this part's target touches.
    std::vector<char> touched(inner.size() + 1, 0);
    for (Eigen::Index k = 0; k < ni; ++k)
      if (rhs.row(k).squaredNorm() > 0) touched[component_of_row[static_cast<std::size_t>(k)]] = 1;
    for (std::size_t k = 0; k < inner.size(); ++k)
      if (touched[component_of_row[k]]) rows_[d].push_back(static_cast<int>(k));
    const Eigen::MatrixXd sol = blender.solve_inner(rhs);
    const auto nr = static_cast<Eigen::Index>(rows_[d].size());
    G_[d].resize(nr * 3, 1 + max_[d]);
    for (int j = 0; j <= max_[d]; ++j) {
      Eigen::MatrixXd block(nr, 3);
      for (Eigen::Index k = 0; k < nr; ++k) block.row(k) = sol.block(rows_[d][k], 3 * j, 1, 3);
      G_[d].col(j) = Eigen::Map<const Eigen::VectorXd>(block.data(), nr * 3);
    }
    if (d < parts::kNumBlendParts) {
      auto core = pca::restrict_rows(P, model.mask.zones.members[d], max_[d]);
      core_mean_[d] = std::move(core.mean);
      core_basis_[d] = std::move(core.basis);
    }
  }
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    for (int e = 0; e < parts::kNumParts; ++e) {
      const auto& core = blender.core_inner_rows(d);
      const auto& rows = rows_[e];
      std::vector<int> pos;
      for (int r : core) {
        const auto it = std::lower_bound(rows.begin(), rows.end(), r);
        if (it == rows.end() || *it != r) break;
        pos.push_back(static_cast<int>(it - rows.begin()));
      }
      if (pos.size() == core.size()) core_in_[d][e] = std::move(pos);
    }
  }
  for (Eigen::Index v = 0; v < n; ++v)
    if (!in_omega[v]) outside_.push_back(static_cast<int>(v));
  const auto& M = model.parts[mask_id];
  auto out = pca::restrict_rows(M, outside_, M.num_components());
  outside_mean_ = std::move(out.mean);
  outside_basis_ = std::move(out.basis);
}

Eigen::MatrixXd FastBlender::response(int d, const Eigen::VectorXd& b) const {
  if (b.size() > max_[d])
    throw Error("fast blend: part " + parts::part_names()[d] + " has responses for " +
                std::to_string(max_[d]) + " eigenvectors, asked for " + std::to_string(b.size()));
  Eigen::VectorXd flat = G_[d].col(0);
  if (b.size() > 0) flat.noalias() += G_[d].middleCols(1, b.size()) * b;
  return Eigen::Map<const Eigen::MatrixXd>(flat.data(), static_cast<Eigen::Index>(rows_[d].size()), 3);
}

void FastBlender::add_component(int d, int j, double w, Eigen::MatrixXd& H) const {
  H += w * Eigen::Map<const Eigen::MatrixXd>(G_[d].col(1 + j).data(),
                                             static_cast<Eigen::Index>(rows_[d].size()), 3);
}

blend::BlendResult FastBlender::blend(const PartWeights& b, const blend::BlendOptions& options,
                                      const blend::OnIteration& on_iteration) const {
  std::array<Eigen::MatrixXd, parts::kNumParts> H;
  std::array<const Eigen::MatrixXd*, parts::kNumParts> ptr;
  for (int d = 0; d < parts::kNumParts; ++d) {
    H[d] = response(d, b[d]);
    ptr[d] = &H[d];
  }
  return blend_responses(ptr, b, options, on_iteration);
}

mesh::Vertices FastBlender::assemble(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                     const std::array<Eigen::Matrix3d, parts::kNumParts>& R,
                                     const PartWeights& b) const {
  const int mask_id = static_cast<int>(parts::Part::mask);
  const auto& inner = inner_;
  Eigen::MatrixXd VI = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(inner.size()), 3);
  for (int d = 0; d < parts::kNumParts; ++d) {
    const Eigen::MatrixXd Hr = d == mask_id ? *H[d] : Eigen::MatrixXd(*H[d] * R[d].transpose());
    const auto& rows = rows_[d];
    for (std::size_t k = 0; k < rows.size(); ++k) VI.row(rows[k]) += Hr.row(static_cast<Eigen::Index>(k));
  }
  mesh::Vertices V(num_vertices_, 3);
  for (std::size_t k = 0; k < inner.size(); ++k) V.row(inner[k]) = VI.row(static_cast<Eigen::Index>(k));
  Eigen::VectorXd out = outside_mean_;
  if (b[mask_id].size() > 0) out.noalias() += outside_basis_.leftCols(b[mask_id].size()) * b[mask_id];
  for (std::size_t k = 0; k < outside_.size(); ++k)
    V.row(outside_[k]) = out.segment<3>(3 * static_cast<Eigen::Index>(k)).transpose();
  return V;
}

blend::BlendResult FastBlender::blend_responses(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                                const PartWeights& b, const blend::BlendOptions& opt,
                                                const blend::OnIteration& on_iteration) const {
  // C[d][e] = sum over part d's core of (x_i - x̄)(h_e,i - h̄_e)^T: then the cross-covariance of X_d's core
  // with V' for rotations R is sum_e C[d][e] R_e^T, with no V' assembled.
  std::array<std::array<Eigen::Matrix3d, parts::kNumParts>, parts::kNumBlendParts> C;
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    Eigen::VectorXd xc = core_mean_[d];
    if (b[d].size() > 0) xc.noalias() += core_basis_[d].leftCols(b[d].size()) * b[d];
    mesh::Vertices P = mesh::unflatten(xc);
    P.rowwise() -= P.colwise().mean();
    for (int e = 0; e < parts::kNumParts; ++e) {
      const auto& pos = core_in_[d][e];
      if (pos.empty()) {
        C[d][e].setZero();
        continue;
      }
      mesh::Vertices Q(static_cast<Eigen::Index>(pos.size()), 3);
      for (std::size_t k = 0; k < pos.size(); ++k) Q.row(static_cast<Eigen::Index>(k)) = H[e]->row(pos[k]);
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
        next[d] = mesh::rotation_from_covariance(cov);
        change += (next[d] - used[d]).norm() / parts::kNumBlendParts;
      }
      r.R = next;
      info.rotation_change = change;
    }
    if (on_iteration) on_iteration(it, assemble(H, used, b));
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
