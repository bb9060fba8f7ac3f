#include "partface/baselines/splocs.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/progress.hpp"
#include "partface/mesh/heat_geodesics.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::baselines {
namespace {

// The reference's constraint set: w >= 0 with max 1 (or, signed, max |w| = 1).
void project_weights(Eigen::Ref<Eigen::VectorXd> w, bool signed_weights) {
  if (!signed_weights) w = w.cwiseMax(0.0);
  const double m = signed_weights ? w.cwiseAbs().maxCoeff() : w.maxCoeff();
  if (m > 0) w /= m;
}

// 0 within d_min of the source, 1 beyond d_max, linear between (distances already in extent units).
Eigen::VectorXd support_map(const Eigen::VectorXd& dist, double d_min, double d_max) {
  return ((dist.array().max(d_min).min(d_max) - d_min) / (d_max - d_min)).matrix();
}

}  // namespace

std::vector<std::pair<Eigen::Index, Eigen::Index>> splocs_column_ranges(const Eigen::RowVectorXd& s,
                                                                        Eigen::Index columns) {
  // Eigen's row-vector-times-matrix product takes the matrix's columns eight at a time from the first, then
  // four, two and one at its end, each group with its own summation: a range that starts at a multiple of 8
  // and ends at one (or at the matrix's end) is summed as the whole product sums it. (A one-column range
  // would be a dot product: the last range is kept longer than 8.)
  constexpr Eigen::Index kGroup = 8;
  std::vector<std::pair<Eigen::Index, Eigen::Index>> out;
  const Eigen::Index blocks = (columns + kGroup - 1) / kGroup;
  const Eigen::Index tail = std::max<Eigen::Index>(0, blocks - 2);  // the last two blocks go together
  Eigen::Index lo = -1, hi = -1;
  for (Eigen::Index b = 0; b < blocks; ++b) {
    bool any = false;
    for (Eigen::Index c = b * kGroup; c < std::min(columns, (b + 1) * kGroup) && !any; ++c)
      any = s(c / 3) != 0;
    if (!any) continue;
    Eigen::Index b0 = std::min(b, tail), b1 = b >= tail ? blocks : b + 1;
    if (lo >= 0 && b0 * kGroup <= hi) {
      hi = std::max(hi, std::min(columns, b1 * kGroup));
    } else {
      if (lo >= 0) out.emplace_back(lo, hi - lo);
      lo = b0 * kGroup, hi = std::min(columns, b1 * kGroup);
    }
    if (b1 == blocks) break;
  }
  if (lo >= 0) out.emplace_back(lo, hi - lo);
  return out;
}

mesh::Vertices SplocsModel::component(int k) const {
  mesh::Vertices C(mean.rows(), 3);
  for (Eigen::Index v = 0; v < mean.rows(); ++v) C.row(v) = components.block<1, 3>(k, 3 * v);
  return C;
}

double splocs_extent(const std::vector<mesh::Vertices>& faces) {
  // The reference: verts.ptp(axis=1).max() over the (frames, vertices, 3) array, after centring on the
  // sequence's mean (a translation, which changes no extent).
  double extent = 0;
  for (const auto& f : faces)
    extent = std::max(extent, (f.colwise().maxCoeff() - f.colwise().minCoeff()).maxCoeff());
  return extent;
}

SplocsRest splocs_rest_from_name(const std::string& name) {
  if (name == "mean") return SplocsRest::mean;
  if (name == "first") return SplocsRest::first;
  throw Error("unknown SPLOCS rest shape '" + name + "' (use mean or first)");
}

std::string splocs_rest_name(SplocsRest rest) {
  return rest == SplocsRest::first ? "first" : "mean";
}

