// annotate: the landmark rules and the mask growth on the ICT template reproduce the committed files.
#include <gtest/gtest.h>

#include "partface/annotate/grow_mask.hpp"
#include "partface/annotate/ict_rules.hpp"
#include "partface/data/ict.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/parts/mask.hpp"
#include "support/test_support.hpp"

using namespace partface;

class IctAnnotation : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto dir = test::ict_dir();
    if (!dir) GTEST_SKIP() << "the ICT-FaceKit light model not found";
    neutral_ = data::load_ict_neutral(*dir);
  }
  mesh::Mesh neutral_;
};

TEST_F(IctAnnotation, RulesReproduceTheCommittedLandmarks) {
  const auto found = annotate::find_ict_landmarks(neutral_);
  const auto committed = measure::read_landmarks(test::source_dir() / "scans/ict/landmarks.json");
  ASSERT_EQ(found.items.size(), committed.items.size());
  for (const auto& l : committed.items) {
    EXPECT_EQ(found.at(l.name).vertices, l.vertices) << l.name;
    EXPECT_EQ(found.at(l.name).rule, l.rule) << l.name;
  }
}

TEST_F(IctAnnotation, GrowingReproducesTheCommittedMask) {
  const auto lm = measure::read_landmarks(test::source_dir() / "scans/ict/landmarks.json");
  const auto labels = annotate::grow_part_labels(neutral_, lm);
  const auto committed = parts::read_mask(test::source_dir() / "scans/ict/mask.json", neutral_);
  EXPECT_EQ(labels, committed.labels);
}

TEST_F(IctAnnotation, LandmarksAreMirrorPairsAndMidlinePointsOnTheMidline) {
  const auto lm = annotate::find_ict_landmarks(neutral_);
  for (const auto& name : measure::landmark_names()) {
    const Eigen::Vector3d p = lm.position(neutral_.V, name);
    if (name.size() > 2 && name.compare(name.size() - 2, 2, "_r") == 0) {
      const Eigen::Vector3d q = lm.position(neutral_.V, name.substr(0, name.size() - 2) + "_l");
      EXPECT_LT(p.x(), 0.0) << name;  // subject's right is -x
      EXPECT_NEAR(p.x(), -q.x(), 0.5) << name;
      EXPECT_NEAR(p.y(), q.y(), 0.5) << name;
      EXPECT_NEAR(p.z(), q.z(), 0.5) << name;
    } else if (name.find('_') == std::string::npos) {
      EXPECT_NEAR(p.x(), 0.0, 0.5) << name;
    }
  }
  // Anatomical order along the face's vertical axis.
  auto y = [&](const char* n) { return lm.position(neutral_.V, n).y(); };
  EXPECT_GT(y("tr"), y("n"));
  EXPECT_GT(y("n"), y("prn"));
  EXPECT_GT(y("prn"), y("sn"));
  EXPECT_GT(y("sn"), y("sto"));
  EXPECT_GT(y("sto"), y("gn"));
  EXPECT_GT(y("sa_r"), y("t_r"));
  EXPECT_GT(y("t_r"), y("sba_r"));
}

TEST_F(IctAnnotation, EarRegionIsTheAuricle) {
  for (const auto side : {annotate::Side::right, annotate::Side::left}) {
    const auto ear = annotate::ear_region(neutral_, side);
    EXPECT_GT(ear.size(), 400u);
    EXPECT_LT(ear.size(), 2500u);
    double top = -1e9, bottom = 1e9;
    for (int v : ear) {
      EXPECT_GT(annotate::side_sign(side) * neutral_.V(v, 0), 50.0);  // on the side of the head
      top = std::max(top, neutral_.V(v, 1));
      bottom = std::min(bottom, neutral_.V(v, 1));
    }
    EXPECT_GT(top - bottom, 48.0);  // an adult auricle is 50-70 mm tall
    EXPECT_LT(top - bottom, 80.0);
  }
}
