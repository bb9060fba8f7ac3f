// model: D_GE (Eq. 2-4) and the part model file (HDF5) round trip.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Geometry>
#include <fstream>

#include "partface/base/error.hpp"
#include "partface/build/build.hpp"
#include "partface/io/hdf5.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/model/cohort.hpp"
#include "partface/model/geometric_error.hpp"
#include "partface/model/model_file.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::TempDir;

namespace {

// Five parts, each a square (or two concentric squares for the mask) in its own place; 24 vertices.
struct Squares {
  mesh::Mesh mesh;
  parts::PartMask mask;
};

Squares squares() {
  Squares s;
  std::vector<int> labels;
  std::vector<Eigen::RowVector3d> pts;
  const std::array<double, 5> radius = {1, 2, 3, 4, 5};
  for (int d = 0; d < parts::kNumParts; ++d) {
    const Eigen::RowVector3d c(20.0 * d, 0, 0);
    const int rings = d == 4 ? 2 : 1;
    for (int r = 1; r <= rings; ++r)
      for (int k = 0; k < 4; ++k) {
        const double a = M_PI / 2 * k;
        pts.push_back(c + r * radius[d] * Eigen::RowVector3d(std::cos(a), std::sin(a), 0));
        labels.push_back(d);
      }
  }
  s.mesh.V.resize(static_cast<Eigen::Index>(pts.size()), 3);
  for (std::size_t i = 0; i < pts.size(); ++i) s.mesh.V.row(static_cast<Eigen::Index>(i)) = pts[i];
  for (int d = 0; d < 4; ++d) s.mesh.F.push_back({4 * d, 4 * d + 1, 4 * d + 2, 4 * d + 3});
  s.mesh.F.push_back({16, 17, 18, 19});
  s.mesh.F.push_back({20, 21, 22, 23});
  s.mask = parts::make_mask(labels, s.mesh.F, "squares");
  return s;
}

}  // namespace

// Moving the faces through the build (no copies of a dense template's faces) gives the same split, and the
// alignment is Procrustes of the train faces with the validation faces fitted onto their mean.
TEST(Cohort, MovedFacesSplitAsCopiedOnesAndAlignByProcrustes) {
  const auto& s = test::synthetic_faces();
  io::Manifest manifest;
  std::vector<mesh::Vertices> faces;
  for (std::size_t i = 0; i < s.train.size(); ++i) {
    manifest.entries.push_back({"t" + std::to_string(i), i % 2 ? "b" : "a", io::Split::train, 0});
    faces.push_back(s.train[i]);
  }
  for (std::size_t i = 0; i < s.validation.size(); ++i) {
    manifest.entries.push_back({"v" + std::to_string(i), i % 2 ? "b" : "a", io::Split::validation, 0});
    faces.push_back(s.validation[i]);
  }
  const auto copied = model::split_by_cohort(manifest, faces);
  auto moved = model::split_by_cohort(manifest, std::move(faces));
  EXPECT_TRUE(faces.empty());
  ASSERT_EQ(moved.size(), 2u);
  for (std::size_t c = 0; c < 2; ++c) {
    EXPECT_EQ(moved[c].cohort, copied[c].cohort);
    EXPECT_EQ(moved[c].train_files, copied[c].train_files);
    ASSERT_EQ(moved[c].train.size(), copied[c].train.size());
    for (std::size_t i = 0; i < moved[c].train.size(); ++i) EXPECT_EQ(moved[c].train[i], copied[c].train[i]);
    // Against the alignment written out: Procrustes of the train faces, each validation face Kabsch-fitted
    // onto their mean.
    const auto gpa = mesh::generalized_procrustes(copied[c].train);
    const auto b = model::align_cohort(std::move(moved[c]), s.reference.F);
    EXPECT_TRUE(moved[c].train.empty());
    EXPECT_EQ(b.reference.V, gpa.mean);
    ASSERT_EQ(b.train.size(), gpa.aligned.size());
    ASSERT_EQ(b.validation.size(), copied[c].validation.size());
    for (std::size_t i = 0; i < b.train.size(); ++i) EXPECT_EQ(b.train[i], gpa.aligned[i]);
    for (std::size_t i = 0; i < b.validation.size(); ++i) {
      const auto& v = copied[c].validation[i];
      EXPECT_EQ(b.validation[i], mesh::apply(mesh::kabsch(v, gpa.mean), v));
    }
  }
  manifest.entries.pop_back();
  std::vector<mesh::Vertices> wrong_count(manifest.entries.size() + 2);
  EXPECT_NE(test::error_of([&] { model::split_by_cohort(manifest, wrong_count); }).find("faces for"),
            std::string::npos);
  EXPECT_NE(
      test::error_of([&] { model::split_by_cohort(manifest, std::move(wrong_count)); }).find("faces for"),
      std::string::npos);
}

