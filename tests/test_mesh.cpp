// mesh: IO (OpenMesh), topology, geometry, heat-method geodesics.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include <Eigen/Geometry>

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/aligned_distance.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/heat_geodesics.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/patch_vertices.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "support/test_support.hpp"

using namespace partface;
using namespace partface::mesh;
using partface::test::TempDir;
namespace fs = std::filesystem;

namespace {

// Expects f() to throw partface::Error whose message contains every fragment.
template <typename F>
void expect_error(F f, std::initializer_list<std::string> fragments) {
  try {
    f();
    FAIL() << "expected partface::Error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    for (const auto& frag : fragments) EXPECT_NE(msg.find(frag), std::string::npos) << "message: " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  }
}

}  // namespace

TEST(MeshIo, ObjAndPlyRoundTripKeepOrderAndValues) {
  TempDir tmp;
  Mesh m = test::quad_grid(3, 2, 0.5);
  m.V(4, 2) = 0.123456789;
  for (const char* name : {"grid.obj", "grid.ply"}) {
    write_mesh(tmp / name, m);
    const Mesh r = read_mesh(tmp / name);
    ASSERT_EQ(r.num_vertices(), m.num_vertices()) << name;
    EXPECT_EQ(r.F, m.F) << name;
    EXPECT_LT((r.V - m.V).cwiseAbs().maxCoeff(), 1e-6) << name;
  }
}

TEST(MeshIo, ReadsOff) {
  TempDir tmp;
  test::write_text(tmp / "t.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  const Mesh m = read_mesh(tmp / "t.off");
  EXPECT_EQ(m.num_vertices(), 4);
  ASSERT_EQ(m.num_polygons(), 2);
  EXPECT_EQ(m.F[1], (Polygon{0, 2, 3}));
}

TEST(MeshIo, FailuresNameTheFileAndTheProblem) {
  TempDir tmp;
  expect_error([&] { read_mesh(tmp / "missing.obj"); }, {"missing.obj", "file not found"});
  test::write_text(tmp / "empty.obj", "");
  expect_error([&] { read_mesh(tmp / "empty.obj"); }, {"empty.obj", "empty file"});
  test::write_text(tmp / "nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
  expect_error([&] { read_mesh(tmp / "nan.obj"); }, {"nan.obj", "NaN or Inf", "vertex 1"});
  test::write_text(tmp / "inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n");
  expect_error([&] { read_mesh(tmp / "inf.obj"); }, {"inf.obj", "vertex 2"});
  test::write_text(tmp / "bad.obj", "v 0 zero 0\n");
  expect_error([&] { read_mesh(tmp / "bad.obj"); }, {"bad.obj", "malformed coordinate"});
  test::write_text(tmp / "comments.obj", "# nothing here\n");
  expect_error([&] { read_mesh(tmp / "comments.obj"); }, {"comments.obj", "no vertices"});
  test::write_text(tmp / "mesh.stl", "solid x\n");
  expect_error([&] { read_mesh(tmp / "mesh.stl"); }, {"mesh.stl", "unsupported mesh format"});
  expect_error([&] { read_mesh(tmp.path()); }, {"folder"});
}

// The soup reader (a cohort's scans) sees the same vertices and polygons as read_mesh on every format, in
// the file's order, and keeps what OpenMesh's connectivity would refuse, for the caller's comparison.
TEST(MeshIo, PolygonSoupIsWhatReadMeshReadsWithoutItsManifoldCheck) {
  TempDir tmp;
  Mesh m = test::quad_grid(4, 3, 0.5);
  m.V(5, 2) = 0.123456789;
  m.F[2] = {m.F[2][2], m.F[2][3], m.F[2][0], m.F[2][1]};  // a polygon not starting at its smallest index
  for (const char* name : {"grid.obj", "grid.ply"}) {
    write_mesh(tmp / name, m);
    const Mesh full = read_mesh(tmp / name), soup = read_polygon_soup(tmp / name);
    EXPECT_EQ(soup.F, full.F) << name;
    EXPECT_EQ(soup.F, m.F) << name;
    ASSERT_EQ(soup.V.rows(), full.V.rows()) << name;
    EXPECT_EQ(soup.V, full.V) << name;  // bit for bit
  }
  test::write_text(tmp / "t.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n");
  EXPECT_EQ(read_polygon_soup(tmp / "t.off").F, read_mesh(tmp / "t.off").F);
  // Three triangles on one edge: read_mesh refuses it, the soup lists all three.
  test::write_text(tmp / "fan.obj",
                   "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n");
  expect_error([&] { read_mesh(tmp / "fan.obj"); }, {"fan.obj", "non-manifold"});
  EXPECT_EQ(read_polygon_soup(tmp / "fan.obj").F, (Polygons{{0, 1, 2}, {1, 0, 3}, {0, 1, 4}}));
  // The checks before OpenMesh are read_mesh's.
  test::write_text(tmp / "nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
  expect_error([&] { read_polygon_soup(tmp / "nan.obj"); }, {"nan.obj", "NaN or Inf", "vertex 1"});
  expect_error([&] { read_polygon_soup(tmp / "missing.ply"); }, {"missing.ply", "file not found"});
  test::write_text(tmp / "far.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 7\n");
  expect_error([&] { read_polygon_soup(tmp / "far.off"); }, {"far.off", "a vertex the file does not have"});
}

// The binary PLY layout PartFace writes is read without OpenMesh (a dense cohort's load): the same vertices
// and polygons as read_mesh, and the soup path's errors (a NaN names its vertex, an index past the
// vertices); a file of that header whose body disagrees with it (truncated, a two-vertex polygon, bytes
// left over) goes to OpenMesh and gives its answer, never a crash.
TEST(MeshIo, TheOwnBinaryPlyLayoutReadsAsOpenMeshReadsIt) {
  TempDir tmp;
  const auto ply = [&](const std::string& name, const std::vector<std::array<float, 3>>& v,
                       const std::vector<std::vector<int>>& f, const std::string& extra = "") {
    std::string text = "ply\nformat binary_little_endian 1.0\ncomment made by a test\nelement vertex " +
                       std::to_string(v.size()) +
                       "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                       std::to_string(f.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const auto& p : v) text.append(reinterpret_cast<const char*>(p.data()), 12);
    for (const auto& poly : f) {
      text.push_back(static_cast<char>(poly.size()));
      text.append(reinterpret_cast<const char*>(poly.data()), 4 * poly.size());
    }
    test::write_text(tmp / name, text + extra);
    return tmp / name;
  };
  const std::vector<std::array<float, 3>> V = {
      {0, 0, 0}, {1.1f, 0, 0}, {1, 1, 0.3f}, {0, 1, 0}, {0.5f, 2, 0}};
  const auto good = ply("good.ply", V, {{0, 1, 2, 3}, {3, 2, 4}});
  const Mesh own = read_polygon_soup(good), om = read_mesh(good);
  EXPECT_EQ(own.F, om.F);
  EXPECT_EQ(own.F, (Polygons{{0, 1, 2, 3}, {3, 2, 4}}));
  EXPECT_EQ(own.V, om.V);  // bit for bit: each float widened
  EXPECT_EQ(own.V(1, 0), static_cast<double>(1.1f));
  auto nan = V;
  nan[3][1] = std::numeric_limits<float>::quiet_NaN();
  expect_error(
      [&] {
        read_polygon_soup(ply("nan.ply", nan, {{0, 1, 2}}));
      },
      {"nan.ply", "NaN or Inf", "vertex 3"});
  expect_error(
      [&] {
        read_polygon_soup(ply("far.ply", V, {{0, 1, 9}}));
      },
      {"far.ply", "a vertex the file does not have"});
  expect_error([&] { read_polygon_soup(ply("none.ply", {}, {})); }, {"none.ply"});
  // Bodies that disagree with the header: OpenMesh's answer (a mesh or one error), whatever it is.
  ply("two.ply", V, {{0, 1}, {0, 1, 2}});
  ply("extra.ply", V, {{0, 1, 2}}, "trailing");
  const std::string whole = test::read_text(ply("short.ply", V, {{0, 1, 2}, {2, 3, 4}}));
  test::write_text(tmp / "short.ply", whole.substr(0, whole.size() - 6));
  for (const char* name : {"two.ply", "extra.ply", "short.ply"}) {
    try {
      const Mesh m = read_polygon_soup(tmp / name);
      EXPECT_EQ(m.V.rows(), 5) << name;
    } catch (const partface::Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

TEST(MeshIo, FailedWriteLeavesNothingBehind) {
  TempDir tmp;
  Mesh m = test::quad_grid(2, 2);
  test::write_text(tmp / "plain", "a file, not a folder");
  expect_error([&] { write_mesh(tmp / "plain" / "x.obj", m); }, {"x.obj", "cannot be created"});
  m.F.push_back({0, 1, 99});
  expect_error([&] { write_mesh(tmp / "x.obj", m); }, {"x.obj", "out-of-range"});
  expect_error([&] { write_mesh(tmp / "x.stl", test::quad_grid(2, 2)); }, {"unsupported output format"});
  EXPECT_EQ(test::list_files(tmp.path()).size(), 1u);
}

// The rule for every output: a missing folder is created.
TEST(MeshIo, WriteCreatesAMissingFolder) {
  TempDir tmp;
  write_mesh(tmp / "new" / "sub" / "x.obj", test::quad_grid(2, 2));
  EXPECT_EQ(read_mesh(tmp / "new" / "sub" / "x.obj").num_vertices(), 9);
}

TEST(Topology, AdjacencyRingsAndComponents) {
  const Mesh m = test::quad_grid(4, 4);  // 5 x 5 vertices
  const auto adj = vertex_adjacency(m.F, m.num_vertices());
  EXPECT_EQ(adj[12].size(), 4u);  // centre vertex: 4 edge neighbours
  const auto padj = polygon_adjacency(m.F, m.num_vertices());
  EXPECT_EQ(padj[12].size(), 8u);  // plus 4 diagonals
  const auto hops = hop_distance(adj, {0});
  EXPECT_EQ(hops[24], 8);  // Manhattan distance across the grid
  EXPECT_EQ(hops[6], 2);
  const auto limited = hop_distance(adj, {0}, 2);
  EXPECT_EQ(limited[24], -1);
  EXPECT_EQ(limited[2], 2);
  std::vector<char> in(25, 0);
  for (int v : {0, 1, 5, 18, 19, 23, 24}) in[v] = 1;
  const auto comps = connected_components(adj, in);
  ASSERT_EQ(comps.size(), 2u);
  EXPECT_EQ(comps[0], (std::vector<int>{0, 1, 5}));
  EXPECT_EQ(comps[1], (std::vector<int>{18, 19, 23, 24}));
}

TEST(Topology, EdgePathDistanceRespectsAllowedSet) {
  const Mesh m = test::quad_grid(4, 1, 2.0);  // 5 x 2 vertices, spacing 2
  const auto adj = vertex_adjacency(m.F, m.num_vertices());
  const auto d = edge_path_distance(m.V, adj, {0});
  EXPECT_DOUBLE_EQ(d[4], 8.0);
  std::vector<char> allowed(10, 1);
  allowed[2] = 0;  // force a detour through the second row
  const auto d2 = edge_path_distance(m.V, adj, {0}, &allowed);
  EXPECT_DOUBLE_EQ(d2[4], 12.0);
}

TEST(Topology, BoundaryLoopsOfGridAndAnnulus) {
  EXPECT_EQ(boundary_loops(test::quad_grid(3, 3).F, 16).size(), 1u);
  EXPECT_EQ(boundary_loops(test::quad_grid(3, 3).F, 16)[0].size(), 12u);
  // Remove the centre quad of a 3x3 grid: an annulus has two loops.
  Mesh a = test::quad_grid(3, 3);
  a.F.erase(a.F.begin() + 4);
  const auto loops = boundary_loops(a.F, a.num_vertices());
  ASSERT_EQ(loops.size(), 2u);
  EXPECT_EQ(std::min(loops[0].size(), loops[1].size()), 4u);
  EXPECT_EQ(boundary_loops(test::uv_sphere(6, 8).F, test::uv_sphere(6, 8).num_vertices()).size(), 0u);
}

TEST(Topology, TriangulateSplitsQuadsAlongShorterDiagonal) {
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 3, 0, 0, 3.2, 1, 0, 0, 1, 0;  // diagonal 0-2 is longer than 1-3
  m.F = {{0, 1, 2, 3}};
  const Triangles T = triangulate(m.F, m.V);
  ASSERT_EQ(T.rows(), 2);
  for (int t = 0; t < 2; ++t) {
    const bool has0 = (T.row(t).array() == 0).any(), has2 = (T.row(t).array() == 2).any();
    EXPECT_FALSE(has0 && has2) << "split along the longer diagonal 0-2";
  }
}

TEST(Topology, DifferenceNamesWhatDiffers) {
  const Mesh a = test::quad_grid(3, 3);
  EXPECT_FALSE(topology_difference(a, a).has_value());
  Mesh b = a;
  b.V.conservativeResize(b.V.rows() - 1, 3);
  EXPECT_EQ(*topology_difference(a, b), "vertex count 15, expected 16");
  Mesh c = a;
  c.F[4] = {5, 6, 10, 11};
  EXPECT_NE(topology_difference(a, c)->find("polygon 4 is (5 6 10 11), expected (5 6 10 9)"),
            std::string::npos);
  Mesh d = a;
  d.F.pop_back();
  EXPECT_EQ(*topology_difference(a, d), "polygon count 8, expected 9");
}

TEST(Topology, DegeneratePolygonsAreFound) {
  Mesh m = test::quad_grid(2, 2);
  EXPECT_TRUE(degenerate_polygons(m).empty());
  m.V.row(m.F[3][2]) = m.V.row(m.F[3][1]);  // collapse an edge
  m.V.row(m.F[3][3]) = m.V.row(m.F[3][0]);
  EXPECT_EQ(degenerate_polygons(m), (std::vector<int>{3}));
}

TEST(Geometry, NormalsMirrorAndNearest) {
  const Mesh g = test::quad_grid(4, 3);
  const Vertices N = vertex_normals(g);
  for (Eigen::Index i = 0; i < N.rows(); ++i) EXPECT_NEAR(N(i, 2), 1.0, 1e-12);
  const auto mirror = mirror_map(g.V);
  for (int v = 0; v < g.num_vertices(); ++v) {
    EXPECT_NEAR(g.V(mirror[v], 0), -g.V(v, 0), 1e-12);
    EXPECT_EQ(mirror[mirror[v]], v);
  }
  Vertices q(2, 3);
  q << 0.9, 0.1, 0.3, -2.0, 3.0, -1.0;
  const auto nn = nearest_vertices(g.V, q);
  EXPECT_EQ(g.V.row(nn[0]), Eigen::RowVector3d(1, 0, 0));
  EXPECT_EQ(g.V.row(nn[1]), Eigen::RowVector3d(-2, 3, 0));
}

TEST(Mesh, FlattenIsTheInverseOfUnflatten) {
  const Mesh g = test::quad_grid(2, 1);
  const Eigen::VectorXd x = flatten(g.V);
  EXPECT_EQ(x(3), g.V(1, 0));
  EXPECT_EQ(x(5), g.V(1, 2));
  EXPECT_EQ(unflatten(x), g.V);
}

TEST(HeatGeodesics, MatchGreatCircleDistancesOnASphere) {
  const auto s = test::uv_sphere(40, 80, 1.0);
  const auto T = mesh::triangulate(s.F, s.V);
  const mesh::HeatGeodesics geo(s.V, T);
  // From the north pole and from a point on the equator.
  for (const int source : {0, 1 + 19 * 80 + 7}) {
    const Eigen::VectorXd d = geo.distance(source);
    const Eigen::Vector3d p = s.V.row(source).transpose();
    double max_err = 0, sum_err = 0;
    for (Eigen::Index i = 0; i < s.V.rows(); ++i) {
      const double exact = std::acos(std::clamp(p.dot(s.V.row(i).transpose()), -1.0, 1.0));
      max_err = std::max(max_err, std::abs(d(i) - exact));
      sum_err += std::abs(d(i) - exact);
    }
    EXPECT_DOUBLE_EQ(d(source), 0.0);
    // Stated error: mean below 1% and max below 3% of the half circumference (pi).
    EXPECT_LT(sum_err / static_cast<double>(s.V.rows()), 0.01 * M_PI) << "source " << source;
    EXPECT_LT(max_err, 0.03 * M_PI) << "source " << source;
    std::printf("source %d: mean error %.4f, max %.4f (radius 1)\n", source,
                sum_err / static_cast<double>(s.V.rows()), max_err);
  }
}

TEST(HeatGeodesics, OtherComponentsGetTheLargestDistance) {
  auto a = test::triangle_grid(4, 4), b = test::triangle_grid(3, 3);
  mesh::Mesh m = a;
  const int off = a.num_vertices();
  m.V.conservativeResize(off + b.num_vertices(), 3);
  m.V.bottomRows(b.num_vertices()) = b.V.rowwise() + Eigen::RowVector3d(10, 0, 0);
  for (auto f : b.F) {
    for (auto& v : f) v += off;
    m.F.push_back(f);
  }
  const auto d = mesh::heat_geodesic_distance(m.V, mesh::triangulate(m.F, m.V), 0);
  const double far = d.head(off).maxCoeff();
  EXPECT_GT(far, 4.0);  // the grid's opposite corner is ~sqrt(32) away
  for (int i = off; i < m.num_vertices(); ++i) EXPECT_EQ(d(i), far);
}

TEST(MeshIo, NaNCoordinatesAreNeverWritten) {
  TempDir tmp;
  auto m = test::quad_grid(3, 3);
  m.V(5, 1) = std::numeric_limits<double>::quiet_NaN();
  for (const char* name : {"nan.obj", "nan.ply"}) {
    const std::string msg = test::error_of([&] { mesh::write_mesh(tmp / name, m); });
    EXPECT_NE(msg.find("refusing to write a NaN or Inf coordinate (vertex 5)"), std::string::npos) << msg;
    EXPECT_FALSE(std::filesystem::exists(tmp / name));
  }
}

TEST(Geometry, DihedralChangeOfAFoldIsItsAngle) {
  const mesh::Mesh grid = test::triangle_grid(4, 2);
  const mesh::Triangles T = mesh::triangulate(grid.F, grid.V);
  const auto E = mesh::interior_edges(T);
  // Every interior edge of a 4 x 2 grid of split quads: 3 * nx * ny - nx - ny.
  EXPECT_EQ(E.rows(), 3 * 4 * 2 - 4 - 2);
  EXPECT_EQ(mesh::max_dihedral_change(grid.V, grid.V, E), 0.0);
  // Fold the half x > 0 up about the line x = 0 by 30 degrees: the only crease is that line.
  mesh::Vertices V = grid.V;
  const double a = 30.0 * 3.14159265358979323846 / 180.0;
  for (Eigen::Index v = 0; v < V.rows(); ++v) {
    if (V(v, 0) <= 0) continue;
    const double x = V(v, 0);
    V(v, 0) = x * std::cos(a);
    V(v, 2) = x * std::sin(a);
  }
  EXPECT_NEAR(mesh::max_dihedral_change(grid.V, V, E), 30.0, 1e-9);
  // The crease field: 30 degrees on the fold line's vertices, 0 everywhere else.
  const Eigen::VectorXd field = mesh::dihedral_change_field(grid.V, V, E);
  ASSERT_EQ(field.size(), grid.V.rows());
  for (Eigen::Index v = 0; v < V.rows(); ++v)
    EXPECT_NEAR(field(v), std::abs(grid.V(v, 0)) < 1e-12 ? 30.0 : 0.0, 1e-9) << "vertex " << v;
  // A rigid motion changes no dihedral angle.
  mesh::Vertices R = V;
  const Eigen::Matrix3d rot =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  for (Eigen::Index v = 0; v < R.rows(); ++v)
    R.row(v) = (rot * V.row(v).transpose()).transpose() + Eigen::RowVector3d(4, 5, 6);
  EXPECT_NEAR(mesh::max_dihedral_change(V, R, E), 0.0, 1e-9);
}

// The per-edge changes (one atan2 of the difference angle) and their maximum (vector comparisons) equal the
// difference of the two signed angles wrapped to [0, 180] degrees, computed here directly, on random
// embeddings that fold some edges past 180 degrees.
TEST(Geometry, DihedralChangesAreTheWrappedDifferenceOfTheTwoAngles) {
  const mesh::Mesh grid = test::triangle_grid(6, 5);
  const auto E = mesh::interior_edges(mesh::triangulate(grid.F, grid.V));
  const double pi = 3.14159265358979323846;
  const auto angle = [](const mesh::Vertices& V, const Eigen::Vector4i& e) {
    const Eigen::Vector3d vi = V.row(e(0)), vj = V.row(e(1)), vk = V.row(e(2)), vl = V.row(e(3));
    const Eigen::Vector3d axis = vj - vi, n1 = axis.cross(vk - vi), n2 = (vl - vi).cross(axis);
    return std::atan2(n1.cross(n2).dot(axis) / axis.norm(), n1.dot(n2));
  };
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  int past_half_turn = 0;
  for (double scale : {0.05, 0.6, 1.5}) {
    mesh::Vertices V0 = grid.V, V1 = grid.V;
    for (Eigen::Index v = 0; v < V0.rows(); ++v)
      for (int c = 0; c < 3; ++c) {
        V0(v, c) += scale * n01(rng);
        if (v % 7 != 3)
          V1(v, c) = V0(v, c) + scale * n01(rng);  // some vertices stay: unmoved edges
        else
          V1(v, c) = V0(v, c);
      }
    const Eigen::VectorXd d = mesh::dihedral_changes(V0, V1, E);
    double worst = 0;
    for (Eigen::Index r = 0; r < E.rows(); ++r) {
      const Eigen::Vector4i e = E.row(r).transpose();
      double want = std::abs(angle(V1, e) - angle(V0, e));
      if (want > pi) {
        want = 2 * pi - want;
        ++past_half_turn;
      }
      want *= 180.0 / pi;
      EXPECT_NEAR(d(r), want, 1e-9) << "edge " << r << ", scale " << scale;
      worst = std::max(worst, want);
    }
    EXPECT_NEAR(mesh::max_dihedral_change(V0, V1, E), worst, 1e-9);
    EXPECT_NEAR(mesh::max_dihedral_change(V0, V1, E), d.maxCoeff(), 1e-12);
    // With the first embedding's vectors computed once: the same number.
    EXPECT_EQ(mesh::max_dihedral_change(V0, mesh::dihedral_vectors(V0, E), V1, E),
              mesh::max_dihedral_change(V0, V1, E));
    // The edge it reports is where the largest change is.
    const auto largest = mesh::largest_dihedral_change(V0, V1, E);
    ASSERT_GE(largest.edge, 0);
    EXPECT_NEAR(d(largest.edge), d.maxCoeff(), 1e-12);
    EXPECT_EQ(largest.degrees, mesh::max_dihedral_change(V0, V1, E));
    // The crease field peaks at that value, at both ends of that edge.
    const Eigen::VectorXd field = mesh::dihedral_change_field(V0, V1, E);
    EXPECT_NEAR(field.maxCoeff(), largest.degrees, 1e-12);
    EXPECT_EQ(field(E(largest.edge, 0)), field.maxCoeff());
    EXPECT_EQ(field(E(largest.edge, 1)), field.maxCoeff());
    // Every path gives the same bits; the reference is the plain per-edge Eigen formula.
    const auto best = mesh::dihedral_vectors(V1, E);
    for (const Isa isa : {Isa::avx2, Isa::sse2, Isa::portable}) {
      if (!cpu_runs(isa)) continue;
      const auto other = mesh::dihedral_vectors(V1, E, isa);
      EXPECT_EQ(std::memcmp(other.data(), best.data(), sizeof(double) * best.size()), 0)
          << static_cast<int>(isa);
    }
    for (Eigen::Index r = 0; r < E.rows(); ++r) {
      const Eigen::Vector4i e = E.row(r).transpose();
      const Eigen::Vector3d vi = V1.row(e(0)), vj = V1.row(e(1)), vk = V1.row(e(2)), vl = V1.row(e(3));
      const Eigen::Vector3d axis = vj - vi, n1 = axis.cross(vk - vi), n2 = (vl - vi).cross(axis);
      EXPECT_EQ(best(r, 0), n1.dot(n2)) << "edge " << r;
      EXPECT_EQ(best(r, 1), n1.cross(n2).dot(axis) / std::sqrt(axis.squaredNorm())) << "edge " << r;
    }
  }
  EXPECT_EQ(mesh::largest_dihedral_change(grid.V, grid.V, E).edge, -1);  // nothing moved
  EXPECT_GT(past_half_turn, 0);                                          // the wrap was exercised
}

// The signed volume of a unit cube is +1 with outward (counter-clockwise from outside) quads, -1 with the
// winding reversed, and keeps its sign with a face taken out (an open surface, like a head's eye sockets).
TEST(Geometry, SignedVolumeTellsTheWinding) {
  mesh::Mesh cube;
  cube.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) cube.V.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
  cube.V.rowwise() += Eigen::RowVector3d(5, -2, 7);  // away from the origin: the centroid is the reference
  cube.F = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  EXPECT_NEAR(mesh::signed_volume(cube), 1.0, 1e-12);
  mesh::Mesh flipped = cube;
  for (auto& p : flipped.F) std::reverse(p.begin(), p.end());
  EXPECT_NEAR(mesh::signed_volume(flipped), -1.0, 1e-12);
  mesh::Mesh open = cube;
  open.F.pop_back();
  EXPECT_GT(mesh::signed_volume(open), 0.5);
  EXPECT_EQ(mesh::signed_volume(mesh::Mesh{}), 0.0);
}

// The selections' distance pass: every kernel this CPU runs gives the same bits (so the
// selection does not depend on the machine), and the sum is the aligned distance, to rounding.
TEST(AlignedDistance, EveryKernelGivesTheSameBitsAndTheDistance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-50.0, 50.0);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  int compared = 0;
  for (const Eigen::Index c : {1, 3, 4, 5, 8, 11, 1001}) {
    std::vector<double> x(3 * c), g(3 * c), q(3 * c), w(c);
    for (auto* v : {&x, &g, &q})
      for (double& e : *v) e = U(rng);
    for (double& e : w) e = std::abs(U(rng)) / 7.0;
    for (const int variant : {0, 1, 2}) {  // plain, with g, with g and weights
      const bool with_g = variant > 0, with_w = variant == 2;
      DistanceTerms d = split_terms(x.data(), with_g ? g.data() : nullptr, U(rng) / 37.0, q.data(), c);
      if (with_w) d.w = w.data();
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) d.R[3 * a + b] = R(a, b);
      for (double& e : d.t) e = U(rng) / 3.0;  // not on the grid of x's last bits
      long double expected = 0;
      for (Eigen::Index v = 0; v < c; ++v) {
        Eigen::Vector3d p(x[v], x[v + c], x[v + 2 * c]);
        if (with_g) p += d.u * Eigen::Vector3d(g[v], g[v + c], g[v + 2 * c]);
        const Eigen::Vector3d r =
            R * p - Eigen::Vector3d(d.t[0], d.t[1], d.t[2]) - Eigen::Vector3d(q[v], q[v + c], q[v + 2 * c]);
        expected += (with_w ? w[v] : 1.0) * r.norm();
      }
      const double best = distance_sum(d);
      EXPECT_NEAR(best, static_cast<double>(expected), 1e-12 * static_cast<double>(expected)) << "c " << c;
      for (auto k : {Isa::avx2, Isa::sse2, Isa::portable}) {
        if (!cpu_runs(k)) continue;
        const double e = distance_sum(d, k);
        EXPECT_EQ(std::memcmp(&e, &best, sizeof e), 0) << "kernel " << static_cast<int>(k) << ", c " << c;
        ++compared;
      }
    }
  }
  EXPECT_GE(compared, 42);  // at least the portable and one vector kernel, on 21 cases
}

// The documented order written out: lane j sums vertices 4i + j in order, then (l0 + l1) + (l2 + l3), then
// the last c mod 4 vertices; per vertex p = x + u g, r = R p - (t + q), w |r|.
static double lane_order_sum(const DistanceTerms& d) {
  const auto one = [&](Eigen::Index v) {
    double p[3];
    for (int a = 0; a < 3; ++a) p[a] = d.g[0] ? d.x[a][v] + d.u * d.g[a][v] : d.x[a][v];
    double r2 = 0;
    for (int a = 0; a < 3; ++a) {
      const double r =
          d.R[3 * a] * p[0] + d.R[3 * a + 1] * p[1] + d.R[3 * a + 2] * p[2] - (d.t[a] + d.q[a][v]);
      r2 = a == 0 ? r * r : r2 + r * r;
    }
    return d.w ? d.w[v] * std::sqrt(r2) : std::sqrt(r2);
  };
  double lanes[4] = {0, 0, 0, 0};
  for (Eigen::Index v = 0; v + 4 <= d.c; v += 4)
    for (int j = 0; j < 4; ++j) lanes[j] += one(v + j);
  double s = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
  for (Eigen::Index v = d.c / 4 * 4; v < d.c; ++v) s += one(v);
  return s;
}

// The batched pass (a selection step's candidates over its faces, the vertices in blocks): each term's sum
// has the bits of the one-pass lane order, whatever the terms' lengths (across several blocks, shorter
// than one, not a multiple of 4), their sharing of arrays and their number (few or many), on every kernel.
TEST(AlignedDistance, TheBatchedSumsHaveEachTermsBits) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-50.0, 50.0);
  const Eigen::Index c_max = 2051;
  std::vector<std::vector<double>> x(3, std::vector<double>(3 * c_max)), g(5, std::vector<double>(3 * c_max));
  std::vector<double> q(3 * c_max), w(c_max);
  for (auto* set : {&x, &g})
    for (auto& v : *set)
      for (double& e : v) e = U(rng);
  for (double& e : q) e = U(rng);
  for (double& e : w) e = std::abs(U(rng)) / 7.0;
  for (const std::size_t n : {std::size_t{3}, std::size_t{15}}) {
    std::vector<DistanceTerms> terms;
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Index c = std::vector<Eigen::Index>{2051, 1500, 7, 1024, 513}[k % 5];
      // Faces (x) share each candidate's g, as in a step; every third term without g, every other weighted.
      DistanceTerms d =
          split_terms(x[k % 3].data(), k % 3 == 2 ? nullptr : g[k % 5].data(), U(rng) / 37.0, q.data(), c);
      if (k % 2) d.w = w.data();
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(U(rng) / 20.0, Eigen::Vector3d(1, 2, 3 + k).normalized()).toRotationMatrix();
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) d.R[3 * a + b] = R(a, b);
      for (double& e : d.t) e = U(rng) / 3.0;
      terms.push_back(d);
    }
    for (auto isa : {Isa::best, Isa::avx2, Isa::sse2, Isa::portable}) {
      if (!cpu_runs(isa)) continue;
      const std::vector<double> sums = distance_sums(terms, isa);
      ASSERT_EQ(sums.size(), n);
      for (std::size_t k = 0; k < n; ++k) {
        const double expected = lane_order_sum(terms[k]), single = distance_sum(terms[k], isa);
        EXPECT_EQ(std::memcmp(&sums[k], &expected, sizeof expected), 0)
            << "term " << k << " of " << n << ", kernel " << static_cast<int>(isa) << ": " << sums[k]
            << " vs " << expected;
        EXPECT_EQ(std::memcmp(&single, &expected, sizeof expected), 0) << "term " << k;
      }
    }
  }
  EXPECT_TRUE(distance_sums({}).empty());
}

