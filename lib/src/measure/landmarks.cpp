#include "partface/measure/landmarks.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <set>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/json_read.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::measure {
namespace {

const std::map<std::string, std::string>& terms() {
  static const std::map<std::string, std::string> t = {{"n", "nasion"},
                                                       {"prn", "pronasale"},
                                                       {"sn", "subnasale"},
                                                       {"al", "alare"},
                                                       {"ac", "alar curvature point"},
                                                       {"sbal", "subalare"},
                                                       {"mf", "maxillofrontale"},
                                                       {"en", "endocanthion"},
                                                       {"ex", "exocanthion"},
                                                       {"p", "pupil"},
                                                       {"ps", "palpebrale superius"},
                                                       {"pi", "palpebrale inferius"},
                                                       {"cph", "crista philtri"},
                                                       {"ch", "cheilion"},
                                                       {"sto", "stomion"},
                                                       {"zy", "zygion"},
                                                       {"go", "gonion"},
                                                       {"t", "tragion"},
                                                       {"sa", "superaurale"},
                                                       {"sba", "subaurale"},
                                                       {"gn", "gnathion"},
                                                       {"tr", "trichion"},
                                                       {"ft", "frontotemporale"},
                                                       {"fw", "lower-face contour at stomion height"},
                                                       {"mfb", "maximum frontal breadth point"}};
  return t;
}

const std::vector<std::string> kMidline = {"n", "prn", "sn", "sto", "gn", "tr"};
const std::vector<std::string> kBilateral = {"al", "ac", "sbal", "mf", "en", "ex",  "p",  "ps", "pi", "cph",
                                             "ch", "zy", "go",   "t",  "sa", "sba", "ft", "fw", "mfb"};

}  // namespace

const std::vector<std::string>& landmark_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out = kMidline;
    for (const auto& b : kBilateral) {
      out.push_back(b + "_r");
      out.push_back(b + "_l");
    }
    return out;
  }();
  return names;
}

std::string farkas_term(const std::string& name) {
  const auto us = name.find('_');
  const std::string base = name.substr(0, us);
  auto it = terms().find(base);
  if (it == terms().end()) throw Error("unknown landmark '" + name + "'");
  if (us == std::string::npos) return it->second;
  return it->second + (name.substr(us + 1) == "r" ? " (right)" : " (left)");
}

const Landmark& Landmarks::at(const std::string& name) const {
  for (const auto& l : items)
    if (l.name == name) return l;
  throw Error("landmark '" + name + "' is not defined");
}

bool Landmarks::has(const std::string& name) const {
  return std::any_of(items.begin(), items.end(), [&](const Landmark& l) { return l.name == name; });
}

Eigen::Vector3d Landmarks::position(const mesh::Vertices& V, const std::string& name) const {
  const Landmark& l = at(name);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  if (!l.weights.empty()) {
    for (std::size_t k = 0; k < l.vertices.size(); ++k) c += l.weights[k] * V.row(l.vertices[k]).transpose();
    return c;
  }
  for (int v : l.vertices) c += V.row(v).transpose();
  return c / static_cast<double>(l.vertices.size());
}