// A face-parts model aligns a new face on its parts: a face that is the reference on the parts and differs
// on the facial mask (a neck and scalp in another pose), moved rigidly, comes back onto the reference's parts
// exactly; aligned on every vertex it does not. The weights are the vertex areas on the parts and 0 on the
// mask; the words round-trip and another is refused.
TEST(Alignment, AFacePartsModelAlignsANewFaceOnItsParts) {
  model::PartModel m = test::synthetic_model().file.model;
  const int mask_label = static_cast<int>(parts::Part::mask);
  const Eigen::VectorXd w =
      model::alignment_weights(m.reference, m.mask.labels, model::Alignment::face_parts);
  const Eigen::VectorXd areas = mesh::vertex_areas(m.reference);
  ASSERT_EQ(w.size(), areas.size());
  int on_mask = 0;
  for (Eigen::Index v = 0; v < w.size(); ++v) {
    const bool mask = m.mask.labels[static_cast<std::size_t>(v)] == mask_label;
    on_mask += mask;
    EXPECT_EQ(w(v), mask ? 0.0 : areas(v)) << "vertex " << v;
  }
  ASSERT_GT(on_mask, 0);
  ASSERT_LT(on_mask, w.size());
  EXPECT_EQ(model::alignment_weights(m.reference, m.mask.labels, model::Alignment::every_vertex).size(), 0);
  mesh::Vertices face = m.reference.V;
  for (Eigen::Index v = 0; v < face.rows(); ++v)
    if (m.mask.labels[static_cast<std::size_t>(v)] == mask_label)
      face.row(v) += Eigen::RowVector3d(0.0, 0.0, 6.0 * std::sin(0.37 * static_cast<double>(v)) + 4.0);
  mesh::Rigid T;
  T.R = Eigen::AngleAxisd(0.25, Eigen::Vector3d(0.2, 1.0, -0.3).normalized()).toRotationMatrix();
  T.t << 30, -12, 8;
  const mesh::Vertices moved = mesh::apply(T, face);
  const auto parts_residual = [&](model::Alignment a) {
    m.alignment = a;
    const mesh::Vertices back = mesh::apply(model::align_to_model(m, moved), moved);
    double worst = 0;
    for (Eigen::Index v = 0; v < back.rows(); ++v)
      if (m.mask.labels[static_cast<std::size_t>(v)] != mask_label)
        worst = std::max(worst, (back.row(v) - m.reference.V.row(v)).norm());
    return worst;
  };
  EXPECT_LT(parts_residual(model::Alignment::face_parts), 1e-9);
  EXPECT_GT(parts_residual(model::Alignment::every_vertex), 0.1);
  for (const auto a : {model::Alignment::every_vertex, model::Alignment::face_parts})
    EXPECT_EQ(model::parse_alignment(model::to_string(a)), a);
  EXPECT_THROW(model::parse_alignment("face"), Error);
  EXPECT_THROW(model::align_to_model(m, moved.topRows(10)), Error);
  // A mask that is all facial mask leaves nothing to align on: the message says what to use instead.
  const std::vector<int> all_mask(m.mask.labels.size(), mask_label);
  const std::string e =
      test::error_of([&] { model::alignment_weights(m.reference, all_mask, model::Alignment::face_parts); });
  EXPECT_NE(e.find("no vertex outside the facial mask (`--align every-vertex`"), std::string::npos) << e;
}

