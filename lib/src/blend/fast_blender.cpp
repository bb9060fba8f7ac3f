#include "partface/blend/fast_blender.hpp"

#include <algorithm>
#include <atomic>
#include <mutex>
#include <type_traits>

#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/base/parallel.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/aligned_distance.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::blend {

using model::GeometricError;
using model::PartModel;
using model::PartWeights;

namespace {

// Adds R (h + w g) (or writes h + w g, `assign`) for a response's rows onto their positions in part order:
// each run maps contiguous rows onto contiguous positions, so these loops vectorise. h, g: #rows by 3
// column-major (g may be null; h double or float, widened as read); v: the #V by 3 face in part order.
template <typename Runs, typename H>
void add_response(const Runs& runs, Eigen::Index nr, const H* h, const double* g, double w,
                  const Eigen::Matrix3d& R, bool assign, mesh::Vertices& v) {
  using HArray = Eigen::Array<H, Eigen::Dynamic, 1>;
  double* out[3] = {v.col(0).data(), v.col(1).data(), v.col(2).data()};
  for (const auto& run : runs) {
    const auto hs = [&](int a) {
      return Eigen::Map<const HArray>(h + a * nr + run.row, run.length).template cast<double>();
    };
    const auto seg = [&](const double* base, int a) {
      return Eigen::Map<const Eigen::ArrayXd>(base + a * nr + run.row, run.length);
    };
    const auto dst = [&](int a) { return Eigen::Map<Eigen::ArrayXd>(out[a] + run.position, run.length); };
    if (assign && g) {
      for (int a = 0; a < 3; ++a) dst(a) = hs(a) + w * seg(g, a);
    } else if (assign) {
      for (int a = 0; a < 3; ++a) dst(a) = hs(a);
    } else if (g) {
      const Eigen::ArrayXd x = hs(0) + w * seg(g, 0), y = hs(1) + w * seg(g, 1), z = hs(2) + w * seg(g, 2);
      for (int a = 0; a < 3; ++a) dst(a) += R(a, 0) * x + R(a, 1) * y + R(a, 2) * z;
    } else {
      const auto x = hs(0), y = hs(1), z = hs(2);
      for (int a = 0; a < 3; ++a) dst(a) += R(a, 0) * x + R(a, 1) * y + R(a, 2) * z;
    }
  }
}

// sum_k p_k h_{pos[k]}^T (3 x 3): p the k-th centred core position, h the response row it sits at; the
// cross-covariance of the core with the response, with no centring of h (the p sum to 0). The core and the
// response are column-major c by 3 and nr by 3; q (weight wq) and g (weight wg) are optional columns added to
// them (a selection candidate's next eigenvector). One pass, no copies. p and h double or float (widened).
template <typename P, typename H>
Eigen::Matrix3d core_covariance(const P* p, const double* q, double wq, Eigen::Index nc,
                                const std::vector<int>& pos, const H* h, const double* g, double wg,
                                Eigen::Index nr) {
  double c00 = 0, c01 = 0, c02 = 0, c10 = 0, c11 = 0, c12 = 0, c20 = 0, c21 = 0, c22 = 0;
  for (Eigen::Index k = 0; k < nc; ++k) {
    double x = static_cast<double>(p[k]), y = static_cast<double>(p[nc + k]),
           z = static_cast<double>(p[2 * nc + k]);
    if (q) {
      x += wq * q[k];
      y += wq * q[nc + k];
      z += wq * q[2 * nc + k];
    }
    const int r = pos[static_cast<std::size_t>(k)];
    double u = static_cast<double>(h[r]), v = static_cast<double>(h[nr + r]),
           t = static_cast<double>(h[2 * nr + r]);
    if (g) {
      u += wg * g[r];
      v += wg * g[nr + r];
      t += wg * g[2 * nr + r];
    }
    c00 += x * u, c01 += x * v, c02 += x * t;
    c10 += y * u, c11 += y * v, c12 += y * t;
    c20 += z * u, c21 += z * v, c22 += z * t;
  }
  Eigen::Matrix3d C;
  C << c00, c01, c02, c10, c11, c12, c20, c21, c22;
  return C;
}

}  // namespace

// ---- FastBlender ----

PartOrder part_order(const mesh::Mesh& reference, const parts::PartMask& mask,
                     const std::vector<int>& inner) {
  PartOrder out;
  const Eigen::Index n = reference.V.rows();
  // Connected components of the blend region: the Dirichlet solve decouples across them.
  const auto adj = mesh::vertex_adjacency(reference.F, static_cast<int>(n));
  std::vector<char> in_omega(static_cast<std::size_t>(n), 0);
  for (int v : inner) in_omega[v] = 1;
  out.component_of_row.assign(inner.size(), -1);
  {
    const auto comps = mesh::connected_components(adj, in_omega);
    std::vector<int> comp_of(static_cast<std::size_t>(n), -1);
    for (std::size_t c = 0; c < comps.size(); ++c)
      for (int v : comps[c]) comp_of[v] = static_cast<int>(c);
    for (std::size_t k = 0; k < inner.size(); ++k) out.component_of_row[k] = comp_of[inner[k]];
  }
  std::vector<char> placed(static_cast<std::size_t>(n), 0);
  std::vector<int> inner_row(static_cast<std::size_t>(n), -1);
  for (std::size_t k = 0; k < inner.size(); ++k) inner_row[inner[k]] = static_cast<int>(k);
  bool partition = true;
  for (int d = 0; d < parts::kNumParts; ++d) {
    out.offset[d] = static_cast<int>(out.order.size());
    std::vector<std::array<int, 3>> keyed;  // (outside, component, row or vertex)
    for (int v : mask.zones.members[d]) {
      const int r = inner_row[v];
      keyed.push_back(r >= 0 ? std::array<int, 3>{0, out.component_of_row[static_cast<std::size_t>(r)], r}
                             : std::array<int, 3>{1, 0, v});
    }
    std::sort(keyed.begin(), keyed.end());
    for (const auto& k : keyed) {
      const int v = k[0] == 0 ? inner[k[2]] : k[2];
      if (placed[v]) partition = false;
      placed[v] = 1;
      out.order.push_back(v);
    }
  }
  out.offset[parts::kNumParts] = static_cast<int>(out.order.size());
  if (!partition || out.order.size() != static_cast<std::size_t>(n)) out.order.clear();
  return out;
}

