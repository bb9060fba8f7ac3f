#pragma once
// Sparse localized deformation components (Neumann et al. 2013) as lib/README.md §9 pins them down from the
// reference implementation: data centred on the mean and scaled by 1/std, greedy initialisation from the
// vertex of largest residual, support maps from heat-method geodesics on the mean, then outer iterations of
// block-coordinate weight updates and ADMM on the components with per-vertex group soft-thresholding.
#include <Eigen/Core>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/mesh/heat_geodesics.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::baselines {

class SplocsShared;

// The rest shape the data is taken relative to and the geodesics are measured on: the mean of the faces
// (this project's default, as the reference's "average") or the first face (the reference's own default).
enum class SplocsRest { mean, first };

struct SplocsOptions {
  int components = 46;    // K
  double sparsity = 2.0;  // lambda
  double rho = 10.0;      // ADMM penalty
  double d_min = 0.1;     // support map, in units of splocs_extent (the reference's -0.5..0.5 box)
  double d_max = 0.7;
  SplocsRest rest = SplocsRest::mean;
  int outer_iterations = 10;
  int admm_iterations = 10;
  bool signed_weights =
      false;  // false: weights projected to >= 0 with max 1 (the reference); true: max|w| = 1
  double heat_time_factor = 10.0;  // t = factor * h^2
  int threads = 2;  // the ADMM's vertex chunks and the support maps (results do not depend on it)
  Reporter report;  // progress and notes (silent when empty)
  // Shared with other fits on the same faces (SplocsShared); null: this fit computes everything itself.
  std::shared_ptr<SplocsShared> shared;
};

struct SplocsIteration {
  double data = 0;      // |X - W C|^2 in the scaled units
  double sparsity = 0;  // sum_k sum_v Lambda_kv |C_kv|
  double seconds = 0;
};

struct SplocsModel {
  mesh::Vertices mean;                   // #V by 3 (mm): the rest shape (the mean or the first face)
  Eigen::MatrixXd components;            // K by 3#V (mm per unit weight), flat [x0 y0 z0 x1 ...] per row
  Eigen::MatrixXd weights;               // #faces by K: the fitted (constrained) weights of the input faces
  std::vector<SplocsIteration> history;  // per outer iteration
  double scale = 1;                      // the 1/std applied to the data
  double extent = 1;                     // mm: the length the geodesic distances are divided by
  SplocsRest rest = SplocsRest::mean;

  int num_components() const { return static_cast<int>(components.rows()); }
  // Component k as a #V by 3 displacement.
  mesh::Vertices component(int k) const;
};

// The reference's normalisation length (its preprocessing scales the whole sequence into a -0.5..0.5 box):
// the largest bounding-box extent of any one face, over every face and axis (mm).
double splocs_extent(const std::vector<mesh::Vertices>& faces);

// What fits of SPLOCS on the same faces, rest shape and support-map options share (the report fits K = 46 and
// K = ours' budget side by side): the rest shape's heat geodesics (factored once), the support maps by source
// vertex, and the greedy initialisation, computed once for `components` components (the first K of it are a
// K-component initialisation's, bit for bit: each component depends only on those before it). A fit with more
// components initialises on its own. Thread-safe; once `fits` fits have finished, it releases what it holds.
class SplocsShared {
 public:
  SplocsShared(int components, int fits);

  // Used by fit_splocs.
  struct Initialisation {
    Eigen::MatrixXd C, W;  // components() by 3#V, #faces by components()
  };
  int components() const { return components_; }
  // Checks that every fit shares the same data and options (throws otherwise).
  void check_key(const std::vector<double>& key);
  const mesh::HeatGeodesics& geodesics(const mesh::Vertices& V, const mesh::Triangles& T, double time_factor);
  std::optional<Eigen::RowVectorXd> support(Eigen::Index v) const;
  void keep_support(Eigen::Index v, const Eigen::RowVectorXd& s);
  // The initialisation once a fit has published it; null: the caller computes it, then publishes it (or
  // abandons, when it fails: another waiting fit then computes it). Blocks while another fit computes it.
  std::shared_ptr<const Initialisation> initialisation();
  void publish(std::shared_ptr<const Initialisation> init);
  void abandon();
  void fit_done();

 private:
  int components_, fits_, done_ = 0;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::vector<double> key_;
  std::unique_ptr<mesh::HeatGeodesics> geo_;
  std::map<Eigen::Index, Eigen::RowVectorXd> support_;
  std::shared_ptr<const Initialisation> init_;  // shared with the fits, never copied
  bool computing_ = false;
};

// faces: rigidly aligned, same topology as F (mm); options.rest picks the rest shape.
SplocsModel fit_splocs(const std::vector<mesh::Vertices>& faces, const mesh::Polygons& F,
                       const SplocsOptions& options = {});

// The column ranges (first, count) of a #faces by `columns` matrix (3 per vertex) that hold every column of a
// vertex with s(v) != 0, each starting at a multiple of 8 and ending at one or at the last column (never a
// single column): a row vector times those ranges gives each column the bits the whole product gives it.
// The greedy initialisation's component lives on its support only; its products run on these.
std::vector<std::pair<Eigen::Index, Eigen::Index>> splocs_column_ranges(const Eigen::RowVectorXd& s,
                                                                        Eigen::Index columns);

// The energy per outer iteration. Columns: iteration (1-based), data_term, sparsity_term, seconds.
std::string splocs_energy_csv(const SplocsModel& model);

// "mean" or "first" (throws on anything else), and back.
SplocsRest splocs_rest_from_name(const std::string& name);
std::string splocs_rest_name(SplocsRest rest);

}  // namespace partface::baselines
