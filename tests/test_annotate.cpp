// annotate: the landmark rules and the mask growth on the ICT template reproduce the committed files.
#include <gtest/gtest.h>

#include "partface/annotate/annotation_session.hpp"
#include "partface/annotate/from_files.hpp"
#include "partface/annotate/grow_mask.hpp"
#include "partface/annotate/ict_rules.hpp"
#include "partface/annotate/transfer.hpp"
#include "partface/data/ict.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/parts/mask.hpp"
#include "support/test_support.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <sstream>

using namespace partface;
namespace fs = std::filesystem;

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

// ---- your own template: labels and points from files (synthetic surface, no ICT data) ----
namespace {

std::string labels_csv(const std::vector<int>& labels) {
  std::string out = "vertex,part\n";
  for (std::size_t v = 0; v < labels.size(); ++v)
    out += std::to_string(v) + "," + parts::part_names()[labels[v]] + "\n";
  return out;
}

std::string colored_ply(const mesh::Mesh& m, const std::vector<int>& labels) {
  std::ostringstream o;
  o << "ply\nformat ascii 1.0\nelement vertex " << m.num_vertices()
    << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar "
       "green\nproperty uchar blue\nelement face "
    << m.F.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
  for (int v = 0; v < m.num_vertices(); ++v) {
    const auto& c = annotate::label_palette()[static_cast<std::size_t>(labels[static_cast<std::size_t>(v)])];
    o << m.V(v, 0) << " " << m.V(v, 1) << " " << m.V(v, 2) << " " << c[0] + (v % 3) << " " << c[1] << " "
      << std::max(0, c[2] - (v % 5)) << "\n";  // small deviations, as colour rounding makes them
  }
  for (const auto& f : m.F) {
    o << f.size();
    for (int i : f) o << " " << i;
    o << "\n";
  }
  return o.str();
}

std::string grouped_obj(const mesh::Mesh& m, const std::vector<int>& labels) {
  std::ostringstream o;
  for (int v = 0; v < m.num_vertices(); ++v)
    o << "v " << m.V(v, 0) << " " << m.V(v, 1) << " " << m.V(v, 2) << "\n";
  // A face belongs to a part when all its corners do, else to the mask.
  for (int g = 0; g < parts::kNumParts; ++g) {
    o << "g " << parts::part_names()[g] << "\n";
    for (const auto& f : m.F) {
      int d = labels[static_cast<std::size_t>(f[0])];
      for (int i : f)
        if (labels[static_cast<std::size_t>(i)] != d) d = static_cast<int>(parts::Part::mask);
      if (d != g) continue;
      o << "f";
      for (int i : f) o << " " << i + 1;
      o << "\n";
    }
  }
  return o.str();
}

}  // namespace

TEST(LabelFiles, CsvPlyAndObjGiveBackTheLabels) {
  const auto& s = test::synthetic_faces();
  test::TempDir tmp;
  test::write_text(tmp / "l.csv", labels_csv(s.mask.labels));
  test::write_text(tmp / "l.ply", colored_ply(s.reference, s.mask.labels));
  test::write_text(tmp / "l.obj", grouped_obj(s.reference, s.mask.labels));
  for (const char* f : {"l.csv", "l.ply", "l.obj"}) {
    const auto labels = annotate::read_part_labels(tmp / f, s.reference);
    EXPECT_EQ(labels, s.mask.labels) << f;
    // Rings, blend region and fixed zone follow from the labels as for the committed masks.
    const auto mask = parts::make_mask(labels, s.reference.F, f);
    EXPECT_EQ(mask.zones.fixed_zone, s.mask.zones.fixed_zone) << f;
    EXPECT_TRUE(annotate::part_piece_warnings(mask, s.reference).empty()) << f;
  }
}

