#pragma once
// Shared helpers for the test suites: tiny synthetic meshes made in code, temporary folders, ICT lookup.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <random>
#include <string>

#include "partface/build/build.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/mesh/mesh.hpp"
#include "partface/parts/mask.hpp"

namespace partface::test {

// A flat grid of nx by ny quads in the z = 0 plane, x in [-nx/2, nx/2] (mirror-symmetric about x = 0),
// spacing h. Vertex (i, j) has index j * (nx + 1) + i.
mesh::Mesh quad_grid(int nx, int ny, double h = 1.0);

// Same grid, each quad split into two triangles.
mesh::Mesh triangle_grid(int nx, int ny, double h = 1.0);

// An icosphere-like UV sphere of radius r (triangles), for geodesic tests.
mesh::Mesh uv_sphere(int rings, int sectors, double r = 1.0);

// A closed box of size (sx, sy, sz) centred on the origin, each face an n by n grid of quads (welded
// edges, outward winding), for "not a face" inputs.
mesh::Mesh box(int n, double sx, double sy, double sz);

// A fresh empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

void write_text(const std::filesystem::path& file, const std::string& text);
std::string read_text(const std::filesystem::path& file);

// The ICT data folder, or nullopt (tests that need it skip with a message).
std::optional<std::filesystem::path> ict_dir();

#define PARTFACE_REQUIRE_ICT(var)                                                                  \
  const auto var##_opt = ::partface::test::ict_dir();                                              \
  if (!var##_opt) GTEST_SKIP() << "the ICT-FaceKit light model not found (../shared/ict-facekit)"; \
  const std::filesystem::path var = *var##_opt

// A folder of test inputs shared by the processes of one test run (ctest runs every test in its own
// process): made once by make(folder) under an exclusive lock, then reused while `key` (what the inputs
// depend on, e.g. the CLI binary's modification time) and the test binary stay the same. Lives under the
// build tree (tests/fixtures/NAME); a failed make leaves nothing, so the next process tries again.
std::filesystem::path shared_fixture(const std::string& name, const std::string& key,
                                     const std::function<void(const std::filesystem::path&)>& make);
// The modification time of a file as text (a shared_fixture key).
std::string modification_key(const std::filesystem::path& file);

// The project's source folder (for scans/ files).
std::filesystem::path source_dir();

// The message of the partface::Error that f() throws, or "" when it throws none.
std::string error_of(const std::function<void()>& f);

// Files in a folder (recursively), to check that nothing was left behind.
std::vector<std::filesystem::path> list_files(const std::filesystem::path& dir);

// A small labelled face-like surface made in code, for the algorithm tests that run without the ICT data: a
// 61 x 45 vertex quad grid (2 mm spacing) bent into a dome, the five parts as blocks (eyes and ears in two
// pieces, every part at least 4 mask rings from the next), and faces = the reference plus seeded smooth
// deformations around each part and over the whole surface, each moved by a small random rigid motion.
// Every Farkas landmark is a vertex in the part that holds it on the ICT template (nose landmarks in the nose
// block, the zygion on the mask, ...), mirrored for _r/_l, so each measurement has the owner part it has
// there.
struct SyntheticFaces {
  mesh::Mesh reference;
  parts::PartMask mask;
  measure::Landmarks landmarks;
  std::vector<mesh::Vertices> train, validation;  // mm, before alignment
};
const SyntheticFaces& synthetic_faces();  // 16 train, 4 validation faces; seed 7; built once per process

// A part model with anthropometry built from synthetic_faces() as ict_model builds from the ICT faces: every
// eigenvector, measurements selected. Built once per process.
const build::BuildResult& synthetic_model();

}  // namespace partface::test

namespace partface::test {

// Faces sampled in memory from the ICT model (as `partface sample-ict` does, without files), split into
// train and validation and aligned (Procrustes), with the committed mask. Loaded once per process.
struct IctDataset {
  std::vector<mesh::Vertices> train_raw, validation_raw;
  mesh::Polygons F;
};
// nullptr when the ICT data is missing.
const IctDataset* ict_dataset(int train, int validation, unsigned seed = 1);

// A part model with anthropometry built from ict_dataset(train, validation) with the committed mask and
// landmarks: every eigenvector (no eigenvector selection), measurements selected. Built once per process;
// nullptr without the ICT data.
const build::BuildResult* ict_model(int train, int validation);

}  // namespace partface::test
