#include "partface/select/measurement_selection.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/QR>

#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/random.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/aligned_distance.hpp"

namespace partface::select {

void PartPredictionData::prepare() {
  const Eigen::Index c = mean.size() / 3;
  mean_xyz.resize(3 * c);
  basis_xyz.resize(3 * c, basis.cols());
  for (Eigen::Index v = 0; v < c; ++v)
    for (Eigen::Index a = 0; a < 3; ++a) {
      mean_xyz(a * c + v) = mean(3 * v + a);
      if (basis.cols() > 0) basis_xyz.row(a * c + v) = basis.row(3 * v + a);
    }
  if (weights.size() != 0 && weights.size() != c)
    throw Error("prediction data: " + std::to_string(weights.size()) + " vertex weights for a part of " +
                std::to_string(c) + " vertices");
  total_weight = weights.size() ? weights.sum() : static_cast<double>(c);
  if (!(total_weight > 0))
    throw Error("prediction data: the part's vertex weights sum to no positive weight");
  truth_centred.clear();
  for (const auto& t : truth) {
    if (t.rows() != c) throw Error("prediction data: a truth has another vertex count than the part");
    if (weights.size() == 0)
      truth_centred.push_back(t.rowwise() - t.colwise().mean());
    else
      truth_centred.push_back(t.rowwise() - (weights.transpose() * t) / total_weight);
  }
  // Row j of face i's matrix: basis_j's moments with Q_i, column-major 3 x 3; one product per coordinate a
  // over every face's Q side by side (c by 3 #faces), the basis rows weighted.
  const auto faces = static_cast<Eigen::Index>(truth_centred.size());
  Eigen::MatrixXd Q_all(c, 3 * faces);
  for (Eigen::Index i = 0; i < faces; ++i)
    Q_all.middleCols(3 * i, 3) = truth_centred[static_cast<std::size_t>(i)];
  basis_moments.assign(truth_centred.size(), Eigen::MatrixXd(basis.cols(), 9));
  if (basis.cols() == 0) return;  // a part with no eigenvector selected: no moments
  for (int a = 0; a < 3; ++a) {
    const auto rows = basis_xyz.middleRows(a * c, c);
    const Eigen::MatrixXd P = weights.size()
                                  ? Eigen::MatrixXd((weights.asDiagonal() * rows).transpose() * Q_all)
                                  : Eigen::MatrixXd(rows.transpose() * Q_all);  // k by 3 #faces
    for (Eigen::Index i = 0; i < faces; ++i)
      for (int b = 0; b < 3; ++b)
        basis_moments[static_cast<std::size_t>(i)].col(3 * b + a) = P.col(3 * i + b);
  }
}

namespace {

// The faces a mapping is fitted on (train columns) and the faces it predicts (columns of [train |
// validation]).
struct Split {
  std::vector<Eigen::Index> fit, eval;
  Eigen::MatrixXd B_fit;  // k by #fit: the fit faces' weights (gathered once, read by every candidate)
};

// In-sample (folds 0): one split, fitted on every train face, predicting every face. k-fold: the train
// faces dealt into k folds by a seeded shuffle; split f predicts fold f from the others.
std::vector<Split> make_splits(const PartPredictionData& d, int folds, std::uint64_t seed) {
  const Eigen::Index nt = d.Z_train.cols(), nv = d.Z_validation.cols();
  std::vector<Split> out;
  if (folds == 0) {
    Split s;
    for (Eigen::Index i = 0; i < nt; ++i) s.fit.push_back(i);
    for (Eigen::Index i = 0; i < nt + nv; ++i) s.eval.push_back(i);
    s.B_fit = d.B_train;
    out.push_back(std::move(s));
    return out;
  }
  if (folds < 2 || folds > nt) {
    throw Error("measurement selection: " + std::to_string(folds) + " folds for " + std::to_string(nt) +
                " train faces (use 2 to " + std::to_string(nt) + ", or 0 for in-sample)");
  }
  std::vector<Eigen::Index> order(static_cast<std::size_t>(nt));
  for (Eigen::Index i = 0; i < nt; ++i) order[static_cast<std::size_t>(i)] = i;
  SplitMix64 rng(seed);
  for (std::size_t i = order.size(); i > 1; --i)  // Fisher-Yates
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.next() % i)]);
  std::vector<int> fold_of(static_cast<std::size_t>(nt));
  for (std::size_t i = 0; i < order.size(); ++i)
    fold_of[static_cast<std::size_t>(order[i])] = static_cast<int>(i % static_cast<std::size_t>(folds));
  for (int f = 0; f < folds; ++f) {
    Split s;
    for (Eigen::Index i = 0; i < nt; ++i)
      (fold_of[static_cast<std::size_t>(i)] == f ? s.eval : s.fit).push_back(i);
    s.B_fit = d.B_train(Eigen::all, s.fit);
    out.push_back(std::move(s));
  }
  return out;
}