TEST(LabelFiles, EachProblemIsOneClearError) {
  const auto& s = test::synthetic_faces();
  test::TempDir tmp;
  const std::string good = labels_csv(s.mask.labels);
  const auto err = [&](const std::string& name, const std::string& text) {
    test::write_text(tmp / name, text);
    return test::error_of([&] { annotate::read_part_labels(tmp / name, s.reference); });
  };
  // An unlabelled vertex: drop the row of vertex 100.
  std::string dropped = good;
  const auto at = dropped.find("\n100,");
  dropped.erase(at, dropped.find('\n', at + 1) - at);
  EXPECT_NE(err("a.csv", dropped).find("vertex 100 has no part (1 unlabelled vertices)"), std::string::npos);
  EXPECT_NE(err("b.csv", good + "7,nose\n").find("vertex 7 is labelled twice"), std::string::npos);
  std::string chin = good;
  chin.replace(chin.find(",mask\n"), 6, ",chin\n");
  EXPECT_NE(err("c.csv", chin).find("unknown part 'chin' (parts: eyes, nose, mouth, ears, mask)"),
            std::string::npos);
  std::string no_nose = labels_csv([&] {
    auto l = s.mask.labels;
    for (auto& x : l)
      if (x == static_cast<int>(parts::Part::nose)) x = static_cast<int>(parts::Part::mask);
    return l;
  }());
  EXPECT_NE(err("d.csv", no_nose).find("part 'nose' has no vertex"), std::string::npos);
  EXPECT_NE(err("e.csv", "index,label\n").find("the header must be 'vertex,part'"), std::string::npos);
  EXPECT_NE(err("f.csv", "vertex,part\n99999,nose\n").find("out of range"), std::string::npos);
  // A colour off the palette, named with its vertex.
  std::string ply = colored_ply(s.reference, s.mask.labels);
  const std::string first = ply.substr(ply.find("end_header\n") + 11);
  const std::string line0 = first.substr(0, first.find('\n'));
  std::string bad_line =
      line0.substr(0, line0.rfind(' ', line0.rfind(' ', line0.rfind(' ') - 1) - 1)) + " 10 20 30";
  ply.replace(ply.find(line0), line0.size(), bad_line);
  EXPECT_NE(err("g.ply", ply).find("vertex 0 has colour (10, 20, 30), not a part of the palette"),
            std::string::npos)
      << err("g.ply", ply);
  EXPECT_NE(err("h.txt", good).find("unknown label file type '.txt'"), std::string::npos);
  // Every message starts with the file.
  EXPECT_EQ(err("a.csv", dropped).rfind((tmp / "a.csv").string() + ": ", 0), 0u);
}

TEST(LabelFiles, APartInMorePiecesThanExpectedIsWarned) {
  const auto& s = test::synthetic_faces();
  auto labels = s.mask.labels;
  // Cut the nose block in two with a column of mask.
  constexpr int nx = 61;
  for (int j = 16; j <= 25; ++j)
    labels[static_cast<std::size_t>(j * nx + 30)] = static_cast<int>(parts::Part::mask);
  const auto mask = parts::make_mask(labels, s.reference.F, "cut");
  const auto w = annotate::part_piece_warnings(mask, s.reference);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0], "part 'nose' falls into 2 pieces (expected 1)");
}