TEST(GeometricError, MatchesAHandComputedValue) {
  const Squares s = squares();
  // Each part scaled about its centre by (1 + e_d): Kabsch cannot undo a scale, so every vertex is off by
  // e_d times its radius.
  const std::array<double, 5> e = {0.1, 0.2, 0.05, 0.0, 0.1};
  mesh::Vertices pred = s.mesh.V;
  for (int v = 0; v < 24; ++v) {
    const int d = s.mask.labels[v];
    const Eigen::RowVector3d c(20.0 * d, 0, 0);
    pred.row(v) = c + (1.0 + e[d]) * (s.mesh.V.row(v) - c);
  }
  const auto g = model::geometric_error(pred, s.mesh.V, s.mask);
  // Part means: e_d * r_d; the mask's two squares have radii 5 and 10.
  const std::array<double, 5> part = {0.1 * 1, 0.2 * 2, 0.05 * 3, 0.0, 0.1 * 7.5};
  for (int d = 0; d < 5; ++d) EXPECT_NEAR(g.per_part[d], part[d], 1e-9) << d;
  const double d_part = (0.1 + 0.4 + 0.15 + 0.0 + 0.75) / 5.0;
  const double d_all = (4 * 0.1 + 4 * 0.4 + 4 * 0.15 + 0 + 8 * 0.75) / 24.0;
  EXPECT_NEAR(g.part, d_part, 1e-9);
  EXPECT_NEAR(g.all, d_all, 1e-9);
  EXPECT_NEAR(g.dge, 0.5 * (d_part + d_all), 1e-9);
}

TEST(GeometricError, InvariantToARigidMotionOfThePrediction) {
  const Squares s = squares();
  mesh::Vertices pred = s.mesh.V;
  for (int v = 0; v < 24; ++v)
    pred.row(v) += Eigen::RowVector3d(0.1 * (v % 3), -0.2 * (v % 5), 0.3 * (v % 2));
  const auto g0 = model::geometric_error(pred, s.mesh.V, s.mask);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const mesh::Vertices moved = (pred * R.transpose()).rowwise() + Eigen::RowVector3d(30, -4, 12);
  const auto g1 = model::geometric_error(moved, s.mesh.V, s.mask);
  EXPECT_GT(g0.dge, 0.05);
  EXPECT_NEAR(g0.dge, g1.dge, 1e-10);
  for (int d = 0; d < 5; ++d) EXPECT_NEAR(g0.per_part[d], g1.per_part[d], 1e-10);
  EXPECT_NEAR(model::geometric_error(s.mesh.V, s.mesh.V, s.mask).dge, 0.0, 1e-12);
}

// A strip 40 mm by 8 mm, five parts of 8 mm side by side along x, meshed with columns at `xs` and rows
// every mm (two triangles per cell).
Squares strip(const std::vector<double>& xs) {
  Squares s;
  const int nx = static_cast<int>(xs.size()), ny = 9;
  s.mesh.V.resize(nx * ny, 3);
  std::vector<int> labels;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      s.mesh.V.row(j * nx + i) << xs[static_cast<std::size_t>(i)], j, 0;
      labels.push_back(std::min(4, static_cast<int>(xs[static_cast<std::size_t>(i)] / 8.0)));
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i;
      s.mesh.F.push_back({a, a + 1, a + nx + 1});
      s.mesh.F.push_back({a, a + nx + 1, a + nx});
    }
  s.mask = parts::make_mask(labels, s.mesh.F, "strip");
  return s;
}