// Measurement m's z-scores at faces `cols` of [train | validation].
Eigen::VectorXd z_at(const PartPredictionData& d, int m, const std::vector<Eigen::Index>& cols) {
  const Eigen::Index nt = d.Z_train.cols();
  Eigen::VectorXd z(static_cast<Eigen::Index>(cols.size()));
  for (std::size_t j = 0; j < cols.size(); ++j)
    z(static_cast<Eigen::Index>(j)) = cols[j] < nt ? d.Z_train(m, cols[j]) : d.Z_validation(m, cols[j] - nt);
  return z;
}

// The design rows of `set` at faces `cols` (#set + 1 by #cols, the last row ones).
Eigen::MatrixXd design(const PartPredictionData& d, const std::vector<int>& set,
                       const std::vector<Eigen::Index>& cols) {
  Eigen::MatrixXd F(static_cast<Eigen::Index>(set.size()) + 1, static_cast<Eigen::Index>(cols.size()));
  for (std::size_t k = 0; k < set.size(); ++k) F.row(static_cast<Eigen::Index>(k)) = z_at(d, set[k], cols);
  F.row(F.rows() - 1).setOnes();
  return F;
}

// The mapping with `set`, fitted on a split's fit faces, applied to its eval faces: the design rows, the
// reconstructed part of each eval face and, per eval face, the moments the alignment needs.
struct Fit {
  const Split* split = nullptr;
  Eigen::MatrixXd F_fit, F_eval;        // #set + 1 by #fit / #eval
  Eigen::MatrixXd X;                    // 3c by #eval, coordinates split as in mean_xyz
  std::vector<Eigen::Matrix3d> H;       // per eval face: sum_v x_v q_v^T (q the centred truth)
  std::vector<Eigen::Vector3d> centre;  // per eval face: the centroid of x
  int rank = 0;
};

// The (weighted) centroid of x split by coordinate (3c).
Eigen::Vector3d centroid(const PartPredictionData& d, const double* x) {
  using Col = Eigen::Map<const Eigen::VectorXd>;
  using Array = Eigen::Map<const Eigen::ArrayXd>;
  const Eigen::Index c = d.mean.size() / 3;
  if (d.weights.size() == 0) return {Array(x, c).mean(), Array(x + c, c).mean(), Array(x + 2 * c, c).mean()};
  return Eigen::Vector3d(d.weights.dot(Col(x, c)), d.weights.dot(Col(x + c, c)),
                         d.weights.dot(Col(x + 2 * c, c))) /
         d.total_weight;
}

// sum_v w_v x_v q_v^T for x split by coordinate (3c) and Q (c by 3), w the part's weights (1 without).
Eigen::Matrix3d moments(const PartPredictionData& d, const double* x, const mesh::Vertices& Q) {
  const Eigen::Index c = Q.rows();
  Eigen::Matrix3d H;
  for (int a = 0; a < 3; ++a) {
    const Eigen::Map<const Eigen::VectorXd> xa(x + a * c, c);
    if (d.weights.size())
      H.row(a) = xa.cwiseProduct(d.weights).transpose() * Q;
    else
      H.row(a) = xa.transpose() * Q;
  }
  return H;
}

