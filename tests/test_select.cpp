// select: incremental eigenvector selection (§4).
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <cstdio>

#include "partface/base/error.hpp"
#include "partface/blend/fast_blender.hpp"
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
  const auto file = build_cohort(GetParam(), 30, 8, 0.01, 3, 4).file;
  const auto& s = file.selection;
  EXPECT_EQ(s.stop_reason, "step budget");
  EXPECT_EQ(s.steps.size(), 5u);
  int total = 0;
  for (int c : file.model.selected) total += c;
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
  EXPECT_EQ(r.file.model.selected, s.steps.back().counts);  // the model keeps the last step's counts
}

// The face-major path (FastBlender::Face per face) takes the same steps as the reference path (a fast blend
// and geometric_error per candidate and face), with the same errors to round-off.
TEST_P(Selection, IncrementalPathMatchesTheReference) {
  const auto built = build_cohort(GetParam(), 30, 8, threshold(), 5, 12);
  const auto& m = built.file.model;
  std::array<int, parts::kNumParts> all{};
  for (int d = 0; d < parts::kNumParts; ++d) all[d] = m.parts[d].num_components();
  const blend::Blender blender(m.reference, m.mask);
  const blend::FastBlender fast(m, blender, all);
  const auto set = build::evaluation_set(m, built.data);
  std::array<double, 2> start_error{};
  for (const auto weighting : {model::ErrorWeighting::vertex, model::ErrorWeighting::area}) {
    SCOPED_TRACE(model::to_string(weighting));
    select::SelectionOptions opt;
    opt.threshold_mm = threshold();
    opt.seed = 5;
    opt.max_steps = 12;
    opt.vertex_weights = model::error_weights(m.reference, weighting);
    const auto fast_path = select::select_eigenvectors(fast, set, opt);
    // The states in float (a dense template's): the same steps, the errors to float's round-off (a state
    // whose responses, cores or outside rows missed an update is off by millimetres).
    opt.state_precision = select::SelectionOptions::Precision::float32;
    const auto compact = select::select_eigenvectors(fast, set, opt);
    ASSERT_EQ(compact.steps.size(), fast_path.steps.size());
    for (std::size_t k = 0; k < compact.steps.size(); ++k) {
      EXPECT_EQ(compact.steps[k].part, fast_path.steps[k].part) << "step " << k;
      EXPECT_NEAR(compact.steps[k].error, fast_path.steps[k].error, 1e-5) << "step " << k;
      for (int d = 0; d < parts::kNumParts; ++d)
        EXPECT_NEAR(compact.steps[k].part_error[d], fast_path.steps[k].part_error[d], 1e-5);
    }
    // These states are small: automatic keeps them in double, the same bits as asking for double.
    opt.state_precision = select::SelectionOptions::Precision::float64;
    const auto exact = select::select_eigenvectors(fast, set, opt);
    for (std::size_t k = 0; k < exact.steps.size(); ++k)
      EXPECT_EQ(exact.steps[k].error, fast_path.steps[k].error);
    opt.state_precision = select::SelectionOptions::Precision::automatic;
    opt.incremental = false;
    const auto reference = select::select_eigenvectors(fast, set, opt);
    ASSERT_EQ(fast_path.steps.size(), reference.steps.size());
    EXPECT_GT(fast_path.steps.size(), 4u);
    for (std::size_t k = 0; k < reference.steps.size(); ++k) {
      EXPECT_EQ(fast_path.steps[k].part, reference.steps[k].part) << "step " << k;
      EXPECT_NEAR(fast_path.steps[k].error, reference.steps[k].error, 1e-9) << "step " << k;
      for (int d = 0; d < parts::kNumParts; ++d)
        EXPECT_NEAR(fast_path.steps[k].part_error[d], reference.steps[k].part_error[d], 1e-9);
    }
    EXPECT_EQ(fast_path.stop_reason, reference.stop_reason);
    start_error[weighting == model::ErrorWeighting::area] = reference.steps.front().error;
  }
  // The weights reach the error (the meshes are not uniform: the two means differ).
  EXPECT_GT(std::abs(start_error[0] - start_error[1]), 1e-3);
}

