#include "partface/model/geometric_error.hpp"

#include "partface/mesh/align.hpp"

namespace partface::model {
namespace {

// Sum of distances after aligning prediction onto truth over `vertices`.
double aligned_distance_sum(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                            const std::vector<int>& vs) {
  const mesh::Vertices P = mesh::gather(prediction, vs), Q = mesh::gather(truth, vs);
  const mesh::Rigid T = mesh::kabsch(P, Q);
  return (mesh::apply(T, P) - Q).rowwise().norm().sum();
}

}  // namespace

double part_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                  const std::vector<int>& vertices) {
  return aligned_distance_sum(prediction, truth, vertices) / static_cast<double>(vertices.size());
}

GeometricError geometric_error(const mesh::Vertices& prediction, const mesh::Vertices& truth,
                               const parts::PartMask& mask) {
  GeometricError e;
  double total = 0.0;
  std::size_t count = 0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto& vs = mask.zones.members[d];
    const double sum = aligned_distance_sum(prediction, truth, vs);
    e.per_part[d] = sum / static_cast<double>(vs.size());
    total += sum;
    count += vs.size();
    e.part += e.per_part[d] / parts::kNumParts;
  }
  e.all = total / static_cast<double>(count);
  e.dge = 0.5 * (e.all + e.part);
  return e;
}

}  // namespace partface::model
