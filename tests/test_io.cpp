// io: manifests, dataset checks, atomic writes, outputs committed as a set.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <functional>
#include <map>
#include <random>
#include <thread>

#include "partface/base/atomic_file.hpp"
#include "partface/base/background.hpp"
#include "partface/base/error.hpp"
#include "partface/base/kernels.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/hdf5.hpp"
#include "partface/io/json_read.hpp"
#include "partface/io/manifest.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/mesh/io.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::error_of;
using partface::test::TempDir;

namespace {

const char* kHead = "# partface-manifest 1\n# unit: mm\nfile,cohort,split\n";

}  // namespace

TEST(Manifest, ParsesEntriesRelativeToItsFolder) {
  TempDir tmp;
  test::write_text(tmp / "m.csv",
                   std::string(kHead) + "a.obj,f,train\nsub/b.obj, f ,validation\n\nc.obj,m,train\n");
  const io::Manifest m = io::read_manifest(tmp / "m.csv");
  ASSERT_EQ(m.entries.size(), 3u);
  EXPECT_EQ(m.entries[1].file, tmp / "sub/b.obj");
  EXPECT_EQ(m.entries[1].cohort, "f");
  EXPECT_EQ(m.entries[1].split, io::Split::validation);
  EXPECT_EQ(m.entries[2].line, 7);  // 3 header lines, 2 rows, a blank line
  EXPECT_EQ(m.cohorts(), (std::vector<std::string>{"f", "m"}));
  EXPECT_EQ(m.counts().at("f").at("train"), 1);
}

TEST(Manifest, UnitIsReadAndUnknownUnitsRefused) {
  TempDir tmp;
  test::write_text(tmp / "cm.csv", "# partface-manifest 1\n# unit: cm\nfile,cohort,split\na.obj,x,train\n");
  EXPECT_DOUBLE_EQ(io::read_manifest(tmp / "cm.csv").to_mm, 10.0);
  test::write_text(tmp / "in.csv", "# partface-manifest 1\n# unit: inch\nfile,cohort,split\na.obj,x,train\n");
  EXPECT_NE(error_of([&] { io::read_manifest(tmp / "in.csv"); }).find("unknown unit 'inch'"),
            std::string::npos);
}

TEST(Manifest, BadManifestsGetOneLineNamingFileLineAndProblem) {
  TempDir tmp;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty manifest"},
      {"file,cohort,split\na.obj,x,train\n", "not a PartFace manifest"},
      {"# partface-manifest 2\nfile,cohort,split\na.obj,x,train\n", "unsupported manifest version '2'"},
      {"# partface-manifest 1\nname,group\n", ":2: header must be 'file,cohort,split'"},
      {std::string(kHead) + "a.obj,x,test\n", ":4: unknown split 'test'"},
      {std::string(kHead) + "a.obj,x,train\nb.obj,x,train\na.obj,x,validation\n",
       ":6: duplicate entry 'a.obj'"},
      {std::string(kHead) + "a.obj,x\n", ":4: expected 3 fields"},
      {std::string(kHead) + "a.obj,,train\n", ":4: empty cohort"},
      {std::string(kHead) + "a.obj,x/../../escaped,train\n",
       ":4: cohort 'x/../../escaped' may use only letters"},
      {std::string(kHead) + "a.obj,f m,train\n", ":4: cohort 'f m' may use only letters"},
      {std::string(kHead), "lists no meshes"},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const auto file = tmp / ("m" + std::to_string(k) + ".csv");
    test::write_text(file, cases[k].first);
    const std::string msg = error_of([&] { io::read_manifest(file); });
    EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
    EXPECT_NE(msg.find(cases[k].second), std::string::npos) << "case " << k << ": " << msg;
  }
  EXPECT_NE(error_of([&] { io::read_manifest(tmp / "nope.csv"); }).find("file not found"), std::string::npos);
}

TEST(Manifest, AcceptsAUtf8ByteOrderMark) {
  TempDir tmp;
  test::write_text(tmp / "m.csv", "\xEF\xBB\xBF" + std::string(kHead) + "a.obj,female_1,train\n");
  const auto m = io::read_manifest(tmp / "m.csv");
  ASSERT_EQ(m.entries.size(), 1u);
  EXPECT_EQ(m.entries[0].cohort, "female_1");
}

