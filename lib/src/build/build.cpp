#include "partface/build/build.hpp"

#include <chrono>
#include <cstdio>
#include <optional>

#include "partface/base/error.hpp"
#include "partface/base/memory.hpp"
#include "partface/base/parallel.hpp"
#include "partface/base/progress.hpp"
#include "partface/blend/fast_blender.hpp"
#include "partface/mesh/align.hpp"

namespace partface::build {

using namespace model;
namespace {

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last_).count();
    last_ = now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

}  // namespace

std::uint64_t build_memory_estimate(std::size_t faces, std::size_t vertices) {
  const double own = static_cast<double>(faces) * static_cast<double>(vertices) * 3.0 * sizeof(double);
  return static_cast<std::uint64_t>(1.65 * own + 0.5e9);
}

void require_build_memory(std::size_t faces, std::size_t vertices) {
  const auto need = build_memory_estimate(faces, vertices);
  const auto room = memory_room();
  if (need > room.bytes)
    throw Error("the build of " + std::to_string(faces) + " faces of " + std::to_string(vertices) +
                " vertices needs about " + format_bytes(need) + " of memory; " + room.limited_by +
                " leaves " + format_bytes(room.bytes));
}

select::EvaluationSet evaluation_set(const PartModel& model, const AlignedCohort& data, int threads) {
  select::EvaluationSet s;
  const auto nt = static_cast<int>(data.train.size()), nv = static_cast<int>(data.validation.size());
  s.train_b.resize(static_cast<std::size_t>(nt));
  s.validation_b.resize(static_cast<std::size_t>(nv));
  // The train faces' weights are the fit's scores when the model has them for these faces; otherwise one
  // projection per face (a dense template's mask: #V * 3 by k per face), the faces in parallel.
  bool scored = true;
  for (int d = 0; d < parts::kNumParts; ++d)
    scored =
        scored && model.scores[d].cols() == nt && model.scores[d].rows() == model.parts[d].num_components();
  parallel_for(nt + nv, threads, [&](int i) {
    if (i < nt && scored) {
      for (int d = 0; d < parts::kNumParts; ++d)
        s.train_b[static_cast<std::size_t>(i)][d] = model.scores[d].col(i);
    } else if (i < nt)
      s.train_b[static_cast<std::size_t>(i)] = project_face(model, data.train[static_cast<std::size_t>(i)]);
    else
      s.validation_b[static_cast<std::size_t>(i - nt)] =
          project_face(model, data.validation[static_cast<std::size_t>(i - nt)]);
  });
  for (const auto& f : data.train) s.train_truth.push_back(&f);
  for (const auto& f : data.validation) s.validation_truth.push_back(&f);
  return s;
}

BuildResult build_part_model(const CohortFaces& faces, const mesh::Polygons& F, const parts::PartMask& mask,
                             const BuildOptions& opt) {
  return build_part_model(CohortFaces(faces), F, mask, opt);
}

