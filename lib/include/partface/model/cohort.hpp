#pragma once
// A dataset's faces grouped by cohort, and their rigid alignment (generalised Procrustes of the train faces,
// validation faces aligned to the train mean; lib/README.md "Alignment").
#include <Eigen/Core>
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

// weights: #V for a weighted alignment (alignment_weights), empty for every vertex alike.
AlignedCohort align_cohort(const CohortFaces& faces, const mesh::Polygons& F,
                           const Eigen::VectorXd& weights = Eigen::VectorXd());
// The same, the faces released once aligned (the validation faces aligned in place): the same values.
AlignedCohort align_cohort(CohortFaces&& faces, const mesh::Polygons& F,
                           const Eigen::VectorXd& weights = Eigen::VectorXd());

// What the rigid alignment of the faces (to each other, and of a new face to a model) weighs.
enum class Alignment {
  every_vertex,  // each vertex alike, the whole template (the paper)
  face_parts,    // the cores of the eyes, nose, mouth and ears by vertex area; the facial mask (the face's
                 // skin, scalp and neck, whose pose varies apart from the features') weighs nothing
};
std::string to_string(Alignment alignment);          // "every-vertex", "face-parts"
Alignment parse_alignment(const std::string& word);  // throws for another word

// The alignment's #V weights on `reference` with its part `labels` (#V); empty for every_vertex.
Eigen::VectorXd alignment_weights(const mesh::Mesh& reference, const std::vector<int>& labels,
                                  Alignment alignment);

}  // namespace partface::model