TEST(PointFiles, PointsSnapToTheirVerticesAndProblemsAreNamed) {
  const auto& s = test::synthetic_faces();
  test::TempDir tmp;
  // Every landmark 0.3 mm off its vertex, in cm (scale 10 brings them to the mesh's mm).
  std::ostringstream csv;
  csv.precision(17);
  csv << "name,x,y,z\n";
  for (const auto& l : s.landmarks.items) {
    const Eigen::RowVector3d p = s.reference.V.row(l.vertices[0]) + Eigen::RowVector3d(0, 0, 0.3);
    csv << l.name << "," << p(0) / 10 << "," << p(1) / 10 << "," << p(2) / 10 << "\n";
  }
  test::write_text(tmp / "p.csv", csv.str());
  const auto snapped = annotate::landmarks_from_points(tmp / "p.csv", s.reference, 1.0, 10.0);
  ASSERT_EQ(snapped.landmarks.items.size(), s.landmarks.items.size());
  for (std::size_t i = 0; i < snapped.landmarks.items.size(); ++i) {
    const auto& got = snapped.landmarks.items[i];
    EXPECT_EQ(got.vertices, s.landmarks.at(got.name).vertices) << got.name;
    EXPECT_NEAR(snapped.snap_mm[i], 0.3, 1e-9) << got.name;
  }
  EXPECT_EQ(snapped.landmarks.vertex_count, s.reference.num_vertices());
  // The measurements are the template's.
  EXPECT_TRUE(measure::measure_all(s.reference.V, snapped.landmarks)
                  .isApprox(measure::measure_all(s.reference.V, s.landmarks)));
  const auto err = [&](const std::string& text, double tol = 1.0) {
    test::write_text(tmp / "q.csv", text);
    return test::error_of([&] { annotate::landmarks_from_points(tmp / "q.csv", s.reference, tol, 10.0); });
  };
  std::string text = csv.str();
  // Missing al_r and al_l: named with the measurements that need them.
  std::string no_al;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("al_", 0) != 0) no_al += line + "\n";
  const std::string m = err(no_al);
  EXPECT_NE(m.find("missing landmarks: al_r (needed by"), std::string::npos) << m;
  EXPECT_NE(m.find(" NB"), std::string::npos) << m;
  EXPECT_NE(m.find("; al_l (needed by"), std::string::npos) << m;
  EXPECT_NE(err(text, 0.1).find("is 0.30 mm from the nearest vertex (tolerance 0.10 mm)"), std::string::npos);
  EXPECT_NE(err(text + "chin,0,0,0\n").find("unknown landmark 'chin'"), std::string::npos);
  EXPECT_NE(err(text + "sn,0,0,0\n").find("landmark 'sn' is given twice"), std::string::npos);
  EXPECT_NE(err("name,x,y\n").find("the header must be 'name,x,y,z'"), std::string::npos);
  EXPECT_NE(err("name,x,y,z\nsn,1,two,3\n").find("coordinate 'two' is not a number"), std::string::npos);
}

// ---- another topology: remeshing and transfer ----
namespace {

// The synthetic surface's height (tests/support synthetic_faces: a dome and a nose bump), for resampling it.
double synthetic_height(double x, double y) {
  return 40.0 * std::exp(-(x * x + y * y) / (2 * 45.0 * 45.0)) +
         12.0 * std::exp(-(x * x + (y + 2) * (y + 2)) / (2 * 6.0 * 6.0));
}

}  // namespace

TEST(Surface, RemeshingKeepsTheSurfaceAndItsBorder) {
  const auto& s = test::synthetic_faces();
  const mesh::Mesh r = mesh::isotropic_remesh(s.reference, 3.0);
  EXPECT_NE(r.num_vertices(), s.reference.num_vertices());
  const mesh::Triangles tri = mesh::triangulate(s.reference.F, s.reference.V);
  const auto at = mesh::closest_surface_points(s.reference.V, tri, r.V);
  double worst = 0;
  for (const auto& p : at) worst = std::max(worst, p.distance);
  EXPECT_LT(worst, 1e-6) << "remeshed vertices lie on the input surface";
  // The border is kept: the bounding box in x and y is the input's, and every input border vertex is a
  // vertex.
  EXPECT_NEAR(r.V.col(0).minCoeff(), s.reference.V.col(0).minCoeff(), 1e-9);
  EXPECT_NEAR(r.V.col(1).maxCoeff(), s.reference.V.col(1).maxCoeff(), 1e-9);
  for (const auto& loop : mesh::boundary_loops(s.reference.F, s.reference.num_vertices()))
    for (int v : loop) {
      const double d = (r.V.rowwise() - s.reference.V.row(v)).rowwise().norm().minCoeff();
      ASSERT_LT(d, 1e-9) << "border vertex " << v << " lost";
    }
  // Edges about the target length.
  double sum = 0;
  int n = 0;
  for (const auto& f : r.F)
    for (std::size_t k = 0; k < f.size(); ++k, ++n)
      sum += (r.V.row(f[k]) - r.V.row(f[(k + 1) % f.size()])).norm();
  EXPECT_GT(sum / n,
            0.7 * 3.0);  // CGAL keeps edges within [4/5, 4/3] of the target; the held border keeps 2 mm
  EXPECT_LT(sum / n, 4.0 / 3.0 * 3.0);
  // Interpolation at surface points reproduces a linear field exactly (here: the coordinates themselves).
  const Eigen::MatrixXd back = mesh::interpolate(tri, s.reference.V, at);
  EXPECT_LT((back - r.V).cwiseAbs().maxCoeff(), 1e-6);
}