FastBlender::FastBlender(const PartModel& model, const Blender& blender,
                         const std::array<int, parts::kNumParts>& max_components, Precision precision,
                         Eigen::Index bilinear_budget, Storage storage)
    : mask_(model.mask),
      num_vertices_(model.reference.num_vertices()),
      inner_(blender.inner()),
      precision_(precision),
      reference_(model.reference.V) {
  const int mask_id = static_cast<int>(parts::Part::mask);
  const auto& inner = blender.inner();
  const auto ni = static_cast<Eigen::Index>(inner.size());
  const Eigen::Index n = model.reference.V.rows();

  const PartOrder order = part_order(model.reference, model.mask, inner);
  const std::vector<int>& component_of_row = order.component_of_row;
  std::vector<int> position(static_cast<std::size_t>(n), -1);
  part_order_ = order.order;
  part_offset_ = order.offset;
  for (std::size_t k = 0; k < part_order_.size(); ++k) position[part_order_[k]] = static_cast<int>(k);
  std::vector<char> in_omega(static_cast<std::size_t>(n), 0);
  for (int v : inner) in_omega[v] = 1;

  // One part at a time, the mask first, its columns on two threads (one right-hand side in memory at a time:
  // on a dense template each is tens of MB).
  for (int i = 0; i < parts::kNumParts; ++i) {
    const int d = (i + mask_id) % parts::kNumParts;
    const auto& P = model.parts[d];
    max_[d] = std::clamp(max_components[d], 0, P.num_components());
    // Right-hand sides of fields [f0, f0 + nf), field 0 the part's mean and field j + 1 its eigenvector j,
    // each a full #V x 3 field (zero off the domain; w_d ∘ L reads only the domain): #inner by 3 nf.
    const auto rhs_fields = [&](int f0, int nf) {
      Eigen::MatrixXd rhs(ni, 3 * nf);
      for (int f = 0; f < nf; ++f) {
        const int j = f0 + f - 1;
        const Eigen::VectorXd flat = j < 0 ? P.mean : Eigen::VectorXd(P.basis.col(j));
        mesh::Vertices field = mesh::Vertices::Zero(n, 3);
        pca::scatter(P, mesh::unflatten(flat), field);
        Eigen::MatrixXd t = blender.weighted_laplacian(d) * field;
        if (d == mask_id) t -= blender.inner_boundary() * mesh::gather(field, blender.boundary());
        rhs.middleCols(3 * f, 3) = t;
      }
      return rhs;
    };
    // Marks the components a block of right-hand sides touches; true when one was not marked before.
    const auto mark_touched = [&](const Eigen::MatrixXd& rhs, std::vector<char>& touched) {
      bool fresh = false;
      for (Eigen::Index k = 0; k < ni; ++k) {
        char& t = touched[static_cast<std::size_t>(component_of_row[static_cast<std::size_t>(k)])];
        if (!t && rhs.row(k).squaredNorm() > 0) t = 1, fresh = true;
      }
      return fresh;
    };
    // Solved a few fields at a time, on two threads: each column's solve is independent of the others (the
    // same numbers as one solve of every column), and only a few fields' right-hand sides are in memory (on a
    // dense template all of them are tens of MB). The rows kept are those of the components the part's fields
    // touch: those the first fields touch, and again from the start should a later field touch another.
    // (At most eight fields a chunk, and at least two chunks: the editor's parts have a few fields each.)
    const int fields = 1 + max_[d], per_chunk = std::clamp((fields + 1) / 2, 1, 8),
              chunks = (fields + per_chunk - 1) / per_chunk;
    std::vector<char> touched(inner.size() + 1, 0);
    Eigen::MatrixXd first = rhs_fields(0, std::min(per_chunk, fields));  // chunk 0's, solved below
    mark_touched(first, touched);
    for (bool complete = false; !complete;) {
      rows_[d].clear();
      for (std::size_t k = 0; k < inner.size(); ++k)
        if (touched[static_cast<std::size_t>(component_of_row[k])]) rows_[d].push_back(static_cast<int>(k));
      if (!part_order_.empty()) {
        std::sort(rows_[d].begin(), rows_[d].end(),
                  [&](int a, int b) { return position[inner[a]] < position[inner[b]]; });
      }
      const auto nr = static_cast<Eigen::Index>(rows_[d].size());
      G_[d].resize(nr * 3, fields);
      std::vector<char> grown = touched;
      std::mutex grown_lock;
      complete = true;
      parallel_for(chunks, 2, [&](int chunk) {
        const int f0 = chunk * per_chunk, nf = std::min(per_chunk, fields - f0);
        const Eigen::MatrixXd rhs = chunk == 0 && first.size() ? std::move(first) : rhs_fields(f0, nf);
        {
          std::vector<char> seen = touched;
          if (mark_touched(rhs, seen)) {
            const std::lock_guard<std::mutex> lock(grown_lock);
            for (std::size_t c = 0; c < seen.size(); ++c) grown[c] = grown[c] || seen[c];
            complete = false;
          }
        }
        const Eigen::MatrixXd sol = blender.solve_inner(rhs);
        for (int f = 0; f < nf; ++f) {
          Eigen::MatrixXd block(nr, 3);
          for (Eigen::Index k = 0; k < nr; ++k) block.row(k) = sol.block(rows_[d][k], 3 * f, 1, 3);
          G_[d].col(f0 + f) = Eigen::Map<const Eigen::VectorXd>(block.data(), nr * 3);
        }
      });
      touched = std::move(grown);
    }
    if (d < parts::kNumBlendParts) {
      auto core = pca::restrict_rows(P, model.mask.zones.members[d], max_[d]);
      core_mean_[d] = std::move(core.mean);
      const auto nc = core_mean_[d].size() / 3;
      core_centred_[d].resize(3 * nc, max_[d]);
      for (int j = 0; j < max_[d]; ++j) {
        mesh::Vertices g = mesh::unflatten(core.basis.col(j));
        g.rowwise() -= g.colwise().mean().eval();
        core_centred_[d].col(j) = Eigen::Map<const Eigen::VectorXd>(g.data(), 3 * nc);
      }
      if (storage == Storage::view)
        core_view_[d] = &P;
      else
        core_basis_[d] = std::move(core.basis);
    }
  }
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    for (int e = 0; e < parts::kNumParts; ++e) {
      const auto& core = blender.core_inner_rows(d);
      std::vector<int> index(inner.size(), -1);
      for (std::size_t k = 0; k < rows_[e].size(); ++k) index[rows_[e][k]] = static_cast<int>(k);
      std::vector<int> pos;
      for (int r : core) {
        if (index[r] < 0) break;
        pos.push_back(index[r]);
      }
      if (pos.size() == core.size()) core_in_[d][e] = std::move(pos);
    }
  }
  Eigen::Index bilinear_size = 0;
  for (int d = 0; d < parts::kNumBlendParts; ++d)
    for (int e = 0; e < parts::kNumParts; ++e)
      if (!core_in_[d][e].empty()) bilinear_size += 9 * Eigen::Index(1 + max_[d]) * (1 + max_[e]);
  bilinear_ready_ = bilinear_size <= bilinear_budget;
  if (bilinear_ready_) {
    for (int d = 0; d < parts::kNumBlendParts; ++d) {
      const auto nc = core_mean_[d].size() / 3;
      Eigen::MatrixXd A(nc, 3 * (1 + max_[d]));  // [Q_d0 | Q_d1 | ...], c by 3 blocks
      mesh::Vertices mean = mesh::unflatten(core_mean_[d]);
      A.leftCols(3) = mean.rowwise() - mean.colwise().mean();
      A.rightCols(3 * max_[d]) = Eigen::Map<const Eigen::MatrixXd>(core_centred_[d].data(), nc, 3 * max_[d]);
      for (int e = 0; e < parts::kNumParts; ++e) {
        const auto& pos = core_in_[d][e];
        if (pos.empty()) continue;
        const auto nr = static_cast<Eigen::Index>(rows_[e].size());
        Eigen::MatrixXd B(nc, 3 * (1 + max_[e]));  // [G_e0 | G_e1 | ...] at the core's rows
        for (int j = 0; j <= max_[e]; ++j)
          for (int a = 0; a < 3; ++a)
            for (Eigen::Index k = 0; k < nc; ++k)
              B(k, 3 * j + a) = G_[e](a * nr + pos[static_cast<std::size_t>(k)], j);
        const Eigen::MatrixXd Z = A.transpose() * B;
        auto& M = bilinear_[d][e];
        M.resize(9 * (1 + max_[d]), 1 + max_[e]);
        for (int i = 0; i <= max_[d]; ++i)
          for (int j = 0; j <= max_[e]; ++j)
            for (int b = 0; b < 3; ++b)
              for (int a = 0; a < 3; ++a) M(9 * i + a + 3 * b, j) = Z(3 * i + a, 3 * j + b);
      }
    }
  }
  for (Eigen::Index v = 0; v < n; ++v)
    if (!in_omega[v]) outside_.push_back(static_cast<int>(v));
  const auto& M = model.parts[mask_id];
  const auto no = static_cast<Eigen::Index>(outside_.size());
  if (storage == Storage::view) {
    auto out = pca::restrict_rows(M, outside_, 0);  // the mean rows only
    outside_mean_ = std::move(out.mean);
    outside_view_ = &M.basis;
    for (int v : outside_)
      outside_from_.push_back(
          3 * static_cast<Eigen::Index>(std::lower_bound(M.domain.begin(), M.domain.end(), v) -
                                        M.domain.begin()));
  } else {
    auto out = pca::restrict_rows(M, outside_, M.num_components());
    outside_mean_ = std::move(out.mean);
    outside_basis_ = std::move(out.basis);
    for (Eigen::Index k = 0; k < no; ++k) outside_from_.push_back(3 * k);
  }
  if (precision_ == Precision::float32) {
    for (int d = 0; d < parts::kNumParts; ++d) G32_[d] = G_[d].rightCols(max_[d]).cast<float>();
    outside_basis32_.resize(3 * no, M.num_components());
    for (int j = 0; j < M.num_components(); ++j) {
      const double* src = outside_column(j);
      for (Eigen::Index k = 0; k < no; ++k)
        for (int a = 0; a < 3; ++a)
          outside_basis32_(3 * k + a, j) =
              static_cast<float>(src[outside_from_[static_cast<std::size_t>(k)] + a]);
    }
  }

  if (part_order_.empty()) return;
  for (int e = 0; e < parts::kNumParts; ++e) {
    const auto& rows = rows_[e];
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const int at = position[inner_[rows[k]]];
      if (k > 0 && at == position[inner_[rows[k - 1]]] + 1) {
        runs_[e].back().length++;
      } else {
        runs_[e].push_back({static_cast<int>(k), at, 1});
      }
    }
  }
  for (int v : outside_) outside_at_.push_back(position[v]);
  mask_covers_region_ = rows_[mask_id].size() == inner.size();
}

