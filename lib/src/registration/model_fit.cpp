#include "partface/registration/model_fit.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/pca/pca.hpp"
#include "partface/registration/nonrigid_icp.hpp"

namespace partface::registration {
namespace {

// sqrt(mean over every part's eigenvectors of (b_j / sd_j)^2).
double shape_sd_of(const model::PartModel& m, const model::PartWeights& b) {
  double sum = 0;
  int components = 0;
  for (int d = 0; d < parts::kNumParts; ++d)
    for (Eigen::Index j = 0; j < b[d].size(); ++j) {
      sum += b[d](j) * b[d](j) / std::max(m.parts[d].variance(j), 1e-12);
      ++components;
    }
  return components ? std::sqrt(sum / components) : 0.0;
}

// The composed face of the part weights b (#V by 3, the model's frame): each vertex where its own part puts
// it, as mapping::composite of model::part_positions (Eq. 1's parts) without their five full copies; the
// parts on the threads (the largest, the mask, first), each writing only its own vertices.
mesh::Vertices compose_face(const model::PartModel& m, const model::PartWeights& b, int threads) {
  mesh::Vertices V = m.reference.V;
  parallel_for(parts::kNumParts, threads, [&](int i) {
    const int d = (i + static_cast<int>(parts::Part::mask)) % parts::kNumParts;
    const auto& part = m.parts[d];
    const mesh::Vertices X = pca::reconstruct(part, b[d]);
    for (std::size_t r = 0; r < part.domain.size(); ++r)
      if (m.mask.labels[static_cast<std::size_t>(part.domain[r])] == d)
        V.row(part.domain[r]) = X.row(static_cast<Eigen::Index>(r));
  });
  return V;
}

// A linear shape model of the template in blocks: vertex v moves with block block_of[v] at its row row[v],
// x_v = mean_b(row) + basis_b(row) w_b (3 rows each); block_of -1: the vertex keeps its place.
struct Blocks {
  struct Block {
    const Eigen::MatrixXd* basis = nullptr;  // 3 n_b by at least k
    const Eigen::VectorXd* mean = nullptr;   // 3 n_b
    Eigen::VectorXd variance;                // k: the prior's sd^2 per weight
    int k = 0;
    int chunks = 1;  // the kept rows in this many shares of one round's sums, each on a thread
  };
  std::vector<Block> blocks;
  std::vector<int> order;          // the blocks in the order the threads take them (the largest first)
  std::vector<int> block_of, row;  // #V
};

// The part model's parts as blocks (vertex v in part labels[v], the composed face of Eq. 1's parts).
Blocks part_blocks(const model::PartModel& m, const std::array<int, parts::kNumParts>& count) {
  const auto n = m.reference.V.rows();
  Blocks B;
  B.block_of.assign(static_cast<std::size_t>(n), -1);
  B.row.assign(static_cast<std::size_t>(n), -1);
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto& dom = m.parts[d].domain;
    for (std::size_t r = 0; r < dom.size(); ++r)
      if (m.mask.labels[static_cast<std::size_t>(dom[r])] == d) {
        B.block_of[static_cast<std::size_t>(dom[r])] = d;
        B.row[static_cast<std::size_t>(dom[r])] = static_cast<int>(r);
      }
    Blocks::Block blk;
    blk.basis = &m.parts[d].basis;
    blk.mean = &m.parts[d].mean;
    blk.k = count[d];
    blk.variance = m.parts[d].variance.head(count[d]);
    B.blocks.push_back(std::move(blk));
    B.order.push_back((d + static_cast<int>(parts::Part::mask)) % parts::kNumParts);
  }
  return B;
}

// The parts' joint prior: the train faces' part weights stacked (sum_d k_d by #train; the model's scores),
// their principal directions U and sds s, so that the part weights b = W c with W = U diag(s) and
// c ~ N(0, I) over the faces the model was built from: the parts move together as in a face, with at most
// #train - 1 weights instead of sum_d k_d. The block's rows are the vertices that may pair or hold a
// landmark (3 rows each: B_d(v) W_d and the part's mean at v), so a dense template's back of the head costs
// nothing; the face itself is composed from the parts' weights W c (every vertex, Eq. 1's parts).
struct JointPrior {
  std::array<Eigen::MatrixXd, parts::kNumParts> W;  // k_d by r
  Eigen::MatrixXd basis;                            // 3 #rows by r
  Eigen::VectorXd mean;                             // 3 #rows
  Eigen::VectorXd variance;                         // r ones
  Eigen::VectorXd scale;                            // r: s, the joint weights' sds in the part weights
  Blocks blocks;                                    // one block, its rows as above
};

// On the heap, so that its block's pointers to its basis and mean stay valid; null when the model has no
// scores for the weights fitted (or too few faces).
std::unique_ptr<const JointPrior> joint_prior(const model::PartModel& m, const Blocks& parts_blocks,
                                              const ModelFitOptions& o) {
  Eigen::Index K = 0, T = -1;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const int k = parts_blocks.blocks[static_cast<std::size_t>(d)].k;
    if (m.scores[d].rows() < k || (T >= 0 && m.scores[d].cols() != T)) return nullptr;
    T = m.scores[d].cols();
    K += k;
  }
  if (T < 3 || K == 0) return nullptr;
  Eigen::MatrixXd S(K, T);
  Eigen::Index at = 0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const int k = parts_blocks.blocks[static_cast<std::size_t>(d)].k;
    S.middleRows(at, k) = m.scores[d].topRows(k);
    at += k;
  }
  S.colwise() -= S.rowwise().mean();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(S, Eigen::ComputeThinU);
  const Eigen::VectorXd& sigma = svd.singularValues();
  Eigen::Index r = 0;
  while (r < sigma.size() && sigma(r) > 1e-9 * sigma(0)) ++r;
  if (r == 0) return nullptr;
  const Eigen::MatrixXd W =
      svd.matrixU().leftCols(r) * (sigma.head(r) / std::sqrt(static_cast<double>(T - 1))).asDiagonal();
  auto owned = std::make_unique<JointPrior>();
  JointPrior& J = *owned;
  J.scale = sigma.head(r) / std::sqrt(static_cast<double>(T - 1));
  at = 0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const int k = parts_blocks.blocks[static_cast<std::size_t>(d)].k;
    J.W[d] = W.middleRows(at, k);
    at += k;
  }
  const auto n = m.reference.V.rows();
  std::vector<char> used(static_cast<std::size_t>(n), o.active.empty());
  for (Eigen::Index v = 0; v < n && !o.active.empty(); ++v)
    used[static_cast<std::size_t>(v)] = o.active[static_cast<std::size_t>(v)];
  for (const auto& l : o.landmarks)
    for (int v : l.vertices) used[static_cast<std::size_t>(v)] = 1;
  Blocks& B = J.blocks;
  B.block_of.assign(static_cast<std::size_t>(n), -1);
  B.row.assign(static_cast<std::size_t>(n), -1);
  int rows = 0;
  for (Eigen::Index v = 0; v < n; ++v)
    if (used[static_cast<std::size_t>(v)] && parts_blocks.block_of[static_cast<std::size_t>(v)] >= 0) {
      B.block_of[static_cast<std::size_t>(v)] = 0;
      B.row[static_cast<std::size_t>(v)] = rows++;
    }
  J.basis.resize(3 * rows, r);
  J.mean.resize(3 * rows);
  for (Eigen::Index v = 0; v < n; ++v) {
    const int q = B.row[static_cast<std::size_t>(v)];
    if (q < 0) continue;
    const int d = parts_blocks.block_of[static_cast<std::size_t>(v)];
    const Eigen::Index pr = parts_blocks.row[static_cast<std::size_t>(v)];
    const int k = parts_blocks.blocks[static_cast<std::size_t>(d)].k;
    J.mean.segment<3>(3 * q) = m.parts[d].mean.segment<3>(3 * pr);
    J.basis.middleRows<3>(3 * q).noalias() = m.parts[d].basis.block(3 * pr, 0, 3, k) * J.W[d];
  }
  J.variance = Eigen::VectorXd::Ones(r);
  Blocks::Block blk;
  blk.basis = &J.basis;
  blk.mean = &J.mean;
  blk.variance = J.variance;
  blk.chunks = 4;  // one block: its rows' sums on the threads
  blk.k = static_cast<int>(r);
  B.blocks.push_back(std::move(blk));
  B.order = {0};
  return owned;
}

