#pragma once
// One model interface for every method of the comparison (ours local/global, global PCA, SPLOCS
// local/global, clustered PCA): project an aligned face, reconstruct, and edit by a measurement change, so
// each experiment runs every method through the same code path (lib/README.md §9-§10).
//
// A measurement edit is given as Δz (#measurements, z-scores, from mapping::measurement_delta: the same
// targets, coupling and locks for every method) plus the edited measurements, which decide what a local
// variant moves. Every method maps measurements to its weights the same way (§7): M = B [z_S; 1]^+ over the
// train faces' projections, S the union of the part model's selected measurement sets.
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "partface/baselines/clustered_pca.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/model/model_file.hpp"
#include "partface/regression/regression.hpp"

namespace partface::baselines {

using Coefficients = std::vector<Eigen::VectorXd>;  // one block per group: part, region, or the whole face

// A measurement edit as every method receives it: the request (ours runs it through edit::FaceEditor), the
// Δz its mapping is fed (mapping::measurement_delta on the input face), and the prescribed change of each
// edited measurement.
struct EditGoal {
  mapping::EditRequest request;
  Eigen::VectorXd dz;          // #measurements
  std::vector<int> edited;     // the edited measurements
  std::vector<double> change;  // per edited measurement: target - value on the input face (its unit)
};
// Builds the goal for `request` on a face with measurements f (#measurements).
EditGoal make_goal(const mapping::AnthropometricModel& a, const Eigen::VectorXd& f,
                   const mapping::EditRequest& request);

// Open loop (the paper's Fig. 15): the measurement change through the method's mapping, once. Closed loop:
// the method solves for its own coefficients until its reconstruction shows the prescribed change (one
// solver for all: edit::solve_closed_loop, smallest change in the method's Mahalanobis norm).
enum class Protocol { open_loop, closed_loop };

// One edit of one aligned face through a method: the unedited and the edited face (#V by 3).
struct FaceEdit {
  mesh::Vertices before, after;
  int iterations = 0;
  bool converged = true;
  Eigen::VectorXd displacement() const { return (after - before).rowwise().norm(); }  // #V, mm
};

// A face as a method holds it before any edit: the aligned input (#V by 3), its coefficients and their
// reconstruction (the `before` of every edit of it). project_face makes it once for many edits of one face.
struct ProjectedFace {
  mesh::Vertices face;
  Coefficients coefficients;
  mesh::Vertices before;
};

class FaceModel {
 public:
  virtual ~FaceModel() = default;
  virtual const std::string& name() const = 0;
  virtual Coefficients project(const mesh::Vertices& aligned_face) const = 0;
  virtual mesh::Vertices reconstruct(const Coefficients& c) const = 0;
  virtual Coefficients edit(const Coefficients& c, const Eigen::VectorXd& dz,
                            const std::vector<int>& edited) const = 0;
  ProjectedFace project_face(const mesh::Vertices& aligned_face) const;
  // True when `other` projects and reconstructs every face as this model does, bit for bit (ours' models
  // that share one editor; linear models with the same groups, as SPLOCS's variants), so one projection
  // serves both. May compare the models' bases: ask once, not per face.
  virtual bool same_projection(const FaceModel& other) const { return &other == this; }
  // True when edit_face gives the same edit under either protocol (ours' local edit closes its own loop).
  virtual bool closes_own_loop() const { return false; }
  // Default: open loop = edit the coefficients, reconstruct; closed loop throws unless the method overrides
  // it. The same result as edit_face on the face itself.
  virtual FaceEdit edit_face(const ProjectedFace& face, const EditGoal& goal, Protocol protocol) const;
  FaceEdit edit_face(const mesh::Vertices& aligned_face, const EditGoal& goal, Protocol protocol) const {
    return edit_face(project_face(aligned_face), goal, protocol);
  }
  // Several edits of one face: edit_face of each goal, in order (a method may share work between them; the
  // linear models read their bases once for all).
  virtual std::vector<FaceEdit> edit_faces(const ProjectedFace& face, const std::vector<EditGoal>& goals,
                                           Protocol protocol) const;
};

// Ours (§4-§6): part weights, blended reconstruction (the precomputed fast blend). mode local (names
// ours-local, ours-global): edit::FaceEditor's local edit, which closes its own loop on the written mesh
// whatever the protocol; mode paper (ours-paper-local, ours-paper-global): Eq. 9/11 and the full blend,
// open loop only. local moves the home parts (paper: the measurement's own part); global adds the parts
// holding its landmarks and every part whose selected set holds it. The face model shares ownership of
// `file`.
std::unique_ptr<FaceModel> make_ours(std::shared_ptr<const model::MorphableModel> file, bool global,
                                     edit::Mode mode = edit::Mode::local);
// The same on a shared editor: the models of one file share its blenders and cached moved sets (an editor is
// safe to use from several threads).
std::unique_ptr<FaceModel> make_ours(std::shared_ptr<const edit::FaceEditor> editor, bool global,
                                     edit::Mode mode = edit::Mode::local);

// A linear model made of groups (vertex domains with a mean and a basis); shared vertices are averaged.
struct LinearGroup {
  std::vector<int> domain;      // vertex indices (n)
  Eigen::VectorXd mean;         // 3n
  Eigen::MatrixXd basis;        // 3n by k
  Eigen::MatrixXd projector;    // k by 3n: least-squares coefficients of a centred domain
  Eigen::VectorXd sd;           // k: standard deviation of each coefficient over the train faces
  regression::PartMapping map;  // measurements -> the group's k weights
  // active(m, j): component j moves when measurement m is edited (#measurements by k).
  Eigen::Matrix<char, Eigen::Dynamic, Eigen::Dynamic> active;
  // Refit (splocs-local-refit): an edit re-projects the train faces on the span of the components it moves
  // and fits the mapping to those weights, instead of taking their rows of the joint fit. Empty otherwise.
  struct Refit {
    Eigen::MatrixXd gram;   // k by k: basis^T basis
    Eigen::MatrixXd inner;  // k by #train: basis^T (train face - mean)
    Eigen::MatrixXd Z;      // #measurements by #train, standardised
    std::vector<int> measurements;
    // The mapping of each set of moving components met so far (it depends on the set alone, so the edits of
    // one measurement share it). Guarded: edits run on several threads.
    mutable std::mutex mu;
    mutable std::map<std::vector<Eigen::Index>, std::shared_ptr<const regression::PartMapping>> mappings;
  };
  std::shared_ptr<const Refit> refit;
};

// The coefficient change of group g for Δz when `edited` are edited (k; zero where nothing is active).
Eigen::VectorXd group_delta(const LinearGroup& g, const Eigen::VectorXd& dz, const std::vector<int>& edited);

class LinearFaceModel final : public FaceModel {
 public:
  LinearFaceModel(std::string name, int num_vertices, std::vector<LinearGroup> groups,
                  const measure::Landmarks& landmarks);
  const std::string& name() const override { return name_; }
  void rename(std::string name) { name_ = std::move(name); }  // e.g. "global-72" at an equal budget
  Coefficients project(const mesh::Vertices& aligned_face) const override;
  mesh::Vertices reconstruct(const Coefficients& c) const override;
  Coefficients edit(const Coefficients& c, const Eigen::VectorXd& dz,
                    const std::vector<int>& edited) const override;
  using FaceModel::edit_face;
  FaceEdit edit_face(const ProjectedFace& face, const EditGoal& goal, Protocol protocol) const override;
  std::vector<FaceEdit> edit_faces(const ProjectedFace& face, const std::vector<EditGoal>& goals,
                                   Protocol protocol) const override;
  bool same_projection(const FaceModel& other) const override;  // the same domains, means and bases
  const std::vector<LinearGroup>& groups() const { return groups_; }
  int num_coefficients() const;  // over every group