// The known answer: the same surface sampled on another grid (triangles, 1.5 mm, shifted), then scaled by
// 1.2, turned by 6 degrees and moved. The transfer finds the motion, gives every vertex away from a part
// border the part of the annotated surface at its place, and puts every landmark back where it was.
TEST(Transfer, AMovedResampledSurfaceGetsTheLabelsAndLandmarksAtTheirPlaces) {
  const auto& s = test::synthetic_faces();
  mesh::Mesh b = test::triangle_grid(78, 57, 1.5);
  for (Eigen::Index v = 0; v < b.V.rows(); ++v) {
    const double x = b.V(v, 0) + 0.37, y = b.V(v, 1) - 42.75 + 0.21;  // inside the annotated grid
    b.V.row(v) << x, y, synthetic_height(x, y);
  }
  // Onto the annotated surface itself (its flat triangles), so that the answer is exact.
  const mesh::Triangles a_tri = mesh::triangulate(s.reference.F, s.reference.V);
  b.V = mesh::interpolate(a_tri, s.reference.V, mesh::closest_surface_points(s.reference.V, a_tri, b.V));
  const mesh::Vertices original = b.V;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(6.0 * M_PI / 180, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  b.V = ((1.2 * original * R.transpose()).rowwise() + Eigen::RowVector3d(30, -12, 7)).eval();
  const auto r = annotate::transfer_annotations(s.reference, s.mask.labels, s.landmarks, b);
  EXPECT_NEAR(r.scale, 1.0 / 1.2, 1e-3);
  EXPECT_LT(r.rms_mm, 0.05);
  // Labels: the part of the annotated vertex nearest in the plane, away from part borders.
  constexpr int nx = 61;
  const auto label_at = [&](double x, double y) {
    const int i = static_cast<int>(std::lround(x / 2.0 + 30)),
              j = static_cast<int>(std::lround(y / 2.0 + 22));
    return s.mask.labels[static_cast<std::size_t>(j * nx + i)];
  };
  int checked = 0, agree = 0;
  for (Eigen::Index v = 0; v < b.V.rows(); ++v) {
    const double x = original(v, 0), y = original(v, 1);
    const int l = label_at(x, y);
    bool interior = true;  // all four neighbours 2 mm away have the same part
    for (const auto& [dx, dy] : {std::pair{2.0, 0.0}, {-2.0, 0.0}, {0.0, 2.0}, {0.0, -2.0}})
      if (std::abs(x + dx) < 60 && std::abs(y + dy) < 44) interior &= label_at(x + dx, y + dy) == l;
    if (!interior) continue;
    ++checked;
    agree += r.labels[static_cast<std::size_t>(v)] == l;
  }
  EXPECT_GT(checked, 3000);
  EXPECT_EQ(agree, checked);
  EXPECT_GT(r.mixed_share, 0.0);
  EXPECT_LT(r.mixed_share, 0.2);
  // Landmarks: on the resampled surface where they were. Its flat 1.8 mm triangles cut the annotated
  // surface's creases, most at the nose tip (0.28 mm there), so the bound is the resampling's, not zero; a
  // landmark moved to the nearest vertex instead would be off by up to a mm.
  ASSERT_EQ(r.landmarks.items.size(), s.landmarks.items.size());
  double worst = 0, mean = 0;
  for (std::size_t k = 0; k < r.landmarks.items.size(); ++k) {
    const auto& name = r.landmarks.items[k].name;
    const double d =
        (r.landmarks.position(original, name) - s.landmarks.position(s.reference.V, name)).norm();
    EXPECT_NEAR(r.landmark_mm[k], d, 1e-3 * (1 + d)) << name;  // the reported distance is that one
    worst = std::max(worst, d);
    mean += d / static_cast<double>(r.landmarks.items.size());
  }
  EXPECT_LT(worst, 0.3);
  EXPECT_LT(mean, 0.06);
  // Written and read back (format version 2 for weighted landmarks).
  test::TempDir tmp;
  measure::write_landmarks(tmp / "l.json", r.landmarks);
  const auto back = measure::read_landmarks(tmp / "l.json");
  EXPECT_NE(test::read_text(tmp / "l.json").find("\"version\": 2"), std::string::npos);
  EXPECT_TRUE(measure::measure_all(original, back).isApprox(measure::measure_all(original, r.landmarks)));
}

// The annotation window's state without a window: strokes are undo steps, mirroring paints the reflected
// vertices, and saving refuses a part with no vertex and names the landmarks still missing.
TEST(AnnotationSession, StrokesMirrorUndoAndSaveRules) {
  const auto& s = test::synthetic_faces();
  constexpr int nx = 61;
  annotate::AnnotationSession a(s.reference);  // every vertex mask
  for (int v : {0, 40 * nx + 10, 30 * nx + 5}) EXPECT_EQ(a.mirror_of(a.mirror_of(v)), v);
  EXPECT_EQ(a.mirror_of(40 * nx + 10), 40 * nx + 50);
  a.set_part(parts::Part::eyes);
  a.set_radius(3.0);
  a.set_mirror(true);
  a.begin_stroke();
  a.paint(32 * nx + 15);
  a.paint(32 * nx + 16);
  a.end_stroke();
  EXPECT_EQ(a.labels()[32 * nx + 15], static_cast<int>(parts::Part::eyes));
  EXPECT_EQ(a.labels()[32 * nx + 45], static_cast<int>(parts::Part::eyes));  // mirrored
  test::TempDir tmp;
  const std::string e = test::error_of([&] { a.save(tmp / "m.json", tmp / "l.json"); });
  EXPECT_NE(e.find("part 'nose' has no vertex yet"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(tmp / "m.json"));
  EXPECT_TRUE(a.undo());
  EXPECT_EQ(std::count(a.labels().begin(), a.labels().end(), static_cast<int>(parts::Part::eyes)), 0);
  EXPECT_FALSE(a.undo());
  EXPECT_TRUE(a.redo());
  // From the synthetic mask, every landmark but two: the mask is saved, the landmarks are named.
  measure::Landmarks partial = s.landmarks;
  partial.items.resize(partial.items.size() - 2);
  annotate::AnnotationSession b(s.reference, s.mask.labels, partial);
  EXPECT_EQ(b.missing_landmarks().size(), 2u);
  const std::string m = test::error_of([&] { b.save(tmp / "m.json", tmp / "l.json"); });
  EXPECT_NE(m.find("missing: " + s.landmarks.items[s.landmarks.items.size() - 2].name), std::string::npos)
      << m;
  EXPECT_TRUE(fs::exists(tmp / "m.json"));
  EXPECT_FALSE(fs::exists(tmp / "l.json"));
  b.place_landmark(b.next_landmark(), 100);
  b.place_landmark(b.next_landmark(), 101);
  EXPECT_EQ(b.next_landmark(), "");
  b.save(tmp / "m.json", tmp / "l.json");
  EXPECT_EQ(measure::read_landmarks(tmp / "l.json").items.size(), s.landmarks.items.size());
  EXPECT_TRUE(b.undo());
  EXPECT_EQ(b.landmark_vertex(s.landmarks.items.back().name), -1);
}