// The same surfaces on two meshings, one uniform, one four times denser in each part's first half: the
// area-weighted D_GE is the same to the discretisation, the per-vertex one follows where the mesh is dense.
TEST(GeometricError, AreaWeightsMakeTheErrorIndependentOfTheMeshing) {
  std::vector<double> uniform, graded;
  for (int k = 0; k <= 40; ++k) uniform.push_back(k);
  for (int part = 0; part < 5; ++part) {
    for (int k = 0; k < 16; ++k) graded.push_back(8.0 * part + 0.25 * k);  // 0.25 mm up to the middle
    for (int k = 0; k < 4; ++k) graded.push_back(8.0 * part + 4.0 + k);    // then 1 mm
  }
  graded.push_back(40);
  std::array<model::GeometricError, 2> area, vertex;
  for (int m = 0; m < 2; ++m) {
    const Squares s = strip(m == 0 ? uniform : graded);
    // A bend no rigid motion undoes: z = 0.02 (x - the part's start)^2, steeper in each part's second half.
    mesh::Vertices pred = s.mesh.V;
    for (Eigen::Index v = 0; v < pred.rows(); ++v) {
      const double xl = pred(v, 0) - 8.0 * s.mask.labels[static_cast<std::size_t>(v)];
      pred(v, 2) = 0.02 * xl * xl;
    }
    area[m] = model::geometric_error(pred, s.mesh.V, s.mask,
                                     model::error_weights(s.mesh, model::ErrorWeighting::area));
    vertex[m] = model::geometric_error(pred, s.mesh.V, s.mask);
    EXPECT_EQ(model::error_weights(s.mesh, model::ErrorWeighting::vertex).size(), 0);
  }
  std::printf("D_GE uniform / graded meshing: area %.4f / %.4f mm, vertex %.4f / %.4f mm\n", area[0].dge,
              area[1].dge, vertex[0].dge, vertex[1].dge);
  EXPECT_GT(area[0].dge, 0.05);
  EXPECT_NEAR(area[1].dge, area[0].dge, 0.03 * area[0].dge);
  EXPECT_GT(std::abs(vertex[1].dge - vertex[0].dge), 0.15 * vertex[0].dge);
  // Uniform weights are the per-vertex means.
  const Squares u = strip(uniform);
  mesh::Vertices pred = u.mesh.V;
  pred.col(2) = 0.01 * pred.col(0).array().square().matrix();
  const auto plain = model::geometric_error(pred, u.mesh.V, u.mask);
  const auto ones =
      model::geometric_error(pred, u.mesh.V, u.mask, Eigen::VectorXd::Constant(pred.rows(), 2.5));
  EXPECT_NEAR(plain.dge, ones.dge, 1e-12);
  EXPECT_THROW(model::geometric_error(pred, u.mesh.V, u.mask, Eigen::VectorXd::Ones(3)), partface::Error);
}

class IctModelFile : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* data = test::ict_dataset(12, 3);
    if (!data) GTEST_SKIP() << "ICT data not found";
    model::CohortFaces faces{"ict", data->train_raw, data->validation_raw, {}, {}};
    const auto mask0 =
        parts::read_mask(test::source_dir() / "scans/ict/mask.json", mesh::Mesh{data->train_raw[0], data->F});
    build::BuildOptions opt;
    opt.selection.threshold_mm = 2.5;  // a few steps are enough here
    built_ = build::build_part_model(faces, data->F, mask0, opt);
  }
  build::BuildResult built_;
};