// The reconstruction runs in `threads` blocks of eval faces (the same product per column: the results do not
// depend on the thread count).
Fit fit_and_reconstruct(const PartPredictionData& d, const Split& s, const std::vector<int>& set,
                        int threads) {
  Fit f;
  f.split = &s;
  const regression::PartMapping map = regression::fit_mapping(d.Z_train(Eigen::all, s.fit), s.B_fit, set);
  f.F_fit = design(d, set, s.fit);
  f.F_eval = design(d, set, s.eval);
  f.rank = map.rank;
  // X = basis (M F_eval), or (basis M) F_eval where the set is small beside the eigenvectors and eval faces
  // (the every-eigenvector model: k = 134, #set + 1 <= 34): the fewer products.
  const Eigen::Index n = f.F_eval.cols(), k = map.M.rows(), s1 = map.M.cols();
  const bool through_set = s1 * (k + n) < k * n;
  Eigen::MatrixXd basis_M, W;  // 3c by #set + 1, or k by #eval
  if (through_set)
    basis_M = d.basis_xyz * map.M;
  else
    W = map.M * f.F_eval;
  const Eigen::MatrixXd& left = through_set ? basis_M : d.basis_xyz;
  const Eigen::MatrixXd& right = through_set ? f.F_eval : W;
  f.X.resize(d.basis_xyz.rows(), n);
  f.H.resize(static_cast<std::size_t>(n));
  f.centre.resize(static_cast<std::size_t>(n));
  const int blocks = static_cast<int>(std::max<Eigen::Index>(1, std::min<Eigen::Index>(threads, n)));
  parallel_for(blocks, blocks, [&](int b) {
    const Eigen::Index lo = n * b / blocks, hi = n * (b + 1) / blocks;
    auto X = f.X.middleCols(lo, hi - lo);
    X.noalias() = left * right.middleCols(lo, hi - lo);
    X.colwise() += d.mean_xyz;
    for (Eigen::Index i = lo; i < hi; ++i) {
      const auto k = static_cast<std::size_t>(i);
      f.H[k] = moments(d, f.X.col(i).data(), d.truth_centred[static_cast<std::size_t>(s.eval[k])]);
      f.centre[k] = centroid(d, f.X.col(i).data());
    }
  });
  return f;
}

std::vector<Fit> fit_all(const PartPredictionData& d, const std::vector<Split>& splits,
                         const std::vector<int>& set, int threads = 1) {
  std::vector<Fit> out;
  for (const auto& s : splits) out.push_back(fit_and_reconstruct(d, s, set, threads));
  return out;
}

// Mean distance of the part p = x + u g (3c each, coordinates split) to the centred truth Q (c by 3) after
// the rigid alignment of the part (lib/README.md §3), given p's moments H = sum_v w_v p_v q_v^T (which is
// the centred cross-covariance, Q being centred) and (weighted) centroid. One pass over the vertices.
double aligned_error(const PartPredictionData& pd, const double* x, const double* g, double u,
                     const mesh::Vertices& Q, const Eigen::Matrix3d& H, const Eigen::Vector3d& centre) {
  const Eigen::Matrix3d R = mesh::rotation_from_covariance(H);
  mesh::DistanceTerms d = mesh::split_terms(x, g, u, Q.data(), Q.rows());
  if (pd.weights.size()) d.w = pd.weights.data();
  mesh::set_alignment(d, R, centre);
  return mesh::distance_sum(d) / pd.total_weight;
}

// Per eval face of every split, in split order.
std::vector<double> errors_of(const std::vector<Fit>& fits, const PartPredictionData& d, int threads = 1) {
  std::vector<std::pair<const Fit*, Eigen::Index>> at;
  for (const auto& f : fits)
    for (Eigen::Index i = 0; i < f.X.cols(); ++i) at.emplace_back(&f, i);
  std::vector<double> err(at.size());
  parallel_for(static_cast<int>(at.size()), threads, [&](int j) {
    const auto& [f, i] = at[static_cast<std::size_t>(j)];
    const auto k = static_cast<std::size_t>(i);
    err[static_cast<std::size_t>(j)] =
        aligned_error(d, f->X.col(i).data(), nullptr, 0.0,
                      d.truth_centred[static_cast<std::size_t>(f->split->eval[k])], f->H[k], f->centre[k]);
  });
  return err;
}

