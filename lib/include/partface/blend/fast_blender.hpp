#pragma once
// The fast blender (lib/README.md §5 "Speed"): the blend of a part model precomputed once per model, the
// part order it keeps the vertices in, and the face states of the eigenvector selection.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "partface/blend/blender.hpp"
#include "partface/model/part_model.hpp"

namespace partface::blend {

// The order a fast blender keeps the vertices in (FastBlender::Face): part 0's vertices, then part 1's, ...;
// within a part the blend region's (inner: Blender::inner()) first, by connected component and row, then the
// rest, so a response lands on a few contiguous runs of positions. order is empty when the parts do not
// partition the vertices.
struct PartOrder {
  std::vector<int> order;                          // position -> vertex
  std::array<int, parts::kNumParts + 1> offset{};  // each part's first position
  std::vector<int> component_of_row;               // per inner row, its connected component of the region
};
PartOrder part_order(const mesh::Mesh& reference, const parts::PartMask& mask, const std::vector<int>& inner);
// The vertices, ascending, that a face state reads of its truth at the D_GE points a fast blender over this
// region gives for these weights and max_points (FastBlender::error_points): it needs no responses, so a
// build can keep only these rows of its faces before the fast blender is made (EvaluationSet::truth_rows).
std::vector<int> error_point_vertices(const mesh::Mesh& reference, const parts::PartMask& mask,
                                      const std::vector<int>& inner, const Eigen::VectorXd& weights,
                                      int max_points);

// Precompute once per model, blend many (lib/README.md §5 "Speed"): for fixed rotations the blend is linear
// in the part weights, so the Dirichlet solves of w_d ∘ L applied to each part's mean and eigenvectors (the
// mask's with the boundary term) are done once; a blend is then a small dense product per part, 3x3 Kabsch
// iterations on precombined cross-covariances, and one assembly. Agrees with Blender::blend to round-off.
class FastBlender {
 public:
  // C[d][e]: cross-covariance of part d's core (d a blend part) with part e's response there.
  using Covariances = std::array<std::array<Eigen::Matrix3d, parts::kNumParts>, parts::kNumBlendParts>;
  // Responses for the first max_components[d] eigenvectors of each part (clamped to what the part has).
  // float32: the eigenvector responses (and the mask's basis outside the blend region) are also kept in
  // single precision for blend() and response(), which read half the bytes (the products are memory-bound);
  // the means stay double, the error is about 1e-6 mm (tests check 1e-4 mm). The selection's Face and
  // add_component always use double.
  enum class Precision { float64, float32 };
  // Where the mask's reconstruction outside the blend region is read from: a copy of those rows of the mask's
  // basis (copy: the blender depends on no object living on), or the model's mask basis itself (view: the
  // model must outlive the blender and keep its mask basis; on a dense template those rows are most of the
  // fast blender, 0.30 GB on the 1.5 mm remesh; the parts' core rows likewise). The same numbers either way,
  // so the same bits; a view's blend() gathers those rows on each call (the selection's face states read them
  // in place).
  enum class Storage { copy, view };
  static constexpr Eigen::Index kBilinearBudget = Eigen::Index(1) << 21;  // 16 MB
  // bilinear_budget: the most doubles the core covariances' bilinear terms may take (below).
  FastBlender(const model::PartModel& model, const Blender& blender,
              const std::array<int, parts::kNumParts>& max_components,
              Precision precision = Precision::float64, Eigen::Index bilinear_budget = kBilinearBudget,
              Storage storage = Storage::copy);

  // H_d(b) = G_d0 + sum_j b_j G_dj: the inner-region solve of part d's target, on the rows of the blend
  // region that part d can reach (`response_rows(d)`; the Dirichlet problem decouples across the region's
  // connected components), #rows by 3.
  Eigen::MatrixXd response(int d, const Eigen::VectorXd& b) const;
  // response(d, *b) for each b, each column of the responses read once for all of them (float32).
  std::vector<Eigen::MatrixXd> responses(int d, const std::vector<const Eigen::VectorXd*>& bs) const;
  void add_component(int d, int j, double weight, Eigen::MatrixXd& H) const;  // H += weight * G_dj
  // Indices into inner(), in part order (see part_order_), not ascending.
  const std::vector<int>& response_rows(int d) const { return rows_[d]; }

