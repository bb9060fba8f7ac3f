// select: incremental eigenvector selection (§4).
#include <gtest/gtest.h>

#include <cstdio>

#include "partface/build/build.hpp"
#include "partface/select/eigen_selection.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

// "ict": the ICT faces (train, validation as given); "synthetic": the labelled synthetic surface.
build::BuildResult build_cohort(const std::string& source, int train, int validation, double threshold,
                                std::uint64_t seed, int max_steps = 500) {
  build::BuildOptions opt;
  opt.selection.threshold_mm = threshold;
  opt.selection.seed = seed;
  opt.selection.max_steps = max_steps;
  if (source == "synthetic") {
    const auto& s = test::synthetic_faces();
    return build::build_part_model({"synthetic", s.train, s.validation, {}, {}}, s.reference.F, s.mask, opt);
  }
  const auto* data = test::ict_dataset(train, validation);
  model::CohortFaces faces{"ict", data->train_raw, data->validation_raw, {}, {}};
  const auto mask =
      parts::read_mask(test::source_dir() / "scans/ict/mask.json", mesh::Mesh{data->train_raw[0], data->F});
  return build::build_part_model(faces, data->F, mask, opt);
}

// Selection on both data sets; the threshold sits between each one's error at 0 eigenvectors and its floor.
class Selection : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (GetParam() == "ict" && !test::ict_dataset(30, 8)) GTEST_SKIP() << "ICT data not found";
  }
  double threshold() const { return GetParam() == "ict" ? 1.6 : kSyntheticThreshold; }
  static constexpr double kSyntheticThreshold = 0.5;
};
INSTANTIATE_TEST_SUITE_P(Data, Selection, ::testing::Values("synthetic", "ict"),
                         [](const auto& info) { return info.param; });

}  // namespace

TEST_P(Selection, ReproducibleWithASeedAndErrorNeverRises) {
  const auto a = build_cohort(GetParam(), 30, 8, threshold(), 11).file.selection;
  const auto b = build_cohort(GetParam(), 30, 8, threshold(), 11).file.selection;
  std::printf("%s: global error %.3f mm at 0 eigenvectors -> %.3f mm after %zu steps (%s)\n",
              GetParam().c_str(), a.steps.front().error, a.steps.back().error, a.steps.size() - 1,
              a.stop_reason.c_str());
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (std::size_t k = 0; k < a.steps.size(); ++k) {
    EXPECT_EQ(a.steps[k].part, b.steps[k].part);
    EXPECT_EQ(a.steps[k].error, b.steps[k].error);
  }
  EXPECT_EQ(a.stop_reason, "threshold");
  EXPECT_LE(a.steps.back().error, threshold());
  EXPECT_GT(a.steps.front().error, threshold());
  EXPECT_GT(a.steps.size(), 3u);
  for (std::size_t k = 1; k < a.steps.size(); ++k) {
    EXPECT_LE(a.steps[k].error, a.steps[k - 1].error) << "step " << k;
    int total = 0;
    for (int c : a.steps[k].counts) total += c;
    EXPECT_EQ(total, static_cast<int>(k));  // one eigenvector per step
    EXPECT_EQ(a.steps[k].counts[a.steps[k].part], a.steps[k - 1].counts[a.steps[k].part] + 1);
  }
  // The global error is the mean of the two medians.
  for (const auto& s : a.steps) EXPECT_NEAR(s.error, 0.5 * (s.train_median + s.validation_median), 1e-12);
}

TEST_P(Selection, StepBudgetIsReported) {
  const auto s = build_cohort(GetParam(), 30, 8, 0.01, 3, 4).file.selection;
  EXPECT_EQ(s.stop_reason, "step budget");
  EXPECT_EQ(s.steps.size(), 5u);
  int total = 0;
  for (int c : s.counts) total += c;
  EXPECT_EQ(total, 4);
}

TEST(Selection, DefaultDataReachesOneMillimetre) {
  if (!test::ict_dataset(135, 19)) GTEST_SKIP() << "ICT data not found";
  const auto r = build_cohort("ict", 135, 19, 1.0, 1);
  const auto& s = r.file.selection;
  EXPECT_EQ(s.stop_reason, "threshold");
  EXPECT_LE(s.steps.back().error, 1.0);
  EXPECT_GT(s.steps.front().error, 2.0);
  for (std::size_t k = 1; k < s.steps.size(); ++k) EXPECT_LE(s.steps[k].error, s.steps[k - 1].error);
  EXPECT_EQ(r.file.model.selected, s.counts);
}
