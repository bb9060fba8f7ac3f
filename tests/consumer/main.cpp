// Uses the installed library end to end on a mesh made here: write and read an OBJ, the cotangent Laplacian
// (rows sum to zero), a rigid alignment that undoes a known rotation. Exit 0 and "consumer ok" when all hold.
#include <Eigen/Geometry>
#include <cstdio>
#include <filesystem>

#include "partface/base/error.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/laplacian.hpp"
#include "partface/mesh/topology.hpp"

int main() {
  using namespace partface;
  mesh::Mesh m;  // a 4 x 4 grid of quads, slightly bent so that the alignment is well posed
  m.V.resize(25, 3);
  for (int j = 0; j < 5; ++j)
    for (int i = 0; i < 5; ++i) m.V.row(j * 5 + i) << i, j, 0.1 * i * j;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i)
      m.F.push_back({j * 5 + i, j * 5 + i + 1, (j + 1) * 5 + i + 1, (j + 1) * 5 + i});
  const auto file = std::filesystem::temp_directory_path() / "partface_consumer.obj";
  mesh::write_mesh(file, m);
  const mesh::Mesh back = mesh::read_mesh(file);
  std::filesystem::remove(file);
  if (back.num_vertices() != 25 || back.num_polygons() != 16) return std::puts("OBJ round trip failed"), 1;
  const auto L = mesh::cotangent_laplacian(back.V, mesh::triangulate(back.F, back.V));
  const double row_sum = (L.L * Eigen::VectorXd::Ones(25)).cwiseAbs().maxCoeff();
  if (row_sum > 1e-9) return std::printf("Laplacian rows sum to %g\n", row_sum), 1;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const mesh::Vertices moved = (m.V * R.transpose()).rowwise() + Eigen::RowVector3d(1, 2, 3);
  const double err = (mesh::apply(mesh::kabsch(moved, m.V), moved) - m.V).cwiseAbs().maxCoeff();
  if (err > 1e-9) return std::printf("alignment error %g\n", err), 1;
  try {
    mesh::read_mesh("/nonexistent.obj");
    return std::puts("a missing file was read"), 1;
  } catch (const Error&) {
  }
  std::puts("consumer ok");
  return 0;
}