  // on_iteration gets each iteration's face (assembled only when it is given).
  BlendResult blend(const model::PartWeights& b, const BlendOptions& options = {},
                    const OnIteration& on_iteration = {}) const;
  // blend(b) for each b (no iteration callback), the responses computed together: the same faces, bit for
  // bit, for less memory traffic.
  std::vector<BlendResult> blend_many(const std::vector<model::PartWeights>& bs,
                                      const BlendOptions& options = {}) const;
  // The same from responses already computed (the selection reuses the parts that did not change).
  BlendResult blend_responses(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                              const model::PartWeights& b, const BlendOptions& options = {},
                              const OnIteration& on_iteration = {}) const;

  const std::array<int, parts::kNumParts>& max_components() const { return max_; }
  const parts::PartMask& mask() const { return mask_; }

  // One face under growing eigenvector counts, for the eigenvector selection's inner loop: D_GE to the
  // face's truth of the blend with the current counts, or with one part's next eigenvector added, without
  // copying responses or assembling a #V by 3 face (the same blend and error as blend_responses and
  // geometric_error, to round-off). Counts start at 0. Not thread-safe per object (scratch space); one
  // object per face.
  struct Run {
    int row = 0, position = 0, length = 0;  // response rows row.. land on positions position..
  };
  // Where a Face takes D_GE: each part's positions (all of them, or a grid quadrature of a part with more
  // than max_points, mesh::grid_quadrature) as slots in part order, with the slot's weight. One per
  // selection, shared by its faces.
  struct ErrorPoints {
    std::array<int, parts::kNumParts + 1> offset{};       // each part's first slot
    std::vector<int> position;                            // slot -> position (ascending)
    Eigen::VectorXd weight;                               // per slot; empty: 1 each
    std::array<std::vector<Run>, parts::kNumParts> runs;  // each response's rows landing on runs of slots
    std::vector<int> outside_slot, outside_row;           // the outside rows at slots: slot, row k
    bool sampled = false;                                 // some part is a quadrature
  };
  // weights: D_GE's vertex weights (#V, error_weights), empty for the per-vertex means; max_points <= 0:
  // every position.
  ErrorPoints error_points(const Eigen::VectorXd& weights, int max_points) const;
  // The bytes of one face's state in double (BasicFace<double>) at these points: its truth at the slots,
  // responses, cores and outside rows.
  std::size_t face_state_bytes(const ErrorPoints& points) const;

  // S: the scalar the state is stored in. double: the selection's numbers as they have always been; float:
  // half the memory (a 1.5 mm template's state is 2.4 MB a face), the arithmetic still in double (each value
  // read is widened; the responses, cores and outside rows rounded once per added eigenvector), so D_GE moves
  // by about 1e-5 mm. Face is the double state.
  template <typename S>
  class BasicFace {
   public:
    using Field = Eigen::Matrix<S, Eigen::Dynamic, 3>;  // #rows by 3, column-major
    // truth: the aligned face (#V by 3); b: its full projections (project_face); weights: D_GE's vertex
    // weights (#V, error_weights), empty for the per-vertex means. Every vertex counts.
    BasicFace(const FastBlender& blender, const mesh::Vertices& truth, model::PartWeights b,
              const Eigen::VectorXd& weights = {});
    // D_GE at `points` (blender.error_points; it outlives the face).
    // rows: the truth holds only some rows, vertex v's at rows[v] (null: all of them, v's at v).
    BasicFace(const FastBlender& blender, const ErrorPoints& points, const mesh::Vertices& truth,
              model::PartWeights b, const std::vector<int>* rows = nullptr);
    // candidate = -1: the current counts; d: part d with counts[d] + 1 eigenvectors.
    model::GeometricError error(const BlendOptions& options, int candidate = -1) const;
    void add(int d);  // part d gains its next eigenvector
    const std::array<int, parts::kNumParts>& counts() const { return counts_; }

