#pragma once
// One model interface for every method of the comparison (ours local/global, global PCA, SPLOCS
// local/global, clustered PCA): project an aligned face, reconstruct, and edit by a measurement change, so
// each experiment runs every method through the same code path (METHOD §9-§10).
//
// A measurement edit is given as Δz (#measurements, z-scores, from mapping::measurement_delta: the same
// targets, coupling and locks for every method) plus the edited measurements, which decide what a local
// variant moves. Every method maps measurements to its weights the same way (§7): M = B [z_S; 1]^+ over the
// train faces' projections, S the union of the part model's selected measurement sets.
#include <memory>
#include <string>
#include <vector>

#include "partface/baselines/clustered_pca.hpp"
#include "partface/baselines/splocs.hpp"
#include "partface/io/model_file.hpp"
#include "partface/mapping/mapping.hpp"

namespace partface::baselines {

using Coefficients = std::vector<Eigen::VectorXd>;  // one block per group: part, region, or the whole face

class FaceModel {
 public:
  virtual ~FaceModel() = default;
  virtual const std::string& name() const = 0;
  virtual Coefficients project(const mesh::Vertices& aligned_face) const = 0;
  virtual mesh::Vertices reconstruct(const Coefficients& c) const = 0;
  virtual Coefficients edit(const Coefficients& c, const Eigen::VectorXd& dz,
                            const std::vector<int>& edited) const = 0;
};

// Ours (§4-§6): part weights, blended reconstruction (the precomputed fast blend). local: the edited
// measurement's own part moves; global: every part whose selected set holds it. `file` must outlive the
// model.
std::unique_ptr<FaceModel> make_ours(const io::PartModelFile& file, bool global);

// A linear model made of groups (vertex domains with a mean and a basis); shared vertices are averaged.
struct LinearGroup {
  std::vector<int> domain;    // vertex indices (n)
  Eigen::VectorXd mean;       // 3n
  Eigen::MatrixXd basis;      // 3n by k
  Eigen::MatrixXd projector;  // k by 3n: least-squares coefficients of a centred domain
  mapping::PartMapping map;   // measurements -> the group's k weights
  // active(m, j): component j moves when measurement m is edited (#measurements by k).
  Eigen::Matrix<char, Eigen::Dynamic, Eigen::Dynamic> active;
};

class LinearFaceModel final : public FaceModel {
 public:
  LinearFaceModel(std::string name, int num_vertices, std::vector<LinearGroup> groups);
  const std::string& name() const override { return name_; }
  Coefficients project(const mesh::Vertices& aligned_face) const override;
  mesh::Vertices reconstruct(const Coefficients& c) const override;
  Coefficients edit(const Coefficients& c, const Eigen::VectorXd& dz,
                    const std::vector<int>& edited) const override;
  const std::vector<LinearGroup>& groups() const { return groups_; }

 private:
  std::string name_;
  int num_vertices_;
  std::vector<LinearGroup> groups_;
  Eigen::VectorXd inv_coverage_;  // #V: 1 / number of groups covering the vertex (0 if none)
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
// one of the measurement's vertices exceeds `local_threshold` of its largest displacement (METHOD §9).
std::unique_ptr<LinearFaceModel> make_splocs(const TrainingSet& t, const SplocsModel& s, bool local,
                                             double local_threshold = 0.01);

// Clustered PCA from a fit: an edit moves the regions holding one of the measurement's vertices.
std::unique_ptr<LinearFaceModel> make_clustered_pca(const TrainingSet& t, const ClusteredPca& c);

// Locality score (METHOD §10): the share of the summed per-vertex displacement (#V) that falls outside
// `zone` (#V flags: the target part and its transition rings). 0 when nothing moved.
double locality_score(const Eigen::VectorXd& displacement, const std::vector<char>& zone);

// The target zone of an edit of `measurement` on the part model's mask: the parts that move in our local
// (or global) edit and their transition rings.
std::vector<char> target_zone(const io::PartModelFile& file, const std::vector<int>& edited, bool global);

}  // namespace partface::baselines

namespace partface::baselines {

// One edit of one aligned face through a method: the unedited and the edited reconstruction (#V by 3).
struct FaceEdit {
  mesh::Vertices before, after;
  Eigen::VectorXd displacement() const { return (after - before).rowwise().norm(); }  // #V, mm
};
FaceEdit edit_face(const FaceModel& model, const mesh::Vertices& aligned_face, const Eigen::VectorXd& dz,
                   const std::vector<int>& edited);

}  // namespace partface::baselines
