#pragma once
// The part-based model file (HDF5, versioned). Each part is a statismo-layout PCA model under
// /parts/<name>/ (model/mean, model/pcaBasis with orthonormal columns, model/pcaVariance = eigenvalues,
// model/noiseVariance, representer with points and cells, modelinfo; an area-weighted part's basis is
// orthonormal in the inner product of partface/vertexWeights, and export_statismo converts it), and /version
// holds statismo's majorVersion 0, minorVersion 9. The project's own group /partface holds the format
// version, the cohort, the reference mesh, the mask labels, the selection and the blend settings. All arrays
// are doubles/ints, so a save-load round trip reproduces every array exactly.
#include <filesystem>

#include "partface/model/morphable_model.hpp"

namespace partface::model {

// 2: the part PCAs area-weighted (/parts/<name>/partface/vertexWeights, pcaBasis orthonormal in that inner
// product; a reader that ignored the weights would project faces wrongly, so such a file says 2); 1: every
// other model (the same bytes as before version 2). This build reads both.
inline constexpr int kModelFormatVersion = 2;
inline constexpr int kOldestModelFormatVersion = 1;

// Atomic: the file appears complete or not at all.
void save_part_model(const std::filesystem::path& file, const MorphableModel& contents);
// Writes the file at `path` directly, no rename: for a path staged by io::OutputSet.
void write_part_model(const std::filesystem::path& path, const MorphableModel& contents);

// One part as a statismo model file, the way statismo itself writes one (root layout: /model with mean,
// pcaBasis, pcaVariance, noiseVariance; /representer with points 3 x n and cells 3 x m; /modelinfo with
// build-time and modelBuilder-0; /version 0.9), float32 arrays, only the part's selected components, so
// that statismo and Scalismo tools open it. The points are the part's PCA domain on the reference (mm).
// Atomic. Throws for a part with no selected component.
void export_statismo(const MorphableModel& contents, int part, const std::filesystem::path& file);

// Which eigenvectors a load reads: every stored one (a build, the report, info), or each part's selected
// ones only (an edit and the window use no other; on a 100k-vertex template the mask's 40 of 134 are a
// third of the file's bytes). A part's num_components() is then its selected count.
enum class Components { all, selected };

// Throws "FILE: problem" for a missing, truncated or corrupt file, another format, or another version.
MorphableModel load_part_model(const std::filesystem::path& file, Components components = Components::all);

}  // namespace partface::model
