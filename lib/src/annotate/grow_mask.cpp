#include "partface/annotate/grow_mask.hpp"

#include <algorithm>
#include <cmath>

#include "partface/annotate/ict_rules.hpp"
#include "partface/base/error.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/parts/mask.hpp"

namespace partface::annotate {
namespace {

using parts::Part;

// Point-in-polygon (even-odd) in 2-D.
bool inside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& q) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > q.y()) != (b.y() > q.y()) &&
        q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      in = !in;
    }
  }
  return in;
}

// |(x-cx)/ax|^p + |(y-cy)/ay|^p <= 1 with separate half-axes on each side of the centre.
bool in_superellipse(double x, double y, double cx, double cy, double ax_neg, double ax_pos, double ay_neg,
                     double ay_pos, double p) {
  const double dx = x - cx, dy = y - cy;
  const double ax = dx < 0 ? ax_neg : ax_pos, ay = dy < 0 ? ay_neg : ay_pos;
  return std::pow(std::abs(dx / ax), p) + std::pow(std::abs(dy / ay), p) <= 1.0;
}

// Connected components of `cand` that contain a seed.
std::vector<char> grow_from(const mesh::Adjacency& adj, const std::vector<char>& cand,
                            const std::vector<int>& seeds) {
  std::vector<char> out(cand.size(), 0);
  std::vector<int> stack;
  for (int s : seeds)
    if (cand[s] && !out[s]) {
      out[s] = 1;
      stack.push_back(s);
    }
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    for (int w : adj[v])
      if (cand[w] && !out[w]) {
        out[w] = 1;
        stack.push_back(w);
      }
  }
  return out;
}

std::vector<char> symmetrize(const std::vector<char>& set, const std::vector<int>& mirror) {
  std::vector<char> out(set.size(), 0);
  for (std::size_t v = 0; v < set.size(); ++v) out[v] = set[v] && set[mirror[v]];
  return out;
}

}  // namespace

std::string grow_rule_description(const GrowOptions& o) {
  return "partface make-mask: frontal outlines from landmarks (nose: hexagon n..sn, root half-width 0.4 "
         "|x(en)|, "
         "alar half-width |x(ac)| + 2 mm; eyes: superellipse en-6 mm..ex+10 mm, pi-12 mm..brow-5 mm; mouth: "
         "superellipse to ch+10 mm, sn..labiomental fold), ears by protrusion (ear_region), "
         "mirror-symmetrized, " +
         std::to_string(o.gap_rings) + " mask rings between parts (priority nose, eyes, mouth, ears)";
}