// The grid quadrature stands for the weighted sum it replaces: on a grid graded 1:400 in x (vertex areas
// varying as much), with weights ten times heavier on one side, a smooth field's weighted mean over 1,000 of
// 40,401 vertices is the exact one to 0.5% (the points' plain mean is far off); the weights sum to the
// total; the points are distinct, ascending, at most the budget, the same on a second call; and with few
// enough vertices, all of them.
TEST(Geometry, TheGridQuadratureStandsForTheWeightedSum) {
  Mesh grid = test::quad_grid(200, 200, 1.0);
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v)
    grid.V(v, 0) = (grid.V(v, 0) + 100.0) * (grid.V(v, 0) + 100.0) / 40.0;  // 0 to 1000 mm
  Eigen::VectorXd A = vertex_areas(grid);
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v) A(v) *= grid.V(v, 0) > 500.0 ? 10.0 : 1.0;
  std::vector<int> all(static_cast<std::size_t>(grid.V.rows()));
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = static_cast<int>(k);
  const auto field = [&](Eigen::Index v) {
    return 1.0 + grid.V(v, 0) / 1000.0 + std::sin(grid.V(v, 1) / 30.0);
  };
  double exact = 0;
  for (Eigen::Index v = 0; v < grid.V.rows(); ++v) exact += A(v) * field(v);
  exact /= A.sum();
  const Quadrature q = grid_quadrature(grid.V, all, A, 1000);
  ASSERT_LE(q.at.size(), 1000u);
  EXPECT_GT(q.at.size(), 500u);
  ASSERT_EQ(static_cast<std::size_t>(q.weights.size()), q.at.size());
  EXPECT_NEAR(q.weights.sum(), A.sum(), 1e-9 * A.sum());
  EXPECT_TRUE(std::is_sorted(q.at.begin(), q.at.end()));
  EXPECT_EQ(std::adjacent_find(q.at.begin(), q.at.end()), q.at.end());
  double approx = 0, uniform = 0;
  for (std::size_t i = 0; i < q.at.size(); ++i) {
    approx += q.weights(static_cast<Eigen::Index>(i)) * field(q.at[i]);
    uniform += field(q.at[i]);
  }
  approx /= q.weights.sum();
  uniform /= static_cast<double>(q.at.size());
  EXPECT_NEAR(approx, exact, 0.005 * std::abs(exact)) << approx << " vs " << exact;
  EXPECT_GT(std::abs(uniform - exact), 0.05 * std::abs(exact)) << "the weights should matter";
  const Quadrature again = grid_quadrature(grid.V, all, A, 1000);
  EXPECT_EQ(again.at, q.at);
  EXPECT_EQ(again.weights, q.weights);
  // A subset as few as the budget: itself, its weights.
  const std::vector<int> some = {5, 17, 400};
  const Quadrature few = grid_quadrature(grid.V, some, Eigen::Vector3d(1, 2, 3), 3);
  EXPECT_EQ(few.at, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(few.weights, Eigen::Vector3d(1, 2, 3));
  EXPECT_THROW(grid_quadrature(grid.V, some, Eigen::Vector2d(1, 2), 3), partface::Error);
}

