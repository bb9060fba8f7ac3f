// parts: zones from labels (rings, beta, blend region, fixed zone, PCA domains), the mask file, the ICT mask.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

#include "partface/base/error.hpp"
#include "partface/data/ict.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/parts/mask.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::error_of;
using partface::test::TempDir;
using parts::Part;

namespace {

constexpr int kN = 14;  // grid of 14 x 14 quads, 15 x 15 vertices
int vid(int i, int j) {
  return j * (kN + 1) + i;
}

// Nose = the 2 x 2 vertex block at (6..7, 6..7); eyes = one vertex at (1, 1); ears (1, 13); mouth (13, 1).
std::vector<int> grid_labels() {
  std::vector<int> labels((kN + 1) * (kN + 1), static_cast<int>(Part::mask));
  for (int i : {6, 7})
    for (int j : {6, 7}) labels[vid(i, j)] = static_cast<int>(Part::nose);
  labels[vid(1, 1)] = static_cast<int>(Part::eyes);
  labels[vid(1, 13)] = static_cast<int>(Part::ears);
  labels[vid(13, 1)] = static_cast<int>(Part::mouth);
  return labels;
}

// Manhattan distance from (i, j) to the nose block.
int block_distance(int i, int j) {
  const int di = i < 6 ? 6 - i : (i > 7 ? i - 7 : 0);
  const int dj = j < 6 ? 6 - j : (j > 7 ? j - 7 : 0);
  return di + dj;
}

}  // namespace

TEST(Zones, RingsAreHopDistancesOutsideThePart) {
  const mesh::Mesh g = test::quad_grid(kN, kN);
  const parts::Zones z = parts::compute_zones(grid_labels(), g.F);
  const int nose = static_cast<int>(Part::nose);
  EXPECT_EQ(z.members[nose].size(), 4u);
  for (int r = 1; r <= 3; ++r) {
    EXPECT_EQ(z.rings[nose][r - 1].size(), static_cast<std::size_t>(4 + 4 * r)) << "ring " << r;
    for (int v : z.rings[nose][r - 1]) EXPECT_EQ(block_distance(v % (kN + 1), v / (kN + 1)), r);
  }
}

TEST(Zones, BetaFollowsTheDefinitionAndWeightsSumToOne) {
  const mesh::Mesh g = test::quad_grid(kN, kN);
  const parts::Zones z = parts::compute_zones(grid_labels(), g.F);
  const int nose = static_cast<int>(Part::nose), mask = static_cast<int>(Part::mask);
  for (int j = 0; j <= kN; ++j)
    for (int i = 0; i <= kN; ++i) {
      const int d = block_distance(i, j);
      const double expected = d == 0 ? 1.0 : (d <= 3 ? parts::kRingBeta[d - 1] : 0.0);
      EXPECT_DOUBLE_EQ(z.beta(vid(i, j), nose), expected) << i << "," << j;
    }
  // Inside the nose the mask reaches in with its ring-1 weight ("outward" for the mask is into the parts).
  EXPECT_DOUBLE_EQ(z.beta(vid(6, 6), mask), 0.75);
  EXPECT_NEAR(z.weights(vid(6, 6), nose), 1.0 / 1.75, 1e-12);
  EXPECT_NEAR(z.weights(vid(5, 6), nose), 0.75 / 1.75, 1e-12);
  for (Eigen::Index v = 0; v < z.weights.rows(); ++v) EXPECT_NEAR(z.weights.row(v).sum(), 1.0, 1e-12);
}

