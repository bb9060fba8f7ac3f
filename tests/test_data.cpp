// data: locating and loading the ICT-FaceKit light model, cutting FaceXModel meshes, seeded sampling.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/base/statistics.hpp"
#include "partface/data/ict.hpp"
#include "partface/data/screen.hpp"
#include "partface/mesh/io.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::error_of;
using partface::test::TempDir;

namespace {}  // namespace

TEST(Sampling, SameSeedSameWeightsOtherSeedOtherWeights) {
  const Eigen::MatrixXd a = data::sample_identity_weights(20, 100, 42);
  const Eigen::MatrixXd b = data::sample_identity_weights(20, 100, 42);
  const Eigen::MatrixXd c = data::sample_identity_weights(20, 100, 43);
  EXPECT_EQ(a, b);
  EXPECT_GT((a - c).cwiseAbs().maxCoeff(), 0.1);
  // A prefix of a longer draw is the shorter draw: face i does not depend on how many follow.
  EXPECT_EQ(data::sample_identity_weights(5, 100, 42), a.topRows(5));
}

TEST(Sampling, WeightsAreStandardNormal) {
  const Eigen::MatrixXd w = data::sample_identity_weights(2000, 100, 7);
  const double mean = w.mean();
  const double var = (w.array() - mean).square().mean();
  EXPECT_NEAR(mean, 0.0, 0.01);  // 200,000 draws: standard error 0.0022
  EXPECT_NEAR(var, 1.0, 0.015);
  const double within1 = (w.array().abs() < 1.0).cast<double>().mean();
  EXPECT_NEAR(within1, 0.6827, 0.005);
}

TEST(Locate, MissingDataSaysWhereToGetIt) {
  const std::string msg = error_of([] { data::locate_ict(std::filesystem::path("/nonexistent/ict")); });
  EXPECT_NE(msg.find("--ict /nonexistent/ict"), std::string::npos) << msg;
  EXPECT_NE(msg.find("ICT-FaceKit"), std::string::npos) << msg;
  ::setenv(data::kIctEnvVar, "/nonexistent/env", 1);
  const std::string env_msg = error_of([] { data::locate_ict(std::nullopt); });
  ::unsetenv(data::kIctEnvVar);
  EXPECT_NE(env_msg.find("$PARTFACE_ICT_DIR=/nonexistent/env"), std::string::npos) << env_msg;
}

TEST(Locate, EnvironmentVariableWins) {
  PARTFACE_REQUIRE_ICT(dir);
  ::setenv(data::kIctEnvVar, dir.c_str(), 1);
  EXPECT_EQ(data::locate_ict(std::nullopt), dir);
  ::unsetenv(data::kIctEnvVar);
}

TEST(IctLayouts, FaceXModelMeshesAreCutToTheSkin) {
  PARTFACE_REQUIRE_ICT(dir);
  const mesh::Mesh light = data::load_ict_neutral(dir);
  // A stand-in for ICT-FaceKit's full FaceXModel mesh: the skin plus extra vertices and polygons
  // (eyeballs, teeth, ...), 26,719 vertices in all, in centimetres.
  mesh::Mesh full;
  full.V = mesh::Vertices::Zero(data::kIctFullVertices, 3);
  full.V.topRows(data::kIctSkinVertices) = light.V / data::kIctUnitToMm;
  for (int i = data::kIctSkinVertices; i < data::kIctFullVertices; ++i)
    full.V.row(i) << 100.0 + i, 0.0, 0.01 * (i % 7);
  full.F = light.F;
  for (int i = data::kIctSkinVertices; i + 2 < data::kIctFullVertices; i += 3)
    full.F.push_back({i, i + 1, i + 2});
  TempDir tmp;
  std::filesystem::create_directories(tmp / "FaceXModel");
  mesh::write_mesh(tmp / "FaceXModel" / "generic_neutral_mesh.obj", full);
  mesh::write_mesh(tmp / "FaceXModel" / "identity000.obj", full);
  EXPECT_EQ(data::locate_ict(tmp.path()), tmp.path());
  const mesh::Mesh cut = data::load_ict_neutral(tmp.path());
  ASSERT_EQ(cut.num_vertices(), data::kIctSkinVertices);
  EXPECT_EQ(cut.F, light.F);
  EXPECT_LT((cut.V - light.V).cwiseAbs().maxCoeff(), 1e-4);
  // Polygons that reach past the skin are refused.
  mesh::Mesh bad = full;
  bad.F[5] = {0, 1, data::kIctSkinVertices + 3};
  EXPECT_NE(error_of([&] { data::cut_to_skin(bad, "bad.obj"); }).find("polygon 5 leaves the skin surface"),
            std::string::npos);
  EXPECT_NE(error_of([&] { data::cut_to_skin(test::quad_grid(3, 3), "tiny.obj"); }).find("too small"),
            std::string::npos);
}