// A fast blender that reads the model's mask basis in place (Storage::view, the build's) gives the copy's
// numbers bit for bit: blends in both precisions, and a face state's errors at every candidate, at a
// quadrature of the mask and at every vertex. And it is a view: scaling the model's mask basis afterwards
// moves its blend, not the copy's.
TEST_P(Selection, AViewOfTheMaskBasisGivesTheCopysBits) {
  const auto built = build_cohort(GetParam(), 30, 8, threshold(), 5, 2);
  model::PartModel m = built.file.model;
  std::array<int, parts::kNumParts> all{};
  for (int d = 0; d < parts::kNumParts; ++d) all[d] = m.parts[d].num_components();
  const blend::Blender blender(m.reference, m.mask);
  using FB = blend::FastBlender;
  for (const auto precision : {FB::Precision::float64, FB::Precision::float32}) {
    const FB copy(m, blender, all, precision);
    const FB view(m, blender, all, precision, FB::kBilinearBudget, FB::Storage::view);
    for (std::size_t i = 0; i < 3; ++i) {
      const auto b = model::truncate(model::project_face(m, built.data.validation[i]),
                                     i == 1 ? std::array<int, 5>{3, 0, 2, 5, 6} : all);
      EXPECT_EQ(copy.blend(b).V, view.blend(b).V) << "face " << i;
    }
  }
  const FB copy(m, blender, all);
  const FB view(m, blender, all, FB::Precision::float64, FB::kBilinearBudget, FB::Storage::view);
  const auto& truth = built.data.validation[1];
  const auto b = model::project_face(m, truth);
  const Eigen::VectorXd areas = model::error_weights(m.reference, model::ErrorWeighting::area);
  const int mask = static_cast<int>(parts::Part::mask);
  const int cap = static_cast<int>(m.mask.zones.members[mask].size()) / 3;
  const auto points = copy.error_points(areas, cap);
  ASSERT_TRUE(points.sampled);
  FB::Face a(copy, points, truth, b), c(view, points, truth, b);
  FB::Face whole_a(copy, truth, b, areas), whole_c(view, truth, b, areas);
  for (int d : {4, 0, 4, 1, 2, 3, 4, 4}) {
    for (int k = -1; k < parts::kNumParts; ++k) {
      EXPECT_EQ(a.error({}, k).dge, c.error({}, k).dge) << "candidate " << k;
      EXPECT_EQ(whole_a.error({}, k).dge, whole_c.error({}, k).dge) << "candidate " << k;
    }
    a.add(d), c.add(d), whole_a.add(d), whole_c.add(d);
  }
  const auto bb = model::truncate(b, all);
  const mesh::Vertices before = view.blend(bb).V;
  m.parts[mask].basis *= 2.0;  // in place: the view reads it, the copy does not
  EXPECT_EQ(copy.blend(bb).V, before);
  EXPECT_GT((view.blend(bb).V - before).cwiseAbs().maxCoeff(), 1e-3);
}

