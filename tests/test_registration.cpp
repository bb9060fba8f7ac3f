// registration: a template registered to a raw scan of another topology, with a cut border, a hole and an
// unknown pose, on the synthetic labelled surface (no ICT data): the automatic start finds the pose, the
// non-rigid ICP lands each template vertex on its true place; the rigid start alone does not.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/part_model.hpp"
#include "partface/registration/model_fit.hpp"
#include "partface/registration/nonrigid_icp.hpp"
#include "partface/registration/register_scan.hpp"
#include "support/test_support.hpp"

using namespace partface;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

struct RawScan {
  mesh::Mesh tmpl;            // the template: a face-like height field
  mesh::Mesh scan;            // another topology, cut, holed, posed
  mesh::Vertices truth;       // the face on the template's topology, in the scan's pose
  std::vector<char> covered;  // #V of the template: the scan covers the vertex, away from its cut
  Eigen::Matrix4d pose;       // the scan's pose
};

// A face-like height field on a 2.5 mm grid (a dome, a nose, two eye pits, a mouth ridge), 100 by 120 mm.
double height(double x, double y, double nose, double mouth) {
  const auto g = [](double dx, double dy, double w) { return std::exp(-(dx * dx + dy * dy) / (2 * w * w)); };
  return 35 * g(x, y, 55) + nose * g(x, y + 5, 7) - 6 * g(x - 20, y - 20, 8) - 6 * g(x + 20, y - 20, 8) +
         mouth * g(x / 2.5, y + 30, 4);
}

mesh::Mesh height_mesh(double nose, double mouth, double shift) {
  constexpr int nx = 41, ny = 49;
  mesh::Mesh m;
  m.V.resize(nx * ny, 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = -50 + 2.5 * i, y = -60 + 2.5 * j;
      // The face's own shape: a longer nose, a fuller mouth, a broad swelling of one cheek.
      m.V.row(j * nx + i) << x, y,
          height(x, y, nose, mouth) + shift * std::exp(-((x - 25) * (x - 25) + y * y) / 600);
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i)
      m.F.push_back({j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i});
  return m;
}

// The scan: the face (nose 18, mouth 4, a 4 mm swelling) remeshed at 2 mm, its outer 10 mm and a disc of 6
// mm on the forehead cut away, turned 75 degrees about y and 15 about x, moved. The template: nose 12,
// mouth 2, no swelling. The face differs from the template along z only, so every template vertex's true
// place is the face's vertex of the same grid position.
RawScan raw_scan() {
  RawScan r;
  r.tmpl = height_mesh(12, 2, 0);
  const mesh::Mesh face = height_mesh(18, 4, 4);
  const mesh::Mesh remeshed = mesh::isotropic_remesh(face, 2.0);
  const Eigen::RowVector3d hole(0, 35, 0);
  const auto inside = [&](const Eigen::RowVector3d& p) {
    return std::abs(p(0)) < 40 && std::abs(p(1)) < 50 && std::hypot(p(0) - hole(0), p(1) - hole(1)) > 6;
  };
  std::vector<char> keep(static_cast<std::size_t>(remeshed.num_vertices()));
  for (Eigen::Index v = 0; v < remeshed.V.rows(); ++v)
    keep[static_cast<std::size_t>(v)] = inside(remeshed.V.row(v));
  const mesh::Mesh cut = mesh::submesh(remeshed, keep);
  r.scan.F = cut.F;
  r.pose = Eigen::Matrix4d::Identity();
  r.pose.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(75 * 3.14159265358979 / 180, Eigen::Vector3d::UnitY()) *
                                  Eigen::AngleAxisd(15 * 3.14159265358979 / 180, Eigen::Vector3d::UnitX()))
                                     .toRotationMatrix();
  r.pose.topRightCorner<3, 1>() << 30, -20, 50;
  r.scan.V = registration::transform(r.pose, cut.V);
  r.truth = registration::transform(r.pose, face.V);
  r.covered.resize(static_cast<std::size_t>(face.V.rows()));
  for (Eigen::Index v = 0; v < face.V.rows(); ++v) {
    const Eigen::RowVector3d p = face.V.row(v);
    r.covered[static_cast<std::size_t>(v)] =
        std::abs(p(0)) < 36 && std::abs(p(1)) < 46 && std::hypot(p(0) - hole(0), p(1) - hole(1)) > 10;
  }
  return r;
}

}  // namespace