void check_prepared(const PartPredictionData& d) {
  if (static_cast<Eigen::Index>(d.truth.size()) != d.Z_train.cols() + d.Z_validation.cols()) {
    throw Error("measurement selection: one truth per train and validation face is needed");
  }
  if (d.truth_centred.size() != d.truth.size()) throw Error("prediction data: call prepare() first");
}

// A candidate's errors, per eval face of every split, as the rank-one update of the current fits: adding
// measurement z to a full-rank design changes every face's predicted weights by a rank-one term
// (Frisch-Waugh): with r the residual of z's fit-face values on the current design rows and u_f the same
// residual at face f, W_new(:, f) = W(:, f) + gamma u_f, gamma = B_fit r / |r|^2. So a candidate's
// reconstruction is X + g u^T with g = basis gamma, and only the alignments remain per face.
struct RankOneUpdate {
  std::vector<Eigen::VectorXd> u, gamma;  // per split: #eval, k
};

// The update of candidate m, or none when some split needs the exact refit (a rank-deficient set, or z
// (nearly) in the span of the set: the pseudo-inverse's rank rule decides).
std::optional<RankOneUpdate> rank_one_update(const PartPredictionData& d, const std::vector<Fit>& fits,
                                             const std::vector<Eigen::HouseholderQR<Eigen::MatrixXd>>& qrs,
                                             int m) {
  RankOneUpdate up;
  for (std::size_t s = 0; s < fits.size(); ++s) {
    const Fit& fit = fits[s];
    const Eigen::VectorXd z_fit = z_at(d, m, fit.split->fit), z_eval = z_at(d, m, fit.split->eval);
    const Eigen::VectorXd beta = qrs[s].solve(z_fit);
    const Eigen::VectorXd r = z_fit - fit.F_fit.transpose() * beta;
    const double r2 = r.squaredNorm();
    if (!(r2 > 1e-12 * z_fit.squaredNorm())) return std::nullopt;
    up.u.push_back(z_eval - fit.F_eval.transpose() * beta);
    up.gamma.push_back(fit.split->B_fit * r / r2);
  }
  return up;
}

// g = basis gamma of every update (columns of one 3c by #updates matrix per split), as weighted_column_sum
// sums each, in one pass over the basis.
std::vector<Eigen::MatrixXd> directions(const PartPredictionData& d,
                                        const std::vector<const RankOneUpdate*>& updates, std::size_t splits,
                                        int threads) {
  std::vector<Eigen::MatrixXd> out;
  for (std::size_t s = 0; s < splits; ++s) {
    Eigen::MatrixXd Gamma(d.basis_xyz.cols(), static_cast<Eigen::Index>(updates.size()));
    for (std::size_t c = 0; c < updates.size(); ++c)
      Gamma.col(static_cast<Eigen::Index>(c)) = updates[c]->gamma[s];
    out.push_back(weighted_column_sums(d.basis_xyz, Gamma, threads));
  }
  return out;
}

