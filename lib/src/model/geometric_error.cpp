#include "partface/model/geometric_error.hpp"

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"

namespace partface::model {
namespace {

struct WeightedSum {
  double sum = 0, weight = 0;  // sum of (weighted) distances, sum of the weights
};

// Distances after aligning prediction onto truth over `vertices` (weighted alignment and sum when weights
// are given).
WeightedSum aligned_distance_sum(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                                 const std::vector<int>& vs, const Eigen::VectorXd& weights) {
  const mesh::Vertices P = mesh::gather(prediction, vs), Q = mesh::gather(truth, vs);
  if (weights.size() == 0) {
    const mesh::Rigid T = mesh::kabsch(P, Q);
    return {(mesh::apply(T, P) - Q).rowwise().norm().sum(), static_cast<double>(vs.size())};
  }
  Eigen::VectorXd w(static_cast<Eigen::Index>(vs.size()));
  for (std::size_t k = 0; k < vs.size(); ++k) w(static_cast<Eigen::Index>(k)) = weights(vs[k]);
  const mesh::Rigid T = mesh::kabsch(P, Q, w);
  return {w.dot((mesh::apply(T, P) - Q).rowwise().norm()), w.sum()};
}

void check_weights(const Eigen::VectorXd& weights, const mesh::Vertices& prediction) {
  if (weights.size() != 0 && weights.size() != prediction.rows())
    throw Error("geometric error: " + std::to_string(weights.size()) + " vertex weights for " +
                std::to_string(prediction.rows()) + " vertices");
}

}  // namespace

std::string to_string(ErrorWeighting weighting) {
  return weighting == ErrorWeighting::area ? "area" : "vertex";
}

ErrorWeighting parse_error_weighting(const std::string& s) {
  if (s == "area") return ErrorWeighting::area;
  if (s == "vertex") return ErrorWeighting::vertex;
  throw Error("'" + s + "' is no error weighting (area or vertex)");
}

Eigen::VectorXd error_weights(const mesh::Mesh& reference, ErrorWeighting weighting) {
  if (weighting == ErrorWeighting::vertex) return {};
  return mesh::vertex_areas(reference);
}

double part_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                  const std::vector<int>& vertices, const Eigen::VectorXd& weights) {
  check_weights(weights, prediction);
  const WeightedSum s = aligned_distance_sum(prediction, truth, vertices, weights);
  return s.sum / s.weight;
}

GeometricError geometric_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                               const parts::PartMask& mask, const Eigen::VectorXd& weights) {
  check_weights(weights, prediction);
  GeometricError e;
  double total = 0.0, total_weight = 0.0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const WeightedSum s = aligned_distance_sum(prediction, truth, mask.zones.members[d], weights);
    e.per_part[d] = s.sum / s.weight;
    total += s.sum;
    total_weight += s.weight;
    e.part += e.per_part[d] / parts::kNumParts;
  }
  e.all = total / total_weight;
  e.dge = 0.5 * (e.all + e.part);
  return e;
}

}  // namespace partface::model
