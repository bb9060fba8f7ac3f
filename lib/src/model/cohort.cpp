#include "partface/model/cohort.hpp"

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/parts/mask.hpp"

namespace partface::model {

namespace {

// take(i): face i, copied or moved.
template <typename Take>
std::vector<CohortFaces> split(const io::Manifest& manifest, std::size_t faces, Take take) {
  if (faces != manifest.entries.size())
    throw Error("split_by_cohort: " + std::to_string(faces) + " faces for " +
                std::to_string(manifest.entries.size()) + " manifest rows");
  std::vector<CohortFaces> out;
  for (const auto& name : manifest.cohorts()) out.push_back({name, {}, {}, {}, {}});
  for (std::size_t i = 0; i < manifest.entries.size(); ++i) {
    const auto& e = manifest.entries[i];
    for (auto& c : out) {
      if (c.cohort != e.cohort) continue;
      (e.split == io::Split::train ? c.train : c.validation).push_back(take(i));
      (e.split == io::Split::train ? c.train_files : c.validation_files).push_back(e.file.string());
    }
  }
  return out;
}

}  // namespace

std::vector<CohortFaces> split_by_cohort(const io::Manifest& manifest,
                                         const std::vector<mesh::Vertices>& faces) {
  return split(manifest, faces.size(), [&](std::size_t i) { return faces[i]; });
}

std::vector<CohortFaces> split_by_cohort(const io::Manifest& manifest, std::vector<mesh::Vertices>&& faces) {
  auto out = split(manifest, faces.size(), [&](std::size_t i) { return std::move(faces[i]); });
  faces.clear();
  return out;
}

AlignedCohort align_cohort(const CohortFaces& faces, const mesh::Polygons& F,
                           const Eigen::VectorXd& weights) {
  return align_cohort(CohortFaces(faces), F, weights);
}

AlignedCohort align_cohort(CohortFaces&& faces, const mesh::Polygons& F, const Eigen::VectorXd& weights) {
  AlignedCohort a;
  auto gpa = mesh::generalized_procrustes(std::move(faces.train), weights);
  std::vector<mesh::Vertices>().swap(faces.train);
  a.reference.V = gpa.mean;
  a.reference.F = F;
  a.train = std::move(gpa.aligned);
  a.procrustes_iterations = gpa.iterations;
  for (auto& v : faces.validation) {
    const mesh::Rigid T = mesh::kabsch(v, gpa.mean, weights);
    v = mesh::apply(T, v);
  }
  a.validation = std::move(faces.validation);
  return a;
}

std::string to_string(Alignment alignment) {
  return alignment == Alignment::face_parts ? "face-parts" : "every-vertex";
}

Alignment parse_alignment(const std::string& word) {
  if (word == "every-vertex") return Alignment::every_vertex;
  if (word == "face-parts") return Alignment::face_parts;
  throw Error("'" + word + "' is no alignment (every-vertex or face-parts)");
}

Eigen::VectorXd alignment_weights(const mesh::Mesh& reference, const std::vector<int>& labels,
                                  Alignment alignment) {
  if (alignment == Alignment::every_vertex) return {};
  if (static_cast<Eigen::Index>(labels.size()) != reference.V.rows())
    throw Error("alignment: " + std::to_string(labels.size()) + " labels for " +
                std::to_string(reference.V.rows()) + " vertices");
  Eigen::VectorXd w = mesh::vertex_areas(reference);
  for (Eigen::Index v = 0; v < w.size(); ++v)
    if (labels[static_cast<std::size_t>(v)] == static_cast<int>(parts::Part::mask)) w(v) = 0;
  if (!(w.sum() > 0))
    throw Error(
        "alignment on the face parts: the mask labels no vertex outside the facial mask (`--align "
        "every-vertex` aligns on the whole template)");
  return w;
}

}  // namespace partface::model