TEST(Zones, BlendRegionFixedZoneAndPcaDomain) {
  const mesh::Mesh g = test::quad_grid(kN, kN);
  const parts::Zones z = parts::compute_zones(grid_labels(), g.F);
  const std::set<int> omega(z.blend_region.begin(), z.blend_region.end());
  // Omega holds each part and its rings 1-3, nothing else.
  for (int j = 0; j <= kN; ++j)
    for (int i = 0; i <= kN; ++i) {
      const bool near_part = block_distance(i, j) <= 3 || std::abs(i - 1) + std::abs(j - 1) <= 3 ||
                             std::abs(i - 1) + std::abs(j - 13) <= 3 ||
                             std::abs(i - 13) + std::abs(j - 1) <= 3;
      EXPECT_EQ(omega.count(vid(i, j)) == 1, near_part) << i << "," << j;
    }
  // Fixed zone: outside Omega, sharing a quad with Omega; ring 4 of the nose is in it, ring 6 is not.
  const std::set<int> fixed(z.fixed_zone.begin(), z.fixed_zone.end());
  for (int v : z.fixed_zone) {
    EXPECT_EQ(omega.count(v), 0u);
    bool touches = false;
    for (const auto& p : g.F) {
      const bool has_v = std::find(p.begin(), p.end(), v) != p.end();
      for (int w : p) touches |= has_v && omega.count(w);
    }
    EXPECT_TRUE(touches) << v;
  }
  EXPECT_EQ(fixed.count(vid(2, 6)), 1u);  // distance 4 from the block
  EXPECT_EQ(fixed.count(vid(4, 4)), 1u);  // distance 4, diagonal corner
  EXPECT_EQ(fixed.count(vid(1, 6)), 0u);  // distance 5 from the block and from the eye
  // Nose PCA domain: part, rings, and their polygon neighbours (distance <= 4, plus quad diagonals).
  const int nose = static_cast<int>(Part::nose);
  const std::set<int> dom(z.pca_domain[nose].begin(), z.pca_domain[nose].end());
  for (int j = 0; j <= kN; ++j)
    for (int i = 0; i <= kN; ++i) {
      if (block_distance(i, j) <= 4) {
        EXPECT_EQ(dom.count(vid(i, j)), 1u) << i << "," << j;
      }
      if (block_distance(i, j) >= 6) {
        EXPECT_EQ(dom.count(vid(i, j)), 0u) << i << "," << j;
      }
    }
  // The mask's domain is the whole mask plus its rings into the parts: here every vertex.
  EXPECT_EQ(z.pca_domain[static_cast<int>(Part::mask)].size(), static_cast<std::size_t>(g.num_vertices()));
}

namespace {

// The grid's parts by position (mm from the grid's corner), so that one layout can be meshed at any
// spacing: the nose the 1 x 1 mm square at (6..7, 6..7), eyes, ears and mouth one vertex each.
std::vector<int> labels_by_position(const mesh::Mesh& g) {
  std::vector<int> labels(static_cast<std::size_t>(g.num_vertices()), static_cast<int>(Part::mask));
  const double x0 = g.V.col(0).minCoeff(), y0 = g.V.col(1).minCoeff();
  for (int v = 0; v < g.num_vertices(); ++v) {
    const double x = g.V(v, 0) - x0, y = g.V(v, 1) - y0;
    auto at = [&](double px, double py) { return std::abs(x - px) < 1e-9 && std::abs(y - py) < 1e-9; };
    if (x > 6 - 1e-9 && x < 7 + 1e-9 && y > 6 - 1e-9 && y < 7 + 1e-9)
      labels[v] = static_cast<int>(Part::nose);
    if (at(1, 1)) labels[v] = static_cast<int>(Part::eyes);
    if (at(1, 13)) labels[v] = static_cast<int>(Part::ears);
    if (at(13, 1)) labels[v] = static_cast<int>(Part::mouth);
  }
  return labels;
}

}  // namespace