TEST(Manifest, ModelSplitsNeedValidationAndEnoughTrainFaces) {
  TempDir tmp;
  test::write_text(tmp / "m.csv",
                   std::string(kHead) + "a.obj,x,train\nb.obj,x,train\nc.obj,y,train\nd.obj,y,validation\n");
  const auto m = io::read_manifest(tmp / "m.csv");
  EXPECT_NE(error_of([&] { io::require_model_splits(m, 1); }).find("cohort 'x' has no validation faces"),
            std::string::npos);
  test::write_text(tmp / "n.csv", std::string(kHead) + "a.obj,x,train\nb.obj,x,validation\n");
  const auto n = io::read_manifest(tmp / "n.csv");
  EXPECT_NE(
      error_of([&] { io::require_model_splits(n, 5); }).find("has 1 train faces, fewer than the 5 needed"),
      std::string::npos);
  EXPECT_NO_THROW(io::require_model_splits(n, 1));
}

TEST(Manifest, WriteThenReadRoundTrips) {
  TempDir tmp;
  io::Manifest m;
  m.unit = "mm";
  m.entries.push_back({tmp / "faces/a.obj", "ict", io::Split::train, 0});
  m.entries.push_back({tmp / "faces/b.obj", "ict", io::Split::validation, 0});
  io::write_manifest(tmp / "manifest.csv", m);
  EXPECT_NE(test::read_text(tmp / "manifest.csv").find("faces/a.obj,ict,train"), std::string::npos);
  const auto r = io::read_manifest(tmp / "manifest.csv");
  ASSERT_EQ(r.entries.size(), 2u);
  EXPECT_EQ(r.entries[1].file, tmp / "faces/b.obj");
}

TEST(Dataset, CheckReportsEveryBadMeshOnce) {
  TempDir tmp;
  const mesh::Mesh good = test::quad_grid(3, 3);
  mesh::write_mesh(tmp / "a.obj", good);
  mesh::Mesh other = good;
  other.V(4, 2) = 0.2;  // a second, different face (a copy of a.obj would be refused)
  mesh::write_mesh(tmp / "b.obj", other);
  mesh::write_mesh(tmp / "fewer.obj", test::quad_grid(3, 2));
  // The same surface with vertices 5 and 6 renumbered: same counts, different polygons.
  mesh::Mesh rewired = good;
  for (auto& p : rewired.F)
    for (int& v : p) v = v == 5 ? 6 : (v == 6 ? 5 : v);
  rewired.V.row(5) = good.V.row(6);
  rewired.V.row(6) = good.V.row(5);
  mesh::write_mesh(tmp / "rewired.obj", rewired);
  mesh::Mesh flat = good;
  flat.V.row(5) = flat.V.row(4);
  flat.V.row(9) = flat.V.row(4);
  flat.V.row(8) = flat.V.row(4);
  mesh::write_mesh(tmp / "flat.obj", flat);
  test::write_text(tmp / "nan.obj", "v 0 0 0\nv nan 0 0\n");
  test::write_text(tmp / "m.csv",
                   std::string(kHead) +
                       "a.obj,x,train\nb.obj,x,validation\nfewer.obj,x,train\nrewired.obj,x,train\n"
                       "flat.obj,x,train\nnan.obj,x,train\nmissing.obj,x,train\n");
  const auto report = io::check_dataset(io::read_manifest(tmp / "m.csv"), std::nullopt);
  EXPECT_EQ(report.meshes_ok, 2);
  ASSERT_EQ(report.problems.size(), 5u);
  auto problem_of = [&](const std::string& name) {
    for (const auto& p : report.problems)
      if (p.file == (tmp / name).string()) return p.problem;
    return std::string("<none>");
  };
  EXPECT_EQ(problem_of("fewer.obj"), "vertex count 12, expected 16");
  EXPECT_NE(problem_of("rewired.obj").find("polygon 0 is (0 1 6 4), expected (0 1 5 4)"), std::string::npos);
  EXPECT_NE(problem_of("flat.obj").find("zero-area polygon 3"), std::string::npos);
  EXPECT_NE(problem_of("nan.obj").find("NaN or Inf coordinate at vertex 1"), std::string::npos);
  EXPECT_EQ(problem_of("missing.obj"), "file not found");
  EXPECT_DOUBLE_EQ(report.bbox_max(0), 1.5);
}