Eigen::MatrixXd FastBlender::response(int d, const Eigen::VectorXd& b) const {
  return std::move(responses(d, {&b}).front());
}

std::vector<Eigen::MatrixXd> FastBlender::responses(int d,
                                                    const std::vector<const Eigen::VectorXd*>& bs) const {
  std::size_t count = 0;
  for (const auto* b : bs) {
    if (b->size() > max_[d])
      throw Error("fast blend: part " + parts::part_names()[d] + " has responses for " +
                  std::to_string(max_[d]) + " eigenvectors, asked for " + std::to_string(b->size()));
    count = std::max(count, static_cast<std::size_t>(b->size()));
  }
  const auto rows = static_cast<Eigen::Index>(rows_[d].size());
  std::vector<Eigen::MatrixXd> H(bs.size(), Eigen::MatrixXd(rows, 3));
  for (std::size_t i = 0; i < bs.size(); ++i) {
    Eigen::Map<Eigen::VectorXd> flat(H[i].data(), H[i].size());
    flat = G_[d].col(0);
    if (bs[i]->size() > 0 && precision_ == Precision::float64)
      flat.noalias() += G_[d].middleCols(1, bs[i]->size()) * *bs[i];
  }
  if (precision_ == Precision::float32 && count > 0) {
    // sum_j b_j G_dj in column order, every column read once for all the weights (core/kernels.hpp).
    const std::size_t m = bs.size();
    std::vector<float> w(m * count, 0.0f);
    for (std::size_t i = 0; i < m; ++i)
      for (Eigen::Index j = 0; j < bs[i]->size(); ++j)
        w[i * count + static_cast<std::size_t>(j)] = static_cast<float>((*bs[i])(j));
    std::vector<const float*> cols(count);
    for (std::size_t j = 0; j < count; ++j) cols[j] = G32_[d].col(static_cast<Eigen::Index>(j)).data();
    std::vector<Eigen::VectorXf> y(m, Eigen::VectorXf::Zero(3 * rows));
    std::vector<float*> out(m);
    for (std::size_t i = 0; i < m; ++i) out[i] = y[i].data();
    add_weighted_columns(out.data(), m, 3 * rows, cols.data(), w.data(), count);
    for (std::size_t i = 0; i < m; ++i)
      Eigen::Map<Eigen::VectorXd>(H[i].data(), H[i].size()) += y[i].cast<double>();
  }
  return H;
}

void FastBlender::add_component(int d, int j, double w, Eigen::MatrixXd& H) const {
  H += w * Eigen::Map<const Eigen::MatrixXd>(G_[d].col(1 + j).data(),
                                             static_cast<Eigen::Index>(rows_[d].size()), 3);
}