std::vector<int> grow_part_labels(const mesh::Mesh& m, const measure::Landmarks& lm, const GrowOptions& opt) {
  const int n = m.num_vertices();
  if (lm.vertex_count != n) throw Error("landmarks are for another topology than the mesh");
  const auto& V = m.V;
  const auto adj = mesh::vertex_adjacency(m.F, n);
  const auto mirror = mesh::mirror_map(V);
  const auto& M = ict_markup68();
  auto P = [&](const std::string& name) { return lm.position(V, name); };
  auto seeds = [&](const std::string& name) { return lm.at(name).vertices; };

  std::array<std::vector<char>, parts::kNumParts> cand;
  for (auto& c : cand) c.assign(static_cast<std::size_t>(n), 0);

  // Nose: nasal root between the inner eye corners down to the subnasale, sidewalls to the alar creases.
  {
    const double root_w = 0.4 * std::abs(P("en_l").x());
    const double al_w = std::abs(P("ac_l").x()) + 2.0;
    const double y_top = P("n").y(), y_bot = P("sn").y() - 1.0, y_al = P("al_l").y() + 8.0;
    const std::vector<Eigen::Vector2d> poly = {{-root_w, y_top}, {root_w, y_top}, {al_w, y_al},
                                               {al_w, y_bot},    {-al_w, y_bot},  {-al_w, y_al}};
    const double z_min = P("ac_l").z() - 8.0;
    for (int v = 0; v < n; ++v) cand[1][v] = V(v, 2) > z_min && inside(poly, {V(v, 0), V(v, 1)});
    cand[1] = grow_from(adj, cand[1], seeds("prn"));
  }
  // Eyes: lids and orbital rim, nose sidewall to 1 cm past the outer corner, under the brow to the upper
  // cheek.
  {
    const double brow_low = std::min({V(M[17], 1), V(M[18], 1), V(M[19], 1), V(M[20], 1), V(M[21], 1)});
    for (const char* sfx : {"_r", "_l"}) {
      const double s = sfx[1] == 'r' ? -1.0 : 1.0;
      const double x_in = std::abs(P(std::string("en") + sfx).x()) - 6.0;
      const double x_out = std::abs(P(std::string("ex") + sfx).x()) + 10.0;
      const double cy = P(std::string("p") + sfx).y();
      const double y_lo = P(std::string("pi") + sfx).y() - 12.0, y_hi = brow_low - 5.0;
      const double cx = 0.5 * (x_in + x_out);
      const double z_min = P(std::string("ex") + sfx).z() - 15.0;
      std::vector<char> c(static_cast<std::size_t>(n), 0);
      for (int v = 0; v < n; ++v) {
        c[v] =
            V(v, 2) > z_min && s * V(v, 0) > 0 &&
            in_superellipse(s * V(v, 0), V(v, 1), cx, cy, cx - x_in, x_out - cx, cy - y_lo, y_hi - cy, 2.5);
      }
      c = grow_from(adj, c, seeds(std::string("p") + sfx));
      for (int v = 0; v < n; ++v) cand[0][v] |= c[v];
    }
  }
  // Mouth: both lips, the philtrum up to the nose base, down to the labiomental fold, 1 cm past the corners.
  {
    const double y_top = P("sn").y();
    const double lower_lip = V(M[57], 1);
    const double y_bot = lower_lip - 0.33 * (lower_lip - P("gn").y());
    const double half_w = std::abs(P("ch_l").x()) + 10.0;
    const double cy = P("sto").y();
    const double z_min = P("ch_l").z() - 10.0;
    for (int v = 0; v < n; ++v) {
      cand[2][v] = V(v, 2) > z_min &&
                   in_superellipse(V(v, 0), V(v, 1), 0.0, cy, half_w, half_w, cy - y_bot, y_top - cy, 3.0);
    }
    cand[2] = grow_from(adj, cand[2], seeds("sto"));
  }
  // Ears: each auricle up to where it meets the head.
  for (const Side side : {Side::right, Side::left})
    for (int v : ear_region(m, side)) cand[3][v] = 1;

  // Symmetry, then separation in priority order.
  std::vector<int> labels(static_cast<std::size_t>(n), static_cast<int>(Part::mask));
  std::vector<int> placed;
  const std::array<std::pair<Part, std::vector<std::string>>, 4> order = {
      {{Part::nose, {"prn"}},
       {Part::eyes, {"p_r", "p_l"}},
       {Part::mouth, {"sto"}},
       {Part::ears, {"t_r", "t_l", "sa_r", "sa_l"}}}};
  for (const auto& [part, seed_names] : order) {
    std::vector<char> c = symmetrize(cand[static_cast<int>(part)], mirror);
    if (!placed.empty()) {
      const auto hops = mesh::hop_distance(adj, placed, opt.gap_rings);
      for (int v = 0; v < n; ++v)
        if (hops[v] >= 0) c[v] = 0;
    }
    std::vector<int> s;
    for (const auto& name : seed_names)
      for (int v : seeds(name)) s.push_back(v);
    // Seeds may sit on the rim of the region (ears) — start from any candidate vertex within 2 rings.
    const auto near = mesh::hop_distance(adj, s, 2);
    std::vector<int> start;
    for (int v = 0; v < n; ++v)
      if (near[v] >= 0 && c[v]) start.push_back(v);
    c = symmetrize(grow_from(adj, c, start), mirror);
    for (int v = 0; v < n; ++v) {
      if (c[v]) {
        labels[v] = static_cast<int>(part);
        placed.push_back(v);
      }
    }
    if (std::none_of(c.begin(), c.end(), [](char x) { return x; })) {
      throw Error("make-mask: part '" + parts::part_name(part) + "' came out empty");
    }
  }
  // Mask islands enclosed by a part (e.g. deep nostril vertices below the depth limit) join that part, so
  // the mask stays one connected piece.
  std::vector<char> is_mask(static_cast<std::size_t>(n), 0);
  for (int v = 0; v < n; ++v) is_mask[v] = labels[v] == static_cast<int>(Part::mask);
  auto comps = mesh::connected_components(adj, is_mask);
  std::sort(comps.begin(), comps.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  for (std::size_t k = 1; k < comps.size(); ++k) {
    std::array<int, parts::kNumParts> votes{};
    for (int v : comps[k])
      for (int w : adj[v])
        if (labels[w] != static_cast<int>(Part::mask)) votes[labels[w]]++;
    const int part = static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
    for (int v : comps[k]) labels[v] = part;
  }
  return labels;
}

}  // namespace partface::annotate