// The distance terms of candidate `up` (its g per split: g[s], 3c values) at every eval face of every split,
// in split order, written to out[0], out[stride], ...: the alignment from the moments, no pass over the part.
void candidate_terms(const PartPredictionData& d, const std::vector<Fit>& fits, const RankOneUpdate& up,
                     const std::vector<const double*>& g, mesh::DistanceTerms* out, std::size_t stride) {
  std::size_t at = 0;
  for (std::size_t s = 0; s < fits.size(); ++s) {
    const Fit& fit = fits[s];
    const Eigen::VectorXd& u = up.u[s];
    const Eigen::VectorXd& gamma = up.gamma[s];
    const Eigen::Vector3d g_centre = centroid(d, g[s]);
    for (Eigen::Index i = 0; i < fit.X.cols(); ++i, at += stride) {
      const auto k = static_cast<std::size_t>(fit.split->eval[static_cast<std::size_t>(i)]);
      // The candidate's moments in reduced coordinates: g = basis gamma, so sum_v g_v q_v^T is
      // sum_j gamma_j (basis_j's moments), precomputed per face.
      const Eigen::Matrix<double, 9, 1> gm = d.basis_moments[k].transpose() * gamma;  // column-major 3 x 3
      const Eigen::Matrix3d G = Eigen::Map<const Eigen::Matrix3d>(gm.data());
      const auto j = static_cast<std::size_t>(i);
      const mesh::Vertices& Q = d.truth_centred[k];
      mesh::DistanceTerms& t = out[at];
      t = mesh::split_terms(fit.X.col(i).data(), g[s], u(i), Q.data(), Q.rows());
      if (d.weights.size()) t.w = d.weights.data();
      mesh::set_alignment(t, mesh::rotation_from_covariance(fit.H[j] + u(i) * G),
                          fit.centre[j] + u(i) * g_centre);
    }
  }
}

// The errors of every updated candidate (per candidate, per eval face of every split), the same bits as
// aligned_error one by one. The terms face-major (a face's candidates side by side), then one blocked pass
// (distance_sums) per thread over a range of faces: every candidate's g, shared by the faces, is read from
// cache instead of once per face from memory (on a 100k-vertex part the pass was bandwidth-bound).
std::vector<std::vector<double>> batched_errors(const PartPredictionData& d, const std::vector<Fit>& fits,
                                                const std::vector<const RankOneUpdate*>& updated,
                                                const std::vector<Eigen::MatrixXd>& G, int threads) {
  const std::size_t nc = updated.size();
  std::size_t faces = 0;
  for (const auto& f : fits) faces += static_cast<std::size_t>(f.X.cols());
  std::vector<mesh::DistanceTerms> terms(faces * nc);
  parallel_for(static_cast<int>(nc), threads, [&](int c) {
    std::vector<const double*> g;
    for (const auto& Gs : G) g.push_back(Gs.col(c).data());
    candidate_terms(d, fits, *updated[static_cast<std::size_t>(c)], g, terms.data() + c, nc);
  });
  std::vector<std::vector<double>> out(nc, std::vector<double>(faces));
  if (nc == 0) return out;
  const int blocks = static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(threads, faces)));
  parallel_for(blocks, blocks, [&](int b) {
    const std::size_t lo = faces * static_cast<std::size_t>(b) / static_cast<std::size_t>(blocks),
                      hi = faces * static_cast<std::size_t>(b + 1) / static_cast<std::size_t>(blocks);
    const std::vector<mesh::DistanceTerms> mine(terms.begin() + static_cast<std::ptrdiff_t>(lo * nc),
                                                terms.begin() + static_cast<std::ptrdiff_t>(hi * nc));
    const std::vector<double> sums = mesh::distance_sums(mine);
    for (std::size_t f = lo; f < hi; ++f)
      for (std::size_t c = 0; c < nc; ++c) out[c][f] = sums[(f - lo) * nc + c] / d.total_weight;
  });
  return out;
}

}  // namespace

std::vector<double> prediction_errors(const PartPredictionData& d, const std::vector<int>& set) {
  check_prepared(d);
  const auto splits = make_splits(d, 0, 0);
  return errors_of(fit_all(d, splits, set), d);
}

std::vector<double> held_out_errors(const PartPredictionData& d, const std::vector<int>& set, int folds,
                                    std::uint64_t seed) {
  check_prepared(d);
  if (folds < 2) throw Error("held-out errors need at least 2 folds");
  const auto splits = make_splits(d, folds, seed);
  const auto e = errors_of(fit_all(d, splits, set), d);
  std::vector<double> out(e.size());
  std::size_t k = 0;
  for (const auto& s : splits)
    for (Eigen::Index i : s.eval) out[static_cast<std::size_t>(i)] = e[k++];
  return out;
}