std::vector<BlendResult> FastBlender::blend_many(const std::vector<PartWeights>& bs,
                                                 const BlendOptions& options) const {
  // Per part, the distinct weight vectors (edits of one face mostly leave a part's weights alone): each
  // response and core shape is computed once and shared, the same bits as computing it per face.
  std::array<std::vector<const Eigen::VectorXd*>, parts::kNumParts> distinct;
  std::array<std::vector<std::size_t>, parts::kNumParts> at;  // face i's entry in distinct[d]
  for (int d = 0; d < parts::kNumParts; ++d)
    for (const auto& b : bs) {
      const auto same = [&](const Eigen::VectorXd* x) { return x->size() == b[d].size() && *x == b[d]; };
      const auto it = std::find_if(distinct[d].begin(), distinct[d].end(), same);
      at[d].push_back(static_cast<std::size_t>(it - distinct[d].begin()));
      if (it == distinct[d].end()) distinct[d].push_back(&b[d]);
    }
  std::array<std::vector<Eigen::MatrixXd>, parts::kNumParts> H;
  for (int d = 0; d < parts::kNumParts; ++d) H[d] = responses(d, distinct[d]);
  std::array<std::vector<Eigen::VectorXd>, parts::kNumBlendParts> cores;  // without the bilinear terms
  if (!bilinear_ready_)
    for (int d = 0; d < parts::kNumBlendParts; ++d) cores[d] = core_shapes(d, distinct[d]);
  std::vector<BlendResult> out;
  for (std::size_t i = 0; i < bs.size(); ++i) {
    std::array<const Eigen::MatrixXd*, parts::kNumParts> ptr;
    for (int d = 0; d < parts::kNumParts; ++d) ptr[d] = &H[d][at[d][i]];
    Covariances C;
    if (bilinear_ready_) {
      C = weight_covariances(bs[i]);
    } else {
      std::array<const Eigen::VectorXd*, parts::kNumBlendParts> core;
      for (int d = 0; d < parts::kNumBlendParts; ++d) core[d] = &cores[d][at[d][i]];
      C = core_covariances(ptr, core);
    }
    out.push_back(finish(ptr, bs[i], C, options, {}));
  }
  return out;
}

BlendResult FastBlender::blend(const PartWeights& b, const BlendOptions& options,
                               const OnIteration& on_iteration) const {
  std::array<Eigen::MatrixXd, parts::kNumParts> H;
  std::array<const Eigen::MatrixXd*, parts::kNumParts> ptr;
  // The responses are memory-bound products (each reads its part's precomputed solves).
  for (int d = 0; d < parts::kNumParts; ++d) H[d] = response(d, b[d]);
  for (int d = 0; d < parts::kNumParts; ++d) ptr[d] = &H[d];
  return finish(ptr, b, bilinear_ready_ ? weight_covariances(b) : response_covariances(ptr, b), options,
                on_iteration);
}

mesh::Vertices FastBlender::assemble(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                     const std::array<Eigen::Matrix3d, parts::kNumParts>& R,
                                     const PartWeights& b) const {
  const int mask_id = static_cast<int>(parts::Part::mask);
  Eigen::VectorXd out = outside_mean_;
  const auto k = b[mask_id].size();
  if (k > 0 && precision_ == Precision::float32) {
    const Eigen::VectorXf w = b[mask_id].cast<float>();
    std::vector<const float*> cols(static_cast<std::size_t>(k));
    for (Eigen::Index j = 0; j < k; ++j) cols[static_cast<std::size_t>(j)] = outside_basis32_.col(j).data();
    Eigen::VectorXf y = Eigen::VectorXf::Zero(out.size());
    float* yp = y.data();
    add_weighted_columns(&yp, 1, y.size(), cols.data(), w.data(), cols.size());
    out += y.cast<double>();
  } else if (k > 0 && !outside_view_) {
    out.noalias() += outside_basis_.leftCols(k) * b[mask_id];
  } else if (k > 0) {  // the rows gathered as copy keeps them, then the same product: the same bits
    Eigen::MatrixXd rows(out.size(), k);
    for (Eigen::Index j = 0; j < k; ++j) {
      const double* src = outside_column(j);
      for (Eigen::Index r = 0; r < out.size(); ++r)
        rows(r, j) = src[outside_from_[static_cast<std::size_t>(r / 3)] + r % 3];
    }
    out.noalias() += rows * b[mask_id];
  }
  mesh::Vertices V(num_vertices_, 3);
  if (part_order_.empty()) {  // parts overlapping: row by row
    const auto& inner = inner_;
    Eigen::MatrixXd VI = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(inner.size()), 3);
    for (int d = 0; d < parts::kNumParts; ++d) {
      const Eigen::MatrixXd Hr = d == mask_id ? *H[d] : Eigen::MatrixXd(*H[d] * R[d].transpose());
      const auto& rows = rows_[d];
      for (std::size_t k = 0; k < rows.size(); ++k) VI.row(rows[k]) += Hr.row(static_cast<Eigen::Index>(k));
    }
    for (std::size_t k = 0; k < inner.size(); ++k) V.row(inner[k]) = VI.row(static_cast<Eigen::Index>(k));
    for (std::size_t k = 0; k < outside_.size(); ++k)
      V.row(outside_[k]) = out.segment<3>(3 * static_cast<Eigen::Index>(k)).transpose();
    return V;
  }
  // In part order (contiguous runs), then one permutation.
  mesh::Vertices P(num_vertices_, 3);
  if (!mask_covers_region_)
    for (int e = 0; e < parts::kNumParts; ++e)
      for (const auto& run : runs_[e]) P.middleRows(run.position, run.length).setZero();
  for (std::size_t k = 0; k < outside_at_.size(); ++k)
    P.row(outside_at_[k]) = out.segment<3>(3 * static_cast<Eigen::Index>(k)).transpose();
  const int order[parts::kNumParts] = {mask_id, 0, 1, 2, 3};
  for (int e : order) {
    const Eigen::Matrix3d Re = e == mask_id ? Eigen::Matrix3d::Identity() : R[e];
    add_response(runs_[e], static_cast<Eigen::Index>(rows_[e].size()), H[e]->data(), nullptr, 0.0, Re,
                 e == mask_id && mask_covers_region_, P);
  }
  for (std::size_t k = 0; k < part_order_.size(); ++k)
    V.row(part_order_[k]) = P.row(static_cast<Eigen::Index>(k));
  return V;
}

RotationIterations FastBlender::blend_rotations(const Covariances& C, const BlendOptions& opt,
                                                const std::function<void(int, const Rotations&)>& each) {
  return iterate_rotations(
      opt,
      [&](int it, const Rotations& R) {
        if (each) each(it, R);
      },
      [&](const Rotations& R) {
        Rotations next = R;
        for (int d = 0; d < parts::kNumBlendParts; ++d) {
          Eigen::Matrix3d cov = C[d][static_cast<int>(parts::Part::mask)];
          for (int e = 0; e < parts::kNumBlendParts; ++e) cov += C[d][e] * R[e].transpose();
          next[d] = mesh::rotation_from_covariance(cov);
        }
        return next;
      });
}

FastBlender::Covariances FastBlender::weight_covariances(const PartWeights& b) const {
  Covariances C;
  Eigen::VectorXd T, a, c;
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    const auto kd = b[d].size();
    a.resize(1 + kd);
    a << 1.0, b[d];
    for (int e = 0; e < parts::kNumParts; ++e) {
      const auto& M = bilinear_[d][e];
      if (M.size() == 0) {
        C[d][e].setZero();
        continue;
      }
      const auto ke = b[e].size();
      c.resize(1 + ke);
      c << 1.0, b[e];
      T.noalias() = M.topLeftCorner(9 * (1 + kd), 1 + ke) * c;  // sum_j c_j Q_di^T G_ej, per i
      Eigen::Map<Eigen::Matrix<double, 9, 1>>(C[d][e].data()).noalias() =
          Eigen::Map<const Eigen::Matrix<double, 9, Eigen::Dynamic>>(T.data(), 9, 1 + kd) * a;
    }
  }
  return C;
}

