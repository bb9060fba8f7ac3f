#include "partface/model/cohort.hpp"

#include "partface/mesh/align.hpp"

namespace partface::model {

std::vector<CohortFaces> split_by_cohort(const io::Manifest& manifest,
                                         const std::vector<mesh::Vertices>& faces) {
  std::vector<CohortFaces> out;
  for (const auto& name : manifest.cohorts()) out.push_back({name, {}, {}, {}, {}});
  for (std::size_t i = 0; i < manifest.entries.size(); ++i) {
    const auto& e = manifest.entries[i];
    for (auto& c : out) {
      if (c.cohort != e.cohort) continue;
      (e.split == io::Split::train ? c.train : c.validation).push_back(faces[i]);
      (e.split == io::Split::train ? c.train_files : c.validation_files).push_back(e.file.string());
    }
  }
  return out;
}

AlignedCohort align_cohort(const CohortFaces& faces, const mesh::Polygons& F) {
  AlignedCohort a;
  const auto gpa = mesh::generalized_procrustes(faces.train);
  a.reference.V = gpa.mean;
  a.reference.F = F;
  a.train = gpa.aligned;
  a.procrustes_iterations = gpa.iterations;
  for (const auto& v : faces.validation) a.validation.push_back(mesh::apply(mesh::kabsch(v, gpa.mean), v));
  return a;
}

}  // namespace partface::model
