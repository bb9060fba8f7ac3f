#include "partface/parts/mask.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/json_read.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::parts {
namespace {

std::vector<int> flagged(const std::vector<char>& f) {
  std::vector<int> out;
  for (std::size_t i = 0; i < f.size(); ++i)
    if (f[i]) out.push_back(static_cast<int>(i));
  return out;
}

// Vertices outside `set` that share a polygon with it.
std::vector<int> polygon_neighbours(const mesh::Adjacency& padj, const std::vector<char>& set) {
  std::vector<char> out(set.size(), 0);
  for (std::size_t v = 0; v < set.size(); ++v)
    if (set[v])
      for (int w : padj[v])
        if (!set[w]) out[w] = 1;
  return flagged(out);
}

// Everything that follows from beta: the normalised weights, Omega, the fixed zone, the PCA domains.
void derive_from_beta(Zones& z, const mesh::Adjacency& padj) {
  const int n = static_cast<int>(z.beta.rows());
  z.weights = z.beta;
  for (int v = 0; v < n; ++v) z.weights.row(v) /= z.beta.row(v).sum();  // every vertex has its own label

  std::vector<char> omega(static_cast<std::size_t>(n), 0);
  for (int d = 0; d < kNumBlendParts; ++d)
    for (int v = 0; v < n; ++v)
      if (z.beta(v, d) > 0) omega[v] = 1;
  z.blend_region = flagged(omega);
  z.fixed_zone = polygon_neighbours(padj, omega);

  for (int d = 0; d < kNumParts; ++d) {
    std::vector<char> support(static_cast<std::size_t>(n), 0);
    for (int v = 0; v < n; ++v) support[v] = z.beta(v, d) > 0;
    for (int v : polygon_neighbours(padj, support)) support[v] = 1;
    z.pca_domain[d] = flagged(support);
  }
}

}  // namespace

const std::array<std::string, kNumParts>& part_names() {
  static const std::array<std::string, kNumParts> n = {"eyes", "nose", "mouth", "ears", "mask"};
  return n;
}

const std::string& part_name(Part p) {
  return part_names()[static_cast<std::size_t>(p)];
}

Part part_from_name(const std::string& name) {
  for (int d = 0; d < kNumParts; ++d)
    if (part_names()[d] == name) return static_cast<Part>(d);
  throw Error("unknown part '" + name + "' (known: eyes, nose, mouth, ears, mask)");
}

Zones compute_zones(const std::vector<int>& labels, const mesh::Polygons& F) {
  const int n = static_cast<int>(labels.size());
  const auto adj = mesh::vertex_adjacency(F, n);
  Zones z;
  z.beta = Eigen::MatrixXd::Zero(n, kNumParts);
  for (int v = 0; v < n; ++v) z.members[labels[v]].push_back(v);
  for (int d = 0; d < kNumParts; ++d) {
    const auto hops = mesh::hop_distance(adj, z.members[d], 3);
    for (int v = 0; v < n; ++v) {
      if (hops[v] == 0) z.beta(v, d) = 1.0;
      if (hops[v] >= 1 && hops[v] <= 3) {
        z.rings[d][hops[v] - 1].push_back(v);
        z.beta(v, d) = kRingBeta[hops[v] - 1];
      }
    }
  }
  derive_from_beta(z, mesh::polygon_adjacency(F, n));
  return z;
}

Zones compute_zones(const std::vector<int>& labels, const mesh::Mesh& reference, double transition_mm) {
  if (!(transition_mm > 0)) return compute_zones(labels, reference.F);
  const int n = static_cast<int>(labels.size());
  if (reference.num_vertices() != n)
    throw Error("mask: the labels are for another vertex count than the mesh");
  const auto padj = mesh::polygon_adjacency(reference.F, n);
  Zones z;
  z.beta = Eigen::MatrixXd::Zero(n, kNumParts);
  for (int v = 0; v < n; ++v) z.members[labels[v]].push_back(v);
  for (int d = 0; d < kNumParts; ++d) {
    const auto dist = mesh::edge_path_distance(reference.V, padj, z.members[d]);
    for (int v = 0; v < n; ++v) {
      if (labels[v] == d) {
        z.beta(v, d) = 1.0;
      } else if (dist[v] <= transition_mm) {
        const int third = std::clamp(static_cast<int>(std::ceil(3.0 * dist[v] / transition_mm)), 1, 3);
        z.rings[d][third - 1].push_back(v);
        z.beta(v, d) = 1.0 - 0.75 * dist[v] / transition_mm;
      }
    }
  }
  derive_from_beta(z, padj);
  return z;
}

