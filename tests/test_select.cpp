// select: incremental eigenvector selection (§4).
#include <gtest/gtest.h>

#include "partface/build/build.hpp"
#include "partface/select/eigen_selection.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

build::BuildResult build_cohort(int train, int validation, double threshold, std::uint64_t seed,
                                int max_steps = 500) {
  const auto* data = test::ict_dataset(train, validation);
  model::CohortFaces faces{"ict", data->train_raw, data->validation_raw, {}, {}};
  const auto mask =
      parts::read_mask(test::source_dir() / "scans/ict/mask.json", mesh::Mesh{data->train_raw[0], data->F});
  build::BuildOptions opt;
  opt.selection.threshold_mm = threshold;
  opt.selection.seed = seed;
  opt.selection.max_steps = max_steps;
  return build::build_part_model(faces, data->F, mask, opt);
}

}  // namespace

TEST(Selection, ReproducibleWithASeedAndErrorNeverRises) {
  if (!test::ict_dataset(30, 8)) GTEST_SKIP() << "ICT data not found";
  const auto a = build_cohort(30, 8, 1.6, 11).file.selection;
  const auto b = build_cohort(30, 8, 1.6, 11).file.selection;
  ASSERT_EQ(a.steps.size(), b.steps.size());
  for (std::size_t k = 0; k < a.steps.size(); ++k) {
    EXPECT_EQ(a.steps[k].part, b.steps[k].part);
    EXPECT_EQ(a.steps[k].error, b.steps[k].error);
  }
  EXPECT_EQ(a.stop_reason, "threshold");
  EXPECT_LE(a.steps.back().error, 1.6);
  EXPECT_GT(a.steps.front().error, 1.6);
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

TEST(Selection, StepBudgetIsReported) {
  if (!test::ict_dataset(30, 8)) GTEST_SKIP() << "ICT data not found";
  const auto s = build_cohort(30, 8, 0.1, 3, 4).file.selection;
  EXPECT_EQ(s.stop_reason, "step budget");
  EXPECT_EQ(s.steps.size(), 5u);
  int total = 0;
  for (int c : s.counts) total += c;
  EXPECT_EQ(total, 4);
}

TEST(Selection, DefaultDataReachesOneMillimetre) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "20x slower under AddressSanitizer; the Release suite runs it";
#endif
  if (!test::ict_dataset(135, 19)) GTEST_SKIP() << "ICT data not found";
  const auto r = build_cohort(135, 19, 1.0, 1);
  const auto& s = r.file.selection;
  EXPECT_EQ(s.stop_reason, "threshold");
  EXPECT_LE(s.steps.back().error, 1.0);
  EXPECT_GT(s.steps.front().error, 2.0);
  for (std::size_t k = 1; k < s.steps.size(); ++k) EXPECT_LE(s.steps[k].error, s.steps[k - 1].error);
  EXPECT_EQ(r.file.model.selected, s.counts);
}