SplocsModel fit_splocs(const std::vector<mesh::Vertices>& faces, const mesh::Polygons& F,
                       const SplocsOptions& o) {
  if (faces.size() < 2) throw Error("SPLOCS needs at least 2 faces");
  if (o.components < 1) throw Error("SPLOCS needs at least 1 component");
  const auto nf = static_cast<Eigen::Index>(faces.size());
  const Eigen::Index nv = faces[0].rows(), n3 = 3 * nv;
  const int K = o.components;
  for (const auto& f : faces)
    if (f.rows() != nv) throw Error("SPLOCS: the faces have different vertex counts");
  SplocsModel out;
  out.rest = o.rest;
  if (o.rest == SplocsRest::first) {
    out.mean = faces[0];
  } else {
    out.mean = mesh::Vertices::Zero(nv, 3);
    for (const auto& f : faces) out.mean += f;
    out.mean /= static_cast<double>(nf);
  }

  // X: #faces by 3#V, relative to the rest shape and scaled by 1/std (of every coordinate, as the reference).
  Eigen::MatrixXd X(nf, n3);
  for (Eigen::Index i = 0; i < nf; ++i)
    for (Eigen::Index v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c) X(i, 3 * v + c) = faces[i](v, c) - out.mean(v, c);
  // np.std(X): about X's own scalar mean (zero when the rest shape is the mean).
  const double sd = std::sqrt((X.array() - X.mean()).square().mean());
  if (!(sd > 0)) throw Error("SPLOCS: the faces do not vary");
  out.scale = 1.0 / sd;
  X *= out.scale;

  const auto T = mesh::triangulate(F, out.mean);
  out.extent = splocs_extent(faces);
  if (!(out.extent > 0)) throw Error("SPLOCS: the faces have no extent");
  SplocsShared* shared = o.shared.get();
  struct FitDone {  // a shared cache counts the fits that finished (or failed)
    SplocsShared* s;
    ~FitDone() {
      if (s) s->fit_done();
    }
  } fit_done{shared};
  if (shared)
    shared->check_key({static_cast<double>(nf), static_cast<double>(nv), static_cast<double>(o.rest),
                       static_cast<double>(F.size()), o.sparsity, o.d_min, o.d_max, o.heat_time_factor,
                       static_cast<double>(o.signed_weights), out.scale, out.extent, out.mean(0, 0),
                       out.mean(nv - 1, 2), X(nf - 1, n3 - 1)});
  std::optional<mesh::HeatGeodesics> own_geo;
  const mesh::HeatGeodesics& geo = shared ? shared->geodesics(out.mean, T, o.heat_time_factor)
                                          : own_geo.emplace(out.mean, T, o.heat_time_factor);
  // Vertex v's support map (a row, as the components' rows it weighs).
  const auto support = [&](Eigen::Index v) -> Eigen::RowVectorXd {
    if (shared)
      if (auto s = shared->support(v)) return std::move(*s);
    Eigen::RowVectorXd s =
        support_map(geo.distance(static_cast<int>(v)) / out.extent, o.d_min, o.d_max).transpose();
    if (shared) shared->keep_support(v, s);
    return s;
  };

  // Greedy initialisation: each component explains the residual motion of its largest-residual vertex,
  // restricted to that vertex's support. Shared: once, for the most components any sharing fit takes.
  const bool share_init = shared && K <= shared->components();
  std::shared_ptr<const SplocsShared::Initialisation> init;
  if (share_init) init = shared->initialisation();
  if (!init) {
    struct Abandon {  // a failed initialisation lets a waiting fit compute its own
      SplocsShared* s;
      ~Abandon() {
        if (s) s->abandon();
      }
    } abandon{share_init ? shared : nullptr};
    const int Kc = share_init ? shared->components() : K;
    Eigen::MatrixXd R = X, C(Kc, n3), W(nf, Kc);
    Progress p(o.report, "SPLOCS initialisation", static_cast<std::size_t>(Kc));
    Eigen::VectorXd mag(nv);  // each vertex's residual motion, kept up to date where a component changes R
    for (Eigen::Index v = 0; v < nv; ++v) mag(v) = R.middleCols(3 * v, 3).squaredNorm();
    for (int k = 0; k < Kc; ++k) {
      Eigen::Index idx = 0;
      mag.maxCoeff(&idx);
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(R.middleCols(3 * idx, 3), Eigen::ComputeThinU);
      Eigen::VectorXd wk = svd.singularValues()(0) * svd.matrixU().col(0);  // per-face weights
      Eigen::VectorXd pos = wk, neg = -wk;
      project_weights(pos, o.signed_weights);
      project_weights(neg, o.signed_weights);
      wk = pos.norm() > neg.norm() ? pos : neg;
      const double ww = wk.squaredNorm();
      const Eigen::RowVectorXd s = (1.0 - support(idx).array()).matrix();
      // The component is 0 beyond the support (s = 0 there, exactly): its product with the residual and the
      // residual's update run on the column ranges that hold the support only (a dense template's support is
      // a small share of its columns), each the same kernel on the same columns as the whole-matrix call, so
      // the same bits (splocs_column_ranges).
      Eigen::RowVectorXd ck = Eigen::RowVectorXd::Zero(n3);
      const auto ranges =
          ww > 0 ? splocs_column_ranges(s, n3) : std::vector<std::pair<Eigen::Index, Eigen::Index>>();
      for (const auto& [lo, len] : ranges)
        ck.segment(lo, len) = Eigen::RowVectorXd(wk.transpose() * R.middleCols(lo, len) / ww);
      for (Eigen::Index v = 0; v < nv; ++v) ck.segment<3>(3 * v) *= s(v);
      C.row(k) = ck;
      W.col(k) = wk;
      for (const auto& [lo, len] : ranges) {
        R.middleCols(lo, len).noalias() -= wk * ck.segment(lo, len);
        for (Eigen::Index v = lo / 3; v < std::min(nv, (lo + len + 2) / 3); ++v)
          mag(v) = R.middleCols(3 * v, 3).squaredNorm();
      }
      p.step();
    }
    init = std::make_shared<const SplocsShared::Initialisation>(
        SplocsShared::Initialisation{std::move(C), std::move(W)});
    if (share_init) {
      shared->publish(init);
      abandon.s = nullptr;
    }
  }
  Eigen::MatrixXd C = init->C.topRows(K), W = init->W.leftCols(K);
  init.reset();

  Eigen::MatrixXd Lambda(K, nv), U = Eigen::MatrixXd::Zero(K, n3);  // scaled dual kept across iterations
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMatrix X_rows = X;  // a face's row contiguous: the column kernel's columns below
  // The ADMM and the energy are separable over vertices: they run on chunks of vertices (each chunk's K by
  // 3m blocks stay in cache for all ADMM iterations), two threads, each chunk's sums kept apart and added in
  // chunk order (the result does not depend on the thread count).
  const Eigen::Index chunk = 64;
  const int chunks = static_cast<int>((nv + chunk - 1) / chunk);
  const int threads = std::max(1, o.threads);
  std::map<Eigen::Index, Eigen::RowVectorXd> support_of;  // source vertex -> its support map (reused)
  Progress p(o.report, "SPLOCS optimisation", static_cast<std::size_t>(o.outer_iterations));
  for (int it = 0; it < o.outer_iterations; ++it) {
    const auto t0 = std::chrono::steady_clock::now();
    // Weights: block coordinate descent, one component at a time, on R = X - W C through the Gram
    // matrices: R C_k^T = (X C^T)_k - W (C C^T)_k.
    const Eigen::MatrixXd XC = X * C.transpose(), CC = C * C.transpose();
    for (int k = 0; k < K; ++k) {
      const double cc = CC(k, k);
      if (cc <= 1e-8) {
        W.col(k).setZero();
        continue;
      }
      Eigen::VectorXd opt = (XC.col(k) - W * CC.col(k)) / cc + W.col(k);
      project_weights(opt, o.signed_weights);
      W.col(k) = opt;
    }
    // Spatially varying sparsity: support maps around each component's largest displacement.
    std::vector<Eigen::Index> peak(static_cast<std::size_t>(K));
    for (int k = 0; k < K; ++k) {
      Eigen::VectorXd mag(nv);
      for (Eigen::Index v = 0; v < nv; ++v) mag(v) = C.block<1, 3>(k, 3 * v).squaredNorm();
      mag.maxCoeff(&peak[static_cast<std::size_t>(k)]);
    }
    std::vector<Eigen::Index> missing;
    for (auto v : peak)
      if (!support_of.count(v) && std::find(missing.begin(), missing.end(), v) == missing.end())
        missing.push_back(v);
    std::vector<Eigen::RowVectorXd> fresh(missing.size());
    parallel_for(static_cast<int>(missing.size()), threads, [&](int i) {
      fresh[static_cast<std::size_t>(i)] = support(missing[static_cast<std::size_t>(i)]);
    });
    for (std::size_t i = 0; i < missing.size(); ++i) support_of[missing[i]] = std::move(fresh[i]);
    for (int k = 0; k < K; ++k) Lambda.row(k) = o.sparsity * support_of.at(peak[static_cast<std::size_t>(k)]);
    // Components: ADMM on 1/2 |X - W C|^2 + sum Lambda |C|_group, split C = Z, from Z = C.
    const Eigen::MatrixXd G = W.transpose() * W + o.rho * Eigen::MatrixXd::Identity(K, K);
    const Eigen::LLT<Eigen::MatrixXd> llt(G);
    if (llt.info() != Eigen::Success) throw Error("SPLOCS: ADMM system not positive definite");
    // Each ADMM step solves G C = rhs for a chunk's K by 3m block: a product with G^-1 (row j of G^-1 weighs
    // the rhs rows into C's row j), which the column kernel runs on rows kept contiguous (row-major). Solved
    // column-major, then stored row-major (a solve into a row-major matrix rounds differently).
    const RowMatrix G_inverse = Eigen::MatrixXd(llt.solve(Eigen::MatrixXd::Identity(K, K)));
    std::vector<double> data(static_cast<std::size_t>(chunks)), sparse(static_cast<std::size_t>(chunks));
    const RowMatrix minus_W = -W;  // row f: the weights of face f's residual, X_f - sum_k W_fk Z_k
    parallel_for(chunks, threads, [&](int q) {
      const Eigen::Index v0 = q * chunk, m = std::min(chunk, nv - v0), c0 = 3 * v0, cols = 3 * m;
      // The chunk's face rows, and a row pointer per row of a K or #faces by 3m row-major block.
      std::vector<const double*> faces_in(static_cast<std::size_t>(nf));
      for (Eigen::Index f = 0; f < nf; ++f) faces_in[static_cast<std::size_t>(f)] = X_rows.row(f).data() + c0;
      const auto rows_of = [](auto& M) {
        std::vector<decltype(M.data())> p(static_cast<std::size_t>(M.rows()));
        for (Eigen::Index r = 0; r < M.rows(); ++r) p[static_cast<std::size_t>(r)] = M.row(r).data();
        return p;
      };
      RowMatrix c = RowMatrix::Zero(K, cols);  // W^T X: row j weighs the face rows by W's column j
      add_weighted_columns(rows_of(c).data(), static_cast<std::size_t>(K), cols, faces_in.data(), W.data(),
                           static_cast<std::size_t>(nf));
      RowMatrix Z = C.middleCols(c0, cols), Uq = U.middleCols(c0, cols), Cq(K, cols), rhs(K, cols);
      const auto out = rows_of(Cq), in = rows_of(rhs);
      for (int a = 0; a < o.admm_iterations; ++a) {
        rhs = c + o.rho * (Z - Uq);
        Cq.setZero();
        add_weighted_columns(out.data(), static_cast<std::size_t>(K), cols, in.data(), G_inverse.data(),
                             static_cast<std::size_t>(K));
        Z = Cq + Uq;
        for (Eigen::Index v = 0; v < m; ++v)
          for (int k = 0; k < K; ++k) {
            auto z = Z.block<1, 3>(k, 3 * v);
            const double len = z.norm();
            const double shrink = len > 0 ? std::max(0.0, 1.0 - Lambda(k, v0 + v) / o.rho / len) : 0.0;
            z *= shrink;
          }
        Uq += Cq - Z;
      }
      U.middleCols(c0, cols) = Uq;
      C.middleCols(c0, cols) = Z;
      RowMatrix residual(nf, cols);
      for (Eigen::Index f = 0; f < nf; ++f) residual.row(f) = X_rows.row(f).segment(c0, cols);
      add_weighted_columns(rows_of(residual).data(), static_cast<std::size_t>(nf), cols, rows_of(Z).data(),
                           minus_W.data(), static_cast<std::size_t>(K));
      data[static_cast<std::size_t>(q)] = residual.squaredNorm();
      double sp = 0;
      for (Eigen::Index v = 0; v < m; ++v)
        for (int k = 0; k < K; ++k) sp += Lambda(k, v0 + v) * Z.block<1, 3>(k, 3 * v).norm();
      sparse[static_cast<std::size_t>(q)] = sp;
    });
    SplocsIteration rec;
    for (int q = 0; q < chunks; ++q) {
      rec.data += data[static_cast<std::size_t>(q)];
      rec.sparsity += sparse[static_cast<std::size_t>(q)];
    }
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out.history.push_back(rec);
    p.step();
  }
  p.done();
  out.components = C / out.scale;
  out.weights = W;
  return out;
}