TEST(Dataset, LoadFacesConvertsUnitsAndThrowsOnBadMesh) {
  TempDir tmp;
  mesh::write_mesh(tmp / "a.obj", test::quad_grid(2, 2));
  test::write_text(tmp / "m.csv", "# partface-manifest 1\n# unit: cm\nfile,cohort,split\na.obj,x,train\n");
  const auto m = io::read_manifest(tmp / "m.csv");
  const auto ref = io::read_reference(m);
  const auto faces = io::load_faces(m, ref);
  ASSERT_EQ(faces.size(), 1u);
  EXPECT_DOUBLE_EQ(faces[0](8, 1), 20.0);  // 2 cm
  EXPECT_NE(error_of([&] { io::load_faces(m, test::quad_grid(3, 3)); }).find("a.obj: vertex count 9"),
            std::string::npos);
}

TEST(Dataset, AnAutoUnitReadsEachMeshsUnitFromItsSize) {
  TempDir tmp;
  mesh::Mesh head = test::quad_grid(3, 3);
  head.V *= 100.0;  // 283 units across: a head in mm
  mesh::write_mesh(tmp / "mm.obj", head);
  mesh::Mesh in_m = head;
  in_m.V /= 1000.0;  // the same in metres
  mesh::write_mesh(tmp / "m.obj", in_m);
  mesh::Mesh tiny = head;
  tiny.V /= 1e5;  // no unit makes it a head
  mesh::write_mesh(tmp / "tiny.obj", tiny);
  test::write_text(tmp / "a.csv",
                   "# partface-manifest 1\n# unit: auto\nfile,cohort,split\nmm.obj,x,train\nm.obj,y,train\n");
  const auto m = io::read_manifest(tmp / "a.csv");
  EXPECT_EQ(m.unit, "auto");
  const auto faces = io::load_faces(m, io::read_reference(m));
  ASSERT_EQ(faces.size(), 2u);
  EXPECT_LT((faces[0] - faces[1]).cwiseAbs().maxCoeff(), 1e-4);  // float files
  EXPECT_NEAR(faces[1](15, 0), head.V(15, 0), 1e-4);
  EXPECT_GT(head.V(15, 0), 100.0);
  test::write_text(
      tmp / "b.csv",
      "# partface-manifest 1\n# unit: auto\nfile,cohort,split\nmm.obj,x,train\ntiny.obj,y,train\n");
  const auto b = io::read_manifest(tmp / "b.csv");
  const std::string err = error_of([&] { io::load_faces(b, io::read_reference(b)); });
  EXPECT_NE(err.find("tiny.obj: bounding box"), std::string::npos) << err;
  EXPECT_NE(err.find("no head's size"), std::string::npos) << err;
}

TEST(Dataset, LoadFacesRefusesACopyWithinACohort) {
  TempDir tmp;
  mesh::write_mesh(tmp / "a.obj", test::quad_grid(2, 2));
  mesh::write_mesh(tmp / "b.ply", test::quad_grid(2, 2));  // the same face, another file and format
  test::write_text(
      tmp / "m.csv",
      "# partface-manifest 1\n# unit: mm\nfile,cohort,split\na.obj,x,train\nb.ply,x,validation\n");
  const auto m = io::read_manifest(tmp / "m.csv");
  const std::string msg = error_of([&] { io::load_faces(m, io::read_reference(m)); });
  EXPECT_NE(msg.find("b.ply: the same vertices as"), std::string::npos) << msg;
  EXPECT_NE(msg.find("a.obj (manifest line 4, train)"), std::string::npos) << msg;
  // In two cohorts the same mesh is no leak.
  test::write_text(tmp / "n.csv",
                   "# partface-manifest 1\n# unit: mm\nfile,cohort,split\na.obj,x,train\nb.ply,y,train\n");
  const auto n = io::read_manifest(tmp / "n.csv");
  EXPECT_EQ(io::load_faces(n, io::read_reference(n)).size(), 2u);
}