namespace {

// The labels checked and kept, without the zones.
PartMask mask_of_labels(std::vector<int> labels, const mesh::Polygons& F, std::string generator) {
  PartMask m;
  m.vertex_count = static_cast<int>(labels.size());
  m.polygon_count = static_cast<int>(F.size());
  for (int l : labels)
    if (l < 0 || l >= kNumParts) throw Error("mask label " + std::to_string(l) + " is not a part");
  m.labels = std::move(labels);
  m.generator = std::move(generator);
  return m;
}

}  // namespace

PartMask make_mask(std::vector<int> labels, const mesh::Polygons& F, std::string generator) {
  PartMask m = mask_of_labels(std::move(labels), F, std::move(generator));
  m.zones = compute_zones(m.labels, F);
  return m;
}

PartMask make_mask(std::vector<int> labels, const mesh::Mesh& reference, std::string generator,
                   double transition_mm) {
  if (!(transition_mm > 0)) return make_mask(std::move(labels), reference.F, std::move(generator));
  if (!std::isfinite(transition_mm) || transition_mm > kMaxTransitionMm) {
    throw Error("the transition width must be a number of mm in (0, " +
                std::to_string(int(kMaxTransitionMm)) + "], not " + std::to_string(transition_mm));
  }
  PartMask m = mask_of_labels(std::move(labels), reference.F, std::move(generator));
  m.zones = compute_zones(m.labels, reference, transition_mm);
  m.transition_mm = transition_mm;
  return m;
}

double transition_width_mm(const PartMask& mask, const mesh::Mesh& reference) {
  const int n = reference.num_vertices();
  if (static_cast<int>(mask.labels.size()) != n)
    throw Error("mask: the labels are for another vertex count than the mesh");
  const auto padj = mesh::polygon_adjacency(reference.F, n);
  std::vector<double> outer;
  for (int d = 0; d < kNumBlendParts; ++d) {
    const auto dist = mesh::edge_path_distance(reference.V, padj, mask.zones.members[d]);
    for (int v : mask.zones.rings[d][2]) outer.push_back(dist[v]);
  }
  if (outer.empty()) return 0;
  auto mid = outer.begin() + static_cast<std::ptrdiff_t>(outer.size() / 2);
  std::nth_element(outer.begin(), mid, outer.end());
  return *mid;
}