struct Schedule {
  int iterations = 0, anneal_iterations = 0, stride = 1;
  double lambda_start = 1, lambda = 1;
  // The prior's centre per block (empty: zero, the mean face): lambda ||(w - anchor) / sd||^2.
  std::vector<Eigen::VectorXd> anchor;
  // The landmarks' fade follows this prior weight (0: the round's), so that they keep the weight they had
  // at the end of the annealing in the rounds after it.
  double landmark_lambda = 0;
};

// Rounds of pairs, pose and shape (the header's objective) on the blocks' weights w, from fit.pose.
// compose: the face (#V by 3, the model's frame) of the weights; part_weights: the part model's weights of
// them (for ModelFit::shape_sd).
void run_rounds(const model::PartModel& m, const ScanSurface& scan, const Blocks& blocks,
                const std::function<mesh::Vertices(const std::vector<Eigen::VectorXd>&)>& compose,
                const std::function<model::PartWeights(const std::vector<Eigen::VectorXd>&)>& part_weights,
                const Schedule& sched, const ModelFitOptions& o, std::vector<Eigen::VectorXd>& w,
                bool& shape_sd_taken, ModelFit& fit) {
  const auto n = m.reference.V.rows();
  const mesh::Triangles& tri = scan.triangles;
  const Eigen::MatrixXd& scan_normals = scan.normals;
  const std::vector<char>& on_boundary = scan.on_boundary;
  const double cos_limit = std::cos(o.max_normal_angle_deg * 3.14159265358979323846 / 180.0);
  const auto nb = static_cast<int>(blocks.blocks.size());
  const std::vector<int>& row = blocks.row;
  const std::vector<int>& block_of = blocks.block_of;
  // Per block, the point-to-point Gram matrix sum_v B_v^T B_v over every active vertex of the block, once:
  // an iteration subtracts its rejected vertices' terms (few) instead of summing its kept ones (many).
  // The annealing rounds on every stride-th active vertex (coarse), the rest on all (fine).
  const int stride = std::max(1, sched.stride);
  std::vector<char> coarse_flags(static_cast<std::size_t>(n), 0);
  {
    int seen = 0;
    for (Eigen::Index v = 0; v < n; ++v)
      if (o.active.empty() || o.active[static_cast<std::size_t>(v)])
        coarse_flags[static_cast<std::size_t>(v)] = seen++ % stride == 0;
  }
  struct Level {
    std::vector<std::vector<int>> part_active;
    std::vector<Eigen::MatrixXd> gram;
  };
  const auto level_of = [&](const std::vector<char>& flags) {
    Level L;
    L.part_active.resize(static_cast<std::size_t>(nb));
    L.gram.resize(static_cast<std::size_t>(nb));
    for (Eigen::Index v = 0; v < n; ++v)
      if ((flags.empty() || flags[static_cast<std::size_t>(v)]) && row[static_cast<std::size_t>(v)] >= 0)
        L.part_active[static_cast<std::size_t>(block_of[static_cast<std::size_t>(v)])].push_back(
            static_cast<int>(v));
    for (int d = 0; d < nb; ++d) {
      const auto& blk = blocks.blocks[static_cast<std::size_t>(d)];
      const int k = blk.k;
      const auto& act = L.part_active[static_cast<std::size_t>(d)];
      Eigen::MatrixXd G(3 * static_cast<Eigen::Index>(act.size()), k);
      for (std::size_t q = 0; q < act.size(); ++q)
        G.middleRows<3>(3 * static_cast<Eigen::Index>(q)) =
            blk.basis->block(3 * row[static_cast<std::size_t>(act[q])], 0, 3, k);
      L.gram[static_cast<std::size_t>(d)] = G.transpose() * G;
    }
    return L;
  };
  const Level fine_level = level_of(o.active);
  const Level coarse_level = stride > 1 ? level_of(coarse_flags) : Level{};
  std::vector<char> kept_flag(static_cast<std::size_t>(n), 0);
  std::vector<mesh::SurfacePoint> previous;  // the last round's closest points, each search's start
  for (int it = 0; it <= sched.iterations; ++it) {
    // Eq.: lambda_it = lambda_start (lambda / lambda_start)^(it / anneal), then lambda.
    const double lambda =
        it >= sched.anneal_iterations
            ? sched.lambda
            : sched.lambda_start * std::pow(sched.lambda / sched.lambda_start,
                                            static_cast<double>(it) / std::max(1, sched.anneal_iterations));
    // The face-or-not measure at a fixed prior weight, whatever the final one (a softer end bends the faces'
    // weights further from the mean too).
    if (!shape_sd_taken && lambda <= o.shape_sd_lambda) {
      fit.shape_sd = shape_sd_of(m, part_weights(w));
      shape_sd_taken = true;
    }
    fit.face = compose(w);
    fit.placed = transform(fit.pose, fit.face);
    if (it == sched.iterations) break;
    const bool coarse = stride > 1 && it < sched.anneal_iterations;
    if (stride > 1 && it == sched.anneal_iterations) previous.clear();  // no hints for the newly active
    const std::vector<char>& active_flags = coarse ? coarse_flags : o.active;
    const Level& level = coarse ? coarse_level : fine_level;
    const auto& part_active = level.part_active;
    const auto& gram = level.gram;
    // Each search starts from the previous round's answer (the face moves little between rounds).
    previous = scan.closest(fit.placed, active_flags, o.threads, previous);
    const auto& closest = previous;
    const mesh::Vertices U = mesh::interpolate(tri, scan.V, closest);
    const mesh::Vertices N = mesh::vertex_normals(mesh::Mesh{fit.placed, m.reference.F});
    std::vector<int> kept;
    std::fill(kept_flag.begin(), kept_flag.end(), 0);
    double sum = 0;
    int active = 0;
    for (Eigen::Index v = 0; v < n; ++v) {
      if (!active_flags.empty() && !active_flags[static_cast<std::size_t>(v)]) continue;
      ++active;
      const auto& c = closest[static_cast<std::size_t>(v)];
      if (c.distance > o.max_distance) continue;
      if (o.reject_boundary && on_boundary[static_cast<std::size_t>(c.triangle)]) continue;
      if (N.row(v).dot(scan_normals.row(c.triangle)) < cos_limit) continue;
      kept.push_back(static_cast<int>(v));
      kept_flag[static_cast<std::size_t>(v)] = 1;
      sum += c.distance * c.distance;
    }
    if (kept.size() < 10)
      throw Error(
          "registration: fewer than 10 of the template's face vertices found the scan: it holds too little "
          "of a "
          "face, or none");
    fit.rms = std::sqrt(sum / static_cast<double>(kept.size()));
    fit.matched = static_cast<double>(kept.size()) / std::max(1, active);
    // Point-to-plane with a little point-to-point (mu): the pairs may slide along the surface, so the fit
    // converges in a few rounds where point-to-point alone creeps (closest points pull only along the normal
    // at first); the shape's features, not the pairs, then decide where each vertex goes along the surface.
    constexpr double mu = 0.1;
    // One Gauss-Newton step in the pose and every part's weights together. The pose's step is a small
    // rotation w about the pairs' centroid and a translation (the 6-vector x_p, J_p = [-[p]x, I] per point),
    // a part's the change of its weights; both at the current pose, so that the parts, coupled only through
    // the pose, are eliminated (the Schur complement on the 6 by 6 pose block). Solving the pose and then
    // the shape one after the other converges slowly: a part's weights can mimic a rigid move, and the
    // two steps undo each other (on six hard scans, the correspondence error's median 0.89 -> 0.67 mm).
    Eigen::RowVector3d centroid = Eigen::RowVector3d::Zero();
    for (int v : kept) centroid += fit.placed.row(v);
    centroid /= static_cast<double>(kept.size());
    const auto cross_matrix = [](const Eigen::Vector3d& p) {  // [p]x
      Eigen::Matrix3d px;
      px << 0, -p(2), p(1), p(2), 0, -p(0), -p(1), p(0), 0;
      return px;
    };
    Eigen::Matrix<double, 6, 6> App = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> gp = Eigen::Matrix<double, 6, 1>::Zero();
    for (int v : kept) {
      const Eigen::Vector3d p = (fit.placed.row(v) - centroid).transpose();
      const Eigen::Vector3d nrm = scan_normals.row(closest[static_cast<std::size_t>(v)].triangle).transpose();
      const Eigen::Vector3d e = (U.row(v) - fit.placed.row(v)).transpose();
      Eigen::Matrix<double, 6, 1> j;
      j << p.cross(nrm), nrm;
      App += j * j.transpose();
      gp += j * nrm.dot(e);
      Eigen::Matrix<double, 3, 6> J;
      J << -cross_matrix(p), Eigen::Matrix3d::Identity();
      App += mu * J.transpose() * J;
      gp += mu * J.transpose() * e;
    }
    // Given landmarks fade with the prior (they place the face while it is stiff; later the pairs know more
    // than a landmark's noise).
    const double beta2 =
        o.landmark_weight * o.landmark_weight *
        std::pow((sched.landmark_lambda > 0 ? sched.landmark_lambda : lambda) / o.lambda_start,
                 o.landmark_fade) /
        (coarse ? stride : 1);
    for (const auto& l : o.landmarks) {
      Eigen::Vector3d at = Eigen::Vector3d::Zero();
      for (std::size_t k = 0; k < l.vertices.size(); ++k)
        at += l.weights[k] * fit.placed.row(l.vertices[k]).transpose();
      Eigen::Matrix<double, 3, 6> J;
      J << -cross_matrix(at - centroid.transpose()), Eigen::Matrix3d::Identity();
      App += beta2 * J.transpose() * J;
      gp += beta2 * J.transpose() * (l.target - at);
    }
    const Eigen::Matrix3d R = fit.pose.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = fit.pose.topRightCorner<3, 1>();
    // A block's kept rows, in chunks of rows (Block::chunks, fixed: the sums do not depend on the threads):
    // each chunk's share of A_pd and the right side (its C^T C goes where share_of is told).
    struct Share {
      Eigen::MatrixXd Apd;  // 6 by k
      Eigen::VectorXd rhs;  // k
    };
    std::vector<std::vector<int>> mine_of(static_cast<std::size_t>(nb));
    for (int v : kept) {
      const int d = block_of[static_cast<std::size_t>(v)];
      if (d >= 0 && row[static_cast<std::size_t>(v)] >= 0) mine_of[static_cast<std::size_t>(d)].push_back(v);
    }
    // The rows [begin, end) of block d's kept rows: A_pd's and the right side's share; C^T C added into
    // *into (the lower half).
    const auto share_of = [&](int d, std::size_t begin, std::size_t end, Eigen::MatrixXd* into) {
      const auto& blk = blocks.blocks[static_cast<std::size_t>(d)];
      const Eigen::MatrixXd& basis = *blk.basis;
      const Eigen::VectorXd& mean = *blk.mean;
      const int k = blk.k;
      const auto& mine = mine_of[static_cast<std::size_t>(d)];
      // The kept vertices stacked: G (3 rows each: B_v, point-to-point) and C (one row each: n'^T B_v,
      // point-to-plane; n' the normal in the model's frame), so that A_d = mu G^T G + C^T C + prior.
      const auto rows = static_cast<Eigen::Index>(end - begin);
      Eigen::MatrixXd G(3 * rows, k), C(rows, k);
      Eigen::VectorXd g(3 * rows), c(rows);
      // A_pd = sum_v J_p^T (n n^T + mu I) R B_v = sum_v (p x n; n) C_v + mu ([p]x R B_v; R B_v), and
      // [p]x R = R [p']x with p' = R^T p: so Jn^T C plus mu (R sum_v [p'_v]x B_v; R sum_v B_v), each sum a
      // product of a column of P' with every third row of G (no per-vertex 3 by k products).
      Eigen::MatrixXd Jn(rows, 6), Pm(rows, 3);
      for (Eigen::Index q = 0; q < rows; ++q) {
        const int v = mine[begin + static_cast<std::size_t>(q)];
        const Eigen::Index r = row[static_cast<std::size_t>(v)];
        const Eigen::Vector3d nrm =
            scan_normals.row(closest[static_cast<std::size_t>(v)].triangle).transpose();
        const Eigen::Vector3d nm = R.transpose() * nrm;
        const Eigen::Vector3d e = R.transpose() * (U.row(v).transpose() - t) - mean.segment<3>(3 * r);
        G.middleRows<3>(3 * q) = basis.block(3 * r, 0, 3, k);
        g.segment<3>(3 * q) = e;
        C.row(q) = nm.transpose() * G.middleRows<3>(3 * q);
        c(q) = nm.dot(e);
        const Eigen::Vector3d p = (fit.placed.row(v) - centroid).transpose();
        Jn.row(q) << p.cross(nrm).transpose(), nrm.transpose();
        Pm.row(q) = (R.transpose() * p).transpose();
      }
      Share sh;
      sh.Apd = Eigen::MatrixXd::Zero(6, k);
      if (rows > 0) {
        sh.Apd.noalias() = Jn.transpose() * C;
        using Strided = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
        const Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic> every_third(3 * rows, 3);
        const Strided Gx(G.data(), rows, k, every_third), Gy(G.data() + 1, rows, k, every_third),
            Gz(G.data() + 2, rows, k, every_third);
        Eigen::Matrix<double, 3, Eigen::Dynamic> sum_b(3, k), sum_pb(3, k);
        sum_b.row(0) = Gx.colwise().sum();
        sum_b.row(1) = Gy.colwise().sum();
        sum_b.row(2) = Gz.colwise().sum();
        sum_pb.row(0) = Pm.col(1).transpose() * Gz - Pm.col(2).transpose() * Gy;
        sum_pb.row(1) = Pm.col(2).transpose() * Gx - Pm.col(0).transpose() * Gz;
        sum_pb.row(2) = Pm.col(0).transpose() * Gy - Pm.col(1).transpose() * Gx;
        sh.Apd.topRows<3>().noalias() += mu * R * sum_pb;
        sh.Apd.bottomRows<3>().noalias() += mu * R * sum_b;
        // + C^T C, the lower half; Eigen's blocking divides by zero on an empty product.
        into->selfadjointView<Eigen::Lower>().rankUpdate(C.transpose());
      }
      sh.rhs = mu * G.transpose() * g;
      sh.rhs.noalias() += C.transpose() * c;
      return sh;
    };
    // mu G^T G: the block's Gram less its rejected vertices' terms.
    const auto gram_kept = [&](int d) {
      const auto& blk = blocks.blocks[static_cast<std::size_t>(d)];
      const int k = blk.k;
      Eigen::MatrixXd A = gram[static_cast<std::size_t>(d)];
      for (int v : part_active[static_cast<std::size_t>(d)])
        if (!kept_flag[static_cast<std::size_t>(v)]) {
          const auto Bv = blk.basis->block(3 * row[static_cast<std::size_t>(v)], 0, 3, k);
          A.noalias() -= Bv.transpose() * Bv;
        }
      A *= mu;
      return A;
    };
    // Per block (on the threads, the largest, the mask, first; a block of several chunks, its chunks): its
    // A_d, its coupling to the pose A_pd (6 by k), and A_d^-1 A_pd^T, A_d^-1 g_d for the elimination.
    std::vector<Eigen::MatrixXd> coupling(static_cast<std::size_t>(nb)),
        coupling_solved(static_cast<std::size_t>(nb));
    std::vector<Eigen::VectorXd> step_solved(static_cast<std::size_t>(nb));
    std::vector<Eigen::MatrixXd> A_of(static_cast<std::size_t>(nb));
    std::vector<Eigen::VectorXd> rhs_of(static_cast<std::size_t>(nb));
    struct Task {
      int d, chunk, chunks;
    };
    std::vector<Task> tasks;
    for (int i = 0; i < nb; ++i) {
      const int d = blocks.order[static_cast<std::size_t>(i)];
      const int chunks = std::max(1, blocks.blocks[static_cast<std::size_t>(d)].chunks);
      for (int q = 0; q < chunks; ++q) tasks.push_back({d, q, chunks});
    }
    std::vector<Share> shares(tasks.size());
    std::vector<Eigen::MatrixXd> chunk_CtC(tasks.size());
    parallel_for(static_cast<int>(tasks.size()), o.threads, [&](int i) {
      const Task& task = tasks[static_cast<std::size_t>(i)];
      const int d = task.d, k = blocks.blocks[static_cast<std::size_t>(d)].k;
      if (k == 0) return;
      const auto n_rows = mine_of[static_cast<std::size_t>(d)].size();
      const std::size_t begin = n_rows * static_cast<std::size_t>(task.chunk) / task.chunks,
                        end = n_rows * static_cast<std::size_t>(task.chunk + 1) / task.chunks;
      if (task.chunks == 1) {  // the whole block here: C^T C straight into A (one task writes A_of[d])
        A_of[static_cast<std::size_t>(d)] = gram_kept(d);
        Share sh = share_of(d, begin, end, &A_of[static_cast<std::size_t>(d)]);
        coupling[static_cast<std::size_t>(d)] = std::move(sh.Apd);
        rhs_of[static_cast<std::size_t>(d)] = std::move(sh.rhs);
      } else {
        chunk_CtC[static_cast<std::size_t>(i)] = Eigen::MatrixXd::Zero(k, k);
        shares[static_cast<std::size_t>(i)] =
            share_of(d, begin, end, &chunk_CtC[static_cast<std::size_t>(i)]);
      }
    });
    // A multi-chunk block's shares, summed in chunk order.
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      const Task& task = tasks[i];
      const auto d = static_cast<std::size_t>(task.d);
      if (task.chunks == 1 || blocks.blocks[d].k == 0) continue;
      if (task.chunk == 0) {
        A_of[d] = gram_kept(task.d);
        coupling[d] = std::move(shares[i].Apd);
        rhs_of[d] = std::move(shares[i].rhs);
      } else {
        coupling[d] += shares[i].Apd;
        rhs_of[d] += shares[i].rhs;
      }
      A_of[d].triangularView<Eigen::Lower>() += chunk_CtC[i];
    }
    parallel_for(nb, o.threads, [&](int i) {
      const int d = blocks.order[static_cast<std::size_t>(i)];
      const auto& blk = blocks.blocks[static_cast<std::size_t>(d)];
      const Eigen::MatrixXd& basis = *blk.basis;
      const Eigen::VectorXd& mean = *blk.mean;
      const int k = blk.k;
      if (k == 0) return;
      Eigen::MatrixXd& A = A_of[static_cast<std::size_t>(d)];
      Eigen::MatrixXd& Apd = coupling[static_cast<std::size_t>(d)];
      Eigen::VectorXd& rhs = rhs_of[static_cast<std::size_t>(d)];
      A = A.selfadjointView<Eigen::Lower>();
      // rhs: A_d b* = rhs would be the weights' solve at a fixed pose; the step's right side is rhs - A_d b.
      for (const auto& l : o.landmarks) {
        const bool here = std::all_of(l.vertices.begin(), l.vertices.end(), [&](int v) {
          return block_of[static_cast<std::size_t>(v)] == d && row[static_cast<std::size_t>(v)] >= 0;
        });
        if (!here) continue;
        Eigen::MatrixXd Bl = Eigen::MatrixXd::Zero(3, k);
        Eigen::Vector3d lmean = Eigen::Vector3d::Zero(), at = Eigen::Vector3d::Zero();
        for (std::size_t q = 0; q < l.vertices.size(); ++q) {
          const Eigen::Index r = row[static_cast<std::size_t>(l.vertices[q])];
          Bl += l.weights[q] * basis.block(3 * r, 0, 3, k);
          lmean += l.weights[q] * mean.segment<3>(3 * r);
          at += l.weights[q] * fit.placed.row(l.vertices[q]).transpose();
        }
        const Eigen::Vector3d target = R.transpose() * (l.target - t);
        A.noalias() += beta2 * Bl.transpose() * Bl;
        rhs.noalias() += beta2 * Bl.transpose() * (target - lmean);
        const Eigen::MatrixXd RB = R * Bl;
        Apd.topRows<3>().noalias() += beta2 * cross_matrix(at - centroid.transpose()) * RB;
        Apd.bottomRows<3>() += beta2 * RB;
      }
      // On the coarse rounds a pair stands for stride vertices: the prior and the landmarks weigh
      // 1 / stride as much against each.
      const double prior = coarse ? lambda / stride : lambda;
      for (int j = 0; j < k; ++j) A(j, j) += prior / std::max(blk.variance(j), 1e-12);
      if (!sched.anchor.empty())
        rhs.array() +=
            prior * sched.anchor[static_cast<std::size_t>(d)].array() / blk.variance.array().max(1e-12);
      const Eigen::VectorXd g_d = rhs - A * w[static_cast<std::size_t>(d)];
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
      coupling_solved[static_cast<std::size_t>(d)] =
          ldlt.solve(coupling[static_cast<std::size_t>(d)].transpose());
      step_solved[static_cast<std::size_t>(d)] = ldlt.solve(g_d);
    });
    // S x_p = g_p - sum_d A_pd A_d^-1 g_d with S = A_pp - sum_d A_pd A_d^-1 A_pd^T; then each part's step
    // A_d^-1 (g_d - A_pd^T x_p).
    Eigen::Matrix<double, 6, 6> S = App;
    Eigen::Matrix<double, 6, 1> r = gp;
    for (std::size_t d = 0; d < coupling.size(); ++d)
      if (blocks.blocks[d].k > 0) {
        S -= coupling[d] * coupling_solved[d];
        r -= coupling[d] * step_solved[d];
      }
    const Eigen::Matrix<double, 6, 1> x = S.ldlt().solve(r);
    for (std::size_t d = 0; d < coupling.size(); ++d)
      if (blocks.blocks[d].k > 0) w[d] += step_solved[d] - coupling_solved[d] * x;
    const Eigen::Vector3d w = x.head<3>();
    Eigen::Matrix3d dR = Eigen::Matrix3d::Identity();
    if (w.norm() > 0) dR = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    step.topLeftCorner<3, 3>() = dR;
    step.topRightCorner<3, 1>() = centroid.transpose() - dR * centroid.transpose() + x.tail<3>();
    fit.pose = step * fit.pose;
  }
}

}  // namespace