BuildResult build_part_model(CohortFaces&& faces, const mesh::Polygons& F, const parts::PartMask& mask,
                             const BuildOptions& opt) {
  if (faces.train.size() < 2) {
    throw Error("cohort '" + faces.cohort + "' has " + std::to_string(faces.train.size()) +
                " train faces; a model needs at least 2");
  }
  if (faces.validation.empty()) throw Error("cohort '" + faces.cohort + "' has no validation faces");
  const std::string cohort = faces.cohort;
  BuildResult r;
  Stopwatch clock;
  auto stage = [&](const char* name) {
    r.stage_seconds.emplace_back(name, clock.lap());
    opt.report.say(format("[%s] %s done (%.2f s)", cohort.c_str(), name, r.stage_seconds.back().second));
  };
  const model::Alignment how = opt.alignment.value_or(opt.error_weighting == model::ErrorWeighting::area
                                                          ? model::Alignment::face_parts
                                                          : model::Alignment::every_vertex);
  const Eigen::VectorXd alignment =
      faces.train.empty() ? Eigen::VectorXd()
                          : model::alignment_weights(mesh::Mesh{faces.train[0], F}, mask.labels, how);
  r.data = align_cohort(std::move(faces), F, alignment);
  release_free_memory();  // the faces as loaded
  stage("align (Procrustes)");
  // A width mask's zones follow the geometry: those of the model's reference (the aligned train mean), the
  // ones a reader of the model file computes.
  const model::ErrorWeighting pca_weighting = opt.pca_weighting.value_or(opt.error_weighting);
  const auto fit = [&](const auto& train) {
    return mask.transition_mm > 0
               ? fit_part_model(
                     train, r.data.reference,
                     parts::make_mask(mask.labels, r.data.reference, mask.generator, mask.transition_mm),
                     cohort, opt.selection.threads, pca_weighting)
               : fit_part_model(train, r.data.reference, mask, cohort, opt.selection.threads, pca_weighting);
  };
  std::vector<mesh::FloatVertices> train32;  // the train faces in float (BuildOptions::double_face_limit)
  {
    std::size_t bytes = 0;
    for (const auto& f : r.data.train) bytes += static_cast<std::size_t>(f.size()) * sizeof(double);
    if (!opt.keep_aligned && opt.run_selection && opt.selection.incremental &&
        bytes > opt.double_face_limit) {
      opt.report.say(format("[%s] the train faces in single precision (%s; %s in double)", cohort.c_str(),
                            format_bytes(bytes / 2).c_str(), format_bytes(bytes).c_str()));
      train32.resize(r.data.train.size());
      for (std::size_t i = 0; i < train32.size(); ++i) {
        train32[i] = r.data.train[i].cast<float>();
        mesh::Vertices().swap(r.data.train[i]);
        if (i % 16 == 15) release_free_memory();
      }
      release_free_memory();
    }
  }
  PartModel m = train32.empty() ? fit(r.data.train) : fit(train32);
  // m holds the reference; r's copy comes back at the end, past the peaks (a dense template's polygons are
  // tens of MB).
  r.data.reference = mesh::Mesh();
  m.error_weighting = opt.error_weighting;
  m.alignment = how;
  stage("part PCA");
  std::optional<blend::Blender> blender(std::in_place, m.reference, m.mask);  // freed once its solves are in
  stage("blender (Laplacian, factor)");
  r.file.blend = opt.selection.blend;
  mapping::AnthropometryOptions aopt;
  aopt.select = opt.select_measurements;
  aopt.threads = opt.selection.threads;
  aopt.report = opt.report;
  // Without keep_aligned each face leaves once the eigenvector selection has its own copy of it (or at once,
  // when there is none), sampled first for the measurement selection.
  const auto nt = static_cast<int>(r.data.train.size()), nv = static_cast<int>(r.data.validation.size());
  const auto face_at = [&r, nt](int i) -> mesh::Vertices& {
    return i < nt ? r.data.train[static_cast<std::size_t>(i)]
                  : r.data.validation[static_cast<std::size_t>(i - nt)];
  };
  std::optional<mapping::FaceSamples> samples;
  if (opt.landmarks && !opt.keep_aligned) samples = mapping::sample_points(m, nt, nv, aopt.max_error_points);
  bool sampled = false;  // every face's samples taken (they are then reduced to the states' rows)
  const auto release_face = [&](int i) {  // distinct faces may leave from different threads
    if (samples && !sampled) mapping::sample_face(*samples, i, face_at(i), *opt.landmarks);
    mesh::Vertices().swap(face_at(i));
    if (i % 16 == 15) release_free_memory();  // the selection's face states do not reuse all of it
  };
  const auto release_faces = [&] {  // those still here
    if (opt.keep_aligned) return;
    for (int i = 0; i < nt + nv; ++i)
      if (face_at(i).rows() > 0) release_face(i);
    std::vector<mesh::Vertices>().swap(r.data.train);
    std::vector<mesh::Vertices>().swap(r.data.validation);
    release_free_memory();
  };
  if (opt.run_selection) {
    std::array<int, parts::kNumParts> all{};
    for (int d = 0; d < parts::kNumParts; ++d) all[d] = m.parts[d].num_components();
    // The faces' projections first (a validation face's needs its every vertex); then, when the faces are to
    // leave anyway, each keeps only the rows its selection state reads (a quarter of a 1.5 mm template's)
    // while the fast blender is made: the states read the same values.
    auto set = evaluation_set(m, r.data, opt.selection.threads);
    if (!opt.keep_aligned && opt.selection.incremental) {
      const auto keep = blend::error_point_vertices(m.reference, m.mask, blender->inner(), error_weights(m),
                                                    opt.selection.max_error_points);
      set.truth_rows.assign(static_cast<std::size_t>(m.reference.num_vertices()), -1);
      for (std::size_t k = 0; k < keep.size(); ++k)
        set.truth_rows[static_cast<std::size_t>(keep[k])] = static_cast<int>(k);
      parallel_for(nt + nv, opt.selection.threads, [&](int i) {
        if (!train32.empty() && i < nt) {  // its samples in float, its state's rows widened
          auto& f = train32[static_cast<std::size_t>(i)];
          if (samples) mapping::sample_face(*samples, i, f, *opt.landmarks);
          face_at(i) = f(keep, Eigen::all).cast<double>();
          mesh::FloatVertices().swap(f);
        } else {
          if (samples) mapping::sample_face(*samples, i, face_at(i), *opt.landmarks);
          face_at(i) = mesh::gather(face_at(i), keep);
        }
        if (i % 16 == 15) release_free_memory();  // the faces' memory back before the next ones' samples
      });
      std::vector<mesh::FloatVertices>().swap(train32);
      sampled = true;
      release_free_memory();
    }
    // A view of m's mask basis (m outlives it): a dense template's outside rows are not copied.
    const blend::FastBlender fast(m, *blender, all, blend::FastBlender::Precision::float64,
                                  blend::FastBlender::kBilinearBudget, blend::FastBlender::Storage::view);
    blender.reset();
    release_free_memory();  // the solves' right-hand sides and solutions
    stage("blend responses");
    auto sel_opt = opt.selection;
    sel_opt.report = opt.report;
    sel_opt.vertex_weights = error_weights(m);
    if (!opt.keep_aligned) sel_opt.on_state_built = release_face;
    auto chosen = select::select_eigenvectors(fast, set, sel_opt);
    release_faces();  // the reference path
    m.selected = chosen.counts;
    r.file.selection = {std::move(chosen.steps), std::move(chosen.stop_reason)};
    stage("eigenvector selection");
  } else {
    r.file.selection.stop_reason = "not run (all eigenvectors)";
    release_faces();
  }
  if (opt.landmarks) {
    r.file.anthropometry = samples ? mapping::fit_anthropometry(m, std::move(*samples), *opt.landmarks, aopt)
                                   : mapping::fit_anthropometry(m, r.data, *opt.landmarks, aopt);
    stage("measurement selection and mapping");
  }
  r.file.model = std::move(m);
  r.data.reference = r.file.model.reference;
  return r;
}

}  // namespace partface::build