SplocsShared::SplocsShared(int components, int fits) : components_(components), fits_(fits) {
  if (components < 1 || fits < 1) throw Error("SPLOCS: a shared cache needs at least 1 component and 1 fit");
}

void SplocsShared::check_key(const std::vector<double>& key) {
  std::lock_guard<std::mutex> lock(m_);
  if (key_.empty())
    key_ = key;
  else if (key_ != key)
    throw Error("SPLOCS: a shared cache is for fits on the same faces with the same support-map options");
}

const mesh::HeatGeodesics& SplocsShared::geodesics(const mesh::Vertices& V, const mesh::Triangles& T,
                                                   double time_factor) {
  std::lock_guard<std::mutex> lock(m_);  // one factorisation; the other fit waits for it
  if (!geo_) geo_ = std::make_unique<mesh::HeatGeodesics>(V, T, time_factor);
  return *geo_;
}

std::optional<Eigen::RowVectorXd> SplocsShared::support(Eigen::Index v) const {
  std::lock_guard<std::mutex> lock(m_);
  const auto it = support_.find(v);
  if (it == support_.end()) return std::nullopt;
  return it->second;
}

void SplocsShared::keep_support(Eigen::Index v, const Eigen::RowVectorXd& s) {
  std::lock_guard<std::mutex> lock(m_);
  support_.emplace(v, s);  // another fit's equal map may have come first: either is it
}

std::shared_ptr<const SplocsShared::Initialisation> SplocsShared::initialisation() {
  std::unique_lock<std::mutex> lock(m_);
  cv_.wait(lock, [&] { return !computing_; });
  if (init_) return init_;
  computing_ = true;
  return nullptr;
}

void SplocsShared::publish(std::shared_ptr<const Initialisation> init) {
  std::lock_guard<std::mutex> lock(m_);
  init_ = std::move(init);
  computing_ = false;
  cv_.notify_all();
}

void SplocsShared::abandon() {
  std::lock_guard<std::mutex> lock(m_);
  computing_ = false;
  cv_.notify_all();
}

void SplocsShared::fit_done() {
  std::lock_guard<std::mutex> lock(m_);
  if (++done_ < fits_) return;
  geo_.reset();
  support_.clear();
  init_.reset();
}

std::string splocs_energy_csv(const SplocsModel& model) {
  std::ostringstream s;
  s << "iteration,data_term,sparsity_term,seconds\n";
  for (std::size_t i = 0; i < model.history.size(); ++i) {
    const auto& h = model.history[i];
    s << i + 1 << "," << h.data << "," << h.sparsity << "," << h.seconds << "\n";
  }
  return s.str();
}

}  // namespace partface::baselines
