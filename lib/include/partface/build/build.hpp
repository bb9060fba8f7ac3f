#pragma once
// Building a part-based model from a dataset, per cohort (lib/README.md §1, §3-§5): rigid generalised
// Procrustes of the train faces, validation faces aligned to the train mean, per-part PCA, blender,
// eigenvector selection.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/model/cohort.hpp"
#include "partface/model/morphable_model.hpp"
#include "partface/select/eigen_selection.hpp"

namespace partface::build {

using model::AlignedCohort;
using model::CohortFaces;

struct BuildOptions {
  select::SelectionOptions selection;
  bool run_selection = true;                      // false: keep every eigenvector
  const measure::Landmarks* landmarks = nullptr;  // when given: measurement selection and mapping (§6)
  bool select_measurements = true;                // false: map every measurement
  // D_GE's vertex weights for the selections and the model's tables (model::PartModel::error_weighting):
  // area, so that another meshing of the same faces gives the same model; vertex reproduces the paper's.
  model::ErrorWeighting error_weighting = model::ErrorWeighting::area;
  // The faces' rigid alignment (model::PartModel::alignment); unset: on the face parts with the area
  // weighting (the same alignment whatever the meshing), on every vertex with the per-vertex one (the paper's
  // pipeline). face_parts weighs the train faces by the first one's vertex areas, a new face by the
  // reference's.
  std::optional<model::Alignment> alignment;
  // How the part PCAs weigh the vertices (model::fit_part_model); unset: as D_GE (area: each part's
  // covariance by surface, so a dense meshing of the eyes does not make their modes; vertex: the paper's).
  std::optional<model::ErrorWeighting> pca_weighting;
  Reporter report;  // progress and notes (silent when empty)
  // false: the aligned faces are released during the build, once the measurement selection's samples of
  // them are taken and the eigenvector selection's face states are built (BuildResult::data then holds the
  // reference only). The same model; on a dense template a quarter less memory at the peak.
  bool keep_aligned = true;
  // Train faces beyond this many bytes in double are kept in float from their alignment to their samples
  // (released faces and the incremental selection only): 1,019 faces of the 1.5 mm remesh are 2.64 GB in
  // double, more than the model they make (1.36 GB). The PCA widens each value it reads (the model in
  // double); the model moves by float's round-off of the aligned coordinates (about 1e-6 mm).
  std::size_t double_face_limit = std::size_t{1} << 30;
};

struct BuildResult {
  model::MorphableModel file;
  AlignedCohort data;  // the aligned faces (BuildOptions::keep_aligned) and the reference
  std::vector<std::pair<std::string, double>> stage_seconds;  // wall time per stage
};

// The mask must match F's topology. Requires at least 2 train faces and 1 validation face.
BuildResult build_part_model(const CohortFaces& faces, const mesh::Polygons& F, const parts::PartMask& mask,
                             const BuildOptions& options);
// The same, the faces released once aligned (a dense template's faces are most of a build's memory).
BuildResult build_part_model(CohortFaces&& faces, const mesh::Polygons& F, const parts::PartMask& mask,
                             const BuildOptions& options);

// About the most memory build_part_model and the measurement selection take for `faces` faces of
// `vertices` vertices (bytes), the faces released as they go (BuildOptions::keep_aligned = false, as the
// build command runs): a base plus a multiple of the faces' own size (faces x vertices x 3 doubles), fitted
// to the address space the build takes beyond the point of the check (its peak, VmPeak, less the size at the
// check, 0.15 GB), 5% above it: 154 faces of the 1.5 mm remesh (108,126 vertices, 0.40 GB of faces) peak at
// 1.23 GB (0.97 GB resident), 1,019 faces of it (2.64 GB, kept in float past their alignment) at 4.71 GB
// (3.76 GB resident); 154 ICT faces at 0.59 GB (0.38 GB resident).
std::uint64_t build_memory_estimate(std::size_t faces, std::size_t vertices);
// Refuses a build before any work when its estimate does not fit the memory there is (partface::memory_room:
// RAM, cgroup, address-space limit), rather than std::bad_alloc halfway: throws one line saying how much it
// needs and how much there is.
void require_build_memory(std::size_t faces, std::size_t vertices);

// The evaluation set for selection and reports: every aligned face with its full projection (the faces
// projected on `threads` threads; the same weights whatever the count).
select::EvaluationSet evaluation_set(const model::PartModel& model, const AlignedCohort& data,
                                     int threads = 1);

}  // namespace partface::build