TEST(Zones, AWidthInMmGivesTheSameBandOnEveryMeshing) {
  // The same 14 x 14 mm square meshed at 1 mm and at 0.5 mm.
  const mesh::Mesh coarse = test::quad_grid(14, 14, 1.0), fine = test::quad_grid(28, 28, 0.5);
  const auto zc = parts::compute_zones(labels_by_position(coarse), coarse, 3.0);
  const auto zf = parts::compute_zones(labels_by_position(fine), fine, 3.0);
  const int nose = static_cast<int>(Part::nose);
  for (int j = 0; j <= 14; ++j)
    for (int i = 0; i <= 14; ++i) {
      const int c = j * 15 + i, f = (2 * j) * 29 + 2 * i;  // the same point on both meshes
      // Edge paths over quads and their diagonals: the octagonal distance to the nose square.
      const double dx = i < 6 ? 6 - i : (i > 7 ? i - 7 : 0), dy = j < 6 ? 6 - j : (j > 7 ? j - 7 : 0);
      const double dist = std::max(dx, dy) + (std::sqrt(2.0) - 1) * std::min(dx, dy);
      const double expected = dist == 0 ? 1.0 : (dist <= 3.0 + 1e-12 ? 1 - 0.75 * dist / 3.0 : 0.0);
      EXPECT_NEAR(zc.beta(c, nose), expected, 1e-12) << i << "," << j;
      EXPECT_NEAR(zf.beta(f, nose), expected, 1e-12) << i << "," << j;
    }
  // Three rings are three edges whatever their length: 3 mm on the coarse grid, 1.5 mm on the fine one.
  const auto rc = parts::compute_zones(labels_by_position(coarse), coarse.F);
  const auto rf = parts::compute_zones(labels_by_position(fine), fine.F);
  EXPECT_DOUBLE_EQ(rc.beta(6 * 15 + 3, nose), 0.25);  // 3 mm left of the square
  EXPECT_DOUBLE_EQ(rf.beta(12 * 29 + 6, nose), 0.0);  // the same point
  EXPECT_NEAR(zf.beta(12 * 29 + 6, nose), 0.25, 1e-12);
  // The outer third is ring 3 of the width band. The ring masks' width, the median distance of their
  // ring-3 vertices: 16 of the 28 lie a knight's move away (1 + sqrt 2 edges), 12 straight out (3 edges).
  for (int v : zf.rings[nose][2]) EXPECT_GT(zf.beta(v, nose), 0.25 - 1e-12);
  for (int v : zf.rings[nose][2]) EXPECT_LT(zf.beta(v, nose), 0.5);
  EXPECT_NEAR(parts::transition_width_mm(parts::make_mask(labels_by_position(coarse), coarse.F, ""), coarse),
              1 + std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(parts::transition_width_mm(parts::make_mask(labels_by_position(fine), fine.F, ""), fine),
              (1 + std::sqrt(2.0)) / 2, 1e-12);
  // The derived sets follow the band: Omega reaches 3 mm on the fine grid, not 1.5.
  const std::set<int> omega(zf.blend_region.begin(), zf.blend_region.end());
  EXPECT_EQ(omega.count(12 * 29 + 6), 1u);
  EXPECT_EQ(omega.count(12 * 29 + 5), 0u);  // 3.5 mm
}

TEST(MaskFile, AWidthMaskRoundTripsAsVersion2) {
  TempDir tmp;
  const mesh::Mesh g = test::quad_grid(kN, kN);
  const auto m = parts::make_mask(labels_by_position(g), g, "width", 2.5);
  EXPECT_DOUBLE_EQ(m.transition_mm, 2.5);
  parts::write_mask(tmp / "mask.json", m);
  const nlohmann::json j = nlohmann::json::parse(test::read_text(tmp / "mask.json"));
  EXPECT_EQ(j["version"], 2);
  EXPECT_EQ(j["transition_mm"], 2.5);
  const auto r = parts::read_mask(tmp / "mask.json", g);
  EXPECT_DOUBLE_EQ(r.transition_mm, 2.5);
  EXPECT_EQ(r.zones.blend_region, m.zones.blend_region);
  EXPECT_TRUE(r.zones.beta.isApprox(m.zones.beta));
  // A ring mask stays version 1, without the width.
  parts::write_mask(tmp / "rings.json", parts::make_mask(labels_by_position(g), g, "rings", 0.0));
  const nlohmann::json k = nlohmann::json::parse(test::read_text(tmp / "rings.json"));
  EXPECT_EQ(k["version"], 1);
  EXPECT_FALSE(k.contains("transition_mm"));
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& fragment) {
    nlohmann::json b = j;
    edit(b);
    test::write_text(tmp / "bad.json", b.dump());
    const std::string msg = error_of([&] { parts::read_mask(tmp / "bad.json", g); });
    EXPECT_NE(msg.find((tmp / "bad.json").string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  };
  refused([](auto& b) { b.erase("transition_mm"); }, "version 2 needs \"transition_mm\"");
  refused([](auto& b) { b["transition_mm"] = -1.0; }, "\"transition_mm\" must be in (0, 100] mm");
  // A width mask's zones follow the mesh it is read with: the same file on another geometry of the topology
  // (the grid stretched along x) gives that geometry's band, not the stored one.
  mesh::Mesh stretched = g;
  stretched.V.col(0) *= 2.0;
  const auto s = parts::read_mask(tmp / "mask.json", stretched);
  const parts::Zones want = parts::compute_zones(s.labels, stretched, 2.5);
  EXPECT_EQ(s.zones.blend_region, want.blend_region);
  EXPECT_TRUE(s.zones.beta.isApprox(want.beta));
  EXPECT_NE(s.zones.blend_region, m.zones.blend_region);
  EXPECT_NE(error_of([&] {
              parts::make_mask(labels_by_position(g), g, "", 1e6);
            }).find("the transition width must be a number of mm in (0, 100]"),
            std::string::npos);
}

TEST(MaskFile, RoundTripAndEveryCorruptionIsRefused) {
  TempDir tmp;
  const mesh::Mesh g = test::quad_grid(kN, kN);
  const parts::PartMask m = parts::make_mask(grid_labels(), g.F, "test grid");
  parts::write_mask(tmp / "mask.json", m);
  const parts::PartMask r = parts::read_mask(tmp / "mask.json", g);
  EXPECT_EQ(r.labels, m.labels);
  EXPECT_EQ(r.zones.fixed_zone, m.zones.fixed_zone);
  EXPECT_EQ(r.generator, "test grid");

  const nlohmann::json good = nlohmann::json::parse(test::read_text(tmp / "mask.json"));
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& fragment) {
    nlohmann::json j = good;
    edit(j);
    const auto file = tmp / "bad.json";
    test::write_text(file, j.dump());
    const std::string msg = error_of([&] { parts::read_mask(file, g); });
    EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  };
  refused([](auto& j) { j["version"] = 3; }, "unsupported mask file version 3 (this build reads 1 to 2)");
  refused([](auto& j) { j.erase("version"); }, "missing \"version\"");
  refused([](auto& j) { j["format"] = "other"; }, "not a PartFace mask file");
  refused([](auto& j) { j["labels"][3] = 9; }, "vertex 3 has unknown label 9");
  refused([](auto& j) { j["parts"][1] = "snout"; }, "unknown part 'snout'");
  refused(
      [](auto& j) {
        for (auto& l : j["labels"])
          if (l == 2) l = 4;
      },
      "part 'mouth' has no vertex");
  refused([](auto& j) { j["zones"]["rings"]["nose"][0].push_back(100000); },
          "ring vertex 100000 is out of range");
  refused([](auto& j) { j["zones"]["rings"]["nose"][1].erase(0); },
          "ring 2 of nose does not follow from the labels");
  refused([](auto& j) { j["zones"]["fixed_zone"].erase(0); }, "fixed zone does not follow");
  refused([](auto& j) { j["vertex_count"] = 7; }, "mask is for 7 vertices");
  refused([](auto& j) { j["labels"].erase(0); }, "\"labels\" has 224 entries");
  // Found by fuzz_mask: a label far outside int's range was converted with undefined behaviour.
  refused([](auto& j) { j["labels"][5] = 4.7777e37; }, "\"labels\" must be an integer, got 4.7777e+37");
  refused([](auto& j) { j["labels"][5] = 3000000000LL; }, "\"labels\" is out of range: 3000000000");
  refused([](auto& j) { j["vertex_count"] = 1.5; }, "\"vertex_count\" must be an integer");
  test::write_text(tmp / "trunc.json", test::read_text(tmp / "mask.json").substr(0, 100));
  EXPECT_NE(error_of([&] { parts::read_mask(tmp / "trunc.json", g); }).find("not valid JSON"),
            std::string::npos);
  EXPECT_NE(error_of([&] { parts::part_from_name("chin"); }).find("unknown part 'chin'"), std::string::npos);
}

// ---- The committed ICT mask (scans/ict/mask.json) ----

class IctMask : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto dir = test::ict_dir();
    if (!dir) GTEST_SKIP() << "the ICT-FaceKit light model not found";
    neutral_ = data::load_ict_neutral(*dir);
    mask_ = parts::read_mask(test::source_dir() / "scans/ict/mask.json", neutral_);
    landmarks_ = measure::read_landmarks(test::source_dir() / "scans/ict/landmarks.json");
  }
  bool in_part(const std::string& landmark, Part p) const {
    for (int v : landmarks_.at(landmark).vertices)
      if (mask_.labels[v] != static_cast<int>(p)) return false;
    return true;
  }
  mesh::Mesh neutral_;
  parts::PartMask mask_;
  measure::Landmarks landmarks_;
};