   private:
    void init(const mesh::Vertices& truth, const std::vector<int>* rows);
    Eigen::Matrix3d covariance(int d, int e) const;  // C[d][e] of the current state (a pass over d's core)
    void update_moments(int d);  // the moments that involve part d (its core, response or next column)
    const FastBlender* fb_;
    std::shared_ptr<const ErrorPoints> owned_;  // the points of the every-vertex constructor
    const ErrorPoints* points_;
    model::PartWeights b_;
    std::array<int, parts::kNumParts> counts_{};
    Field truth_;  // #slots by 3, centred per part (weighted when weights are given)
    std::array<double, parts::kNumParts> part_weight_{};  // each part's total weight (its count unweighted)
    std::array<Field, parts::kNumParts> H_;               // current responses (#rows by 3)
    std::array<Field, parts::kNumBlendParts> core_;       // current core positions, centred
    // The mask reconstruction outside the blend region at the outside slots (points_->outside_slot).
    Field base_;
    Covariances C_;
    // With q_d, g_e the next eigenvector's centred core columns (c_d by 3) and response (#rows_e by 3), a
    // candidate's covariances are C_ plus these moments times its weight w (no pass over the cores):
    //   next_g_[d][e] = core_d^T g_e,  next_q_[d][e] = q_d^T H_e,  next_qg_[d] = q_d^T g_d (on d's core
    //   rows), C[d][c] = C_[d][c] + w next_g_[d][c] (d != c),  C[c][e] = C_[c][e] + w next_q_[c][e] (e != c),
    //   C[c][c] = C_[c][c] + w (next_g_[c][c] + next_q_[c][c]) + w^2 next_qg_[c].
    Covariances next_g_, next_q_;
    std::array<Eigen::Matrix3d, parts::kNumBlendParts> next_qg_;
    // D_GE's per-part alignment needs sum_k w_k x_k q_k^T and sum_k w_k x_k over the part's positions (q the
    // centred truth, w the vertex weights). The face there is the outside rows plus sum_e R_e (H_e + w g_e),
    // so these sums come from the same sums of each piece: a candidate's alignments cost O(1), not passes
    // over the assembled face.
    struct PartSums {
      Eigen::Matrix3d xq = Eigen::Matrix3d::Zero();
      Eigen::Vector3d x = Eigen::Vector3d::Zero();
    };
    using Sums = std::array<PartSums, parts::kNumParts>;  // per part
    // The sums of part d's next column (and the mask's next outside column); fresh: of its response (and the
    // outside rows) too, otherwise those were updated by add().
    void update_sums(int d, bool fresh);
    std::array<Sums, parts::kNumParts> h_sums_, g_sums_;  // per response e: of H_e and of its next column
    Sums base_sums_, outside_next_sums_;  // the outside rows of base_, and of the mask's next column there
    // The face being evaluated at the slots lives in a scratch per thread (one state per face would hold a
    // #slots by 3 copy each); the scratch remembers whose outside rows, at which version of base_, it holds.
    struct Id {  // unique per state, a copy included
      std::uint64_t value = next();
      Id() = default;
      Id(const Id&) : value(next()) {}
      Id& operator=(const Id&) {
        value = next();
        return *this;
      }
      static std::uint64_t next();
    };
    Id id_;
    std::uint64_t outside_version_ = 1;  // bumped when base_ changes
  };
  using Face = BasicFace<double>;

 private:
  template <typename>
  friend class BasicFace;
  // The rotation iterations of the blend (iterate_rotations) from the cross-covariances C[d][e] of part d's
  // core with part e's response; `each` gets every iteration's solve rotations.
  static RotationIterations blend_rotations(const Covariances& C, const BlendOptions& options,
                                            const std::function<void(int, const Rotations&)>& each = {});

  // C[d][e] from the part weights alone (blend(): H_e = response(e, b_e)), or by a pass over the cores.
  Covariances weight_covariances(const model::PartWeights& b) const;
  Covariances response_covariances(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                                   const model::PartWeights& b) const;
  // Part d's core for each weight set: core mean + core basis b (3 n_c), the basis's columns summed in order
  // for all the sets in one read of it (core/kernels.hpp).
  std::vector<Eigen::VectorXd> core_shapes(int d, const std::vector<const Eigen::VectorXd*>& bs) const;
  // The pass over the cores, given each blend part's core shape.
  Covariances core_covariances(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                               const std::array<const Eigen::VectorXd*, parts::kNumBlendParts>& core) const;
  BlendResult finish(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                     const model::PartWeights& b, const Covariances& C, const BlendOptions& options,
                     const OnIteration& on_iteration) const;
  mesh::Vertices assemble(const std::array<const Eigen::MatrixXd*, parts::kNumParts>& H,
                          const std::array<Eigen::Matrix3d, parts::kNumParts>& R,
                          const model::PartWeights& b) const;