// From the scan's pose, non-rigid ICP lands every covered template vertex on its true place (the face differs
// from the template by a longer nose, a fuller mouth and a swollen cheek): median <= 0.5 mm, 95th
// percentile <= 2 mm; the rigid placement alone is far from it.
TEST(Registration, NonRigidIcpLandsTheTemplateOnARawScan) {
  const RawScan raw = raw_scan();
  const mesh::Mesh& t = raw.tmpl;
  ASSERT_GT(raw.scan.num_vertices(), 1000);
  const mesh::Mesh placed{registration::transform(raw.pose, t.V), t.F};
  const auto nicp = registration::nonrigid_icp(placed, raw.scan);
  std::vector<double> rigid, registered, surface;
  int covered = 0, matched = 0;
  for (Eigen::Index v = 0; v < t.V.rows(); ++v) {
    if (!raw.covered[static_cast<std::size_t>(v)]) continue;
    ++covered;
    matched += nicp.matched[static_cast<std::size_t>(v)];
    rigid.push_back((placed.V.row(v) - raw.truth.row(v)).norm());
    registered.push_back((nicp.V.row(v) - raw.truth.row(v)).norm());
    surface.push_back(nicp.distance(v));
  }
  ASSERT_GT(covered, 700);
  EXPECT_GT(static_cast<double>(matched) / covered, 0.95);
  EXPECT_LE(median(registered), 0.5);
  EXPECT_LE(quantile(registered, 0.95), 2.0);
  EXPECT_LE(median(surface), 0.05);
  EXPECT_GT(quantile(rigid, 0.95), 2.0) << "the test's face is too close to the template to test anything";
  // Where the scan has no data (the cut border, the forehead hole), nothing pulls: those vertices are not
  // matched at the end.
  int unmatched_outside = 0, outside = 0;
  for (Eigen::Index v = 0; v < t.V.rows(); ++v) {
    const Eigen::RowVector3d p = t.V.row(v);
    if (std::abs(p(0)) < 44 && std::abs(p(1)) < 54) continue;
    ++outside;
    unmatched_outside += !nicp.matched[static_cast<std::size_t>(v)];
  }
  EXPECT_GT(unmatched_outside, outside * 9 / 10);
}

// The automatic start finds a pose turned 75 degrees about y and 15 about x without landmarks, from 21 tried
// rotations: within 6 degrees and 8 mm of it over the covered vertices (measured: 4.4 degrees; the rest is a
// bias of a rigid fit between two different shapes, which the model-based fit is for).
TEST(Registration, TheAutomaticStartFindsTheScansPose) {
  const RawScan raw = raw_scan();
  const auto start = registration::automatic_start(raw.tmpl.V, raw.scan);
  const Eigen::Matrix3d R = start.T.topLeftCorner<3, 3>(), R0 = raw.pose.topLeftCorner<3, 3>();
  const double angle = Eigen::AngleAxisd(R * R0.transpose()).angle() * 180 / 3.14159265358979;
  EXPECT_LT(angle, 6.0);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9) << "the start is rigid";
  double worst = 0;
  for (Eigen::Index v = 0; v < raw.tmpl.V.rows(); ++v)
    if (raw.covered[static_cast<std::size_t>(v)])
      worst = std::max(worst, (registration::transform(start.T, raw.tmpl.V.row(v)) -
                               registration::transform(raw.pose, raw.tmpl.V.row(v)))
                                  .norm());
  EXPECT_LT(worst, 8.0) << "rotation and offset together";
  EXPECT_LT(start.rms, 2.5);
  std::printf("automatic start: %.2f degrees, at most %.2f mm from the pose, trimmed rms %.2f mm\n", angle,
              worst, start.rms);
}

// The ICT fixture of the tests below: a 24-face part model with anthropometry, its faces, and a face taken
// to the model's frame.
class IctRegistration : public ::testing::Test {
 protected:
  void SetUp() override {
    built_ = test::ict_model(24, 6);
    if (!built_) GTEST_SKIP() << "ICT data not found";
    data_ = test::ict_dataset(24, 6);
  }
  const model::PartModel& model() const { return built_->file.model; }
  mesh::Vertices in_model_frame(const mesh::Vertices& raw) const {
    return mesh::apply(mesh::kabsch(raw, model().reference.V), raw);
  }
  const build::BuildResult* built_ = nullptr;
  const test::IctDataset* data_ = nullptr;
};

