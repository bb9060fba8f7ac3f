#include "partface/annotate/ict_rules.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "partface/base/error.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::annotate {
namespace {

using mesh::Mesh;
constexpr double kMidlineMm = 0.5;  // |x| below this is on the midline

template <typename Pred, typename Score>
int argmax(int n, Pred keep, Score score) {
  int best = -1;
  double best_s = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    if (!keep(i)) continue;
    const double s = score(i);
    if (s > best_s) {
      best_s = s;
      best = i;
    }
  }
  if (best < 0) throw Error("landmark rule found no candidate vertex");
  return best;
}

// Boundary loop whose centroid is nearest to p.
std::vector<int> loop_near(const Mesh& m, const Eigen::Vector3d& p) {
  const auto loops = mesh::boundary_loops(m.F, m.num_vertices());
  if (loops.empty()) throw Error("template has no boundary loop (eye and mouth openings are needed)");
  std::size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < loops.size(); ++k) {
    const Eigen::Vector3d c = mesh::gather(m.V, loops[k]).colwise().mean().transpose();
    if ((c - p).norm() < best_d) {
      best_d = (c - p).norm();
      best = k;
    }
  }
  auto loop = loops[best];
  std::sort(loop.begin(), loop.end());
  return loop;
}

// Counter-clockwise convex hull (Andrew's monotone chain).
std::vector<Eigen::Vector2d> convex_hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(),
            [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  if (p.size() < 3) return p;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k - 1);
  return h;
}

// 0 inside a counter-clockwise convex polygon, else the distance to its boundary.
double distance_to_convex_polygon(const std::vector<Eigen::Vector2d>& h, const Eigen::Vector2d& q) {
  bool inside = h.size() >= 3;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d a = h[i], b = h[(i + 1) % h.size()];
    const Eigen::Vector2d ab = b - a, aq = q - a;
    if (ab.x() * aq.y() - ab.y() * aq.x() < 0) inside = false;
    const double t = std::clamp(aq.dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (a + t * ab - q).norm());
  }
  return inside ? 0.0 : best;
}

}  // namespace

const std::array<int, 68>& ict_markup68() {
  static const std::array<int, 68> m = {
      1225, 1888, 1052, 367,  1719, 1722, 2199, 1447, 966,  3661, 4390, 3927, 3924, 2608, 3272, 4088, 3443,
      268,  493,  1914, 2044, 1401, 3615, 4240, 4114, 2734, 2509, 978,  4527, 4942, 4857, 1140, 2075, 1147,
      4269, 3360, 1507, 1542, 1537, 1528, 1518, 1511, 3742, 3751, 3756, 3721, 3725, 3732, 5708, 5695, 2081,
      0,    4275, 6200, 6213, 6346, 6461, 5518, 5957, 5841, 5702, 5711, 5533, 6216, 6207, 6470, 5517, 5966};
  return m;
}