// A vertex's area is its share of the polygons around it: the shares sum to the surface's area, a grid's
// inner vertex of quads of side h gets h^2, its corner h^2 / 4, the same with the quads split in two.
TEST(Geometry, VertexAreasShareThePolygonsAreas) {
  for (const bool triangles : {false, true}) {
    const mesh::Mesh grid = triangles ? test::triangle_grid(4, 3, 2.0) : test::quad_grid(4, 3, 2.0);
    const Eigen::VectorXd A = mesh::vertex_areas(grid);
    ASSERT_EQ(A.size(), grid.V.rows());
    EXPECT_NEAR(A.sum(), 8.0 * 6.0, 1e-12);
    EXPECT_NEAR(A.maxCoeff(), 4.0, 1e-12);  // an inner vertex: h^2 (four quads or six triangles)
    // A corner: a quarter of one quad, or a third of one triangle (2 mm^2) / of two.
    EXPECT_NEAR(A.minCoeff(), triangles ? 2.0 / 3.0 : 1.0, 1e-12);
  }
}

// The inverse of a rigid transform brings its points back, and the fit the other way round is it.
TEST(Align, TheInverseOfARigidTransformUndoesIt) {
  std::mt19937 rng(5);
  std::normal_distribution<double> N(0.0, 50.0);
  mesh::Vertices P(20, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << N(rng), N(rng), N(rng);
  mesh::Rigid T;
  T.R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, -0.4).normalized()).toRotationMatrix();
  T.t << 120, -40, 7;
  const mesh::Vertices Q = mesh::apply(T, P);
  const mesh::Rigid back = mesh::inverse(T);
  EXPECT_LT((mesh::apply(back, Q) - P).cwiseAbs().maxCoeff(), 1e-12);
  const mesh::Rigid fitted = mesh::kabsch(Q, P);
  EXPECT_LT((fitted.R - back.R).norm(), 1e-12);
  EXPECT_LT((fitted.t - back.t).norm(), 1e-10);
  EXPECT_GT((back.t - T.t).norm(), 1.0);  // not the transform itself
  // As a 4 by 4 matrix: it moves homogeneous points as apply does, its inverse is the matrix inverse, and
  // it comes back to the same R and t.
  const Eigen::Matrix4d M = mesh::to_matrix(T);
  const Eigen::Vector4d p(P(0, 0), P(0, 1), P(0, 2), 1.0);
  EXPECT_LT(((M * p).head<3>() - Q.row(0).transpose()).norm(), 1e-10);
  EXPECT_EQ(M.row(3), Eigen::RowVector4d(0, 0, 0, 1));
  EXPECT_LT((mesh::to_matrix(back) - M.inverse()).cwiseAbs().maxCoeff(), 1e-12);
  const mesh::Rigid again = mesh::rigid_of(M);
  EXPECT_EQ(again.R, T.R);
  EXPECT_EQ(again.t, T.t);
}

