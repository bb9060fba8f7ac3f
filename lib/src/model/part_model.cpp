#include "partface/model/part_model.hpp"

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"
#include "partface/mesh/geometry.hpp"

namespace partface::model {

namespace {

template <typename Face>
PartModel fit_parts(const std::vector<Face>& train, const mesh::Mesh& reference, const parts::PartMask& mask,
                    const std::string& cohort, int threads, ErrorWeighting weighting) {
  const Eigen::VectorXd area =
      weighting == ErrorWeighting::area ? mesh::vertex_areas(reference) : Eigen::VectorXd();
  PartModel m;
  m.cohort = cohort;
  m.reference = reference;
  m.mask = mask;
  m.train_count = static_cast<int>(train.size());
  const auto fit_part = [&](int d, int threads) {
    const auto& domain = mask.zones.pca_domain[d];
    auto fit = pca::fit_pca_and_project(train, domain, pca_weights(area, domain), threads);
    m.parts[d] = std::move(fit.basis);
    m.selected[d] = m.parts[d].num_components();
    m.scores[d] = std::move(fit.scores);
  };
  // The mask (most of the face: on its own, the work of the other four several times over) with its products
  // on every thread, then the other parts side by side.
  fit_part(static_cast<int>(parts::Part::mask), threads);
  parallel_for(parts::kNumBlendParts, threads, [&](int d) { fit_part(d, 1); });
  return m;
}

}  // namespace

Eigen::VectorXd pca_weights(const Eigen::VectorXd& area, const std::vector<int>& domain) {
  if (area.size() == 0) return {};
  Eigen::VectorXd w(static_cast<Eigen::Index>(domain.size()));
  for (std::size_t k = 0; k < domain.size(); ++k) w(static_cast<Eigen::Index>(k)) = area(domain[k]);
  const double mean = w.mean();
  if (!(mean > 0)) throw Error("the part PCA's area weighting: a part's vertices have no area");
  // A vertex of no area (an isolated vertex) would leave its coordinates out of the inner product.
  return (w / mean).cwiseMax(1e-6);
}

ErrorWeighting pca_weighting(const PartModel& m) {
  return m.parts[0].weights.size() > 0 ? ErrorWeighting::area : ErrorWeighting::vertex;
}

PartModel fit_part_model(const std::vector<mesh::Vertices>& train, const mesh::Mesh& reference,
                         const parts::PartMask& mask, const std::string& cohort, int threads,
                         ErrorWeighting weighting) {
  return fit_parts(train, reference, mask, cohort, threads, weighting);
}

PartModel fit_part_model(const std::vector<mesh::FloatVertices>& train, const mesh::Mesh& reference,
                         const parts::PartMask& mask, const std::string& cohort, int threads,
                         ErrorWeighting weighting) {
  return fit_parts(train, reference, mask, cohort, threads, weighting);
}

Eigen::VectorXd error_weights(const PartModel& m) {
  return error_weights(m.reference, m.error_weighting);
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

PartPositions part_positions(const PartModel& m, const PartWeights& b) {
  PartPositions X;
  for (int d = 0; d < parts::kNumParts; ++d) {
    X[d] = m.reference.V;
    pca::scatter(m.parts[d], pca::reconstruct(m.parts[d], b[d]), X[d]);
  }
  return X;
}

Eigen::VectorXd alignment_weights(const PartModel& model) {
  return alignment_weights(model.reference, model.mask.labels, model.alignment);
}

mesh::Rigid align_to_model(const PartModel& model, const mesh::Vertices& face) {
  return align_to_model(model, face, alignment_weights(model));
}

mesh::Rigid align_to_model(const PartModel& model, const mesh::Vertices& face,
                           const Eigen::VectorXd& weights) {
  if (face.rows() != model.reference.V.rows())
    throw Error("alignment to the model: the face has " + std::to_string(face.rows()) +
                " vertices, the model " + std::to_string(model.reference.V.rows()));
  return mesh::kabsch(face, model.reference.V, weights);
}

}  // namespace partface::model
