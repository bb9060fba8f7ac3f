#include "partface/experiments/context.hpp"

#include <chrono>
#include <cstdio>
#include <set>

#include "partface/base/error.hpp"
#include "partface/io/dataset.hpp"
#include "partface/mesh/align.hpp"

namespace partface::experiments {

Context make_context(std::shared_ptr<const model::MorphableModel> file, model::AlignedCohort data) {
  if (!file) throw Error("experiments: no model");
  Context c;
  c.model_file = std::move(file);
  c.data = std::move(data);
  const auto& a = c.file().anthropometry;
  if (a.empty()) throw Error("the model has no anthropometric mapping (build it without --no-measurements)");
  if (c.data.train.size() < 2 || c.data.validation.empty())
    throw Error("experiments need at least 2 train faces and 1 validation face");
  c.F_train = mapping::measure_faces(c.data.train, a.landmarks);
  c.F_validation = mapping::measure_faces(c.data.validation, a.landmarks);
  std::set<int> all;
  for (int d = 0; d < parts::kNumParts; ++d)
    all.insert(a.parts[d].measurements.begin(), a.parts[d].measurements.end());
  c.measurements.assign(all.begin(), all.end());
  return c;
}

Context make_context(std::shared_ptr<const model::MorphableModel> file, const io::Manifest& manifest,
                     const std::vector<mesh::Vertices>& faces, const std::string& manifest_path) {
  if (!file) throw Error("experiments: no model");
  if (faces.size() != manifest.entries.size())
    throw Error("experiments: one face per manifest entry expected");
  model::AlignedCohort data;
  data.reference = file->model.reference;
  std::vector<std::string> validation_files;
  const Eigen::VectorXd weights = model::alignment_weights(file->model);
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const auto& e = manifest.entries[i];
    if (e.cohort != file->model.cohort) continue;
    const auto aligned = mesh::apply(model::align_to_model(file->model, faces[i], weights), faces[i]);
    if (e.split == io::Split::train) {
      data.train.push_back(aligned);
    } else {
      data.validation.push_back(aligned);
      validation_files.push_back(e.file.string());
    }
  }
  if (data.train.size() < 2 || data.validation.empty()) {
    throw file_error(manifest_path,
                     "needs train and validation faces of cohort '" + file->model.cohort + "'");
  }
  Context c = make_context(std::move(file), std::move(data));
  c.validation_files = std::move(validation_files);
  return c;
}

Context load_context(const std::filesystem::path& model_path, const std::filesystem::path& manifest_path,
                     const Reporter& report) {
  model::MorphableModel file = model::load_part_model(model_path);
  if (file.anthropometry.empty())
    throw file_error(model_path.string(),
                     "has no anthropometric mapping (build it without --no-measurements)");
  const io::Manifest manifest = io::read_manifest(manifest_path);
  const auto faces = io::load_faces(manifest, file.model.reference, report);
  return make_context(std::make_shared<const model::MorphableModel>(std::move(file)), manifest, faces,
                      manifest_path.string());
}

const std::vector<std::string>& method_names() {
  static const std::vector<std::string> names = {"ours-local",         "ours-global",   "ours-paper-local",
                                                 "ours-paper-global",  "global",        "splocs-local",
                                                 "splocs-local-refit", "splocs-global", "cpca"};
  return names;
}

std::vector<std::string> parse_methods(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto end = std::min(text.find(',', start), text.size());
    const std::string name = text.substr(start, end - start);
    if (!name.empty()) {
      bool known = false;
      for (const auto& n : method_names()) known |= n == name;
      if (!known) {
        std::string list;
        for (const auto& n : method_names()) list += (list.empty() ? "" : ", ") + n;
        throw Error("unknown method '" + name + "' (methods: " + list + ")");
      }
      if (std::find(out.begin(), out.end(), name) == out.end()) out.push_back(name);
    }
    start = end + 1;
  }
  if (out.empty()) throw Error("no method given");
  return out;
}