// Weighted Kabsch: unit weights are Kabsch; zero weights drop points (outliers moved far do not move the
// fit); the fit of weights w equals that of repeating each point w times.
TEST(Align, WeightedKabschWeighsThePoints) {
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 10.0);
  mesh::Vertices P(8, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) P.row(i) << N(rng), N(rng), N(rng);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  mesh::Vertices Q = (P * R.transpose()).rowwise() + Eigen::RowVector3d(1, 2, 3);
  for (Eigen::Index i = 0; i < Q.rows(); ++i)
    Q.row(i) += 0.3 * Eigen::RowVector3d(N(rng), N(rng), N(rng)) / 10.0;
  const mesh::Rigid plain = mesh::kabsch(P, Q), ones = mesh::kabsch(P, Q, Eigen::VectorXd::Ones(8));
  EXPECT_LT((plain.R - ones.R).norm(), 1e-12);
  EXPECT_LT((plain.t - ones.t).norm(), 1e-12);
  // Two far outliers with weight 0: the fit of the other six.
  mesh::Vertices Qo = Q;
  Qo.row(0) += Eigen::RowVector3d(100, 0, 0);
  Qo.row(5) -= Eigen::RowVector3d(0, 80, 20);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(8);
  w(0) = w(5) = 0;
  std::vector<int> six = {1, 2, 3, 4, 6, 7};
  const mesh::Rigid dropped = mesh::kabsch(P, Qo, w),
                    subset = mesh::kabsch(mesh::gather(P, six), mesh::gather(Q, six));
  EXPECT_LT((dropped.R - subset.R).norm(), 1e-12);
  EXPECT_LT((dropped.t - subset.t).norm(), 1e-10);
  // Weight 3 on point 2 = point 2 three times.
  w.setOnes();
  w(2) = 3;
  std::vector<int> repeated = {0, 1, 2, 2, 2, 3, 4, 5, 6, 7};
  const mesh::Rigid weighted = mesh::kabsch(P, Q, w),
                    copies = mesh::kabsch(mesh::gather(P, repeated), mesh::gather(Q, repeated));
  EXPECT_LT((weighted.R - copies.R).norm(), 1e-12);
  EXPECT_LT((weighted.t - copies.t).norm(), 1e-10);
  EXPECT_GT((weighted.R - plain.R).norm(), 1e-6);  // and the weights matter
  // Empty weights: every point alike, the unweighted fit's bits.
  const mesh::Rigid none = mesh::kabsch(P, Qo, Eigen::VectorXd());
  EXPECT_EQ(none.R, mesh::kabsch(P, Qo).R);
  EXPECT_EQ(none.t, mesh::kabsch(P, Qo).t);
  EXPECT_THROW(mesh::kabsch(P, Q, Eigen::VectorXd::Zero(8)), partface::Error);
  EXPECT_THROW(mesh::kabsch(P, Q, Eigen::VectorXd::Ones(7)), partface::Error);
}