// The model's prior, on the ICT fixture (a 24-face part model): fitted to a raw scan of a validation face
// (remeshed at 2 mm, the back of the head cut away, turned 30 degrees), the part model puts the template's
// front vertices where they belong (their true place: the face on the ICT topology) far better than the rigid
// start of the mean does (a rigid start on the mean is off by the face's own shape, sideways too).
TEST_F(IctRegistration, TheModelFitPutsTheTemplateWhereTheFaceIs) {
  const auto& m = model();
  const mesh::Mesh face{in_model_frame(data_->validation_raw[0]), data_->F};
  const double front = face.V.col(2).mean();
  const mesh::Mesh remeshed = mesh::isotropic_remesh(face, 2.0);
  std::vector<char> keep(static_cast<std::size_t>(remeshed.num_vertices()));
  for (Eigen::Index v = 0; v < remeshed.V.rows(); ++v)
    keep[static_cast<std::size_t>(v)] = remeshed.V(v, 2) > front;
  mesh::Mesh scan = mesh::submesh(remeshed, keep);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.5236, Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.topRightCorner<3, 1>() << 20, -10, 30;
  scan.V = registration::transform(pose, scan.V);
  const mesh::Vertices truth = registration::transform(pose, face.V);
  std::vector<char> active(static_cast<std::size_t>(m.reference.V.rows()));
  std::vector<Eigen::RowVector3d> front_points;
  for (Eigen::Index v = 0; v < m.reference.V.rows(); ++v) {
    active[static_cast<std::size_t>(v)] = m.reference.V(v, 2) > front + 5;
    if (active[static_cast<std::size_t>(v)]) front_points.push_back(m.reference.V.row(v));
  }
  mesh::Vertices moving(static_cast<Eigen::Index>(front_points.size()), 3);
  for (std::size_t k = 0; k < front_points.size(); ++k)
    moving.row(static_cast<Eigen::Index>(k)) = front_points[k];
  const auto start = registration::automatic_start(moving, scan);
  registration::ModelFitOptions o;
  o.active = active;
  const auto fit = registration::fit_model(m, scan, start.T, o);
  std::vector<double> rigid, fitted;
  const int ears = static_cast<int>(parts::Part::ears);
  for (Eigen::Index v = 0; v < face.V.rows(); ++v) {
    if (face.V(v, 2) < front + 10 || m.mask.labels[static_cast<std::size_t>(v)] == ears) continue;
    rigid.push_back((registration::transform(start.T, m.reference.V.row(v)) - truth.row(v)).norm());
    fitted.push_back((fit.placed.row(v) - truth.row(v)).norm());
  }
  ASSERT_GT(fitted.size(), 1000u);
  std::printf("median correspondence error: rigid start %.2f mm, model fit %.2f mm (95th: %.2f, %.2f)\n",
              median(rigid), median(fitted), quantile(rigid, 0.95), quantile(fitted, 0.95));
  // Measured: 2.80 -> 1.59 mm median, 6.95 -> 3.25 mm at the 95th percentile (the parts' own priors only:
  // 1.75 and 4.55; a 24-face model: its eigenvectors cannot hold all of a validation face).
  EXPECT_LT(median(fitted), 0.7 * median(rigid));
  EXPECT_LT(quantile(fitted, 0.95), 0.7 * quantile(rigid, 0.95));
  EXPECT_GT(fit.matched, 0.8);
}

// The parts' joint prior (ModelFitOptions::joint_prior): fitted to the front of a train face (the ears and
// the back of the head not in the scan), the parts move together as in the faces the model was built from,
// so the unseen ears follow the face; fitted part by part, the ears have no pairs and stay the mean ears.
// A joint prior that did not couple the parts, or a face composed without the unseen parts' weights, fails.
TEST_F(IctRegistration, TheJointPriorCarriesTheFaceIntoThePartsTheScanDoesNotShow) {
  const auto& m = model();
  const mesh::Vertices face = in_model_frame(data_->train_raw[5]);
  const double front = m.reference.V.col(2).mean();
  const int ears = static_cast<int>(parts::Part::ears);
  std::vector<char> keep(static_cast<std::size_t>(face.rows())), active(keep.size());
  for (Eigen::Index v = 0; v < face.rows(); ++v) {
    const bool ear = m.mask.labels[static_cast<std::size_t>(v)] == ears;
    keep[static_cast<std::size_t>(v)] = !ear && face(v, 2) > front;
    active[static_cast<std::size_t>(v)] = !ear && m.reference.V(v, 2) > front + 5;
  }
  const mesh::Mesh scan = mesh::submesh(mesh::Mesh{face, data_->F}, keep);
  registration::ModelFitOptions o;
  o.active = active;
  const auto joint = registration::fit_model(m, scan, Eigen::Matrix4d::Identity(), o);
  o.joint_prior = false;
  const auto by_part = registration::fit_model(m, scan, Eigen::Matrix4d::Identity(), o);
  std::vector<double> at_joint, at_parts, at_mean;
  for (Eigen::Index v = 0; v < face.rows(); ++v) {
    if (m.mask.labels[static_cast<std::size_t>(v)] != ears) continue;
    at_joint.push_back((joint.placed.row(v) - face.row(v)).norm());
    at_parts.push_back((by_part.placed.row(v) - face.row(v)).norm());
    at_mean.push_back((m.reference.V.row(v) - face.row(v)).norm());
  }
  std::printf("the unseen ears' median error: mean ears %.3f mm, fitted by part %.3f mm, jointly %.3f mm\n",
              median(at_mean), median(at_parts), median(at_joint));
  EXPECT_LT(median(at_joint), 0.3 * median(at_parts));
  EXPECT_GT(median(at_mean), 0.5);
}