std::vector<Eigen::VectorXd> FastBlender::core_shapes(int d,
                                                      const std::vector<const Eigen::VectorXd*>& bs) const {
  std::size_t count = 0;
  for (const auto* b : bs) count = std::max(count, static_cast<std::size_t>(b->size()));
  std::vector<Eigen::VectorXd> out(bs.size(), core_mean_[d]);
  if (count == 0) return out;
  std::vector<double> w(bs.size() * count, 0.0);
  for (std::size_t i = 0; i < bs.size(); ++i)
    for (Eigen::Index j = 0; j < bs[i]->size(); ++j) w[i * count + static_cast<std::size_t>(j)] = (*bs[i])(j);
  // A view gathers the core's rows of the model's basis here (the same values as a copy's).
  const Eigen::MatrixXd gathered =
      core_view_[d]
          ? pca::restrict_rows(*core_view_[d], mask_.zones.members[d], static_cast<int>(count)).basis
          : Eigen::MatrixXd();
  const Eigen::MatrixXd& basis = core_view_[d] ? gathered : core_basis_[d];
  std::vector<const double*> cols(count);
  for (std::size_t j = 0; j < count; ++j) cols[j] = basis.col(static_cast<Eigen::Index>(j)).data();
  std::vector<double*> x(bs.size());
  for (std::size_t i = 0; i < bs.size(); ++i) x[i] = out[i].data();
  add_weighted_columns(x.data(), x.size(), core_mean_[d].size(), cols.data(), w.data(), count);
  return out;
}

FastBlender::Covariances FastBlender::response_covariances(
    const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H, const PartWeights& b) const {
  std::array<Eigen::VectorXd, parts::kNumBlendParts> xc;
  std::array<const Eigen::VectorXd*, parts::kNumBlendParts> ptr;
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    xc[d] = std::move(core_shapes(d, {&b[d]}).front());
    ptr[d] = &xc[d];
  }
  return core_covariances(H, ptr);
}

FastBlender::Covariances FastBlender::core_covariances(
    const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
    const std::array<const Eigen::VectorXd*, parts::kNumBlendParts>& core) const {
  // C[d][e] = sum over part d's core of (x_i - x̄)(h_e,i - h̄_e)^T: then the cross-covariance of X_d's core
  // with V' for rotations R is sum_e C[d][e] R_e^T, with no V' assembled.
  Covariances C;
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    mesh::Vertices P = mesh::unflatten(*core[d]);
    P.rowwise() -= P.colwise().mean();
    for (int e = 0; e < parts::kNumParts; ++e) {
      const auto& pos = core_in_[d][e];
      C[d][e] = pos.empty() ? Eigen::Matrix3d::Zero()
                            : core_covariance(P.data(), nullptr, 0.0, P.rows(), pos, H[e]->data(), nullptr,
                                              0.0, H[e]->rows());
    }
  }
  return C;
}

BlendResult FastBlender::blend_responses(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                         const PartWeights& b, const BlendOptions& opt,
                                         const OnIteration& on_iteration) const {
  return finish(H, b, response_covariances(H, b), opt, on_iteration);
}

BlendResult FastBlender::finish(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                const PartWeights& b, const Covariances& C, const BlendOptions& opt,
                                const OnIteration& on_iteration) const {
  BlendResult r;
  const RotationIterations fit = blend_rotations(C, opt, [&](int it, const Rotations& used) {
    if (on_iteration) on_iteration(it, assemble(H, used, b));
  });
  r.R = fit.latest;
  r.iterations = fit.iterations;
  r.converged = fit.converged;
  r.V = assemble(H, fit.solve, b);
  if (!r.V.allFinite()) throw Error("blend produced a non-finite vertex (check the part weights)");
  return r;
}

// ---- FastBlender::Face ----

namespace {

// A state field from its double value: moved in (double), or rounded once (float).
template <typename S, typename M>
void store(Eigen::Matrix<S, Eigen::Dynamic, 3>& dst, M&& src) {
  if constexpr (std::is_same_v<S, double>)
    dst = std::forward<M>(src);
  else
    dst = src.template cast<S>();
}

// D_GE's slots over a part order (FastBlender::error_points): each part's positions, or a grid quadrature of
// a part with more than max_points, with their weights.
struct Slots {
  std::array<int, parts::kNumParts + 1> offset{};
  std::vector<int> position;
  std::vector<double> weight;
  bool sampled = false;
};

Slots error_slots(const std::vector<int>& order, const std::array<int, parts::kNumParts + 1>& part_offset,
                  const mesh::Vertices& reference, const Eigen::VectorXd& weights, int max_points) {
  if (order.empty())
    throw partface::Error(
        "fast blend: the parts do not partition the vertices (a vertex has no part or two)");
  const auto n = static_cast<Eigen::Index>(order.size());
  if (weights.size() != 0 && weights.size() != n)
    throw partface::Error("fast blend: the vertex weights are for another vertex count than the model");
  Slots out;
  for (int p = 0; p < parts::kNumParts; ++p) {
    out.offset[p] = static_cast<int>(out.position.size());
    const int off = part_offset[p], cp = part_offset[p + 1] - off;
    Eigen::VectorXd wp(cp);
    std::vector<int> vertices(static_cast<std::size_t>(cp));
    for (int k = 0; k < cp; ++k) {
      vertices[static_cast<std::size_t>(k)] = order[static_cast<std::size_t>(off + k)];
      wp(k) = weights.size() ? weights(vertices[static_cast<std::size_t>(k)]) : 1.0;
    }
    if (max_points > 0 && cp > max_points) {
      const auto q = mesh::grid_quadrature(reference, vertices, wp, max_points);
      for (std::size_t i = 0; i < q.at.size(); ++i) {
        out.position.push_back(off + q.at[i]);
        out.weight.push_back(q.weights(static_cast<Eigen::Index>(i)));
      }
      out.sampled = true;
    } else {
      for (int k = 0; k < cp; ++k) out.position.push_back(off + k), out.weight.push_back(wp(k));
    }
  }
  out.offset[parts::kNumParts] = static_cast<int>(out.position.size());
  return out;
}

}  // namespace

std::vector<int> error_point_vertices(const mesh::Mesh& reference, const parts::PartMask& mask,
                                      const std::vector<int>& inner, const Eigen::VectorXd& weights,
                                      int max_points) {
  const PartOrder order = part_order(reference, mask, inner);
  const Slots slots = error_slots(order.order, order.offset, reference.V, weights, max_points);
  std::vector<int> out;
  out.reserve(slots.position.size());
  for (int at : slots.position) out.push_back(order.order[static_cast<std::size_t>(at)]);
  std::sort(out.begin(), out.end());
  return out;
}