// Weighted generalised Procrustes: faces that are one shape on the weighted vertices, each moved rigidly, and
// whose other vertices (weight 0) vary on their own: the weighted alignment brings the weighted vertices of
// every face onto each other (to round-off), the unweighted one does not; empty weights are the unweighted
// function's bits; weights for another vertex count are refused. Fails with the iterations' fits unweighted
// and only the last weighted (checked).
TEST(Align, WeightedProcrustesAlignsOnTheWeightedVertices) {
  std::mt19937 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  const int n = 60;
  mesh::Vertices base(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) base.row(i) << 40 * N(rng), 40 * N(rng), 20 * N(rng);
  Eigen::VectorXd w(n);
  for (Eigen::Index i = 0; i < n; ++i) w(i) = i < 40 ? 1.0 + 0.05 * static_cast<double>(i % 7) : 0.0;
  std::vector<mesh::Vertices> faces;
  for (int f = 0; f < 6; ++f) {
    mesh::Vertices V = base;
    for (Eigen::Index i = 40; i < n; ++i) V.row(i) += 8.0 * Eigen::RowVector3d(N(rng), N(rng), N(rng));
    mesh::Rigid T;
    T.R = Eigen::AngleAxisd(0.3 * N(rng), Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized())
              .toRotationMatrix();
    T.t << 10 * N(rng), 10 * N(rng), 10 * N(rng);
    faces.push_back(mesh::apply(T, V));
  }
  const auto spread = [](const mesh::ProcrustesResult& r) {  // of the first 40 vertices over the faces
    double worst = 0;
    for (const auto& f : r.aligned)
      worst = std::max(worst, (f.topRows(40) - r.aligned[0].topRows(40)).cwiseAbs().maxCoeff());
    return worst;
  };
  const auto weighted = mesh::generalized_procrustes(std::vector<mesh::Vertices>(faces), w, 1e-12, 200);
  const auto plain = mesh::generalized_procrustes(faces, 1e-12, 200);
  EXPECT_LT(spread(weighted), 1e-8);
  EXPECT_GT(spread(plain), 0.1);
  // The iterations weigh too: the mean is the shape on the weighted vertices (an average of copies aligned
  // otherwise is not).
  const auto shape_residual = [&](const mesh::Vertices& mean) {
    const mesh::Vertices m40 = mean.topRows(40), b40 = base.topRows(40);
    return (mesh::apply(mesh::kabsch(b40, m40), b40) - m40).cwiseAbs().maxCoeff();
  };
  EXPECT_LT(shape_residual(weighted.mean), 1e-8);
  EXPECT_GT(shape_residual(plain.mean), 1e-3);  // measured 5.5e-3
  const auto empty =
      mesh::generalized_procrustes(std::vector<mesh::Vertices>(faces), Eigen::VectorXd(), 1e-12, 200);
  EXPECT_EQ(empty.mean, plain.mean);
  EXPECT_EQ(empty.aligned[3], plain.aligned[3]);
  EXPECT_THROW(mesh::generalized_procrustes(std::vector<mesh::Vertices>(faces), Eigen::VectorXd::Ones(n - 1)),
               partface::Error);
}

