// measure: landmark files and the 33 measurements.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <map>

#include "partface/base/error.hpp"
#include "partface/data/ict.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/measure/measurements.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::error_of;
using partface::test::TempDir;

namespace {

// A point cloud with one vertex per landmark at chosen positions (the rest at the origin), so every
// measurement can be worked out by hand. The pupil is the centroid of two vertices.
struct Synthetic {
  mesh::Vertices V;
  measure::Landmarks lm;
};

Synthetic synthetic_face() {
  const std::map<std::string, Eigen::Vector3d> pos = {
      {"n", {0, 40, 0}},       {"prn", {0, 0, 20}},    {"sn", {0, -10, 5}},       {"sto", {0, -30, 5}},
      {"gn", {0, -80, 0}},     {"tr", {0, 100, 0}},    {"al_r", {-17, -5, 0}},    {"al_l", {17, -5, 0}},
      {"ac_r", {-15, -8, 0}},  {"ac_l", {15, -8, 0}},  {"sbal_r", {-12, -10, 5}}, {"sbal_l", {12, -10, 5}},
      {"mf_r", {-10, 35, 0}},  {"mf_l", {10, 35, 0}},  {"en_r", {-15, 30, 0}},    {"en_l", {15, 30, 0}},
      {"ex_r", {-45, 30, 0}},  {"ex_l", {47, 30, 0}},  {"ps_r", {-30, 35, 0}},    {"ps_l", {30, 35, 0}},
      {"pi_r", {-30, 25, 0}},  {"pi_l", {30, 25, 0}},  {"cph_r", {-6, -20, 0}},   {"cph_l", {6, -20, 0}},
      {"ch_r", {-25, -30, 0}}, {"ch_l", {25, -30, 0}}, {"zy_r", {-70, 20, 0}},    {"zy_l", {70, 20, 0}},
      {"go_r", {-50, -50, 0}}, {"go_l", {50, -50, 0}}, {"t_r", {-75, 0, 0}},      {"t_l", {75, 0, 0}},
      {"sa_r", {-80, 30, 0}},  {"sa_l", {80, 30, 0}},  {"sba_r", {-80, -30, 0}},  {"sba_l", {80, -28, 0}},
      {"ft_r", {-50, 60, 0}},  {"ft_l", {50, 60, 0}},  {"fw_r", {-60, -30, 0}},   {"fw_l", {60, -30, 0}},
      {"mfb_r", {-58, 70, 0}}, {"mfb_l", {58, 70, 0}}};
  Synthetic s;
  const auto& names = measure::landmark_names();
  s.V = mesh::Vertices::Zero(static_cast<Eigen::Index>(names.size()) + 4, 3);
  s.lm.vertex_count = static_cast<int>(s.V.rows());
  int next = 0;
  for (const auto& name : names) {
    if (name == "p_r" || name == "p_l") {
      const double x = name == "p_r" ? -31.0 : 31.0;
      const int a = next++, b = next++;
      s.V.row(a) << x - 2, 30, 0;
      s.V.row(b) << x + 2, 30, 0;
      s.lm.items.push_back({name, {a, b}, "test", {}});
      continue;
    }
    s.V.row(next) = pos.at(name).transpose();
    s.lm.items.push_back({name, {next++}, "test", {}});
  }
  return s;
}

double value(const Eigen::VectorXd& v, const std::string& abbr) {
  return v(measure::measurement_index(abbr));
}

}  // namespace

TEST(Measurements, TableHas33InMethodOrder) {
  const auto& t = measure::measurement_table();
  ASSERT_EQ(t.size(), 33u);
  EXPECT_EQ(t.front().abbr, "NWRW");
  EXPECT_EQ(t.back().abbr, "MinFB");
  EXPECT_TRUE(t[measure::measurement_index("EF")].paper_rejected);
  EXPECT_FALSE(t[measure::measurement_index("nb")].paper_rejected);
  EXPECT_EQ(t[measure::measurement_index("LL")].part, "mouth");
  EXPECT_NE(error_of([] { measure::measurement_index("XYZ"); }).find("unknown measurement 'XYZ'"),
            std::string::npos);
}

TEST(Measurements, HandComputedValuesOnASyntheticFace) {
  const Synthetic s = synthetic_face();
  const Eigen::VectorXd v = measure::measure_all(s.V, s.lm);
  const double NB = 34.0, mfmf = 20.0, npr = std::hypot(40.0, 20.0), snprn = std::hypot(10.0, 15.0);
  EXPECT_NEAR(value(v, "NB"), NB, 1e-12);
  EXPECT_NEAR(value(v, "NWRW"), NB / mfmf, 1e-12);
  EXPECT_NEAR(value(v, "NL"), npr, 1e-12);
  EXPECT_NEAR(value(v, "NP"), snprn, 1e-12);
  EXPECT_NEAR(value(v, "NBTP"), npr / snprn, 1e-12);
  EXPECT_NEAR(value(v, "NWWN"), NB / 12.0, 1e-12);  // sbal-sn = 12 on both sides
  EXPECT_NEAR(value(v, "OFL"), 31.0, 1e-12);        // bilateral: mean of 30 and 32
  EXPECT_NEAR(value(v, "OBW"), 92.0, 1e-12);
  EXPECT_NEAR(value(v, "ID"), 62.0, 1e-12);  // pupils are vertex-set centroids
  EXPECT_NEAR(value(v, "EH"), 59.0, 1e-12);  // mean of 60 and 58
  EXPECT_NEAR(value(v, "FH"), std::hypot(120.0, 0.0), 1e-12);
  EXPECT_NEAR(value(v, "F"), 100.0 * 120.0 / 140.0, 1e-12);
  EXPECT_NEAR(value(v, "N"), 100.0 * NB / std::hypot(50.0, 5.0), 1e-12);
  EXPECT_NEAR(value(v, "BWFH"), 100.0 * 92.0 / 180.0, 1e-12);
  EXPECT_NEAR(value(v, "EF"), 100.0 * 10.0 / 31.0, 1e-12);
  EXPECT_NEAR(value(v, "MaxFB"), 116.0, 1e-12);
  EXPECT_NEAR(value(v, "LL"), 50.0, 1e-12);
  EXPECT_NEAR(value(v, "MFW"), 100.0 * 50.0 / 140.0, 1e-12);
  EXPECT_NEAR(value(v, "WNTP"), 30.0 / snprn, 1e-12);
}