 private:
  // One edit's coefficient change (closed loop: solved on the landmark frame, e's iterations and converged
  // set).
  Coefficients edit_delta(const ProjectedFace& face, const EditGoal& goal, Protocol protocol,
                          FaceEdit& e) const;
  // reconstruct(c + delta) per delta given before = reconstruct(c): only the groups and columns that move
  // (an edit moves a few regions of clustered PCA, a few components of local SPLOCS).
  std::vector<mesh::Vertices> add_changes(const mesh::Vertices& before,
                                          const std::vector<Coefficients>& deltas) const;

  std::string name_;
  int num_vertices_;
  std::vector<LinearGroup> groups_;
  Eigen::VectorXd inv_coverage_;  // #V: 1 / number of groups covering the vertex (0 if none)
  edit::LandmarkFrame frame_;
  std::vector<std::vector<int>> frame_pos_;  // per group, per frame vertex: its row in the domain or -1
};

// The train data every baseline is built from: aligned train faces and their measurements.
struct TrainingSet {
  const std::vector<mesh::Vertices>* faces = nullptr;  // aligned train faces
  mesh::Mesh mean;                                     // their mean and the polygons
  Eigen::MatrixXd Z;                                   // #measurements by #faces, standardised
  std::vector<int> measurements;                       // S: which rows the mappings use
  const measure::Landmarks* landmarks = nullptr;
};

// Global PCA 3DMM, the first `components` eigenvectors of the whole mesh.
std::unique_ptr<LinearFaceModel> make_global_pca(const TrainingSet& t, int components = 46);

// SPLOCS from a fitted model. local: a component joins a measurement's edit only if its displacement at
// one of the measurement's vertices exceeds `local_threshold` of its largest displacement (lib/README.md §9);
// the edit applies those components' rows of the mapping fitted on all of them (the paper's rule,
// "splocs-local"). refit: the same components, with the mapping refitted on their own projection of the
// train faces ("splocs-local-refit"): the components the joint fit balanced against the dropped ones no
// longer carry that balance.
enum class SplocsVariant { global, local, local_refit };
std::unique_ptr<LinearFaceModel> make_splocs(const TrainingSet& t, const SplocsModel& s,
                                             SplocsVariant variant, double local_threshold = 0.01);

// Clustered PCA from a fit: an edit moves the regions holding one of the measurement's vertices.
std::unique_ptr<LinearFaceModel> make_clustered_pca(const TrainingSet& t, const ClusteredPca& c);

// Locality score (lib/README.md §10): the share of the summed per-vertex displacement (#V) that falls outside
// `zone` (#V flags: the target part and its transition rings). 0 when nothing moved.
double locality_score(const Eigen::VectorXd& displacement, const std::vector<char>& zone);

// The zone locality is measured against, whatever the method and mode: the home parts of the edited
// measurements (edit::home_parts: what they measure) and their transition rings.
std::vector<char> target_zone(const model::MorphableModel& file, const std::vector<int>& edited);

}  // namespace partface::baselines
