#include "partface/viewer/edit_session.hpp"

#include <algorithm>
#include <chrono>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/json_read.hpp"
#include "partface/measure/measurements.hpp"

namespace partface::viewer {

EditSession::EditSession(std::shared_ptr<const model::MorphableModel> file_ptr, const mesh::Vertices& face)
    : file_ptr_(file_ptr ? std::move(file_ptr) : throw Error("edit session: no model")),
      file_(*file_ptr_),
      face_input_(face.rows() ? face : file_.model.reference.V) {
  const auto& file = file_;
  if (file.anthropometry.empty())
    throw Error("the model has no anthropometric mapping (build it with measurements)");
  if (face_input_.rows() != file.model.reference.V.rows())
    throw Error("the face has another vertex count than the model");
  editor_ = std::make_unique<edit::FaceEditor>(file_ptr_);
  to_model_ = mesh::kabsch(face_input_, file.model.reference.V);
  face_ = mesh::apply(to_model_, face_input_);
  measured_ = measure::measure_all(face_, file.anthropometry.landmarks);
  b_ = model::truncate(model::project_face(file.model, face_), file.model.selected);
  recompute();
}

EditSession::~EditSession() = default;

void EditSession::add_method(std::unique_ptr<baselines::FaceModel> model) {
  baselines_.push_back(std::move(model));
}

std::vector<std::string> EditSession::methods() const {
  std::vector<std::string> out = {"ours"};
  for (const auto& m : baselines_) out.push_back(m->name());
  return out;
}

void EditSession::set(const EditSettings& s, bool push_undo) {
  if (s == settings_) return;
  const auto names = methods();
  if (std::find(names.begin(), names.end(), s.method) == names.end())
    throw Error("unknown method '" + s.method + "' in this session");
  if (push_undo) begin_step();
  settings_ = s;
  recompute();
}

void EditSession::set_delta(int measurement, double value, bool push_undo) {
  EditSettings s = settings_;
  if (value == 0) {
    s.deltas.erase(measurement);
  } else {
    s.deltas[measurement] = value;
  }
  set(s, push_undo);
}

void EditSession::begin_step() {
  undo_.push_back(settings_);
  redo_.clear();
}

bool EditSession::undo() {
  if (undo_.empty()) return false;
  redo_.push_back(settings_);
  settings_ = undo_.back();
  undo_.pop_back();
  recompute();
  return true;
}

bool EditSession::redo() {
  if (redo_.empty()) return false;
  undo_.push_back(settings_);
  settings_ = redo_.back();
  redo_.pop_back();
  recompute();
  return true;
}

void EditSession::reset_delta(int measurement) {
  set_delta(measurement, 0.0);
}

void EditSession::reset_all() {
  EditSettings s = settings_;
  s.deltas.clear();
  set(s);
}

std::vector<int> EditSession::part_measurements(std::size_t* owned) const {
  const int d = static_cast<int>(settings_.part);
  const auto& a = file_.anthropometry;
  std::vector<int> mine, shared, rest;  // at home on this part alone, on it and another, elsewhere
  for (int m = 0; m < static_cast<int>(measure::measurement_table().size()); ++m) {
    if (a.standardizer.constant[static_cast<std::size_t>(m)]) continue;
    const auto home = edit::home_parts({m});
    if (std::find(home.begin(), home.end(), d) != home.end()) {
      (home.size() == 1 ? mine : shared).push_back(m);
    } else if (a.parts[d].uses(m)) {
      rest.push_back(m);
    }
  }
  mine.insert(mine.end(), shared.begin(), shared.end());
  if (owned) *owned = mine.size();
  mine.insert(mine.end(), rest.begin(), rest.end());
  return mine;
}

void EditSession::recompute() {
  const auto t0 = std::chrono::steady_clock::now();
  const auto& a = file_.anthropometry;
  warnings_.clear();
  readout_.clear();
  mapping::EditRequest req;
  for (const auto& [k, v] : settings_.deltas) req.changes.push_back({k, v, true});
  req.coupling = settings_.coupling;
  req.global = settings_.global;
  req.range = mapping::RangePolicy::clamp;
  // No req.part: an edit moves its measurement's home parts, whichever part is selected.
  std::vector<int> edited;
  for (const auto& c : req.changes) edited.push_back(c.measurement);

  if (settings_.method == "ours") {
    if (req.changes.empty()) {
      if (settings_.mode == edit::Mode::local) {
        unedited_ = face_;
      } else {
        unedited_ = editor_->fast_blender().blend(b_, file_.blend).V;  // the face's model fit
      }
      edited_ = unedited_;
    } else {
      edit::EditOptions options;
      options.mode = settings_.mode;
      options.calibration = settings_.calibrate ? edit::Calibration::parts : edit::Calibration::none;
      last_ = editor_->edit(face_input_, req, options);
      warnings_ = last_.warnings;
      unedited_ = last_.before;
      edited_ = last_.after;
    }
    unedited_method_ = "ours-" + edit::mode_name(settings_.mode);
  } else {
    const baselines::FaceModel* model = nullptr;
    for (const auto& bm : baselines_)
      if (bm->name() == settings_.method) model = bm.get();
    if (!model) throw Error("unknown method '" + settings_.method + "'");
    if (req.changes.empty()) {
      if (unedited_method_ != settings_.method) unedited_ = model->reconstruct(model->project(face_));
      edited_ = unedited_;
    } else {
      const auto goal = baselines::make_goal(a, measured_, req);
      warnings_ = mapping::measurement_delta(a, measured_, req).warnings;
      const auto e = model->edit_face(face_, goal, baselines::Protocol::open_loop);
      unedited_ = e.before;
      edited_ = e.after;
    }
    unedited_method_ = settings_.method;
  }
  displacement_ = (edited_ - unedited_).rowwise().norm();
  const Eigen::VectorXd shown_before = measure::measure_all(unedited_, a.landmarks);
  const Eigen::VectorXd shown_after = measure::measure_all(edited_, a.landmarks);
  for (const auto& c : req.changes) {
    const double requested = std::clamp(measured_(c.measurement) + c.value, a.standardizer.min(c.measurement),
                                        a.standardizer.max(c.measurement)) -
                             measured_(c.measurement);
    const double achieved = shown_after(c.measurement) - shown_before(c.measurement);
    const bool reached = std::abs(achieved - requested) <=
                         edit::acceptance_tolerance(c.measurement, requested, measured_(c.measurement));
    readout_.push_back({c.measurement, requested, achieved, reached});
  }
  std::vector<char> zone;
  if (!edited.empty()) {
    zone = baselines::target_zone(file_, edited);
  } else {
    zone = edit::part_zone(file_.model.mask, {static_cast<int>(settings_.part)});
  }
  const auto l = edit::locality_of(displacement_, zone);
  Eigen::VectorXd sd = a.standardizer.sd;
  for (Eigen::Index m = 0; m < sd.size(); ++m)
    if (a.standardizer.constant[static_cast<std::size_t>(m)]) sd(m) = 0;
  side_ = edit::side_effects(shown_before, shown_after, sd, edited, displacement_, file_.model.mask);
  locality_ = l.share_outside;
  max_outside_ = l.max_outside_mm;
  crease_ = mesh::max_dihedral_change(unedited_, edited_, editor_->edges());
  last_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

mesh::Vertices EditSession::written() const {
  if (settings_.method == "ours" && !settings_.deltas.empty() && !last_.edited.empty()) return last_.written;
  if (settings_.method == "ours" && settings_.mode == edit::Mode::local) return face_input_;
  return mesh::apply(mesh::inverse(to_model_), edited_);
}

nlohmann::json EditSession::model_identity() const {
  const auto& m = file_.model;
  return {{"cohort", m.cohort},
          {"vertices", m.reference.num_vertices()},
          {"train_faces", m.train_count},
          {"eigenvectors", std::vector<int>(m.selected.begin(), m.selected.end())}};
}

nlohmann::json EditSession::preset() const {
  nlohmann::json deltas = nlohmann::json::object();
  for (const auto& [k, v] : settings_.deltas)
    deltas[measure::measurement_table()[static_cast<std::size_t>(k)].abbr] = v;
  return {{"format", "partface-preset"},
          {"version", kPresetVersion},
          {"model", model_identity()},
          {"deltas", deltas},
          {"part", parts::part_names()[static_cast<int>(settings_.part)]},
          {"global", settings_.global},
          {"coupling", mapping::coupling_name(settings_.coupling)},
          {"mode", edit::mode_name(settings_.mode)},
          {"calibrate", settings_.calibrate},
          {"method", settings_.method}};
}

void EditSession::load_preset(const nlohmann::json& j) {
  io::json_format_version(j, "partface-preset", "preset", kPresetVersion, kPresetVersion);
  if (j.contains("model") && j["model"] != model_identity())
    throw Error("the preset was made for another model (" + j["model"].dump() + ")");
  EditSettings s;
  try {
    for (const auto& [abbr, v] : j.at("deltas").items())
      s.deltas[measure::measurement_index(abbr)] = v.get<double>();
    s.part = parts::part_from_name(j.value("part", "nose"));
    s.global = j.value("global", false);
    s.coupling = mapping::coupling_from_name(j.value("coupling", "dependent"));
    s.mode = edit::mode_from_name(j.value("mode", "local"));
    s.calibrate = j.value("calibrate", false);
    s.method = j.value("method", "ours");
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("malformed preset: ") + e.what());
  }
  set(s);
}

void EditSession::save_preset(const std::filesystem::path& file) const {
  partface::write_text_atomically(file, preset().dump(2) + "\n");
}

void EditSession::load_preset(const std::filesystem::path& file) {
  try {
    load_preset(nlohmann::json::parse(partface::read_text(file)));
  } catch (const nlohmann::json::parse_error& e) {
    throw file_error(file.string(), std::string("not JSON (") + e.what() + ")");
  } catch (const Error& e) {
    throw file_error(file.string(), e.what());
  }
}

}  // namespace partface::viewer