TEST_F(IctMask, EveryVertexHasExactlyOneLabelAndComponentsAreConnected) {
  ASSERT_EQ(mask_.labels.size(), static_cast<std::size_t>(data::kIctSkinVertices));
  std::size_t total = 0;
  for (int d = 0; d < parts::kNumParts; ++d) total += mask_.zones.members[d].size();
  EXPECT_EQ(total, mask_.labels.size());
  const std::array<std::size_t, 5> expected_components = {2, 1, 1, 2, 1};
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto comps = parts::part_components(mask_, neutral_, static_cast<Part>(d));
    EXPECT_EQ(comps.size(), expected_components[d]) << parts::part_names()[d];
    if (comps.size() == 2) {  // a right (x < 0) and a left (x > 0) component
      for (int v : comps[0]) EXPECT_LT(neutral_.V(v, 0), 0.0);
      for (int v : comps[1]) EXPECT_GT(neutral_.V(v, 0), 0.0);
    }
  }
}

TEST_F(IctMask, LeftAndRightMirrorEachOther) {
  const auto mirror = mesh::mirror_map(neutral_.V);
  // The mesh itself is not exactly symmetric, so a vertex may mirror onto the far side of a part border: then
  // its own label is on a neighbour of its mirror image. Anywhere else the labels must agree.
  const auto adj = mesh::vertex_adjacency(neutral_.F, neutral_.num_vertices());
  int agree = 0, off_border = 0;
  for (std::size_t v = 0; v < mask_.labels.size(); ++v) {
    if (mask_.labels[v] == mask_.labels[mirror[v]]) {
      ++agree;
      continue;
    }
    bool near = false;
    for (int u : adj[mirror[v]]) near |= mask_.labels[u] == mask_.labels[v];
    if (!near) ++off_border;
  }
  EXPECT_EQ(off_border, 0) << "vertices whose mirror image is not at the border of their part";
  EXPECT_GE(static_cast<double>(agree) / mask_.labels.size(), 0.99);
}