TEST_F(IctModelFile, RoundTripReproducesEveryArrayExactly) {
  TempDir tmp;
  model::save_part_model(tmp / "m.h5", built_.file);
  const auto back = model::load_part_model(tmp / "m.h5");
  const auto& a = built_.file.model;
  const auto& b = back.model;
  EXPECT_EQ(b.cohort, "ict");
  EXPECT_EQ(b.reference.V, a.reference.V);
  EXPECT_EQ(b.reference.F, a.reference.F);
  EXPECT_EQ(b.mask.labels, a.mask.labels);
  EXPECT_EQ(b.selected, a.selected);
  EXPECT_EQ(b.train_count, 12);
  for (int d = 0; d < parts::kNumParts; ++d) {
    EXPECT_EQ(b.parts[d].mean, a.parts[d].mean);
    EXPECT_EQ(b.parts[d].basis, a.parts[d].basis);
    EXPECT_EQ(b.parts[d].variance, a.parts[d].variance);
    EXPECT_EQ(b.parts[d].domain, a.parts[d].domain);
    EXPECT_EQ(b.parts[d].weights, a.parts[d].weights);
    EXPECT_EQ(b.scores[d], a.scores[d]);
    // The default build's part PCAs are area-weighted: one weight per domain vertex, averaging 1.
    ASSERT_EQ(a.parts[d].weights.size(), static_cast<Eigen::Index>(a.parts[d].domain.size()));
    EXPECT_NEAR(a.parts[d].weights.mean(), 1.0, 1e-12);
  }
  EXPECT_EQ(model::pca_weighting(b), model::ErrorWeighting::area);
  // Such a file says format version 2 (a reader that ignored the weights would project wrongly); the same
  // model with Euclidean part PCAs is a version-1 file without them, as every file before them.
  EXPECT_EQ(io::h5::File::open_read((tmp / "m.h5").string()).read_int("/partface/formatVersion"), 2);
  {
    auto plain = built_.file;
    for (auto& P : plain.model.parts) P.weights.resize(0);
    model::save_part_model(tmp / "plain.h5", plain);
    const auto f = io::h5::File::open_read((tmp / "plain.h5").string());
    EXPECT_EQ(f.read_int("/partface/formatVersion"), 1);
    EXPECT_FALSE(f.exists("/parts/nose/partface/vertexWeights"));
    EXPECT_EQ(model::pca_weighting(model::load_part_model(tmp / "plain.h5").model),
              model::ErrorWeighting::vertex);
  }
  // Loaded with the selected eigenvectors only: each part's first k columns, variances and score rows.
  const auto selected = model::load_part_model(tmp / "m.h5", model::Components::selected);
  for (int d = 0; d < parts::kNumParts; ++d) {
    const int k = a.selected[d];
    const auto& s = selected.model.parts[d];
    EXPECT_EQ(s.basis, a.parts[d].basis.leftCols(k)) << "part " << d;
    EXPECT_EQ(s.variance, a.parts[d].variance.head(k));
    EXPECT_EQ(s.mean, a.parts[d].mean);
    EXPECT_EQ(selected.model.scores[d], a.scores[d].topRows(k));
    EXPECT_EQ(selected.model.selected[d], k);
  }
  EXPECT_LT(selected.model.parts[4].num_components(), a.parts[4].num_components());
  ASSERT_EQ(back.selection.steps.size(), built_.file.selection.steps.size());
  EXPECT_GT(back.selection.steps.size(), 1u);
  EXPECT_EQ(back.selection.steps.back().error, built_.file.selection.steps.back().error);
  EXPECT_EQ(back.selection.steps.back().counts, built_.file.selection.steps.back().counts);
  EXPECT_EQ(back.selection.stop_reason, built_.file.selection.stop_reason);
  EXPECT_EQ(back.blend.max_iterations, 6);
  EXPECT_EQ(back.blend.tolerance, 0.01);
  // The error weighting: area (the build's default) is stored; vertex, the paper's, is a file without the
  // attribute (as every file before it), and reads back as vertex.
  EXPECT_EQ(a.error_weighting, model::ErrorWeighting::area);
  EXPECT_EQ(b.error_weighting, model::ErrorWeighting::area);
  {
    auto paper = built_.file;
    paper.model.error_weighting = model::ErrorWeighting::vertex;
    model::save_part_model(tmp / "vertex.h5", paper);
    EXPECT_FALSE(io::h5::File::open_read((tmp / "vertex.h5").string())
                     .has_attr("/partface/selection", "errorWeighting"));
    EXPECT_EQ(model::load_part_model(tmp / "vertex.h5").model.error_weighting, model::ErrorWeighting::vertex);
  }
  // The alignment the same way: face parts (the area weighting's) is stored; every vertex alike, the paper's,
  // is a file without the attribute and reads back as every vertex.
  EXPECT_EQ(a.alignment, model::Alignment::face_parts);
  EXPECT_EQ(b.alignment, model::Alignment::face_parts);
  {
    auto paper = built_.file;
    paper.model.alignment = model::Alignment::every_vertex;
    model::save_part_model(tmp / "every.h5", paper);
    EXPECT_FALSE(
        io::h5::File::open_read((tmp / "every.h5").string()).has_attr("/partface/selection", "alignment"));
    EXPECT_EQ(model::load_part_model(tmp / "every.h5").model.alignment, model::Alignment::every_vertex);
  }
  // The statismo layout other tools read.
  const auto f = io::h5::File::open_read((tmp / "m.h5").string());
  EXPECT_EQ(f.read_string_attr("/partface/selection", "errorWeighting"), "area");
  EXPECT_EQ(f.read_int("/version/majorVersion"), 0);
  EXPECT_EQ(f.read_int("/version/minorVersion"), 9);
  EXPECT_EQ(f.read_matrix("/parts/nose/representer/points").rows(), 3);
  EXPECT_EQ(f.read_int_matrix("/parts/nose/representer/cells").rows(), 3);
  EXPECT_EQ(f.read_string_attr("/parts/nose/representer", "datasetType"), "POLYGON_MESH");
  EXPECT_EQ(f.read_scalar("/parts/mask/model/noiseVariance"), 0.0);
  EXPECT_NE(f.read_string_attr("/parts/eyes/modelinfo", "basis-scaling").find("orthonormal"),
            std::string::npos);
}