// A submesh keeps the flagged vertices in order and the polygons whose corners are all kept.
TEST(Topology, ASubmeshKeepsTheFlaggedVerticesAndTheirPolygons) {
  const mesh::Mesh grid = test::quad_grid(2, 2);  // 3 x 3 vertices, 4 quads
  std::vector<char> keep(9, 1);
  keep[2] = keep[5] = keep[8] = 0;  // the last column
  const mesh::Mesh sub = mesh::submesh(grid, keep);
  ASSERT_EQ(sub.num_vertices(), 6);
  EXPECT_EQ(sub.F.size(), 2u);
  EXPECT_EQ(sub.V.row(2), grid.V.row(3));
  for (const auto& f : sub.F)
    for (int v : f) EXPECT_LT(v, 6);
  EXPECT_NE(
      test::error_of([&] { mesh::submesh(grid, std::vector<char>(4, 1)); }).find("4 flags for 9 vertices"),
      std::string::npos);
}

namespace {

// The lines of a text file.
std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t eol = text.find('\n', pos);
    out.push_back(text.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos));
    if (eol == std::string::npos) break;
    pos = eol + 1;
  }
  return out;
}

}  // namespace

TEST(PatchVertices, AnObjKeepsEveryLineButTheMovedVerticesCoordinates) {
  TempDir tmp;
  const std::string src =
      "# a scan\nmtllib scan.mtl\nv 0.1 0.2 0.3 0.9 0.5 0.1\nv 1 0 0\r\nvt 0.5 0.5\nv 0 1 0 1.0\nvn 0 0 1\n"
      "f 1/1/1 2/1/1 3/1/1\n";
  test::write_text(tmp / "s.obj", src);
  Vertices V(3, 3);
  V << 0.1, 0.2, 0.3, 1.25, -0.5, 1e-7, 0, 1, 0;
  write_with_moved_vertices(tmp / "s.obj", tmp / "e.obj", V, {0, 1, 0});
  const auto a = lines_of(src), b = lines_of(test::read_text(tmp / "e.obj"));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k)
    if (k != 3) {
      EXPECT_EQ(a[k], b[k]) << "line " << k;
    }
  EXPECT_EQ(b[3], "v 1.25 -0.5 1e-07\r");  // the line's own ending kept
  const Mesh m = read_mesh(tmp / "e.obj");
  for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(static_cast<float>(m.V(1, c)), static_cast<float>(V(1, c)));
  // Refusals: another vertex count, another format, a mesh without vertices.
  EXPECT_NE(test::error_of([&] {
              write_with_moved_vertices(tmp / "s.obj", tmp / "f.obj", V.topRows(2), {0, 1});
            }).find("has 3 vertices"),
            std::string::npos);
  EXPECT_NE(test::error_of([&] {
              write_with_moved_vertices(tmp / "s.obj", tmp / "f.ply", V, {0, 1, 0});
            }).find("source's format"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(tmp / "f.obj"));
  EXPECT_FALSE(fs::exists(tmp / "f.ply"));
}