TEST_F(IctMask, PartsAreAtLeastFourMaskRingsApart) {
  const auto adj = mesh::vertex_adjacency(neutral_.F, neutral_.num_vertices());
  for (int a = 0; a < parts::kNumBlendParts; ++a) {
    const auto hops = mesh::hop_distance(adj, mask_.zones.members[a]);
    for (int b = 0; b < parts::kNumBlendParts; ++b) {
      if (a == b) continue;
      int closest = 1 << 30;
      for (int v : mask_.zones.members[b]) closest = std::min(closest, hops[v]);
      EXPECT_GE(closest, 5) << parts::part_names()[a] << " vs " << parts::part_names()[b];
    }
  }
}

TEST_F(IctMask, RingsAndBetaMatchTheDefinition) {
  const auto adj = mesh::vertex_adjacency(neutral_.F, neutral_.num_vertices());
  for (int d = 0; d < parts::kNumParts; ++d) {
    const auto hops = mesh::hop_distance(adj, mask_.zones.members[d]);
    for (int r = 0; r < 3; ++r) {
      EXPECT_FALSE(mask_.zones.rings[d][r].empty());
      for (int v : mask_.zones.rings[d][r]) {
        ASSERT_EQ(hops[v], r + 1);
        EXPECT_DOUBLE_EQ(mask_.zones.beta(v, d), parts::kRingBeta[r]);
      }
    }
  }
  // The blend region is about 6,000 unknowns on this head (lib/README.md §5).
  EXPECT_GT(mask_.zones.blend_region.size(), 4000u);
  EXPECT_LT(mask_.zones.blend_region.size(), 8000u);
}

TEST_F(IctMask, PartsCoverTheirLandmarks) {
  for (const char* l : {"prn", "al_r", "al_l", "sn"}) EXPECT_TRUE(in_part(l, Part::nose)) << l;
  for (const char* l : {"ch_r", "ch_l", "sto", "cph_r", "cph_l"}) EXPECT_TRUE(in_part(l, Part::mouth)) << l;
  for (const char* l : {"sa_r", "sa_l", "sba_r", "sba_l", "t_r", "t_l"})
    EXPECT_TRUE(in_part(l, Part::ears)) << l;
  for (const char* l : {"en_r", "en_l", "ex_r", "ex_l", "p_r", "p_l"})
    EXPECT_TRUE(in_part(l, Part::eyes)) << l;
  for (const char* l : {"gn", "tr", "zy_r", "zy_l", "go_r", "go_l"}) EXPECT_TRUE(in_part(l, Part::mask)) << l;
}