// The JSON envelope every format of the project carries: the format's name and a version in range.
TEST(JsonEnvelope, TheFormatAndAVersionInRangeAreRequired) {
  const auto check = [](const nlohmann::json& j, int first, int last) {
    return test::error_of([&] { io::json_format_version(j, "partface-mask", "mask file", first, last); });
  };
  nlohmann::json j = {{"format", "partface-mask"}, {"version", 2}};
  EXPECT_EQ(io::json_format_version(j, "partface-mask", "mask file", 1, 2), 2);
  EXPECT_EQ(check(j, 1, 1), "unsupported mask file version 2 (this build reads version 1)");
  EXPECT_EQ(check(j, 3, 4), "unsupported mask file version 2 (this build reads 3 to 4)");
  j["version"] = 2.5;
  EXPECT_EQ(check(j, 1, 2), "missing \"version\"");
  j["version"] = 1e40;
  EXPECT_EQ(check(j, 1, 2), "missing \"version\"");
  j.erase("version");
  EXPECT_EQ(check(j, 1, 2), "missing \"version\"");
  const std::string not_a_mask = "not a PartFace mask file (\"format\" must be \"partface-mask\")";
  EXPECT_EQ(check({{"format", "partface-landmarks"}, {"version", 1}}, 1, 2), not_a_mask);
  EXPECT_EQ(check({{"version", 1}}, 1, 2), not_a_mask);
  EXPECT_EQ(check(nlohmann::json::array({1, 2}), 1, 2), not_a_mask);
  EXPECT_EQ(check({{"format", 7}, {"version", 1}}, 1, 2), not_a_mask);
}

TEST(AtomicFile, ExceptionLeavesNoFileAndKeepsTheOldOne) {
  TempDir tmp;
  partface::write_text_atomically(tmp / "out.txt", "old");
  EXPECT_THROW(partface::write_atomically(tmp / "out.txt",
                                          [](const std::filesystem::path& t) {
                                            test::write_text(t, "half");
                                            throw Error("disk on fire");
                                          }),
               Error);
  EXPECT_EQ(test::read_text(tmp / "out.txt"), "old");
  EXPECT_EQ(test::list_files(tmp.path()).size(), 1u);
  // A folder that is a file cannot hold output.
  test::write_text(tmp / "plain", "x");
  const std::string msg = error_of([&] { partface::write_text_atomically(tmp / "plain" / "out.txt", "x"); });
  EXPECT_NE(msg.find("cannot write"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] {
              partface::ensure_writable_dir(tmp / "plain" / "sub");
            }).find("cannot create output folder"),
            std::string::npos);
}

// Found by fuzz_model_file: a corrupt header claimed a dataset of ~10^17 values and the reader tried to
// allocate it. A chunked dataset with huge dimensions and no data written is the same lie in a small file.
TEST(Hdf5, ADatasetClaimingMoreThanTheFileHoldsIsRefusedBeforeAllocating) {
  TempDir tmp;
  const std::string file = (tmp / "liar.h5").string();
  {
    const hid_t f = H5Fcreate(file.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hsize_t dims[2] = {hsize_t{1} << 40, 3}, chunk[2] = {1024, 3};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(plist, 2, chunk);
    const hid_t d = H5Dcreate2(f, "/x", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, plist, H5P_DEFAULT);
    ASSERT_GE(d, 0);
    H5Dclose(d);
    H5Pclose(plist);
    H5Sclose(space);
    H5Fclose(f);
  }
  ASSERT_LT(std::filesystem::file_size(file), 100000u);
  const auto h = io::h5::File::open_read(file);
  const std::string msg = error_of([&] { (void)h.read_matrix("/x"); });
  EXPECT_NE(msg.find(file), std::string::npos) << msg;
  EXPECT_NE(msg.find("dataset /x claims more values than the file holds"), std::string::npos) << msg;
}

// The size check counts stored bytes: a float32 dataset holds twice the values per byte of the file that a
// double one does (a statismo export of a part with many components was refused as "claims more values").
TEST(Hdf5, AFloat32DatasetFillingTheFileReadsBack) {
  TempDir tmp;
  const std::string file = (tmp / "f32.h5").string();
  Eigen::MatrixXd M(300, 200);
  for (Eigen::Index i = 0; i < M.size(); ++i) M.data()[i] = static_cast<double>(i % 977) / 8.0;
  {
    auto f = io::h5::File::create(file);
    f.write_matrix_f32("/m", M);
  }
  ASSERT_LT(std::filesystem::file_size(file), static_cast<std::uintmax_t>(M.size()) * sizeof(double));
  const auto h = io::h5::File::open_read(file);
  EXPECT_EQ(h.read_matrix("/m"), M);  // k / 8 is exact in float
}

// Also from fuzz_model_file: a damaged datatype made libhdf5 allocate a 4 GB conversion buffer, and a
// compact layout with a wrong size made it copy past its buffer. Both are refused before reading.
TEST(Hdf5, DatasetsOfAnotherTypeOrLayoutAreRefused) {
  TempDir tmp;
  const std::string file = (tmp / "odd.h5").string();
  {
    auto f = io::h5::File::create(file);
    f.write_ints("/ints", {1, 2, 3});
  }
  {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hsize_t dims[1] = {4};
    const hid_t space = H5Screate_simple(1, dims, nullptr);
    const hid_t plist = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_layout(plist, H5D_COMPACT);
    const hid_t d = H5Dcreate2(f, "/compact", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, plist, H5P_DEFAULT);
    const double v[4] = {1, 2, 3, 4};
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v);
    H5Dclose(d);
    H5Pclose(plist);
    H5Sclose(space);
    H5Fclose(f);
  }
  const auto h = io::h5::File::open_read(file);
  EXPECT_NE(error_of([&] { (void)h.read_vector("/ints"); }).find("does not hold floating-point values"),
            std::string::npos);
  EXPECT_EQ(h.read_ints("/ints"), (std::vector<int>{1, 2, 3}));
  EXPECT_NE(error_of([&] { (void)h.read_vector("/compact"); }).find("is not stored as PartFace writes it"),
            std::string::npos);
}