// The fit region (RegisterOptions::fit_ears): a scan of a validation face with its ears (cut behind them),
// fitted with the ears and the sides of the head pairing, puts the template's ears on the scan's; with only
// the face region pairing, the ears are the model's prediction from the face, millimetres off. A fit region
// that left the ears out, or let them pull nothing, fails.
TEST_F(IctRegistration, TheEarsOfTheScanPullTheFitWhereTheScanHasThem) {
  const auto& m = model();
  const mesh::Vertices face = in_model_frame(data_->validation_raw[1]);
  const int ears = static_cast<int>(parts::Part::ears);
  double ear_back = std::numeric_limits<double>::infinity();
  for (Eigen::Index v = 0; v < face.rows(); ++v)
    if (m.mask.labels[static_cast<std::size_t>(v)] == ears) ear_back = std::min(ear_back, face(v, 2));
  std::vector<char> keep(static_cast<std::size_t>(face.rows()));
  for (Eigen::Index v = 0; v < face.rows(); ++v)
    keep[static_cast<std::size_t>(v)] = face(v, 2) > ear_back - 8;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  pose.topRightCorner<3, 1>() << 10, 20, -5;
  const mesh::Vertices truth = registration::transform(pose, face);
  mesh::Mesh scan = mesh::submesh(mesh::Mesh{face, data_->F}, keep);
  scan.V = registration::transform(pose, scan.V);
  registration::RegisterOptions o;
  o.start_pose = pose;
  o.nonrigid = false;  // the model fit alone: what it does with the pairs
  const auto with_ears = registration::register_scan(m, &built_->file.anthropometry.landmarks, scan, o);
  o.fit_ears = false;
  const auto without = registration::register_scan(m, &built_->file.anthropometry.landmarks, scan, o);
  std::vector<double> at_with, at_without;
  for (Eigen::Index v = 0; v < face.rows(); ++v) {
    if (m.mask.labels[static_cast<std::size_t>(v)] != ears) continue;
    at_with.push_back((with_ears.V.row(v) - truth.row(v)).norm());
    at_without.push_back((without.V.row(v) - truth.row(v)).norm());
  }
  std::printf("the ears' median error: fitted with the ears %.3f mm, from the face alone %.3f mm\n",
              median(at_with), median(at_without));
  // Measured: 1.61 mm with the ears (a 24-face model: its ears cannot take every shape), 3.52 from the face.
  EXPECT_LT(median(at_with), 0.6 * median(at_without));
  EXPECT_GT(median(at_without), 1.0);
}

// The fit's given start (a study's start from the truth): with start weights (a face's projection) and a
// known pose, the fit's face before any round is the model's face of those weights, posed; without them it is
// the mean face, millimetres away. A fit that ignored the weights, or applied the pose the other way, fails.
TEST_F(IctRegistration, TheModelFitStartsFromGivenWeightsAndPose) {
  const auto& m = model();
  const mesh::Vertices face = in_model_frame(data_->train_raw[3]);
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
  pose.topLeftCorner<3, 3>() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0).normalized()).toRotationMatrix();
  pose.topRightCorner<3, 1>() << 40, -15, 25;
  const model::PartWeights b = model::project_face(m, face);
  const mesh::Vertices truth =
      registration::transform(pose, mapping::composite(m, model::part_positions(m, b)));
  const mesh::Mesh scan{truth, data_->F};
  registration::ModelFitOptions o;
  o.iterations = 0;
  o.part_iterations = 0;
  const auto mean_start = registration::fit_model(m, scan, pose, o);
  o.start_weights = b;
  const auto given = registration::fit_model(m, scan, pose, o);
  const Eigen::VectorXd at_mean = (mean_start.placed - truth).rowwise().norm();
  const Eigen::VectorXd at_given = (given.placed - truth).rowwise().norm();
  std::printf("start from the mean: %.3f mm on average, from the given weights: %.2e mm\n", at_mean.mean(),
              at_given.mean());
  EXPECT_LT(at_given.maxCoeff(), 1e-9);
  EXPECT_GT(at_mean.mean(), 1.0);
  // Too few weights for a part: refused, naming the part.
  o.start_weights[static_cast<int>(parts::Part::nose)] = Eigen::VectorXd::Zero(1);
  EXPECT_THROW(registration::fit_model(m, scan, pose, o), Error);
}