std::vector<int> ear_region(const Mesh& m, Side side, double tau_mm) {
  const double s = side_sign(side);
  const auto& M = ict_markup68();
  const double chin_y = m.V(M[8], 1);
  const int n = m.num_vertices();
  // Most lateral vertex above the chin: on a head, a point of the helix.
  const int e = argmax(
      n, [&](int i) { return m.V(i, 1) > chin_y; }, [&](int i) { return s * m.V(i, 0); });
  const Eigen::Vector2d c(m.V(e, 1), m.V(e, 2));
  auto yz_dist = [&](int i) { return (Eigen::Vector2d(m.V(i, 1), m.V(i, 2)) - c).norm(); };
  const mesh::Vertices N = mesh::vertex_normals(m);

  // Least-squares fit of s*x = q(y, z) on laterally facing skin of the annulus.
  std::vector<int> fit;
  for (int i = 0; i < n; ++i) {
    const double d = yz_dist(i);
    if (s * m.V(i, 0) > 0 && d >= 45.0 && d <= 70.0 && s * N(i, 0) > 0.5) fit.push_back(i);
  }
  if (fit.size() < 10) throw Error("ear rule: too few head-surface vertices around the ear to fit");
  Eigen::MatrixXd A(static_cast<Eigen::Index>(fit.size()), 6);
  Eigen::VectorXd b(static_cast<Eigen::Index>(fit.size()));
  auto basis = [&](int i) {
    const double y = m.V(i, 1) - c(0), z = m.V(i, 2) - c(1);
    Eigen::Matrix<double, 1, 6> r;
    r << 1.0, y, z, y * y, y * z, z * z;
    return r;
  };
  for (std::size_t k = 0; k < fit.size(); ++k) {
    A.row(static_cast<Eigen::Index>(k)) = basis(fit[k]);
    b(static_cast<Eigen::Index>(k)) = s * m.V(fit[k], 0);
  }
  const Eigen::VectorXd q = A.colPivHouseholderQr().solve(b);

  // The auricle's rim: vertices standing more than tau out of the head surface, connected to e.
  std::vector<char> out_of_head(static_cast<std::size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    if (s * m.V(i, 0) <= 0 || yz_dist(i) > 45.0) continue;
    out_of_head[i] = (s * m.V(i, 0) - basis(i).dot(q)) > tau_mm;
  }
  const auto adj = mesh::vertex_adjacency(m.F, n);
  std::vector<int> rim;
  for (const auto& comp : mesh::connected_components(adj, out_of_head)) {
    if (std::binary_search(comp.begin(), comp.end(), e)) rim = comp;
  }
  if (rim.empty()) throw Error("ear rule: the helix vertex is not out of the fitted head surface");

  // The ear: everything on this side whose side-view (y, z) lies within 4 mm of the rim's convex hull
  // (concha, tragus, lobe, and the skin the auricle covers), connected to e.
  std::vector<Eigen::Vector2d> pts;
  for (int v : rim) pts.emplace_back(m.V(v, 1), m.V(v, 2));
  const auto hull = convex_hull(pts);
  std::vector<char> in_ear(static_cast<std::size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    if (s * m.V(i, 0) <= 0 || yz_dist(i) > 60.0) continue;
    in_ear[i] = distance_to_convex_polygon(hull, Eigen::Vector2d(m.V(i, 1), m.V(i, 2))) <= 4.0 &&
                (s * m.V(i, 0) - basis(i).dot(q)) > -15.0;
  }
  for (const auto& comp : mesh::connected_components(adj, in_ear)) {
    if (std::binary_search(comp.begin(), comp.end(), e)) return comp;
  }
  throw Error("ear rule: no ear region around the helix vertex");
}