TEST(Measurements, VerticesOfAMeasurementAreItsLandmarks) {
  const Synthetic s = synthetic_face();
  const auto nb = measure::measurement_vertices(measure::measurement_index("NB"), s.lm);
  EXPECT_EQ(nb, (std::vector<int>{s.lm.at("al_r").vertices[0], s.lm.at("al_l").vertices[0]}));
  EXPECT_EQ(measure::measurement_vertices(measure::measurement_index("ID"), s.lm).size(), 4u);
}

TEST(LandmarkFile, RoundTripAndEveryCorruptionIsRefused) {
  TempDir tmp;
  const Synthetic s = synthetic_face();
  measure::write_landmarks(tmp / "lm.json", s.lm);
  const auto r = measure::read_landmarks(tmp / "lm.json");
  ASSERT_EQ(r.items.size(), s.lm.items.size());
  EXPECT_EQ(r.at("p_l").vertices, s.lm.at("p_l").vertices);
  const nlohmann::json good = nlohmann::json::parse(test::read_text(tmp / "lm.json"));
  auto refused = [&](const std::function<void(nlohmann::json&)>& edit, const std::string& fragment) {
    nlohmann::json j = good;
    edit(j);
    test::write_text(tmp / "bad.json", j.dump());
    const std::string msg = error_of([&] { measure::read_landmarks(tmp / "bad.json"); });
    EXPECT_NE(msg.find((tmp / "bad.json").string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
  };
  refused([](auto& j) { j["landmarks"][0]["vertices"][0] = 5000; }, "vertex index 5000 out of range");
  refused([](auto& j) { j["landmarks"][0]["vertices"][0] = -1; }, "vertex index -1 out of range");
  refused([](auto& j) { j["landmarks"][2]["name"] = "nosetip"; }, "unknown landmark name 'nosetip'");
  refused([](auto& j) { j["landmarks"].erase(3); }, "is missing");
  refused([](auto& j) { j["landmarks"].push_back(j["landmarks"][0]); }, "listed twice");
  refused([](auto& j) { j["version"] = 7; }, "unsupported landmark file version 7");
  refused([](auto& j) { j["format"] = "csv"; }, "not a PartFace landmark file");
  refused([](auto& j) { j["landmarks"][0]["vertices"] = nlohmann::json::array(); }, "has no vertex");
  refused([](auto& j) { j["landmarks"][0]["vertices"][0] = 1e40; }, "\"vertices\" must be an integer");
  refused([](auto& j) { j["vertex_count"] = 9e18; }, "\"vertex_count\" must be an integer");
  test::write_text(tmp / "broken.json", "{\"format\": ");
  EXPECT_NE(error_of([&] { measure::read_landmarks(tmp / "broken.json"); }).find("not valid JSON"),
            std::string::npos);
  EXPECT_NE(error_of([&] { measure::read_landmarks(tmp / "none.json"); }).find("file not found"),
            std::string::npos);
}

TEST(Measurements, WrongTopologyIsRefused) {
  const Synthetic s = synthetic_face();
  const mesh::Vertices fewer = s.V.topRows(10);
  EXPECT_NE(error_of([&] { measure::measure_all(fewer, s.lm); }).find("mesh has 10 vertices"),
            std::string::npos);
}

TEST(Measurements, IctNeutralFallsInAdultNorms) {
  PARTFACE_REQUIRE_ICT(dir);
  const mesh::Mesh neutral = data::load_ict_neutral(dir);
  const auto lm = measure::read_landmarks(test::source_dir() / "scans/ict/landmarks.json");
  const Eigen::VectorXd v = measure::measure_all(neutral.V, lm);
  const auto& t = measure::measurement_table();
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_GE(v(i), t[i].norm_min) << t[i].abbr;
    EXPECT_LE(v(i), t[i].norm_max) << t[i].abbr;
  }
  // The four ranges lib/README.md §6 gives, and the distances the ICT README measured on this mesh.
  EXPECT_GE(value(v, "OIW"), 28.0);
  EXPECT_LE(value(v, "OIW"), 40.0);
  EXPECT_GE(value(v, "OBW"), 80.0);
  EXPECT_LE(value(v, "OBW"), 100.0);
  EXPECT_GE(value(v, "LL"), 40.0);
  EXPECT_LE(value(v, "LL"), 60.0);
  EXPECT_GE(value(v, "BB"), 115.0);
  EXPECT_LE(value(v, "BB"), 150.0);
  EXPECT_NEAR(value(v, "OBW"), 89.2, 0.1);
  EXPECT_NEAR(value(v, "OIW"), 36.9, 0.1);
  EXPECT_NEAR(value(v, "LL"), 50.7, 0.1);
}