TEST(PatchVertices, AnAsciiPlyAndAnOffKeepTheirColoursAndOtherVertices) {
  TempDir tmp;
  const std::string ply =
      "ply\nformat ascii 1.0\ncomment scanner X\nelement vertex 3\nproperty uchar red\nproperty float x\n"
      "property float y\nproperty float z\nproperty uchar green\nproperty uchar blue\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n200 0 0 0 10 20\n201 1 0 0 11 21\n"
      "202 0 1 0 12 22\n3 0 1 2\n";
  test::write_text(tmp / "s.ply", ply);
  Vertices V(3, 3);
  V << 0, 0, 0, 1, 0, 0, 0.1, 1.5, -2;
  write_with_moved_vertices(tmp / "s.ply", tmp / "e.ply", V, {0, 0, 1});
  const auto a = lines_of(ply), b = lines_of(test::read_text(tmp / "e.ply"));
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k)
    if (k != 15) {
      EXPECT_EQ(a[k], b[k]) << "line " << k;
    }
  EXPECT_EQ(b[15], "202 0.1 1.5 -2 12 22");
  const ColoredMesh c = read_colored_mesh(tmp / "e.ply");
  EXPECT_EQ(c.colors(2, 0), 202);
  EXPECT_EQ(c.colors(2, 2), 22);
  EXPECT_FLOAT_EQ(static_cast<float>(c.mesh.V(2, 0)), 0.1f);

  const std::string off =
      "COFF\n# comment\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2\n";
  test::write_text(tmp / "s.off", off);
  write_with_moved_vertices(tmp / "s.off", tmp / "e.off", V, {1, 0, 0});
  const auto oa = lines_of(off), ob = lines_of(test::read_text(tmp / "e.off"));
  ASSERT_EQ(oa.size(), ob.size());
  for (std::size_t k = 0; k < oa.size(); ++k)
    if (k != 3) {
      EXPECT_EQ(oa[k], ob[k]) << "line " << k;
    }
  EXPECT_EQ(ob[3], "0 0 0 255 0 0 255");  // moved to where it was: the same digits
  write_with_moved_vertices(tmp / "s.off", tmp / "f.off", V, {0, 0, 1});
  EXPECT_EQ(lines_of(test::read_text(tmp / "f.off"))[5], "0.1 1.5 -2 0 0 255 255");
}