namespace {

// Runs f in a child process and returns how it ended: its exit code, or 128 + the signal that killed it.
int in_child(const std::function<void()>& f) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    try {
      f();
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Every file of a folder, hidden ones included, with its content.
std::map<std::string, std::string> contents(const std::filesystem::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& f : test::list_files(dir)) m[f.lexically_relative(dir).string()] = test::read_text(f);
  return m;
}

// Run "old" writes a, b, c; run "new" writes a, b and no c (c is an earlier run's table: removed on commit).
void write_set(const std::filesystem::path& dir, const std::string& run) {
  io::OutputSet out(dir);
  out.stage_text(dir / "model.a", run + " a");
  out.stage_text(dir / "model.b.csv", run + " b");
  if (run == "old")
    out.stage_text(dir / "model.c.csv", run + " c");
  else
    out.remove_on_commit(dir / "model.c.csv");
  out.commit();
}

}  // namespace

// A kill -9 at every point of a commit: the folder then holds the old set or, once the interrupted commit is
// completed (`partface repair`, or the next run), the new one; never a mix, and no temporary file after the
// next run. Readers see the interrupted commit and change nothing.
TEST(OutputSet, AKillAtAnyPointLeavesTheOldSetOrTheNewOne) {
  TempDir tmp;
  const auto dir = tmp.path();
  write_set(dir, "old");
  const auto old_set = contents(dir);
  ASSERT_EQ(old_set.size(), 3u);
  TempDir ref;
  write_set(ref.path(), "old");
  write_set(ref.path(), "new");
  const auto new_set = contents(ref.path());
  ASSERT_EQ(new_set.size(), 2u);  // c removed
  // Killed after the commit point and 0, 1 or 2 renames (the journal is written first).
  for (int n = 0; n <= 2; ++n) {
    SCOPED_TRACE(n);
    const int code = in_child([&] {
      ::setenv("PARTFACE_TEST_KILL_AFTER_RENAMES", std::to_string(n).c_str(), 1);
      write_set(dir, "new");
    });
    ASSERT_EQ(code, 128 + SIGKILL);
    const auto mid = contents(dir);
    EXPECT_NE(mid, new_set);  // on disk, mid-commit
    // A reader finds the interrupted commit of the files it names, and changes nothing.
    EXPECT_EQ(io::interrupted_commits(dir, "model.a").size(), 1u);
    EXPECT_EQ(io::interrupted_commits(dir, "model.c.csv").size(), 1u);  // removed by the new set
    EXPECT_TRUE(io::interrupted_commits(dir, "another.h5").empty());
    EXPECT_EQ(io::interrupted_commits(dir).size(), 1u);
    EXPECT_EQ(contents(dir), mid);
    EXPECT_EQ(io::complete_interrupted_commits(dir), 1);  // what `partface repair` and the next build do
    EXPECT_EQ(contents(dir), new_set);
    EXPECT_TRUE(io::interrupted_commits(dir).empty());
    write_set(dir, "old");
    EXPECT_EQ(contents(dir), old_set);
  }
  // Killed before the commit point (a failure while staging is the same): the old set, with temporaries
  // until the next run of the same outputs removes them.
  const int code = in_child([&] {
    io::OutputSet out(dir);
    out.stage_text(dir / "model.a", "new a");
    out.stage_text(dir / "model.b.csv", "new b");
    ::kill(::getpid(), SIGKILL);
  });
  ASSERT_EQ(code, 128 + SIGKILL);
  EXPECT_EQ(contents(dir).size(), 5u);  // two temporaries beside the old set
  io::complete_interrupted_commits(dir);
  for (const auto& [name, text] : old_set) EXPECT_EQ(test::read_text(dir / name), text);
  write_set(dir, "new");
  EXPECT_EQ(contents(dir), new_set);
  // An exception while staging: the destructor removes the staged files, the old set stays.
  write_set(dir, "old");
  EXPECT_THROW(
      {
        io::OutputSet out(dir);
        out.stage_text(dir / "model.a", "new a");
        throw Error("the second cohort failed");
      },
      Error);
  EXPECT_EQ(contents(dir), old_set);
  // A live process's temporaries are never touched.
  test::write_text(dir / (".model.tmp" + std::to_string(::getpid()) + "_99.a"), "mine");
  partface::remove_stale_temporaries(dir / "model.a");
  EXPECT_TRUE(std::filesystem::exists(dir / (".model.tmp" + std::to_string(::getpid()) + "_99.a")));
}