FastBlender::ErrorPoints FastBlender::error_points(const Eigen::VectorXd& weights, int max_points) const {
  const auto n = static_cast<Eigen::Index>(part_order_.size());
  Slots slots = error_slots(part_order_, part_offset_, reference_, weights, max_points);
  ErrorPoints pts;
  pts.offset = slots.offset;
  pts.position = std::move(slots.position);
  pts.sampled = slots.sampled;
  const std::vector<double>& w = slots.weight;
  if (weights.size() || pts.sampled)
    pts.weight = Eigen::Map<const Eigen::VectorXd>(w.data(), static_cast<Eigen::Index>(w.size()));
  std::vector<int> slot_of(static_cast<std::size_t>(n), -1);
  for (std::size_t k = 0; k < pts.position.size(); ++k)
    slot_of[static_cast<std::size_t>(pts.position[k])] = static_cast<int>(k);
  // A response's runs over positions, kept where they land on slots (every position a slot: the same runs).
  for (int e = 0; e < parts::kNumParts; ++e)
    for (const auto& run : runs_[e])
      for (int k = 0; k < run.length; ++k) {
        const int slot = slot_of[static_cast<std::size_t>(run.position + k)];
        if (slot < 0) continue;
        auto& out = pts.runs[e];
        if (!out.empty() && out.back().row + out.back().length == run.row + k &&
            out.back().position + out.back().length == slot)
          out.back().length++;
        else
          out.push_back({run.row + k, slot, 1});
      }
  for (std::size_t k = 0; k < outside_at_.size(); ++k)
    if (const int slot = slot_of[static_cast<std::size_t>(outside_at_[k])]; slot >= 0) {
      pts.outside_slot.push_back(slot);
      pts.outside_row.push_back(static_cast<int>(k));
    }
  return pts;
}

std::size_t FastBlender::face_state_bytes(const ErrorPoints& points) const {
  std::size_t rows = points.position.size() + points.outside_slot.size();
  for (const auto& r : rows_) rows += r.size();
  for (int d = 0; d < parts::kNumBlendParts; ++d) rows += static_cast<std::size_t>(core_mean_[d].size() / 3);
  return rows * 3 * sizeof(double);
}

template <typename S>
FastBlender::BasicFace<S>::BasicFace(const FastBlender& fb, const mesh::Vertices& truth, PartWeights b,
                                     const Eigen::VectorXd& weights)
    : fb_(&fb),
      owned_(std::make_shared<const ErrorPoints>(fb.error_points(weights, 0))),
      points_(owned_.get()),
      b_(std::move(b)) {
  init(truth, nullptr);
}

template <typename S>
FastBlender::BasicFace<S>::BasicFace(const FastBlender& fb, const ErrorPoints& points,
                                     const mesh::Vertices& truth, PartWeights b, const std::vector<int>* rows)
    : fb_(&fb), points_(&points), b_(std::move(b)) {
  init(truth, rows);
}

template <typename S>
void FastBlender::BasicFace<S>::init(const mesh::Vertices& truth, const std::vector<int>* rows) {
  const auto& fb = *fb_;
  const auto& pts = *points_;
  if (fb.part_order_.empty())
    throw partface::Error(
        "fast blend: the parts do not partition the vertices (a vertex has no part or two)");
  if (rows ? rows->size() != fb.part_order_.size()
           : truth.rows() != static_cast<Eigen::Index>(fb.part_order_.size()))
    throw partface::Error("fast blend: the face has another vertex count than the model");
  for (int d = 0; d < parts::kNumParts; ++d)
    if (b_[d].size() < fb.max_[d])
      throw partface::Error("fast blend: part " + parts::part_names()[d] + " needs " +
                            std::to_string(fb.max_[d]) + " weights, has " + std::to_string(b_[d].size()));
  const auto ns = static_cast<Eigen::Index>(pts.position.size());
  mesh::Vertices centred(ns, 3);
  for (Eigen::Index k = 0; k < ns; ++k) {
    const int v = fb.part_order_[static_cast<std::size_t>(pts.position[static_cast<std::size_t>(k)])];
    const int r = rows ? (*rows)[static_cast<std::size_t>(v)] : v;
    if (r < 0 || r >= truth.rows())
      throw partface::Error("fast blend: the face does not hold vertex " + std::to_string(v) +
                            ", a D_GE point");
    centred.row(k) = truth.row(r);
  }
  for (int p = 0; p < parts::kNumParts; ++p) {
    const Eigen::Index off = pts.offset[p], cp = pts.offset[p + 1] - off;
    auto block = centred.middleRows(off, cp);
    if (pts.weight.size() == 0) {
      block.rowwise() -= block.colwise().mean().eval();
      part_weight_[p] = static_cast<double>(cp);
    } else {
      const auto wp = pts.weight.segment(off, cp);
      part_weight_[p] = wp.sum();
      if (!(part_weight_[p] > 0))
        throw partface::Error("fast blend: part " + parts::part_names()[p] + " has no vertex weight");
      block.rowwise() -= ((wp.transpose() * block) / part_weight_[p]).eval();
    }
  }
  store(truth_, std::move(centred));
  for (int e = 0; e < parts::kNumParts; ++e) store(H_[e], fb.response(e, Eigen::VectorXd()));
  for (int d = 0; d < parts::kNumBlendParts; ++d) {
    mesh::Vertices core = mesh::unflatten(fb.core_mean_[d]);
    core.rowwise() -= core.colwise().mean().eval();
    store(core_[d], std::move(core));
  }
  mesh::Vertices base(static_cast<Eigen::Index>(pts.outside_row.size()), 3);
  for (std::size_t i = 0; i < pts.outside_row.size(); ++i)
    base.row(static_cast<Eigen::Index>(i)) =
        fb.outside_mean_.segment<3>(3 * static_cast<Eigen::Index>(pts.outside_row[i])).transpose();
  store(base_, std::move(base));
  for (int d = 0; d < parts::kNumBlendParts; ++d)
    for (int e = 0; e < parts::kNumParts; ++e) C_[d][e] = covariance(d, e);
  for (int d = 0; d < parts::kNumParts; ++d) update_moments(d), update_sums(d, true);
}

namespace {

// xq += v q^T and xs += v for each k in [0, n), v = (x, y, z)[src(k)] times w[at(k)] (w null: 1),
// q = (qx, qy, qz)[at(k)]: vertex by vertex in order, the same operations as Eigen's, in locals (the sums
// kept in memory made every vertex wait for the previous one's store). x and q double or float (widened).
template <typename X, typename Q, typename Src, typename At>
void accumulate_sums(Eigen::Matrix3d& xq, Eigen::Vector3d& xs, Eigen::Index n, const X* x, const X* y,
                     const X* z, Src src, const double* w, const Q* qx, const Q* qy, const Q* qz, At at) {
  double m[9], c[3];
  for (int a = 0; a < 3; ++a) {
    c[a] = xs(a);
    for (int b = 0; b < 3; ++b) m[3 * a + b] = xq(a, b);
  }
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index i = at(k), r = src(k);
    double v[3] = {static_cast<double>(x[r]), static_cast<double>(y[r]), static_cast<double>(z[r])};
    if (w)
      for (double& e : v) e *= w[i];
    const double q[3] = {static_cast<double>(qx[i]), static_cast<double>(qy[i]), static_cast<double>(qz[i])};
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m[3 * a + b] += v[a] * q[b];
    for (int a = 0; a < 3; ++a) c[a] += v[a];
  }
  for (int a = 0; a < 3; ++a) {
    xs(a) = c[a];
    for (int b = 0; b < 3; ++b) xq(a, b) = m[3 * a + b];
  }
}

}  // namespace