  // Everything a blend needs is copied in: the fast blender depends on no object living on.
  parts::PartMask mask_;
  int num_vertices_ = 0;
  std::vector<int> inner_;  // the blend region's free vertices (the Blender's inner())
  std::array<int, parts::kNumParts> max_{};
  std::array<std::vector<int>, parts::kNumParts> rows_;       // inner rows each part's response covers
  std::array<Eigen::MatrixXd, parts::kNumParts> G_;           // (#rows * 3) by (1 + max_d), #rows x 3 blocks
  std::array<Eigen::VectorXd, parts::kNumParts> core_mean_;   // 3c, part d's core vertices
  std::array<Eigen::MatrixXd, parts::kNumParts> core_basis_;  // 3c by max_d (Storage::copy; view: empty)
  std::array<const pca::PcaBasis*, parts::kNumParts> core_view_{};  // Storage::view: the model's part
  // The same columns centred, each a c by 3 column-major block (the x's, then the y's, then the z's).
  std::array<Eigen::MatrixXd, parts::kNumParts> core_centred_;
  // core_in_[d][e]: positions of part d's core rows within response_rows(e); empty when e cannot reach d.
  std::array<std::array<std::vector<int>, parts::kNumParts>, parts::kNumBlendParts> core_in_;
  // C[d][e] is bilinear in (1, b_d) and (1, b_e): with a = (1, b_d), c = (1, b_e),
  //   C[d][e] = sum_ij a_i c_j Q_di^T G_ej   (Q_d0 the centred core mean, Q_di its centred eigenvectors,
  // G_ej part e's responses at the core's rows). bilinear_[d][e] holds Q_di^T G_ej (3 x 3, column-major) in
  // rows 9i.. 9i+8 and column j: a blend's covariances then cost 9 (1 + k_d)(1 + k_e) products each instead
  // of a pass over the core. Empty when e cannot reach d's core; not built (bilinear_ready_ false) when all
  // of them would exceed the constructor's bilinear_budget doubles (default kBilinearBudget; a blender for
  // every eigenvector: blend() makes the pass).
  std::array<std::array<Eigen::MatrixXd, parts::kNumParts>, parts::kNumBlendParts> bilinear_;
  bool bilinear_ready_ = false;
  // The mask reconstruction outside the blend region (every vertex there is a mask vertex): outside vertex
  // k's rows of eigenvector j are outside_column(j)[outside_from_[k] + 0, 1, 2].
  std::vector<int> outside_;
  Eigen::VectorXd outside_mean_;
  Eigen::MatrixXd outside_basis_;                  // Storage::copy: 3 #outside by #components; view: empty
  const Eigen::MatrixXd* outside_view_ = nullptr;  // Storage::view: the model's mask basis
  std::vector<Eigen::Index> outside_from_;         // per outside vertex, its first row (copy: 3k)
  const double* outside_column(Eigen::Index j) const {
    return outside_view_ ? outside_view_->col(j).data() : outside_basis_.col(j).data();
  }
  Precision precision_ = Precision::float64;
  std::array<Eigen::MatrixXf, parts::kNumParts> G32_;  // float32: G_'s eigenvector columns
  Eigen::MatrixXf outside_basis32_;
  // Part order: the vertices of part 0, then part 1, ... (the parts partition the vertices).
  std::array<int, parts::kNumParts + 1> part_offset_{};  // each part's first position
  std::vector<int> part_order_;                          // position -> vertex
  std::array<std::vector<Run>, parts::kNumParts> runs_;
  mesh::Vertices reference_;         // the template (error_points' grid)
  std::vector<int> outside_at_;      // per outside vertex, its position
  bool mask_covers_region_ = false;  // the mask's response rows are the whole blend region
};

}  // namespace partface::blend