// A build that releases the aligned faces as it goes (BuildOptions::keep_aligned = false, the build
// command's) builds the same model: the same selection steps and errors, the same measurement selections
// and mappings, bit for bit; and the faces are gone from its result. Both eigenvector selection paths; the
// measurement selection (which does not depend on the path, and is most of the time: 17 s under ASan) on
// the incremental one.
TEST(Build, ReleasingTheAlignedFacesBuildsTheSameModel) {
  const auto& s = test::synthetic_faces();
  for (const bool incremental : {true, false}) {
    SCOPED_TRACE(incremental ? "incremental" : "reference");
    build::BuildOptions opt;
    opt.selection.threshold_mm = 0.5;
    opt.selection.seed = 3;
    opt.selection.max_steps = 10;
    opt.selection.incremental = incremental;
    opt.landmarks = incremental ? &s.landmarks : nullptr;
    const model::CohortFaces faces{"synthetic", s.train, s.validation, {}, {}};
    const auto kept = build::build_part_model(faces, s.reference.F, s.mask, opt);
    opt.keep_aligned = false;
    const auto released = build::build_part_model(faces, s.reference.F, s.mask, opt);
    EXPECT_EQ(kept.data.train.size(), s.train.size());
    EXPECT_TRUE(released.data.train.empty());
    EXPECT_TRUE(released.data.validation.empty());
    EXPECT_EQ(released.data.reference.V, kept.data.reference.V);
    const auto &a = kept.file, &b = released.file;
    ASSERT_EQ(a.selection.steps.size(), b.selection.steps.size());
    EXPECT_GT(a.selection.steps.size(), 3u);
    for (std::size_t k = 0; k < a.selection.steps.size(); ++k) {
      EXPECT_EQ(a.selection.steps[k].part, b.selection.steps[k].part);
      EXPECT_EQ(a.selection.steps[k].error, b.selection.steps[k].error);
    }
    EXPECT_EQ(a.model.selected, b.model.selected);
    if (!incremental) continue;
    std::size_t measurements = 0;
    for (int d = 0; d < parts::kNumParts; ++d) measurements += a.anthropometry.selection[d].selected.size();
    EXPECT_GT(measurements, 0u);
    for (int d = 0; d < parts::kNumParts; ++d) {
      EXPECT_EQ(a.anthropometry.selection[d].selected, b.anthropometry.selection[d].selected);
      ASSERT_EQ(a.anthropometry.selection[d].trajectory.size(),
                b.anthropometry.selection[d].trajectory.size());
      for (std::size_t k = 0; k < a.anthropometry.selection[d].trajectory.size(); ++k)
        EXPECT_EQ(a.anthropometry.selection[d].trajectory[k].mean_dge,
                  b.anthropometry.selection[d].trajectory[k].mean_dge);
      EXPECT_EQ(a.anthropometry.parts[d].M, b.anthropometry.parts[d].M);
    }
    // The selection's states in float (as a dense template's): the same steps, the errors to float's
    // round-off, and the same measurements (their selection reads the faces' own samples).
    opt.selection.state_precision = select::SelectionOptions::Precision::float32;
    const auto compact = build::build_part_model(faces, s.reference.F, s.mask, opt);
    const auto& c = compact.file;
    ASSERT_EQ(c.selection.steps.size(), a.selection.steps.size());
    for (std::size_t k = 0; k < a.selection.steps.size(); ++k) {
      EXPECT_EQ(c.selection.steps[k].part, a.selection.steps[k].part);
      EXPECT_NEAR(c.selection.steps[k].error, a.selection.steps[k].error, 1e-5);
    }
    for (int d = 0; d < parts::kNumParts; ++d)
      EXPECT_EQ(c.anthropometry.selection[d].selected, a.anthropometry.selection[d].selected);
    // The train faces in float too (as a large cohort's): the same eigenvector steps, the errors to float's
    // round-off of the coordinates, and the measurement selection the same in its leading picks (its tail
    // compares improvements of the order of that round-off).
    opt.double_face_limit = 0;
    const auto narrow = build::build_part_model(faces, s.reference.F, s.mask, opt);
    const auto& f = narrow.file;
    for (int d = 0; d < parts::kNumParts; ++d)
      EXPECT_NEAR(f.model.parts[d].variance(0), a.model.parts[d].variance(0),
                  1e-5 * a.model.parts[d].variance(0));
    ASSERT_EQ(f.selection.steps.size(), a.selection.steps.size());
    for (std::size_t k = 0; k < a.selection.steps.size(); ++k) {
      EXPECT_EQ(f.selection.steps[k].part, a.selection.steps[k].part);
      EXPECT_NEAR(f.selection.steps[k].error, a.selection.steps[k].error, 1e-4);
    }
    for (int d = 0; d < parts::kNumParts; ++d) {
      const auto &x = f.anthropometry.selection[d].selected, &y = a.anthropometry.selection[d].selected;
      const std::size_t lead = std::min<std::size_t>(8, y.size());
      ASSERT_GE(x.size(), lead);
      EXPECT_TRUE(std::equal(y.begin(), y.begin() + static_cast<std::ptrdiff_t>(lead), x.begin()))
          << parts::part_names()[d];
    }
  }
}

