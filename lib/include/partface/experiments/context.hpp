#pragma once
// What every experiment of lib/README.md §10 starts from: a built part model (with its anthropometry), the
// faces of its cohort aligned to its reference, their measurements, and the comparison methods built on the
// same train faces.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/baselines/face_model.hpp"
#include "partface/build/build.hpp"
#include "partface/io/manifest.hpp"
#include "partface/model/model_file.hpp"

namespace partface::experiments {

struct Context {
  std::shared_ptr<const model::MorphableModel> model_file;  // shared with the methods built from it
  const model::MorphableModel& file() const { return *model_file; }
  model::AlignedCohort data;              // the model's cohort, rigidly aligned to its reference
  Eigen::MatrixXd F_train, F_validation;  // #measurements by #faces
  std::vector<std::string> validation_files;
  std::vector<int> measurements;  // the union of the parts' selected sets (sorted)
};

// Throws "FILE: problem" when the model has no anthropometry or the manifest lacks the model's cohort.
Context load_context(const std::filesystem::path& model, const std::filesystem::path& manifest,
                     const Reporter& report = {});

// The same from the manifest's faces already read (io::load_faces, manifest order): those of the model's
// cohort, each rigidly aligned to the model's reference. `manifest_path` names the manifest in errors.
Context make_context(std::shared_ptr<const model::MorphableModel> file, const io::Manifest& manifest,
                     const std::vector<mesh::Vertices>& faces, const std::string& manifest_path);

// The same from data already aligned (tests).
Context make_context(std::shared_ptr<const model::MorphableModel> file, model::AlignedCohort data);

// Method names: ours-local, ours-global (the local edit), ours-paper-local, ours-paper-global (the paper's
// pipeline), global, splocs-local (the paper's rule), splocs-local-refit (its mapping refitted on the chosen
// components), splocs-global, cpca.
const std::vector<std::string>& method_names();
std::vector<std::string> parse_methods(const std::string& comma_separated);  // throws on an unknown name

struct MethodOptions {
  baselines::SplocsOptions splocs;
  baselines::ClusteringOptions clustering;
  int global_components = 46;
  int cluster_components = 46;  // per region
  // > 0: clustered PCA with this many eigenvectors in all, split over the regions by explained variance
  // (baselines::with_budget) instead of cluster_components each.
  int cluster_budget = 0;
  // With cluster_budget: a clustered PCA already fitted on the same faces with the same clustering options
  // (the default methods'); the budget is cut from it when that is exact (baselines::budget_is_exact),
  // otherwise fitted again.
  const baselines::ClusteredPca* fitted_cpca = nullptr;
  std::string name_suffix;  // appended to the baselines' names ("-72" at an equal budget)
  Reporter report;          // progress and notes (silent when empty)
};

// The baselines at one coefficient budget (the equal budget: ours' total eigenvector count):
// global PCA with `budget` modes, SPLOCS with K = budget (local, local refit, global), clustered PCA with
// `budget` eigenvectors split over its regions; names carry "-<budget>".
MethodOptions budget_options(const MethodOptions& base, int budget);
const std::vector<std::string>& budget_method_names();  // global, splocs-local, splocs-local-refit, cpca

struct Methods {
  std::vector<std::unique_ptr<baselines::FaceModel>> models;  // in the order asked for
  baselines::SplocsModel splocs;                              // when a SPLOCS method was asked for
  baselines::ClusteredPca cpca;                               // when cpca was asked for
  std::vector<std::pair<std::string, double>> seconds;        // build time per method family
  const baselines::FaceModel& get(const std::string& name) const;
};

Methods build_methods(const Context& context, const std::vector<std::string>& names,
                      const MethodOptions& options);

baselines::TrainingSet training_set(const Context& context);

}  // namespace partface::experiments