// A reader arriving while another process is inside its commit (renaming; here slowed to 0.3 s after its
// first rename, as a process killed mid-commit is still being torn down) waits for it: it then finds the new
// set whole, never half of it.
TEST(OutputSet, AReaderWaitsForACommitInProgress) {
  TempDir tmp;
  const auto dir = tmp.path();
  write_set(dir, "old");
  TempDir ref;
  write_set(ref.path(), "old");
  write_set(ref.path(), "new");
  const auto new_set = contents(ref.path());
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("PARTFACE_TEST_PAUSE_AFTER_RENAMES", "1", 1);
    try {
      write_set(dir, "new");
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  ASSERT_GT(pid, 0);
  const auto journal = dir / (".partface-commit." + std::to_string(pid) + ".json");
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!std::filesystem::exists(journal) && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_TRUE(std::filesystem::exists(journal)) << "the writer never reached its commit";
  EXPECT_TRUE(io::interrupted_commits(dir, "model.a").empty());  // what every model reader does first
  EXPECT_EQ(contents(dir), new_set);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

TEST(OutputSet, TargetsOutsideItsFolderOrTwiceAreRefused) {
  TempDir tmp;
  std::filesystem::create_directories(tmp / "sub");
  io::OutputSet out(tmp.path());
  EXPECT_NE(error_of([&] { out.stage(tmp / "sub" / "x.csv"); }).find("not in the output folder"),
            std::string::npos);
  EXPECT_NE(error_of([&] { out.stage(tmp / "sub"); }).find("it is a folder"), std::string::npos);
  out.stage(tmp / "x.csv");
  EXPECT_NE(error_of([&] { out.stage(tmp / "x.csv"); }).find("staged twice"), std::string::npos);
}

// The report's folder: a kill before the swap leaves the old folder, a kill after it the new one; the next
// run removes every staging folder left behind.
TEST(StagedFolder, AKillLeavesTheOldFolderOrTheNewOneAndTheNextRunCleansUp) {
  TempDir tmp;
  const auto target = tmp / "report";
  const auto write_report = [&](const std::string& run, bool kill_before_commit) {
    io::StagedFolder f(target);
    test::write_text(f.path() / "index.md", run);
    std::filesystem::create_directories(f.path() / "tables");
    test::write_text(f.path() / "tables" / "t.csv", run + " table");
    if (kill_before_commit) ::kill(::getpid(), SIGKILL);
    f.commit();
  };
  write_report("first", false);  // no target yet: a plain rename
  EXPECT_EQ(test::read_text(target / "index.md"), "first");
  ASSERT_EQ(in_child([&] { write_report("second", true); }), 128 + SIGKILL);
  EXPECT_EQ(contents(target),
            (std::map<std::string, std::string>{{"index.md", "first"}, {"tables/t.csv", "first table"}}));
  ASSERT_EQ(in_child([&] {
              ::setenv("PARTFACE_TEST_KILL_AFTER_RENAMES", "1", 1);
              write_report("third", false);
            }),
            128 + SIGKILL);
  EXPECT_EQ(contents(target),
            (std::map<std::string, std::string>{{"index.md", "third"}, {"tables/t.csv", "third table"}}));
  // The third run removed the second's staging folder when it started; its own, holding the old report, is
  // left by the kill.
  EXPECT_EQ(test::list_files(tmp.path()).size(), 4u);
  write_report("fourth", false);
  EXPECT_EQ(contents(tmp.path()),
            (std::map<std::string, std::string>{{"report/index.md", "fourth"},
                                                {"report/tables/t.csv", "fourth table"}}));
  // Without commit the target stays as it was and nothing is left.
  {
    io::StagedFolder f(target);
    test::write_text(f.path() / "index.md", "never");
  }
  EXPECT_EQ(test::read_text(target / "index.md"), "fourth");
  EXPECT_EQ(test::list_files(tmp.path()).size(), 2u);
  test::write_text(tmp / "file", "x");
  EXPECT_NE(error_of([&] { io::StagedFolder f(tmp / "file"); }).find("not a folder"), std::string::npos);
}

// The weighted column sum (the linear baselines' edits, several at once): every path this CPU runs gives
// the same bits, each output the sum of its nonzero terms in column order. The AVX2 path takes outputs four
// at a time and rows 8 (double) or 16 (float) at a time, so the counts cover full tiles and every remainder.
// Many weight vectors at once: column j of weighted_column_sums is weighted_column_sum of X's column j bit
// for bit, on one thread and in row blocks on three (rows not a multiple of the blocks, of the kernel's tiles
// or of 64; some weights 0), and a wrong weight count is refused.
TEST(Kernels, WeightedColumnSumsAreEachColumnsSum) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const Eigen::Index n = 1001, k = 23;
  Eigen::MatrixXd A(n, k), X(k, 6);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = U(rng);
  for (Eigen::Index i = 0; i < X.size(); ++i) X.data()[i] = i % 5 == 2 ? 0.0 : U(rng) * 3.0;
  for (const int threads : {1, 3}) {
    const Eigen::MatrixXd Y = partface::weighted_column_sums(A, X, threads);
    ASSERT_EQ(Y.rows(), n);
    ASSERT_EQ(Y.cols(), X.cols());
    for (Eigen::Index j = 0; j < X.cols(); ++j) {
      const Eigen::VectorXd y = partface::weighted_column_sum(A, X.col(j));
      EXPECT_EQ(std::memcmp(Y.col(j).data(), y.data(), sizeof(double) * static_cast<std::size_t>(n)), 0)
          << "column " << j << ", " << threads << " threads";
    }
  }
  EXPECT_EQ(partface::weighted_column_sums(A, Eigen::MatrixXd(k, 0)).cols(), 0);
  EXPECT_THROW(partface::weighted_column_sums(A, Eigen::MatrixXd::Ones(k + 1, 2)), partface::Error);
}

TEST(Kernels, WeightedColumnsGiveTheSameBitsOnEveryPath) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int compared = 0;
  for (const std::size_t m : {1, 2, 3, 4, 7, 9})
    for (const std::ptrdiff_t n : {1, 3, 4, 7, 8, 37, 480}) {
      const std::size_t count = 9;
      std::vector<std::vector<double>> data(count, std::vector<double>(static_cast<std::size_t>(n)));
      std::vector<const double*> cols;
      for (auto& c : data) {
        for (double& e : c) e = U(rng) * 1e3;
        cols.push_back(c.data());
      }
      std::vector<double> w(m * count);
      for (std::size_t k = 0; k < w.size(); ++k) w[k] = k % 4 == 1 ? 0.0 : U(rng) / 7.0;  // some skipped
      std::vector<double> start(m * static_cast<std::size_t>(n));
      for (double& e : start) e = U(rng);
      std::vector<double> expected = start;
      for (std::size_t j = 0; j < m; ++j)
        for (std::size_t k = 0; k < count; ++k)
          for (std::ptrdiff_t r = 0; r < n; ++r) {
            if (w[j * count + k] == 0) continue;
            volatile double term = w[j * count + k] * cols[k][r];  // rounded before the add, as the kernel's
            expected[j * static_cast<std::size_t>(n) + static_cast<std::size_t>(r)] += term;
          }
      for (const partface::Isa isa :
           {partface::Isa::best, partface::Isa::avx2, partface::Isa::sse2, partface::Isa::portable}) {
        if (!partface::cpu_runs(isa)) continue;
        std::vector<double> x = start;
        std::vector<double*> xs;
        for (std::size_t j = 0; j < m; ++j) xs.push_back(x.data() + j * static_cast<std::size_t>(n));
        partface::add_weighted_columns(xs.data(), m, n, cols.data(), w.data(), count, isa);
        EXPECT_EQ(std::memcmp(x.data(), expected.data(), x.size() * sizeof(double)), 0)
            << "path " << static_cast<int>(isa) << ", n " << n;
        ++compared;
      }
    }
  EXPECT_GE(compared, 6 * 7 * 3);
  // Single precision (the fast blend's responses): the same rule, the same bits on every path; m outputs of
  // 1003 rows (62 tiles of 16 and a remainder), weights of output j: (0.3 + j, -1.7), except output 2: (0,
  // 0), starting at -0, which a skipped term leaves as it is (adding 0 * a would give +0 where a > 0).
  std::vector<float> a(1003), b(1003);
  for (std::size_t r = 0; r < a.size(); ++r)
    a[r] = static_cast<float>(U(rng)), b[r] = static_cast<float>(U(rng));
  const float* fc[2] = {a.data(), b.data()};
  for (const std::size_t m : {1, 2, 5}) {
    std::vector<float> fw;
    for (std::size_t j = 0; j < m; ++j)
      fw.insert(fw.end(), {j == 2 ? 0.0f : 0.3f + static_cast<float>(j), j == 2 ? 0.0f : -1.7f});
    const auto start = [](std::size_t j) { return j == 2 ? -0.0f : 0.5f; };
    std::vector<std::vector<float>> want;
    for (std::size_t j = 0; j < m; ++j) want.emplace_back(a.size(), start(j));
    for (std::size_t j = 0; j < m; ++j)
      for (std::size_t r = 0; r < a.size(); ++r)
        for (std::size_t k = 0; k < 2; ++k) {
          if (fw[2 * j + k] == 0) continue;
          volatile float t = fw[2 * j + k] * fc[k][r];
          want[j][r] += t;
        }
    for (const partface::Isa isa :
         {partface::Isa::best, partface::Isa::avx2, partface::Isa::sse2, partface::Isa::portable}) {
      if (!partface::cpu_runs(isa)) continue;
      std::vector<std::vector<float>> y;
      for (std::size_t j = 0; j < m; ++j) y.emplace_back(a.size(), start(j));
      std::vector<float*> yp;
      for (auto& v : y) yp.push_back(v.data());
      partface::add_weighted_columns(yp.data(), m, static_cast<std::ptrdiff_t>(a.size()), fc, fw.data(), 2,
                                     isa);
      for (std::size_t j = 0; j < m; ++j)
        EXPECT_EQ(std::memcmp(y[j].data(), want[j].data(), a.size() * sizeof(float)), 0)
            << static_cast<int>(isa) << ", m " << m << ", output " << j;
    }
  }
}