TEST_F(IctModelFile, TruncatedCorruptOrForeignFilesAreRefused) {
  TempDir tmp;
  model::save_part_model(tmp / "m.h5", built_.file);
  const std::string bytes = test::read_text(tmp / "m.h5");
  auto error_of = [](const std::filesystem::path& p) {
    try {
      model::load_part_model(p);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  // A word this version does not know (the stored word patched in place, after `after`: same length).
  const auto unknown_word = [&](const std::string& after, const std::string& word, const std::string& other,
                                const std::string& file, const std::string& message) {
    std::string patched = bytes;
    const auto value = patched.find(word, patched.find(after));
    ASSERT_NE(value, std::string::npos) << word;
    patched.replace(value, word.size(), other);
    test::write_text(tmp / file, patched);
    const std::string e = error_of(tmp / file);
    EXPECT_NE(e.find(file), std::string::npos) << e;
    EXPECT_NE(e.find(message), std::string::npos) << e;
  };
  unknown_word("errorWeighting", "area", "dune", "weighting.h5", "unknown error weighting 'dune'");
  unknown_word("alignment", "face-parts", "face-poses", "alignment.h5", "unknown alignment 'face-poses'");
  test::write_text(tmp / "trunc.h5", bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(error_of(tmp / "trunc.h5").find("trunc.h5"), std::string::npos);
  EXPECT_FALSE(error_of(tmp / "trunc.h5").empty());
  test::write_text(tmp / "junk.h5", "this is not HDF5 at all, just text pretending to be a model");
  EXPECT_NE(error_of(tmp / "junk.h5").find("not an HDF5 file"), std::string::npos);
  EXPECT_NE(error_of(tmp / "none.h5").find("file not found"), std::string::npos);
  {
    auto f = io::h5::File::create((tmp / "other.h5").string());
    f.create_group("/model");
    f.write_vector("/model/mean", Eigen::VectorXd::Zero(3));
  }
  EXPECT_NE(error_of(tmp / "other.h5").find("not a PartFace model file"), std::string::npos);
  // Another version of our own format.
  {
    auto f = io::h5::File::create((tmp / "v3.h5").string());
    f.create_group("/partface");
    f.write_string_attr("/partface", "format", "partface-model");
    f.write_int("/partface/formatVersion", model::kModelFormatVersion + 1);
  }
  EXPECT_NE(error_of(tmp / "v3.h5").find("unsupported model file version 3"), std::string::npos);
  // The file lists the selected counts twice (each part's, and the selection's); the model keeps them once,
  // so a file whose two lists disagree is refused, naming the part.
  {
    std::filesystem::copy_file(tmp / "m.h5", tmp / "counts.h5");
    const hid_t f = H5Fopen((tmp / "counts.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t d = H5Dopen2(f, "/partface/selection/counts", H5P_DEFAULT);
    ASSERT_GE(d, 0);
    std::vector<int> counts(built_.file.model.selected.begin(), built_.file.model.selected.end());
    counts[1] += 1;
    ASSERT_GE(H5Dwrite(d, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts.data()), 0);
    H5Dclose(d);
    H5Fclose(f);
    const std::string e = error_of(tmp / "counts.h5");
    EXPECT_NE(e.find("counts.h5: selection counts disagree with part nose's selected count"),
              std::string::npos)
        << e;
  }
  // A NaN in a part's basis is named with the file and the part when the model is read, not as a
  // non-finite blend later.
  {
    auto damaged = built_.file;
    damaged.model.parts[1].basis(7, 0) = std::numeric_limits<double>::quiet_NaN();
    model::save_part_model(tmp / "nan.h5", damaged);
  }
  const std::string nan_msg = error_of(tmp / "nan.h5");
  EXPECT_NE(nan_msg.find("nan.h5: /parts/nose: the mean, basis or variance holds a NaN"), std::string::npos)
      << nan_msg;
  // The part PCAs' vertex weights: a zero, a wrong count, weights on some parts only, and weights in a
  // version-1 file (whose readers would ignore them) are refused, naming the file and the part.
  const auto damaged_weights = [&](const std::string& file, auto&& damage, const std::string& message) {
    auto damaged = built_.file;
    damage(damaged.model);
    model::save_part_model(tmp / file, damaged);
    const std::string e = error_of(tmp / file);
    EXPECT_NE(e.find(file + ": " + message), std::string::npos) << e;
  };
  damaged_weights(
      "zero.h5", [](model::PartModel& m) { m.parts[2].weights(4) = 0; },
      "/parts/mouth: a vertex weight is not a finite number above 0");
  damaged_weights(
      "count.h5", [](model::PartModel& m) { m.parts[3].weights.conservativeResize(5); },
      "/parts/ears: 5 vertex weights for a domain of");
  damaged_weights(
      "some.h5", [](model::PartModel& m) { m.parts[1].weights.resize(0); },
      "/parts/nose: vertex weights on some parts only");
  {
    std::filesystem::copy_file(tmp / "m.h5", tmp / "old.h5");
    const hid_t f = H5Fopen((tmp / "old.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t d = H5Dopen2(f, "/partface/formatVersion", H5P_DEFAULT);
    const int one = 1;
    ASSERT_GE(H5Dwrite(d, H5T_NATIVE_INT, H5S_ALL, H5S_ALL, H5P_DEFAULT, &one), 0);
    H5Dclose(d);
    H5Fclose(f);
    const std::string e = error_of(tmp / "old.h5");
    EXPECT_NE(e.find("old.h5: /parts/eyes: vertex weights in a version 1 file"), std::string::npos) << e;
  }
  // A failed save (its folder cannot be made: a file holds the name) leaves nothing behind.
  test::write_text(tmp / "plain", "a file, not a folder");
  EXPECT_THROW(model::save_part_model(tmp / "plain" / "m.h5", built_.file), Error);
  EXPECT_EQ(test::read_text(tmp / "plain"), "a file, not a folder");
}

// export-statismo writes a part as statismo itself writes a model: root layout, float32 arrays, string
// datasets for the model info, only the selected components; read back, the file gives the part's own
// instances to float precision.
TEST_F(IctModelFile, StatismoExportIsARootLayoutFileOfTheSelectedComponents) {
  TempDir tmp;
  const auto& m = built_.file.model;
  int exported = 0;
  for (int d = 0; d < parts::kNumParts; ++d) {
    SCOPED_TRACE(parts::part_names()[d]);
    const auto file = tmp / (parts::part_names()[d] + ".h5");
    const int k = m.selected[d];
    if (k == 0) {
      EXPECT_NE(
          test::error_of([&] { model::export_statismo(built_.file, d, file); }).find("no selected component"),
          std::string::npos);
      EXPECT_FALSE(std::filesystem::exists(file));
      continue;
    }
    model::export_statismo(built_.file, d, file);
    ++exported;
    const auto& P = m.parts[d];
    const auto n = static_cast<Eigen::Index>(P.domain.size());
    const auto f = io::h5::File::open_read(file.string());
    EXPECT_FALSE(f.exists("/parts")) << "root layout, not PartFace's";
    EXPECT_FALSE(f.exists("/partface"));
    EXPECT_EQ(f.read_int("/version/majorVersion"), 0);
    EXPECT_EQ(f.read_int("/version/minorVersion"), 9);
    for (const char* ds : {"/model/mean", "/model/pcaBasis", "/model/pcaVariance", "/model/noiseVariance",
                           "/representer/points"})
      EXPECT_EQ(f.stored_type(ds), "float32") << ds;
    EXPECT_EQ(f.stored_type("/representer/cells"), "uint32");
    EXPECT_EQ(f.stored_type("/modelinfo/build-time"), "string");
    EXPECT_EQ(f.read_string_attr("/representer", "datasetType"), "POLYGON_MESH");
    EXPECT_FALSE(f.read_string("/modelinfo/build-time").empty());
    EXPECT_NE(f.read_string("/modelinfo/modelBuilder-0/builderName").find("partface"), std::string::npos);
    const Eigen::VectorXd mean = f.read_vector("/model/mean");
    const Eigen::MatrixXd U = f.read_matrix("/model/pcaBasis");
    const Eigen::VectorXd var = f.read_vector("/model/pcaVariance");
    ASSERT_EQ(mean.size(), 3 * n);
    ASSERT_EQ(U.rows(), 3 * n);
    ASSERT_EQ(U.cols(), k);  // only the selected components
    ASSERT_EQ(var.size(), k);
    const Eigen::MatrixXd pts = f.read_matrix("/representer/points");
    ASSERT_EQ(pts.rows(), 3);
    ASSERT_EQ(pts.cols(), n);
    EXPECT_LT((pts.transpose() - mesh::gather(m.reference.V, P.domain)).cwiseAbs().maxCoeff(), 1e-3);
    const auto cells = f.read_int_matrix("/representer/cells");
    ASSERT_EQ(cells.rows(), 3);
    EXPECT_GT(cells.cols(), n / 2);  // a surface patch: about 2 triangles per vertex, fewer at its border
    EXPECT_LT(cells.maxCoeff(), n);
    // statismo's basis is orthonormal (the part's own is, in the area inner product, not in this one), and
    // its Gaussian is the part's: the same covariance U diag(var) U^T, to float precision (mm^2).
    EXPECT_LT((U.transpose() * U - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-5);
    const Eigen::MatrixXd Pk = P.basis.leftCols(k);
    EXPECT_GT((Pk.transpose() * Pk - Eigen::MatrixXd::Identity(k, k)).cwiseAbs().maxCoeff(), 1e-3);
    const Eigen::MatrixXd probe = Eigen::MatrixXd::Random(3 * n, 3);
    const Eigen::MatrixXd ours = Pk * (P.variance.head(k).asDiagonal() * (Pk.transpose() * probe));
    const Eigen::MatrixXd theirs = U * (var.asDiagonal() * (U.transpose() * probe));
    EXPECT_LT((ours - theirs).cwiseAbs().maxCoeff(), 1e-4 * ours.cwiseAbs().maxCoeff());
    // Each train face from its exported weights is the part's reconstruction of it (mm).
    const Eigen::MatrixXd scores = f.read_matrix("/modelinfo/scores");
    ASSERT_EQ(scores.rows(), k);
    for (Eigen::Index i = 0; i < scores.cols(); ++i) {
      const Eigen::VectorXd mine = P.mean + Pk * m.scores[d].col(i).head(k);
      EXPECT_LT((mean + U * scores.col(i) - mine).cwiseAbs().maxCoeff(), 1e-3) << i;
      EXPECT_GT((mine - P.mean).cwiseAbs().maxCoeff(), 0.1);  // the weights moved the part
    }
  }
  EXPECT_GE(exported, 1);
}