baselines::TrainingSet training_set(const Context& c) {
  baselines::TrainingSet t;
  t.faces = &c.data.train;
  t.mean = c.data.reference;
  t.Z = c.file().anthropometry.standardizer.apply(c.F_train);
  t.measurements = c.measurements;
  t.landmarks = &c.file().anthropometry.landmarks;
  return t;
}

const baselines::FaceModel& Methods::get(const std::string& name) const {
  for (const auto& m : models)
    if (m->name() == name) return *m;
  throw Error("method '" + name + "' was not built");
}

Methods build_methods(const Context& c, const std::vector<std::string>& names, const MethodOptions& o) {
  Methods out;
  const auto wants = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  };
  const auto t = training_set(c);
  const auto timed = [&](const std::string& what, auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    o.report.say("[methods] building " + what);
    f();
    out.seconds.emplace_back(what,
                             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  };
  if (wants("splocs-local") || wants("splocs-local-refit") || wants("splocs-global")) {
    timed("splocs", [&] {
      auto so = o.splocs;
      so.report = o.report;
      out.splocs = baselines::fit_splocs(c.data.train, c.data.reference.F, so);
    });
  }
  if (wants("cpca"))
    timed("cpca", [&] {
      if (o.cluster_budget > 0 && o.fitted_cpca &&
          baselines::num_coefficients(*o.fitted_cpca) >= o.cluster_budget &&
          baselines::budget_is_exact(*o.fitted_cpca, o.cluster_budget)) {
        out.cpca = baselines::with_budget(*o.fitted_cpca, o.cluster_budget);
      } else if (o.cluster_budget > 0) {
        // A small cohort's regions may hold fewer eigenvectors than the budget: then every one of them.
        const auto fitted =
            baselines::fit_clustered_pca(c.data.train, c.data.reference, o.clustering, o.cluster_budget);
        out.cpca =
            baselines::with_budget(fitted, std::min(o.cluster_budget, baselines::num_coefficients(fitted)));
      } else {
        out.cpca =
            baselines::fit_clustered_pca(c.data.train, c.data.reference, o.clustering, o.cluster_components);
      }
    });
  const auto add = [&](std::unique_ptr<baselines::LinearFaceModel> m) {
    m->rename(m->name() + o.name_suffix);
    out.models.push_back(std::move(m));
  };
  std::shared_ptr<const edit::FaceEditor> editor;  // one for all of ours' models
  for (const auto& n : names) {
    if (n == "ours-local" || n == "ours-global" || n == "ours-paper-local" || n == "ours-paper-global") {
      const bool global = n.size() > 6 && n.compare(n.size() - 6, 6, "global") == 0;
      const auto mode = n.rfind("ours-paper", 0) == 0 ? edit::Mode::paper : edit::Mode::local;
      timed(n, [&] {
        if (!editor) editor = std::make_shared<const edit::FaceEditor>(c.model_file);
        out.models.push_back(baselines::make_ours(editor, global, mode));
      });
    } else if (n == "global") {
      timed(n, [&] { add(baselines::make_global_pca(t, o.global_components)); });
    } else if (n == "splocs-local" || n == "splocs-local-refit" || n == "splocs-global") {
      const auto variant = n == "splocs-global"  ? baselines::SplocsVariant::global
                           : n == "splocs-local" ? baselines::SplocsVariant::local
                                                 : baselines::SplocsVariant::local_refit;
      add(baselines::make_splocs(t, out.splocs, variant));
    } else if (n == "cpca") {
      add(baselines::make_clustered_pca(t, out.cpca));
    } else {
      throw Error("unknown method '" + n + "'");
    }
  }
  return out;
}

MethodOptions budget_options(const MethodOptions& base, int budget) {
  if (budget < 1) throw Error("a coefficient budget must be at least 1");
  MethodOptions o = base;
  o.global_components = budget;
  o.splocs.components = budget;
  o.cluster_budget = budget;
  o.name_suffix = "-" + std::to_string(budget);
  return o;
}

const std::vector<std::string>& budget_method_names() {
  static const std::vector<std::string> names = {"global", "splocs-local", "splocs-local-refit", "cpca"};
  return names;
}

}  // namespace partface::experiments