template <typename S>
void FastBlender::BasicFace<S>::update_sums(int d, bool fresh) {
  const auto& fb = *fb_;
  const auto& pts = *points_;
  const int mask_id = static_cast<int>(parts::Part::mask);
  const S* qx = truth_.col(0).data();
  const S* qy = truth_.col(1).data();
  const S* qz = truth_.col(2).data();
  const auto part_of = [&](int slot) {
    return static_cast<int>(std::upper_bound(pts.offset.begin(), pts.offset.end(), slot) -
                            pts.offset.begin()) -
           1;
  };
  const double* w = pts.weight.size() ? pts.weight.data() : nullptr;
  // A response field h (#rows by 3, column-major) over its runs, split where a run crosses a part boundary.
  const auto response_sums = [&](const auto* h, Sums& out) {
    out = Sums{};
    if (!h) return;
    const auto nr = static_cast<Eigen::Index>(fb.rows_[d].size());
    for (const auto& run : pts.runs[d]) {
      for (int k = 0; k < run.length;) {
        const int at = run.position + k, p = part_of(at);
        const int end = std::min(run.length, pts.offset[p + 1] - run.position);
        const Eigen::Index r = run.row + k;
        accumulate_sums(
            out[p].xq, out[p].x, end - k, h + r, h + nr + r, h + 2 * nr + r, [](Eigen::Index i) { return i; },
            w, qx, qy, qz, [at](Eigen::Index i) { return at + i; });
        k = end;
      }
    }
  };
  // A 3-column field at the outside slots, slot i's entry at (fx, fy, fz)[src(i)], split where the slots
  // cross a part boundary.
  const auto outside_sums = [&](const auto* fx, const auto* fy, const auto* fz, auto src, Sums& out) {
    const auto n = static_cast<Eigen::Index>(pts.outside_slot.size());
    const int* at = pts.outside_slot.data();
    for (Eigen::Index k = 0; k < n;) {
      const int p = part_of(at[k]);
      Eigen::Index end = k;
      while (end < n && at[end] < pts.offset[p + 1] && at[end] >= pts.offset[p]) ++end;
      accumulate_sums(
          out[p].xq, out[p].x, end - k, fx, fy, fz, [&](Eigen::Index i) { return src(k + i); }, w, qx, qy, qz,
          [&](Eigen::Index i) { return at[k + i]; });
      k = end;
    }
  };
  if (fresh) response_sums(H_[d].data(), h_sums_[d]);
  response_sums(
      counts_[d] < fb.max_[d] ? fb.G_[d].col(1 + counts_[d]).data() : static_cast<const double*>(nullptr),
      g_sums_[d]);
  if (d != mask_id) return;
  if (fresh) {
    base_sums_ = Sums{};
    outside_sums(
        base_.col(0).data(), base_.col(1).data(), base_.col(2).data(), [](Eigen::Index i) { return i; },
        base_sums_);
  }
  outside_next_sums_ = Sums{};
  const int j = counts_[d];
  if (j < fb.max_[d]) {
    const double* f = fb.outside_column(j);
    const int* row = pts.outside_row.data();
    const Eigen::Index* from = fb.outside_from_.data();
    outside_sums(
        f, f + 1, f + 2, [row, from](Eigen::Index i) { return from[row[i]]; }, outside_next_sums_);
  }
}

// C[d][e] of the current state. Part d's core positions are centred, so sum_k p_k (h_k - h̄)^T =
// sum_k p_k h_k^T: one pass, no copies.
template <typename S>
Eigen::Matrix3d FastBlender::BasicFace<S>::covariance(int d, int e) const {
  const auto& fb = *fb_;
  const auto& pos = fb.core_in_[d][e];
  if (pos.empty()) return Eigen::Matrix3d::Zero();
  return core_covariance(core_[d].data(), nullptr, 0.0, static_cast<Eigen::Index>(pos.size()), pos,
                         H_[e].data(), nullptr, 0.0, static_cast<Eigen::Index>(fb.rows_[e].size()));
}

template <typename S>
void FastBlender::BasicFace<S>::update_moments(int d) {
  const auto& fb = *fb_;
  // sum_k a_k h_{pos[k]}^T for a core field a (c by 3) and a response field h (#rows_e by 3).
  const auto moment = [&](int a, int e, const auto* core, const auto* response) -> Eigen::Matrix3d {
    const auto& pos = fb.core_in_[a][e];
    if (pos.empty() || !core || !response) return Eigen::Matrix3d::Zero();
    return core_covariance(core, nullptr, 0.0, static_cast<Eigen::Index>(pos.size()), pos, response, nullptr,
                           0.0, static_cast<Eigen::Index>(fb.rows_[e].size()));
  };
  const auto next_q = [&](int a) {
    return counts_[a] < fb.max_[a] ? fb.core_centred_[a].col(counts_[a]).data() : nullptr;
  };
  const auto next_g = [&](int e) {
    return counts_[e] < fb.max_[e] ? fb.G_[e].col(1 + counts_[e]).data() : nullptr;
  };
  for (int a = 0; a < parts::kNumBlendParts; ++a) {
    for (int e = 0; e < parts::kNumParts; ++e) {
      if (a != d && e != d) continue;
      next_g_[a][e] = moment(a, e, core_[a].data(), next_g(e));
      next_q_[a][e] = moment(a, e, next_q(a), H_[e].data());
    }
  }
  if (d < parts::kNumBlendParts) next_qg_[d] = moment(d, d, next_q(d), next_g(d));
}

template <typename S>
std::uint64_t FastBlender::BasicFace<S>::Id::next() {
  static std::atomic<std::uint64_t> counter{1};
  return counter.fetch_add(1, std::memory_order_relaxed);
}

