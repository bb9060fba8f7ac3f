#include "partface/model/cohort.hpp"

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"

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

AlignedCohort align_cohort(const CohortFaces& faces, const mesh::Polygons& F) {
  return align_cohort(CohortFaces(faces), F);
}

AlignedCohort align_cohort(CohortFaces&& faces, const mesh::Polygons& F) {
  AlignedCohort a;
  auto gpa = mesh::generalized_procrustes(std::move(faces.train));
  std::vector<mesh::Vertices>().swap(faces.train);
  a.reference.V = gpa.mean;
  a.reference.F = F;
  a.train = std::move(gpa.aligned);
  a.procrustes_iterations = gpa.iterations;
  for (auto& v : faces.validation) {
    const mesh::Rigid T = mesh::kabsch(v, gpa.mean);
    v = mesh::apply(T, v);
  }
  a.validation = std::move(faces.validation);
  return a;
}

}  // namespace partface::model