measure::Landmarks find_ict_landmarks(const Mesh& m) {
  const int n = m.num_vertices();
  const auto& M = ict_markup68();
  for (int v : M)
    if (v >= n) throw Error("template has fewer vertices than the ICT 68-point markup needs");
  const mesh::Vertices N = mesh::vertex_normals(m);
  const auto adj = mesh::vertex_adjacency(m.F, n);
  const auto& V = m.V;
  auto X = [&](int i) { return V(i, 0); };
  auto Y = [&](int i) { return V(i, 1); };
  auto Z = [&](int i) { return V(i, 2); };

  measure::Landmarks lm;
  lm.vertex_count = n;
  auto add = [&](const std::string& name, std::vector<int> verts, const std::string& rule) {
    lm.items.push_back({name, std::move(verts), rule, {}});
  };
  auto add1 = [&](const std::string& name, int v, const std::string& rule) { add(name, {v}, rule); };
  auto m68 = [&](const std::string& name, int k) {
    add1(name, M[k], "ICT 68-point markup point " + std::to_string(k));
  };

  m68("sn", 33);
  m68("gn", 8);
  const int prn = argmax(
      n, [](int) { return true; }, [&](int i) { return Z(i); });
  add1("prn", prn, "most anterior vertex (max z)");
  const int brow_inner = M[21];
  const int n_v = argmax(
      n,
      [&](int i) {
        return std::abs(X(i)) < kMidlineMm && Z(i) > Z(M[39]) && Y(i) >= Y(M[39]) && Y(i) <= Y(brow_inner);
      },
      [&](int i) { return -Z(i); });
  add1("n", n_v, "deepest (min z) midline vertex in front of en, between the en and inner-brow heights");

  // Eye and mouth openings.
  const Eigen::Vector3d mouth_c = 0.5 * (V.row(M[48]) + V.row(M[54])).transpose();
  const auto mouth_loop = loop_near(m, mouth_c);
  std::vector<int> sto;
  for (int v : mouth_loop)
    if (std::abs(X(v)) < kMidlineMm) sto.push_back(v);
  if (sto.empty()) throw Error("stomion rule: no midline vertex on the mouth opening");
  add("sto", sto, "midline vertices of the mouth opening rim (centroid)");

  // Trichion: top of ICT's narrow face area (vertices 0-6705) on the midline: ICT's hairline.
  const int tr = argmax(
      std::min(n, 6706), [&](int i) { return std::abs(X(i)) < kMidlineMm; }, [&](int i) { return Y(i); });
  add1("tr", tr, "highest midline vertex of ICT's narrow face area (vertices 0-6705), the hairline");

  const std::vector<int> ear_r = ear_region(m, Side::right), ear_l = ear_region(m, Side::left);
  const double brow_y = std::max(Y(M[19]), Y(M[24]));

  for (const Side side : {Side::right, Side::left}) {
    const double s = side_sign(side);
    const std::string sfx = side == Side::right ? "_r" : "_l";
    const bool R = side == Side::right;
    auto on_side = [&](int i) { return s * X(i) > kMidlineMm; };
    m68("en" + sfx, R ? 39 : 42);
    m68("ex" + sfx, R ? 36 : 45);
    m68("ch" + sfx, R ? 48 : 54);
    add1("cph" + sfx, M[R ? 50 : 52],
         "ICT 68-point markup point " + std::to_string(R ? 50 : 52) +
             " (peak of Cupid's bow at the philtral column)");
    add1("sbal" + sfx, M[R ? 31 : 35],
         "ICT 68-point markup point " + std::to_string(R ? 31 : 35) + " (lateral end of the nostril base)");
    const int en = M[R ? 39 : 42], ex = M[R ? 36 : 45];

    // Eye opening: pupil, palpebrale superius and inferius.
    const auto eye_loop = loop_near(m, 0.5 * (V.row(en) + V.row(ex)).transpose());
    add("p" + sfx, eye_loop, "eye opening rim vertices (centroid)");
    add("ps" + sfx, {M[R ? 37 : 43], M[R ? 38 : 44]},
        "ICT 68-point markup points " + std::string(R ? "37, 38" : "43, 44") +
            " (upper lid margin, centroid)");
    add("pi" + sfx, {M[R ? 40 : 46], M[R ? 41 : 47]},
        "ICT 68-point markup points " + std::string(R ? "40, 41" : "46, 47") +
            " (lower lid margin, centroid)");

    // Alare: the most lateral vertex of the nose whose normal faces sideways (the frontal silhouette of the
    // ala; cheek skin faces forward), within 30 mm path of prn, between the sn and prn heights.
    const auto dprn = mesh::edge_path_distance(V, adj, {prn});
    const int al = argmax(
        n,
        [&](int i) {
          return on_side(i) && dprn[i] <= 30.0 && Y(i) >= Y(M[33]) && Y(i) <= Y(prn) && s * N(i, 0) > 0.7;
        },
        [&](int i) { return s * X(i); });
    add1("al" + sfx, al,
         "most lateral sideways-facing (n_x > 0.7) nose vertex within 30 mm of prn, sn to prn height");
    const auto dal = mesh::edge_path_distance(V, adj, {al});
    const int ac = argmax(
        n,
        [&](int i) { return on_side(i) && dal[i] <= 10.0 && s * X(i) <= s * X(al) + 1.0 && Y(i) <= Y(al); },
        [&](int i) { return -Z(i); });
    add1("ac" + sfx, ac,
         "most posterior vertex within 10 mm of al, at or below it and not lateral of it: the alar crease");

    // Maxillofrontale: front surface under (0.55 x_en, halfway between en and n heights).
    const double mx = 0.55 * X(en), my = 0.5 * (Y(en) + Y(n_v));
    const int mf = argmax(
        n, [&](int i) { return Z(i) > Z(en) && std::hypot(X(i) - mx, Y(i) - my) < 2.0; },
        [&](int i) { return Z(i); });
    add1("mf" + sfx, mf, "front-most vertex under x = 0.55 x(en), y halfway between en and n");

    // Ear landmarks on the ear region.
    const auto& ear = R ? ear_r : ear_l;
    auto ear_arg = [&](auto score) {
      return *std::max_element(ear.begin(), ear.end(), [&](int a, int b) { return score(a) < score(b); });
    };
    const int t = ear_arg([&](int i) { return Z(i); });
    add1("t" + sfx, t, "most anterior vertex of the ear region (the tragus)");
    add1("sa" + sfx, ear_arg([&](int i) { return Y(i); }), "highest vertex of the ear region");
    add1("sba" + sfx, ear_arg([&](int i) { return -Y(i); }), "lowest vertex of the ear region");

    // Zygion: most lateral vertex between sn and en heights, at least 10 mm in front of the tragion.
    const int zy = argmax(
        n, [&](int i) { return on_side(i) && Y(i) >= Y(M[33]) && Y(i) <= Y(en) && Z(i) > Z(t) + 20.0; },
        [&](int i) { return s * X(i); });
    add1("zy" + sfx, zy, "most lateral vertex between sn and en heights, 20 mm or more in front of t");

    // Lower-face contour at stomion height.
    const double sto_y = lm.position(V, "sto").y();
    const int fw = argmax(
        n, [&](int i) { return on_side(i) && std::abs(Y(i) - sto_y) < 2.0 && Z(i) > Z(t) + 10.0; },
        [&](int i) { return s * X(i); });
    add1("fw" + sfx, fw, "most lateral vertex within 2 mm of stomion height, 10 mm or more in front of t");

    // Gonion: jaw contour vertex (68-point 0-8 on the right, 8-16 on the left) farthest from its chord.
    {
      const int a = M[R ? 0 : 16], b = M[8];
      const Eigen::Vector3d pa = V.row(a), pb = V.row(b), u = (pb - pa).normalized();
      int best = -1;
      double best_d = -1;
      for (int k = R ? 1 : 9; k <= (R ? 7 : 15); ++k) {
        const Eigen::Vector3d p = V.row(M[k]);
        const double d = ((p - pa) - (p - pa).dot(u) * u).norm();
        if (d > best_d) {
          best_d = d;
          best = M[k];
        }
      }
      add1("go" + sfx, best,
           "ICT 68-point jaw contour point farthest from the chord ear-end to chin (the jaw angle)");
    }

    // Frontotemporale: on the forehead section 10 mm above the brows, where the surface turns 45 degrees
    // from frontal to lateral (the temporal line).
    const int ft = argmax(
        n, [&](int i) { return on_side(i) && std::abs(Y(i) - (brow_y + 10.0)) < 2.0 && N(i, 2) > 0.0; },
        [&](int i) { return -std::abs(s * N(i, 0) - std::sqrt(0.5)); });
    add1("ft" + sfx, ft, "forehead vertex 10 mm above the brows whose normal is 45 degrees lateral");
    // Maximum frontal breadth: widest front-facing vertex of the forehead band.
    const int mfb = argmax(
        n,
        [&](int i) { return on_side(i) && Y(i) >= brow_y + 10.0 && Y(i) <= Y(tr) - 10.0 && N(i, 2) >= 0.5; },
        [&](int i) { return s * X(i); });
    add1("mfb" + sfx, mfb,
         "most lateral forehead vertex facing forward (n_z >= 0.5), 10 mm above the brows to 10 mm below tr");
  }
  // Keep the canonical order.
  measure::Landmarks ordered;
  ordered.vertex_count = n;
  for (const auto& name : measure::landmark_names()) ordered.items.push_back(lm.at(name));
  return ordered;
}

}  // namespace partface::annotate