TEST(PatchVertices, ABinaryPlyChangesOnlyTheMovedCoordinatesBytes) {
  TempDir tmp;
  Mesh m;
  m.V.resize(4, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  m.F = {{0, 1, 2}, {0, 2, 3}};
  write_mesh(tmp / "s.ply", m);  // binary little endian, float
  const std::string before = test::read_text(tmp / "s.ply");
  ASSERT_NE(before.find("binary_little_endian"), std::string::npos);
  Vertices V = m.V;
  V.row(1) << 0.3, -0.25, 7;
  write_with_moved_vertices(tmp / "s.ply", tmp / "e.ply", V, {0, 1, 0, 0});
  const std::string after = test::read_text(tmp / "e.ply");
  ASSERT_EQ(before.size(), after.size());
  std::size_t differing = 0;
  for (std::size_t k = 0; k < before.size(); ++k) differing += before[k] != after[k];
  EXPECT_GT(differing, 0u);
  EXPECT_LE(differing, 12u);  // three floats of one vertex
  const Mesh e = read_mesh(tmp / "e.ply");
  EXPECT_FLOAT_EQ(static_cast<float>(e.V(1, 0)), 0.3f);
  EXPECT_FLOAT_EQ(static_cast<float>(e.V(1, 2)), 7.0f);
  EXPECT_EQ(e.V.row(0), m.V.row(0));
  EXPECT_EQ(e.V.row(3), m.V.row(3));
  EXPECT_EQ(e.F, m.F);
  // Big endian, double coordinates and an extra property: the same vertex read back.
  std::string big =
      "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
      "property double z\nproperty uchar flag\nend_header\n";
  const auto put = [&](double d) {
    char b[8];
    std::memcpy(b, &d, 8);
    std::reverse(b, b + 8);
    big.append(b, 8);
  };
  for (int v = 0; v < 2; ++v) {
    put(v);
    put(2 * v);
    put(3 * v);
    big += static_cast<char>(40 + v);
  }
  test::write_text(tmp / "big.ply", big);
  Vertices W(2, 3);
  W << 0, 0, 0, -1.5, 2.5, 0.125;
  write_with_moved_vertices(tmp / "big.ply", tmp / "big_e.ply", W, {0, 1});
  const std::string be2 = test::read_text(tmp / "big_e.ply");
  ASSERT_EQ(be2.size(), big.size());
  const std::size_t row1 = big.size() - 25;
  double y;
  char b[8];
  std::memcpy(b, &be2[row1 + 8], 8);
  std::reverse(b, b + 8);
  std::memcpy(&y, b, 8);
  EXPECT_EQ(y, 2.5);
  EXPECT_EQ(be2.substr(0, row1), big.substr(0, row1));
  EXPECT_EQ(be2.back(), static_cast<char>(41));
  // A vertex element with a list property is refused, naming the file.
  test::write_text(tmp / "list.ply",
                   "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty "
                   "float z\nproperty list uchar float extra\nend_header\n0 0 0 1 5\n");
  const std::string err = test::error_of(
      [&] { write_with_moved_vertices(tmp / "list.ply", tmp / "list_e.ply", Vertices::Zero(1, 3), {1}); });
  EXPECT_NE(err.find("list.ply"), std::string::npos) << err;
  EXPECT_NE(err.find("list property"), std::string::npos) << err;
}

// A search started from a hint (an iterated fit's previous answer, or a poor one) finds the same closest
// point as the tree's own: the distance and the point agree, whatever the hint.
TEST(ClosestPoints, AHintedSearchFindsTheSameClosestPoint) {
  const mesh::Mesh sphere = test::uv_sphere(24, 48, 50.0);
  const mesh::Triangles T = mesh::triangulate(sphere.F, sphere.V);
  const mesh::ClosestPoints tree(sphere.V, T);
  std::mt19937 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  mesh::Vertices P(300, 3);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    Eigen::Vector3d d(normal(rng), normal(rng), normal(rng));
    P.row(i) = (d.normalized() * (50.0 + 3.0 * normal(rng))).transpose();
  }
  const auto plain = tree.closest(P, 2);
  // Hints: the answers for the points moved by up to 1 mm (a fit's next round), and bad ones (triangle 0).
  mesh::Vertices moved = P;
  for (Eigen::Index i = 0; i < P.rows(); ++i)
    for (int c = 0; c < 3; ++c) moved(i, c) += 0.5 * normal(rng);
  auto near = tree.closest(moved, 2);
  std::vector<mesh::SurfacePoint> far(static_cast<std::size_t>(P.rows()));
  for (auto& h : far) h.triangle = 0, h.bary << 1, 0, 0;
  std::vector<mesh::SurfacePoint> none(static_cast<std::size_t>(P.rows()));  // triangle -1
  for (const auto* hints : {&near, &far, &none}) {
    const auto hinted = tree.closest(P, *hints, 2);
    const auto a = mesh::interpolate(T, sphere.V, plain), b = mesh::interpolate(T, sphere.V, hinted);
    for (std::size_t i = 0; i < plain.size(); ++i) {
      EXPECT_NEAR(hinted[i].distance, plain[i].distance, 1e-12) << i;
      EXPECT_LT((a.row(static_cast<Eigen::Index>(i)) - b.row(static_cast<Eigen::Index>(i))).norm(), 1e-9)
          << i;
    }
  }
  EXPECT_NE(
      test::error_of([&] { tree.closest(P, std::vector<mesh::SurfacePoint>(3), 1); }).find("3 hints for 300"),
      std::string::npos);
}