// Background work records its progress and the waiter draws it: the last state drawn is the work's last
// report (done == total), the result comes back, and a throw reaches the waiter after an open bar is closed.
TEST(Background, TheWaiterDrawsTheWorksProgressAndGetsItsResult) {
  partface::Background<int> work("counting", [](const partface::Reporter& r) {
    partface::Progress p(r, "steps", 4);
    for (int i = 0; i < 4; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(120));
      p.step();
    }
    return 42;
  });
  std::vector<std::pair<std::string, std::size_t>> drawn;
  partface::Reporter terminal;
  terminal.progress = [&](const std::string& stage, std::size_t done, std::size_t) {
    drawn.emplace_back(stage, done);
  };
  EXPECT_EQ(work.wait(terminal), 42);
  ASSERT_FALSE(drawn.empty());
  EXPECT_EQ(drawn.back().first, "counting: steps");
  EXPECT_EQ(drawn.back().second, 4u);
  EXPECT_GE(work.seconds(), 0.4);
}

TEST(Background, AThrowReachesTheWaiterAndClosesAnOpenBar) {
  partface::Background<int> work("failing", [](const partface::Reporter& r) -> int {
    r.progress("steps", 1, 10);  // a bar left open (a Progress would close it as it unwinds)
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    throw partface::Error("a.ply: broken");
  });
  std::vector<std::string> notes;
  partface::Reporter terminal;
  terminal.progress = [](const std::string&, std::size_t, std::size_t) {};
  terminal.note = [&](const std::string& line) { notes.push_back(line); };
  try {
    work.wait(terminal);
    FAIL() << "no throw";
  } catch (const partface::Error& e) {
    EXPECT_STREQ(e.what(), "a.ply: broken");
  }
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_EQ(notes[0], "");
}