PartMask parse_mask(const std::string& text, const std::string& src, const mesh::Mesh& reference) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw file_error(src, std::string("not valid JSON (") + e.what() + ")");
  }
  try {
    const int version = io::json_format_version(j, "partface-mask", "mask file", 1, kMaskFormatVersion);
    double transition_mm = 0;
    if (version >= 2) {
      if (!j.contains("transition_mm") || !j["transition_mm"].is_number())
        throw file_error(src, "version 2 needs \"transition_mm\" (the transition zone's width in mm)");
      transition_mm = j["transition_mm"].get<double>();
      if (!(transition_mm > 0) || transition_mm > kMaxTransitionMm) {
        throw file_error(src, "\"transition_mm\" must be in (0, " + std::to_string(int(kMaxTransitionMm)) +
                                  "] mm, not " + std::to_string(transition_mm));
      }
    }
    const int nv = io::json_int(j.at("vertex_count"), "vertex_count"),
              np = io::json_int(j.at("polygon_count"), "polygon_count");
    if (nv != reference.num_vertices()) {
      throw file_error(src, "mask is for " + std::to_string(nv) + " vertices, the mesh has " +
                                std::to_string(reference.num_vertices()));
    }
    if (np != reference.num_polygons()) {
      throw file_error(src, "mask is for " + std::to_string(np) + " polygons, the mesh has " +
                                std::to_string(reference.num_polygons()));
    }
    const auto names = j.at("parts").get<std::vector<std::string>>();
    if (names.size() != kNumParts) throw file_error(src, "\"parts\" must list eyes, nose, mouth, ears, mask");
    for (int d = 0; d < kNumParts; ++d) {
      if (names[d] != part_names()[d]) {
        throw file_error(src, "unknown part '" + names[d] + "' at position " + std::to_string(d) +
                                  " (expected eyes, nose, mouth, ears, mask)");
      }
    }
    const auto labels = io::json_int_array(j.at("labels"), "labels");
    if (static_cast<int>(labels.size()) != nv) {
      throw file_error(src, "\"labels\" has " + std::to_string(labels.size()) + " entries, expected " +
                                std::to_string(nv));
    }
    std::array<int, kNumParts> count{};
    for (std::size_t v = 0; v < labels.size(); ++v) {
      if (labels[v] < 0 || labels[v] >= kNumParts) {
        throw file_error(src,
                         "vertex " + std::to_string(v) + " has unknown label " + std::to_string(labels[v]));
      }
      count[labels[v]]++;
    }
    for (int d = 0; d < kNumParts; ++d)
      if (count[d] == 0) throw file_error(src, "part '" + part_names()[d] + "' has no vertex");
    PartMask m = make_mask(labels, reference, j.value("generator", ""), transition_mm);
    // A width mask's zones follow the geometry (distances on `reference`): recomputed here, the stored ones
    // being those of the mesh it was written on. A ring mask's follow the labels and polygons alone, so the
    // stored ones must match.
    if (version >= 2) return m;
    const auto& zj = j.at("zones");
    for (int d = 0; d < kNumParts; ++d) {
      const auto& rj = zj.at("rings").at(part_names()[d]);
      for (int r = 0; r < 3; ++r) {
        const auto stored = io::json_int_array(rj.at(r), "rings");
        for (int v : stored)
          if (v < 0 || v >= nv)
            throw file_error(src, "ring vertex " + std::to_string(v) + " is out of range");
        if (stored != m.zones.rings[d][r]) {
          throw file_error(src, "ring " + std::to_string(r + 1) + " of " + part_names()[d] +
                                    " does not follow from the labels (regenerate the mask)");
        }
      }
    }
    if (io::json_int_array(zj.at("blend_region"), "blend_region") != m.zones.blend_region) {
      throw file_error(src, "blend region does not follow from the labels (regenerate the mask)");
    }
    if (io::json_int_array(zj.at("fixed_zone"), "fixed_zone") != m.zones.fixed_zone) {
      throw file_error(src, "fixed zone does not follow from the labels (regenerate the mask)");
    }
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw file_error(src, std::string("malformed mask file (") + e.what() + ")");
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.rfind(src + ": ", 0) == 0) throw;  // already names the file
    throw file_error(src, what);
  }
}

PartMask read_mask(const std::filesystem::path& file, const mesh::Mesh& reference) {
  return parse_mask(partface::read_text(file), file.string(), reference);
}

void write_mask(const std::filesystem::path& file, const PartMask& m) {
  nlohmann::ordered_json j;
  j["format"] = "partface-mask";
  j["version"] = m.transition_mm > 0 ? 2 : 1;  // a ring mask keeps version 1's layout
  j["generator"] = m.generator;
  j["vertex_count"] = m.vertex_count;
  j["polygon_count"] = m.polygon_count;
  j["parts"] = part_names();
  if (m.transition_mm > 0)
    j["transition_mm"] = m.transition_mm;
  else
    j["ring_beta"] = kRingBeta;
  j["labels"] = m.labels;
  nlohmann::ordered_json z;
  for (int d = 0; d < kNumParts; ++d) z["rings"][part_names()[d]] = m.zones.rings[d];
  z["blend_region"] = m.zones.blend_region;
  z["fixed_zone"] = m.zones.fixed_zone;
  j["zones"] = z;
  // Short arrays on one line each keep the file diff-friendly.
  partface::write_text_atomically(file, j.dump() + "\n");
}

std::vector<std::vector<int>> part_components(const PartMask& mask, const mesh::Mesh& reference, Part d) {
  const auto adj = mesh::vertex_adjacency(reference.F, reference.num_vertices());
  std::vector<char> in(mask.labels.size(), 0);
  for (std::size_t v = 0; v < in.size(); ++v) in[v] = mask.labels[v] == static_cast<int>(d);
  auto comps = mesh::connected_components(adj, in);
  auto mean_x = [&](const std::vector<int>& c) {
    double s = 0;
    for (int v : c) s += reference.V(v, 0);
    return s / static_cast<double>(c.size());
  };
  std::sort(comps.begin(), comps.end(), [&](const auto& a, const auto& b) { return mean_x(a) < mean_x(b); });
  return comps;
}

}  // namespace partface::parts