ModelFit fit_model(const model::PartModel& m, const mesh::Mesh& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& o) {
  return fit_model(m, ScanSurface(scan), start, o);
}

ModelFit fit_model(const model::PartModel& m, const ScanSurface& scan, const Eigen::Matrix4d& start,
                   const ModelFitOptions& o) {
  const auto n = m.reference.V.rows();
  if (!o.active.empty() && static_cast<Eigen::Index>(o.active.size()) != n)
    throw Error("registration: the active flags are for another vertex count than the model");
  ModelFit fit;
  for (const auto& l : o.landmarks)
    if (l.vertices.empty() || l.vertices.size() != l.weights.size() ||
        std::any_of(l.vertices.begin(), l.vertices.end(), [&](int v) { return v < 0 || v >= n; }))
      throw Error("registration: a landmark needs template vertices and one weight per vertex");
  if (!(o.lambda > 0) || !(o.lambda_start >= o.lambda) || o.anneal_iterations < 0 || o.iterations < 0 ||
      o.part_iterations < 0)
    throw Error("registration: the model fit needs 0 < lambda <= lambda_start and non-negative rounds");
  fit.pose = start;
  std::array<int, parts::kNumParts> count{};
  for (int d = 0; d < parts::kNumParts; ++d) {
    count[d] = o.every_eigenvector ? m.parts[d].num_components() : m.selected[d];
    fit.b[d] = Eigen::VectorXd::Zero(count[d]);
    if (const auto& w = o.start_weights[static_cast<std::size_t>(d)]; w.size() > 0) {
      if (w.size() < count[d])
        throw Error("registration: the start weights of part " + parts::part_names()[d] + " hold " +
                    std::to_string(w.size()) + " of its " + std::to_string(count[d]) + " eigenvectors");
      fit.b[d] = w.head(count[d]);
    }
  }
  const Blocks parts_blocks = part_blocks(m, count);
  const auto as_parts = [](const std::vector<Eigen::VectorXd>& w) {
    model::PartWeights b;
    for (int d = 0; d < parts::kNumParts; ++d) b[d] = w[static_cast<std::size_t>(d)];
    return b;
  };
  const auto compose_parts = [&](const std::vector<Eigen::VectorXd>& w) {
    return compose_face(m, as_parts(w), o.threads);
  };
  bool shape_sd_taken = false;
  const std::unique_ptr<const JointPrior> joint = o.joint_prior ? joint_prior(m, parts_blocks, o) : nullptr;
  fit.joint = joint != nullptr;
  if (joint) {
    // The annealed rounds in the joint space, then part_iterations rounds of the parts on their own.
    const auto to_parts = [&](const std::vector<Eigen::VectorXd>& c) {
      model::PartWeights b;
      for (int d = 0; d < parts::kNumParts; ++d) b[d] = joint->W[d] * c[0];
      return b;
    };
    const auto compose_joint = [&](const std::vector<Eigen::VectorXd>& c) {
      return compose_face(m, to_parts(c), o.threads);
    };
    // The start: the joint weights nearest the start weights (W = U diag(s), U orthonormal: c = s^-1 U^T b;
    // zero from the mean).
    std::vector<Eigen::VectorXd> c{Eigen::VectorXd::Zero(joint->blocks.blocks[0].k)};
    for (int d = 0; d < parts::kNumParts; ++d) c[0].noalias() += joint->W[d].transpose() * fit.b[d];
    c[0].array() /= joint->scale.array().square();
    run_rounds(
        m, scan, joint->blocks, compose_joint, to_parts,
        {o.iterations, o.anneal_iterations, std::max(1, o.coarse_stride), o.lambda_start, o.lambda, {}, 0}, o,
        c, shape_sd_taken, fit);
    fit.b = to_parts(c);
    if (o.part_iterations > 0) {
      std::vector<Eigen::VectorXd> w(fit.b.begin(), fit.b.end());
      run_rounds(m, scan, parts_blocks, compose_parts, as_parts,
                 {o.part_iterations, 0, 1, o.part_lambda, o.part_lambda, w, o.lambda}, o, w, shape_sd_taken,
                 fit);
      fit.b = as_parts(w);
    }
  } else {
    std::vector<Eigen::VectorXd> w(fit.b.begin(), fit.b.end());
    run_rounds(
        m, scan, parts_blocks, compose_parts, as_parts,
        {o.iterations, o.anneal_iterations, std::max(1, o.coarse_stride), o.lambda_start, o.lambda, {}, 0}, o,
        w, shape_sd_taken, fit);
    fit.b = as_parts(w);
  }
  if (!shape_sd_taken) fit.shape_sd = shape_sd_of(m, fit.b);
  return fit;
}

}  // namespace partface::registration