template <typename S>
GeometricError FastBlender::BasicFace<S>::error(const BlendOptions& opt, int c) const {
  const auto& fb = *fb_;
  const auto& pts = *points_;
  const int mask_id = static_cast<int>(parts::Part::mask);
  if (c >= 0 && counts_[c] >= fb.max_[c])
    throw partface::Error("fast blend: part has no further eigenvector");
  const int j = c >= 0 ? counts_[c] : -1;
  const double w = c >= 0 ? b_[c](j) : 0.0;
  Covariances C = C_;
  if (c >= 0) {
    for (int d = 0; d < parts::kNumBlendParts; ++d) C[d][c] += w * next_g_[d][c];
    if (c < parts::kNumBlendParts) {
      for (int e = 0; e < parts::kNumParts; ++e) C[c][e] += w * next_q_[c][e];
      C[c][c] += (w * w) * next_qg_[c];
    }
  }
  const Rotations R = blend_rotations(C, opt).solve;

  // Assemble the face at the slots (x, y, z columns). The mask's response covers the whole blend region
  // (checked at construction, otherwise those slots are cleared first) and is written first; slots outside
  // the region keep the mask reconstruction from the previous call unless it changed.
  struct Scratch {
    std::uint64_t face = 0, version = 0;  // version 0: the outside rows are not base_'s
    mesh::Vertices V;
    mesh::Vertices Q;  // float state: truth_ widened (double: truth_ is read in place)
  };
  thread_local Scratch scratch;
  const auto ns = static_cast<Eigen::Index>(pts.position.size());
  if (scratch.face != id_.value || scratch.V.rows() != ns) {
    scratch.face = id_.value;
    scratch.version = 0;
    scratch.V = mesh::Vertices::Zero(ns, 3);
    if constexpr (!std::is_same_v<S, double>) scratch.Q = truth_.template cast<double>();
  }
  mesh::Vertices& V = scratch.V;
  double* vx = V.col(0).data();
  double* vy = V.col(1).data();
  double* vz = V.col(2).data();
  if (c == mask_id || scratch.version != outside_version_) {
    const double* col = c == mask_id ? fb.outside_column(j) : nullptr;
    for (std::size_t i = 0; i < pts.outside_slot.size(); ++i) {
      const int at = pts.outside_slot[i];
      V.row(at) = base_.row(static_cast<Eigen::Index>(i)).template cast<double>();
      if (c == mask_id) {
        const double* f = col + fb.outside_from_[static_cast<std::size_t>(pts.outside_row[i])];
        vx[at] += w * f[0];
        vy[at] += w * f[1];
        vz[at] += w * f[2];
      }
    }
    scratch.version = c == mask_id ? 0 : outside_version_;
  }
  if (!fb.mask_covers_region_) {
    for (int e = 0; e < parts::kNumParts; ++e)
      for (const auto& run : pts.runs[e]) V.middleRows(run.position, run.length).setZero();
  }
  const int order[parts::kNumParts] = {mask_id, 0, 1, 2, 3};
  for (int e : order) {
    const Eigen::Matrix3d Re = e == mask_id ? Eigen::Matrix3d::Identity() : R[e];
    add_response(pts.runs[e], static_cast<Eigen::Index>(fb.rows_[e].size()), H_[e].data(),
                 e == c ? fb.G_[e].col(1 + j).data() : nullptr, w, Re, e == mask_id && fb.mask_covers_region_,
                 V);
  }

  // D_GE (geometric_error): per part, Kabsch onto the centred truth, then the mean distance.
  GeometricError out;
  double total = 0, total_weight = 0;
  for (int p = 0; p < parts::kNumParts; ++p) {
    const Eigen::Index off = pts.offset[p], cp = pts.offset[p + 1] - off;
    const auto P = V.middleRows(off, cp);
    const double* Q[3];
    for (int a = 0; a < 3; ++a) {
      if constexpr (std::is_same_v<S, double>)
        Q[a] = truth_.col(a).data() + off;
      else
        Q[a] = scratch.Q.col(a).data() + off;
    }
    // Q is centred, so sum (p - centre) q^T = sum p q^T; both sums from the pieces' (update_sums).
    Eigen::Matrix3d M = base_sums_[p].xq;
    Eigen::Vector3d at = base_sums_[p].x;
    if (c == mask_id) M += w * outside_next_sums_[p].xq, at += w * outside_next_sums_[p].x;
    for (int e = 0; e < parts::kNumParts; ++e) {
      Eigen::Matrix3d xq = h_sums_[e][p].xq;
      Eigen::Vector3d x = h_sums_[e][p].x;
      if (e == c) xq += w * g_sums_[e][p].xq, x += w * g_sums_[e][p].x;
      if (e == mask_id) {
        M += xq, at += x;
      } else {
        M += R[e] * xq, at += R[e] * x;
      }
    }
    const Eigen::Vector3d centre = at / part_weight_[p];
    mesh::DistanceTerms terms;
    for (int a = 0; a < 3; ++a) {
      terms.x[a] = P.col(a).data();
      terms.q[a] = Q[a];
    }
    terms.c = cp;
    if (pts.weight.size()) terms.w = pts.weight.data() + off;
    mesh::set_alignment(terms, mesh::rotation_from_covariance(M), centre);
    const double sum = mesh::distance_sum(terms);
    out.per_part[p] = sum / part_weight_[p];
    total += sum;
    total_weight += part_weight_[p];
    out.part += out.per_part[p] / parts::kNumParts;
  }
  out.all = total / total_weight;
  out.dge = 0.5 * (out.all + out.part);
  return out;
}

template <typename S>
void FastBlender::BasicFace<S>::add(int d) {
  const auto& fb = *fb_;
  if (counts_[d] >= fb.max_[d]) throw partface::Error("fast blend: part has no further eigenvector");
  const int j = counts_[d];
  const double w = b_[d](j);
  const auto nr = static_cast<Eigen::Index>(fb.rows_[d].size());
  H_[d] = (H_[d].template cast<double>() +
           w * Eigen::Map<const mesh::Vertices>(fb.G_[d].col(1 + j).data(), nr, 3))
              .template cast<S>();
  if (d == static_cast<int>(parts::Part::mask)) {
    ++outside_version_;
    const auto& rows = points_->outside_row;
    const double* col = fb.outside_column(j);
    for (std::size_t i = 0; i < rows.size(); ++i)
      base_.row(static_cast<Eigen::Index>(i)) =
          (base_.row(static_cast<Eigen::Index>(i)).template cast<double>() +
           w * Eigen::Map<const Eigen::Vector3d>(col + fb.outside_from_[static_cast<std::size_t>(rows[i])])
                   .transpose())
              .template cast<S>();
  }
  if (d < parts::kNumBlendParts) {
    const auto nc = core_[d].rows();
    core_[d] = (core_[d].template cast<double>() +
                w * Eigen::Map<const mesh::Vertices>(fb.core_centred_[d].col(j).data(), nc, 3))
                   .template cast<S>();
  }
  counts_[d]++;
  for (int a = 0; a < parts::kNumBlendParts; ++a)
    for (int e = 0; e < parts::kNumParts; ++e)
      if (a == d || e == d) C_[a][e] = covariance(a, e);
  update_moments(d);
  // H_d and the outside gained w times the column whose sums are known: add those, then sum the next one.
  for (int p = 0; p < parts::kNumParts; ++p) {
    h_sums_[d][p].xq += w * g_sums_[d][p].xq, h_sums_[d][p].x += w * g_sums_[d][p].x;
    if (d == static_cast<int>(parts::Part::mask))
      base_sums_[p].xq += w * outside_next_sums_[p].xq, base_sums_[p].x += w * outside_next_sums_[p].x;
  }
  update_sums(d, false);
}

template class FastBlender::BasicFace<double>;
template class FastBlender::BasicFace<float>;

}  // namespace partface::blend
