#pragma once
// A dataset's faces grouped by cohort, and their rigid alignment (generalised Procrustes of the train faces,
// validation faces aligned to the train mean; lib/README.md "Alignment").
#include <string>
#include <vector>

#include "partface/io/manifest.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::model {

struct CohortFaces {
  std::string cohort;
  std::vector<mesh::Vertices> train, validation;  // mm, as read
  std::vector<std::string> train_files, validation_files;
};

// Groups loaded faces (manifest order) by cohort, in first-seen order.
std::vector<CohortFaces> split_by_cohort(const io::Manifest& manifest,
                                         const std::vector<mesh::Vertices>& faces);
// The same, the faces moved into their cohorts (no copy: a dense template's faces are most of a build's
// memory).
std::vector<CohortFaces> split_by_cohort(const io::Manifest& manifest, std::vector<mesh::Vertices>&& faces);

struct AlignedCohort {
  mesh::Mesh reference;  // aligned train mean + polygons
  std::vector<mesh::Vertices> train, validation;
  int procrustes_iterations = 0;
};

AlignedCohort align_cohort(const CohortFaces& faces, const mesh::Polygons& F);
// The same, the faces released once aligned (the validation faces aligned in place): the same values.
AlignedCohort align_cohort(CohortFaces&& faces, const mesh::Polygons& F);

}  // namespace partface::model