TEST(IctModel, LoadsNeutralAndHundredIdentitiesInMillimetres) {
  PARTFACE_REQUIRE_ICT(dir);
  const data::IctModel model = data::load_ict(dir);
  EXPECT_EQ(model.layout, "light");
  ASSERT_EQ(model.identity_deltas.size(), 100u);
  const double height = model.neutral.V.col(1).maxCoeff() - model.neutral.V.col(1).minCoeff();
  EXPECT_GT(height, 250.0);  // head and neck, in mm
  EXPECT_LT(height, 450.0);
  // Mode 0 moves vertices 4.1 mm on average, mode 99 0.08 mm (ICT README).
  EXPECT_NEAR(model.identity_deltas[0].rowwise().norm().mean(), 4.1, 0.1);
  EXPECT_NEAR(model.identity_deltas[99].rowwise().norm().mean(), 0.08, 0.01);
  EXPECT_EQ(data::synthesize_face(model, Eigen::VectorXd::Zero(100)), model.neutral.V);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(100);
  w(3) = 2.0;
  EXPECT_LT((data::synthesize_face(model, w) - model.neutral.V - 2.0 * model.identity_deltas[3])
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

// The screen flags each kind of poisoned face that passes the topology check, and nothing on clean faces.
TEST(Screen, FlagsFarVerticesScaleAndScrambledOrderOnly) {
  const auto* d = test::ict_dataset(24, 6);
  if (!d) GTEST_SKIP() << "ICT data not found";
  io::Manifest m;
  std::vector<mesh::Vertices> faces;
  for (std::size_t i = 0; i < 12; ++i) {
    m.entries.push_back(
        {"face" + std::to_string(i) + ".ply", "ict", io::Split::train, static_cast<int>(i) + 4});
    faces.push_back(d->train_raw[i]);
  }
  EXPECT_TRUE(data::screen_faces(m, faces).empty()) << data::screen_faces(m, faces).front().problem;
  faces[2].row(100) += Eigen::RowVector3d(1e6, 0, 0);  // a vertex 1 km away
  faces[4] *= 10.0;                                    // cm read as mm
  faces[6](300, 1) = 3e38;                             // a float's overflow
  Eigen::PermutationMatrix<Eigen::Dynamic> p(faces[8].rows());
  p.setIdentity();
  std::shuffle(p.indices().data(), p.indices().data() + p.indices().size(), std::mt19937(3));
  faces[8] = p * faces[8];  // the same points in another order, under the same polygons
  const auto out = data::screen_faces(m, faces);
  std::vector<std::size_t> flagged;
  for (const auto& o : out) flagged.push_back(o.index);
  EXPECT_EQ(flagged, (std::vector<std::size_t>{2, 4, 6, 8}));
  ASSERT_EQ(out.size(), 4u);
  EXPECT_NE(out[0].problem.find("farthest vertex, 100"), std::string::npos) << out[0].problem;
  EXPECT_NE(out[1].problem.find("times the cohort's median"), std::string::npos) << out[1].problem;
  EXPECT_NE(out[3].problem.find("scrambled vertex order"), std::string::npos) << out[3].problem;
  const auto serial = data::screen_faces(m, faces, 1);  // the same findings, to the digit, on one thread
  ASSERT_EQ(serial.size(), out.size());
  for (std::size_t k = 0; k < out.size(); ++k) EXPECT_EQ(serial[k].problem, out[k].problem);
  // Another cohort is screened on its own: a cohort at another scale is not an outlier.
  for (std::size_t i = 12; i < 16; ++i) {
    m.entries.push_back(
        {"big" + std::to_string(i) + ".ply", "other", io::Split::train, static_cast<int>(i) + 4});
    faces.push_back(d->train_raw[i] * 1.5);
  }
  EXPECT_EQ(data::screen_faces(m, faces).size(), 4u);
}

// The one median of the library (the selections' global error, the comparisons' tables, the outlier screen):
// the middle value of an odd count, the mean of the two middle values of an even one, 0 for none, whatever
// the order; against the sorted values written out.
TEST(Statistics, TheMedianIsTheMiddleOfTheSortedValues) {
  EXPECT_EQ(partface::median({}), 0.0);
  EXPECT_EQ(partface::median({4.0}), 4.0);
  EXPECT_EQ(partface::median({3.0, -1.0, 7.0}), 3.0);
  EXPECT_EQ(partface::median({5.0, 1.0, 9.0, 2.0}), 3.5);
  EXPECT_EQ(partface::median({2.0, 2.0, 2.0, 8.0}), 2.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-10.0, 10.0);
  for (const std::size_t n : {std::size_t{7}, std::size_t{10}, std::size_t{101}}) {
    std::vector<double> v(n);
    for (double& x : v) x = U(rng);
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    const double expected = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    EXPECT_EQ(partface::median(v), expected) << n;
  }
}
