#pragma once
// The benchmarks' data: the default faces (135 train + 19 validation, seed 1, as `partface sample-ict`
// makes them, in memory) aligned, and the main job's model file. Needs the ICT data.
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "partface/build/build.hpp"
#include "partface/data/ict.hpp"

namespace partface::bench {

// The default faces as sampled (not aligned) and the template's polygons.
struct DefaultFaces {
  model::CohortFaces faces;
  mesh::Polygons F;
};

inline const DefaultFaces& default_faces() {
  static const std::unique_ptr<DefaultFaces> d = [] {
    const data::IctModel ict = data::load_ict(data::locate_ict(std::nullopt));
    const Eigen::MatrixXd W = data::sample_identity_weights(154, data::kIctIdentityModes, 1);
    auto out = std::make_unique<DefaultFaces>();
    out->faces.cohort = "ict";
    for (int i = 0; i < 154; ++i)
      (i < 135 ? out->faces.train : out->faces.validation)
          .push_back(data::synthesize_face(ict, W.row(i).transpose()));
    out->F = ict.neutral.F;
    return out;
  }();
  return *d;
}

inline const model::AlignedCohort& default_cohort() {
  static const std::unique_ptr<model::AlignedCohort> d = [] {
    return std::make_unique<model::AlignedCohort>(
        model::align_cohort(default_faces().faces, default_faces().F));
  }();
  return *d;
}

// $PARTFACE_BENCH_MODEL, default out/report/model.h5 (written by scripts/run); empty when missing.
inline std::string main_job_model() {
  const char* env = std::getenv("PARTFACE_BENCH_MODEL");
  const std::string path = env ? env : "out/report/model.h5";
  return std::filesystem::exists(path) ? path : std::string();
}

}  // namespace partface::bench