MeasurementSelection select_measurements(const PartPredictionData& d,
                                         const MeasurementSelectionOptions& opt) {
  check_prepared(d);
  const int nm = static_cast<int>(d.Z_train.rows());
  const auto splits = make_splits(d, opt.folds, opt.seed);
  MeasurementSelection out;
  std::vector<Fit> fits = fit_all(d, splits, {}, opt.threads);
  std::vector<double> current = errors_of(fits, d, opt.threads);
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  double current_mean = mean(current);
  out.trajectory.push_back({0, -1, current_mean, 0.0, 0.0});
  for (int step = 1;; ++step) {
    std::vector<int> cand;
    for (int m = 0; m < nm; ++m)
      if (!d.constant[static_cast<std::size_t>(m)] &&
          std::find(out.selected.begin(), out.selected.end(), m) == out.selected.end())
        cand.push_back(m);
    if (cand.empty()) {
      out.stop_reason = "no candidate left";
      break;
    }
    bool incremental = opt.incremental;
    for (const auto& f : fits) incremental = incremental && f.rank == static_cast<int>(f.F_fit.rows());
    std::vector<Eigen::HouseholderQR<Eigen::MatrixXd>> qrs;
    if (incremental)
      for (const auto& f : fits) qrs.emplace_back(f.F_fit.transpose());
    // Every candidate's update, then their directions in one pass over the basis, then their errors.
    std::vector<std::optional<RankOneUpdate>> updates(cand.size());
    if (incremental)
      parallel_for(static_cast<int>(cand.size()), opt.threads, [&](int c) {
        updates[static_cast<std::size_t>(c)] =
            rank_one_update(d, fits, qrs, cand[static_cast<std::size_t>(c)]);
      });
    std::vector<const RankOneUpdate*> updated;
    std::vector<std::ptrdiff_t> column(cand.size(), -1);  // a candidate's column of the directions
    for (std::size_t c = 0; c < cand.size(); ++c)
      if (updates[c]) {
        column[c] = static_cast<std::ptrdiff_t>(updated.size());
        updated.push_back(&*updates[c]);
      }
    const auto G = directions(d, updated, fits.size(), opt.threads);
    const auto batched = batched_errors(d, fits, updated, G, opt.threads);
    std::vector<double> dge(cand.size()), dni(cand.size());
    parallel_for(static_cast<int>(cand.size()), opt.threads, [&](int c) {
      const int m = cand[static_cast<std::size_t>(c)];
      std::vector<double> refit;
      if (column[static_cast<std::size_t>(c)] < 0) {
        auto set = out.selected;
        set.push_back(m);
        refit = errors_of(fit_all(d, splits, set), d);
      }
      const std::vector<double>& e =
          column[static_cast<std::size_t>(c)] >= 0
              ? batched[static_cast<std::size_t>(column[static_cast<std::size_t>(c)])]
              : refit;
      int improved = 0;
      for (std::size_t i = 0; i < e.size(); ++i) improved += e[i] < current[i];
      dge[static_cast<std::size_t>(c)] = mean(e);
      dni[static_cast<std::size_t>(c)] = static_cast<double>(improved) / static_cast<double>(e.size());
    });
    auto norm = [](const std::vector<double>& v, std::size_t i) {
      const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
      return *hi > *lo ? (v[i] - *lo) / (*hi - *lo) : 0.0;
    };
    std::size_t best = 0;
    double best_q = -std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < cand.size(); ++c) {
      const double q = norm(dni, c) + 1.0 - norm(dge, c);
      if (q > best_q) {
        best_q = q;
        best = c;
      }
    }
    if (dge[best] > current_mean && dni[best] < 0.5) {
      out.stop_reason = "best candidate raises D_GE with D_NI below 50%";
      break;
    }
    out.selected.push_back(cand[best]);
    fits = fit_all(d, splits, out.selected, opt.threads);  // the set's exact fit: no drift from the updates
    current = errors_of(fits, d, opt.threads);
    current_mean = mean(current);
    out.trajectory.push_back({step, cand[best], dge[best], dni[best], best_q});
  }
  return out;
}

}  // namespace partface::select