// One face's state: the error of the current counts and of each candidate equal a blend and D_GE.
TEST_P(Selection, FaceStateErrorIsTheBlendedGeometricError) {
  const auto built = build_cohort(GetParam(), 30, 8, threshold(), 5, 2);
  const auto& m = built.file.model;
  std::array<int, parts::kNumParts> all{};
  for (int d = 0; d < parts::kNumParts; ++d) all[d] = std::min(6, m.parts[d].num_components());
  const blend::Blender blender(m.reference, m.mask);
  const blend::FastBlender fast(m, blender, all);
  const auto& truth = built.data.validation[1];
  const auto b = model::project_face(m, truth);
  const Eigen::VectorXd areas = model::error_weights(m.reference, model::ErrorWeighting::area);
  blend::FastBlender::Face face(fast, truth, b), weighted(fast, truth, b, areas);
  const int adds[] = {4, 0, 4, 1, 2, 3, 4, 1};
  for (int d : adds) face.add(d), weighted.add(d);
  for (int c = -1; c < parts::kNumParts; ++c) {
    auto counts = face.counts();
    if (c >= 0) counts[c]++;
    const mesh::Vertices blended = fast.blend(model::truncate(b, counts)).V;
    for (const bool by_area : {false, true}) {
      const auto expected =
          model::geometric_error(blended, truth, m.mask, by_area ? areas : Eigen::VectorXd());
      const auto got = (by_area ? weighted : face).error({}, c);
      EXPECT_NEAR(got.dge, expected.dge, 1e-9) << "candidate " << c << (by_area ? " area" : " vertex");
      EXPECT_NEAR(got.all, expected.all, 1e-9);
      for (int d = 0; d < parts::kNumParts; ++d) EXPECT_NEAR(got.per_part[d], expected.per_part[d], 1e-9);
    }
  }
  EXPECT_GT(std::abs(weighted.error({}, -1).dge - face.error({}, -1).dge), 1e-4);
  // At a grid quadrature of the mask (a third of its vertices, the other parts whole, as a dense template's
  // mask is taken): each candidate's error is the every-vertex one to 1% on ICT (3% on the coarse synthetic
  // surface, whose errors vary within a cell), the unsampled parts' exactly (bit for bit: a point of
  // weight 1 is a vertex), and with no cap the points are every position.
  {
    const int mask = static_cast<int>(parts::Part::mask);
    const int cap = static_cast<int>(m.mask.zones.members[mask].size()) / 3;
    const auto points = fast.error_points(areas, cap);
    EXPECT_TRUE(points.sampled);
    EXPECT_LE(points.offset[mask + 1] - points.offset[mask], cap);
    EXPECT_FALSE(fast.error_points(areas, 0).sampled);
    blend::FastBlender::Face sampled(fast, points, truth, b);
    const double tolerance = std::string(GetParam()) == "ict" ? 0.01 : 0.03;
    for (int d : adds) sampled.add(d);
    for (int c = -1; c < parts::kNumParts; ++c) {
      const auto exact = weighted.error({}, c), got = sampled.error({}, c);
      EXPECT_NEAR(got.per_part[mask], exact.per_part[mask], tolerance * exact.per_part[mask])
          << "candidate " << c;
      EXPECT_NEAR(got.dge, exact.dge, tolerance * exact.dge) << "candidate " << c;
      for (int d = 0; d < parts::kNumBlendParts; ++d) EXPECT_EQ(got.per_part[d], exact.per_part[d]);
    }
  }
  // The same state in float, at every vertex and at the quadrature: each candidate's error, after the same
  // eigenvectors and after one more of each part, to float's round-off of millimetre coordinates.
  for (const int cap : {0, static_cast<int>(m.mask.zones.members[4].size()) / 3}) {
    const auto points = fast.error_points(areas, cap);
    blend::FastBlender::Face exact(fast, points, truth, b);
    blend::FastBlender::BasicFace<float> compact(fast, points, truth, b);
    for (int d : adds) exact.add(d), compact.add(d);
    for (int extra = -1; extra < parts::kNumParts; ++extra) {
      if (extra >= 0 && exact.counts()[extra] < all[extra]) exact.add(extra), compact.add(extra);
      ASSERT_EQ(compact.counts(), exact.counts());
      for (int c = -1; c < parts::kNumParts; ++c) {
        if (c >= 0 && exact.counts()[c] >= all[c]) continue;
        const auto want = exact.error({}, c), got = compact.error({}, c);
        EXPECT_NEAR(got.dge, want.dge, 1e-5) << "cap " << cap << " candidate " << c;
        for (int d = 0; d < parts::kNumParts; ++d) EXPECT_NEAR(got.per_part[d], want.per_part[d], 1e-5);
      }
    }
  }
  // A state over a face that holds only the rows error_point_vertices names (a build's faces once their
  // samples are taken) is the state over the whole face, bit for bit; a face missing one of them is refused.
  {
    const int cap = static_cast<int>(m.mask.zones.members[4].size()) / 3;
    const auto points = fast.error_points(areas, cap);
    const auto keep = blend::error_point_vertices(m.reference, m.mask, blender.inner(), areas, cap);
    EXPECT_EQ(keep.size(), points.position.size());
    EXPECT_TRUE(std::is_sorted(keep.begin(), keep.end()));
    EXPECT_LT(keep.size(), static_cast<std::size_t>(m.reference.num_vertices()));
    std::vector<int> rows(static_cast<std::size_t>(m.reference.num_vertices()), -1);
    for (std::size_t k = 0; k < keep.size(); ++k)
      rows[static_cast<std::size_t>(keep[k])] = static_cast<int>(k);
    const mesh::Vertices part = mesh::gather(truth, keep);
    blend::FastBlender::Face whole(fast, points, truth, b), reduced(fast, points, part, b, &rows);
    for (int d : adds) whole.add(d), reduced.add(d);
    for (int c = -1; c < parts::kNumParts; ++c) EXPECT_EQ(reduced.error({}, c).dge, whole.error({}, c).dge);
    auto missing = rows;
    missing[static_cast<std::size_t>(keep[keep.size() / 2])] = -1;
    EXPECT_THROW(blend::FastBlender::Face(fast, points, part, b, &missing), partface::Error);
  }
  // A candidate changes the error (the test is not blind to the added eigenvector).
  EXPECT_NE(face.error({}, 4).dge, face.error({}, -1).dge);
  // The states share a scratch per thread: a copy given one more mask eigenvector, evaluated in turn with its
  // original, gives what a state built afresh with the same eigenvectors gives, and the original its own.
  {
    const double original = face.error({}, -1).dge;
    auto copy = face;
    copy.add(static_cast<int>(parts::Part::mask));
    blend::FastBlender::Face fresh(fast, truth, b);
    for (int d : adds) fresh.add(d);
    fresh.add(static_cast<int>(parts::Part::mask));
    for (int round = 0; round < 2; ++round) {
      EXPECT_EQ(face.error({}, -1).dge, original);
      EXPECT_EQ(copy.error({}, -1).dge, fresh.error({}, -1).dge);
      EXPECT_EQ(copy.error({}, 0).dge, fresh.error({}, 0).dge);
    }
    EXPECT_NE(copy.error({}, -1).dge, original);
    // Another face's state with the same eigenvectors (so the same version of its outside rows, other
    // values): evaluated in turn with this one, each keeps the error it has alone, candidates that reuse the
    // outside rows (0) included.
    const auto& truth2 = built.data.validation[2];
    const auto b2 = model::project_face(m, truth2);
    blend::FastBlender::Face other(fast, truth2, b2);
    for (int d : adds) other.add(d);
    const double other_alone = other.error({}, -1).dge, other_alone0 = other.error({}, 0).dge;
    const double face_alone0 = face.error({}, 0).dge;
    ASSERT_NE(other_alone, original);
    for (int round = 0; round < 2; ++round) {
      EXPECT_EQ(face.error({}, 0).dge, face_alone0);
      EXPECT_EQ(other.error({}, 0).dge, other_alone0);
      EXPECT_EQ(face.error({}, -1).dge, original);
      EXPECT_EQ(other.error({}, -1).dge, other_alone);
    }
  }
  // Parts without a further eigenvector are refused.
  for (int k = face.counts()[0]; k < all[0]; ++k) face.add(0);
  EXPECT_THROW(face.error({}, 0), partface::Error);
}
