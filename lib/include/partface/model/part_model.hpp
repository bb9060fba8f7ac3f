#pragma once
// The part-based 3DMM (§4): one PCA per part over its PCA domain and a count of eigenvectors in use per part.
// The blend that joins the part reconstructions into one face (§5) is blend/ (above this area).
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "partface/mesh/align.hpp"
#include "partface/model/cohort.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/pca/pca.hpp"

namespace partface::model {

// The most vertices a part's error is evaluated at in the selections: a larger part (a dense template's mask)
// is evaluated at a grid quadrature of this many (mesh::grid_quadrature, each point weighted by the vertices
// it stands for), so a selection costs the same whatever the meshing. The ICT template's parts (6,125
// vertices at most) are evaluated at every vertex.
inline constexpr int kMaxErrorPoints = 16384;

using PartWeights = std::array<Eigen::VectorXd, parts::kNumParts>;  // b_d per part
// Part reconstructions: X[d] is #V by 3; only the rows of part d's PCA domain are read.
using PartPositions = std::array<mesh::Vertices, parts::kNumParts>;

struct PartModel {
  std::string cohort;
  mesh::Mesh reference;  // the aligned train mean (#V by 3, mm) and the template polygons
  parts::PartMask mask;
  std::array<pca::PcaBasis, parts::kNumParts> parts;
  std::array<int, parts::kNumParts> selected{};  // eigenvectors in use per part (k_d)
  int train_count = 0;
  std::array<Eigen::MatrixXd, parts::kNumParts> scores;  // k_d by #train: each train face's weights
  // How D_GE (and the measurement selection's part error) weighs the vertices: the selection was made so,
  // and every table of the model measures so.
  ErrorWeighting error_weighting = ErrorWeighting::vertex;
  Alignment alignment = Alignment::every_vertex;  // how the faces were aligned, and a new face is
};

// alignment_weights(model.reference, model.mask.labels, model.alignment): #V, or empty for every vertex.
Eigen::VectorXd alignment_weights(const PartModel& model);

// The rigid motion that puts `face` (#V by 3, mm) in the model's frame: Kabsch onto the reference, weighted
// as the model's faces were aligned (model.alignment). `weights`: alignment_weights(model), computed once by
// a caller that aligns many faces (the two-argument form computes them: O(#V)).
mesh::Rigid align_to_model(const PartModel& model, const mesh::Vertices& face);
mesh::Rigid align_to_model(const PartModel& model, const mesh::Vertices& face,
                           const Eigen::VectorXd& weights);

// error_weights(model.reference, model.error_weighting): #V, or empty for the per-vertex means.
Eigen::VectorXd error_weights(const PartModel& model);

// Fits every part's PCA on aligned train faces (on `threads` threads, the same model whatever the count);
// `selected` starts at every eigenvector. `weighting`: each part's covariance sums its vertices alike
// (vertex, the paper) or by their share of the reference's surface (area: the part PCAs in the area inner
// product, pca_weights, so a densely meshed region does not weigh more than its surface).
PartModel fit_part_model(const std::vector<mesh::Vertices>& aligned_train, const mesh::Mesh& reference,
                         const parts::PartMask& mask, const std::string& cohort, int threads = 2,
                         ErrorWeighting weighting = ErrorWeighting::vertex);
// The same from faces kept in float (a large cohort's: half the memory; the model in double).
PartModel fit_part_model(const std::vector<mesh::FloatVertices>& aligned_train, const mesh::Mesh& reference,
                         const parts::PartMask& mask, const std::string& cohort, int threads = 2,
                         ErrorWeighting weighting = ErrorWeighting::vertex);

// A part PCA's vertex weights from the reference's vertex areas (#V, mesh::vertex_areas; empty: none): the
// domain's areas over their mean (each at least 1e-6), so the weights average 1 and the variances keep their
// scale (mm^2 per vertex).
Eigen::VectorXd pca_weights(const Eigen::VectorXd& area, const std::vector<int>& domain);

// How the model's part PCAs weigh the vertices: area when they carry weights.
ErrorWeighting pca_weighting(const PartModel& model);

// Every part's full projection b_d = P_d^T (S_d - mean_d) (all eigenvectors; truncate to use fewer).
PartWeights project_face(const PartModel& model, const mesh::Vertices& aligned_face);

// The first counts[d] entries of each b_d (counts = model.selected when empty).
PartWeights truncate(const PartWeights& b, const std::array<int, parts::kNumParts>& counts);

// Part reconstructions (Eq. 1) as full #V by 3 matrices (rows outside each domain copy the reference).
PartPositions part_positions(const PartModel& model, const PartWeights& b);

}  // namespace partface::model