Landmarks parse_landmarks(const std::string& text, const std::string& src) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw file_error(src, std::string("not valid JSON (") + e.what() + ")");
  }
  try {
    const int version =
        io::json_format_version(j, "partface-landmarks", "landmark file", 1, kLandmarkFormatVersion);
    Landmarks out;
    out.vertex_count = io::json_int(j.at("vertex_count"), "vertex_count");
    if (j.contains("topology")) {
      if (!j["topology"].is_string()) throw file_error(src, "\"topology\" must be a string");
      out.topology = j["topology"].get<std::string>();
    }
    if (out.vertex_count <= 0) throw file_error(src, "\"vertex_count\" must be positive");
    const auto& known = landmark_names();
    std::set<std::string> seen;
    for (const auto& item : j.at("landmarks")) {
      Landmark l;
      l.name = item.at("name").get<std::string>();
      if (std::find(known.begin(), known.end(), l.name) == known.end()) {
        throw file_error(src, "unknown landmark name '" + l.name + "'");
      }
      if (!seen.insert(l.name).second) throw file_error(src, "landmark '" + l.name + "' is listed twice");
      l.vertices = io::json_int_array(item.at("vertices"), "vertices");
      if (l.vertices.empty()) throw file_error(src, "landmark '" + l.name + "' has no vertex");
      for (int v : l.vertices) {
        if (v < 0 || v >= out.vertex_count) {
          throw file_error(src, "landmark '" + l.name + "' has vertex index " + std::to_string(v) +
                                    " out of range [0, " + std::to_string(out.vertex_count) + ")");
        }
      }
      if (item.contains("weights")) {
        if (version < 2) throw file_error(src, "landmark '" + l.name + "' has weights, which need version 2");
        for (const auto& w : item.at("weights")) {
          if (!w.is_number()) throw file_error(src, "landmark '" + l.name + "': weights must be numbers");
          l.weights.push_back(w.get<double>());
        }
        double sum = 0;
        for (double w : l.weights) {
          if (!std::isfinite(w) || w < -1e-9)
            throw file_error(src, "landmark '" + l.name + "' has a negative weight");
          sum += w;
        }
        if (l.weights.size() != l.vertices.size())
          throw file_error(src, "landmark '" + l.name + "' has " + std::to_string(l.weights.size()) +
                                    " weights for " + std::to_string(l.vertices.size()) + " vertices");
        if (std::abs(sum - 1.0) > 1e-6)
          throw file_error(
              src, "landmark '" + l.name + "': its weights sum to " + std::to_string(sum) + ", not 1");
      }
      l.rule = item.value("rule", "");
      out.items.push_back(std::move(l));
    }
    for (const auto& name : known) {
      if (!seen.count(name)) throw file_error(src, "landmark '" + name + "' is missing");
    }
    return out;
  } catch (const nlohmann::json::exception& e) {
    throw file_error(src, std::string("malformed landmark file (") + e.what() + ")");
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.rfind(src + ": ", 0) == 0) throw;  // already names the file
    throw file_error(src, what);
  }
}

Landmarks read_landmarks(const std::filesystem::path& file) {
  return parse_landmarks(partface::read_text(file), file.string());
}

void write_landmarks(const std::filesystem::path& file, const Landmarks& lm) {
  partface::write_text_atomically(file, landmarks_to_json(lm));
}

std::string landmarks_to_json(const Landmarks& lm) {
  nlohmann::ordered_json j;
  j["format"] = "partface-landmarks";
  bool weighted = false;
  for (const auto& l : lm.items) weighted |= !l.weights.empty();
  j["version"] = weighted ? 2 : 1;
  j["vertex_count"] = lm.vertex_count;
  if (!lm.topology.empty()) j["topology"] = lm.topology;
  j["landmarks"] = nlohmann::ordered_json::array();
  for (const auto& l : lm.items) {
    nlohmann::ordered_json item;
    item["name"] = l.name;
    item["farkas"] = farkas_term(l.name);
    item["vertices"] = l.vertices;
    if (!l.weights.empty()) item["weights"] = l.weights;
    item["rule"] = l.rule;
    j["landmarks"].push_back(item);
  }
  return j.dump(1) + "\n";
}

void check_landmarks_fit(const Landmarks& lm, const mesh::Mesh& m, const std::string& name) {
  if (lm.vertex_count != m.num_vertices())
    throw file_error(name, "has " + std::to_string(m.num_vertices()) + " vertices; the landmarks are for " +
                               std::to_string(lm.vertex_count));
  if (!lm.topology.empty() && lm.topology != mesh::topology_fingerprint(m.F))
    throw file_error(name,
                     "its polygons are not the landmark file's template (" + mesh::topology_fingerprint(m.F) +
                         ", expected " + lm.topology +
                         "): renumbered vertices or another topology; register it to the template first");
}

}  // namespace partface::measure
