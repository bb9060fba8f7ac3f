// The partface command end to end: exit codes, one-line errors, nothing half-written, reproducible output.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <array>
#include <cstdio>

#include "partface/mesh/io.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::TempDir;
namespace fs = std::filesystem;

namespace {

struct CmdResult {
  int code;
  std::string out;  // stdout and stderr
};

CmdResult run(const std::string& args) {
  const std::string cmd = std::string(PARTFACE_CLI) + " " + args + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe)) out += buf.data();
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), out};
}

// The error line of a failed run: "partface: error: ..." alone, no crash.
void expect_clean_failure(const CmdResult& r, std::initializer_list<std::string> fragments) {
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_EQ(r.out.rfind("partface: error: ", 0), 0u) << r.out;
  for (const auto& f : fragments) EXPECT_NE(r.out.find(f), std::string::npos) << r.out;
}

const char* kHead = "# partface-manifest 1\n# unit: mm\nfile,cohort,split\n";

}  // namespace

TEST(Cli, CheckReportsAGoodDataset) {
  TempDir tmp;
  for (const char* n : {"a.obj", "b.obj", "c.obj"}) mesh::write_mesh(tmp / n, test::quad_grid(3, 3));
  test::write_text(tmp / "m.csv", std::string(kHead) + "a.obj,f,train\nb.obj,f,validation\nc.obj,m,train\n");
  const CmdResult r = run("check -q " + (tmp / "m.csv").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 meshes, one topology: 16 vertices, 9 polygons"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cohort f            train    1  validation    1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("x [-1.5, 1.5]"), std::string::npos) << r.out;
}

TEST(Cli, CheckPrintsOneLinePerBadFileAndFails) {
  TempDir tmp;
  mesh::write_mesh(tmp / "a.obj", test::quad_grid(3, 3));
  mesh::write_mesh(tmp / "b.obj", test::quad_grid(3, 2));
  test::write_text(tmp / "c.obj", "v 0 0 0\nv 0 inf 0\n");
  test::write_text(tmp / "m.csv",
                   std::string(kHead) + "a.obj,x,train\nb.obj,x,train\nc.obj,x,validation\nd.obj,x,train\n");
  const CmdResult r = run("check -q " + (tmp / "m.csv").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find((tmp / "b.obj").string() + ": vertex count 12, expected 16\n"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find((tmp / "c.obj").string() + ": NaN or Inf coordinate at vertex 1\n"),
            std::string::npos);
  EXPECT_NE(r.out.find((tmp / "d.obj").string() + ": file not found\n"), std::string::npos);
  EXPECT_NE(r.out.find("3 of 4 meshes failed the check"), std::string::npos);
}

TEST(Cli, BadManifestAndMaskFailCleanly) {
  TempDir tmp;
  mesh::write_mesh(tmp / "a.obj", test::quad_grid(3, 3));
  test::write_text(tmp / "dup.csv", std::string(kHead) + "a.obj,x,train\na.obj,x,validation\n");
  expect_clean_failure(run("check -q " + (tmp / "dup.csv").string()), {"dup.csv:5: duplicate entry 'a.obj'"});
  test::write_text(tmp / "split.csv", std::string(kHead) + "a.obj,x,testing\n");
  expect_clean_failure(run("check -q " + (tmp / "split.csv").string()), {"unknown split 'testing'"});
  expect_clean_failure(run("check -q " + (tmp / "none.csv").string()), {"none.csv: file not found"});
  test::write_text(tmp / "ok.csv", std::string(kHead) + "a.obj,x,train\n");
  const fs::path mask = test::source_dir() / "scans/ict/mask.json";
  expect_clean_failure(run("check -q " + (tmp / "ok.csv").string() + " --mask " + mask.string()),
                       {"mask.json: mask is for 11248 vertices, the mesh has 16"});
}

TEST(Cli, SampleIctIsSeededAndWritesAManifest) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const std::string base = "sample-ict -q --ict " + dir.string() + " --train 3 --validation 1 ";
  ASSERT_EQ(run(base + "--seed 5 --out " + (tmp / "a").string()).code, 0);
  ASSERT_EQ(run(base + "--seed 5 --out " + (tmp / "b").string()).code, 0);
  ASSERT_EQ(run(base + "--seed 6 --out " + (tmp / "c").string()).code, 0);
  const auto files = test::list_files(tmp / "a");
  ASSERT_EQ(files.size(), 6u);  // 4 faces, manifest, weights
  for (const auto& f : files) {
    const fs::path rel = fs::relative(f, tmp / "a");
    EXPECT_EQ(test::read_text(f), test::read_text(tmp / "b" / rel)) << rel;
  }
  EXPECT_NE(test::read_text(tmp / "a/faces/train_000.ply"), test::read_text(tmp / "c/faces/train_000.ply"));
  EXPECT_EQ(test::read_text(tmp / "a/manifest.csv"),
            "# partface-manifest 1\n# unit: mm\nfile,cohort,split\nfaces/train_000.ply,ict,train\n"
            "faces/train_001.ply,ict,train\nfaces/train_002.ply,ict,train\nfaces/"
            "validation_000.ply,ict,validation\n");
  // The faces are in mm and pass the check.
  const CmdResult check = run("check -q " + (tmp / "a/manifest.csv").string() + " --mask " +
                              (test::source_dir() / "scans/ict/mask.json").string());
  EXPECT_EQ(check.code, 0) << check.out;
  EXPECT_NE(check.out.find("every vertex has a part: yes (11248 of 11248)"), std::string::npos) << check.out;
}

TEST(Cli, SampleIctWithoutDataSaysWhereToGetItAndWritesNothing) {
  TempDir tmp;
  expect_clean_failure(run("sample-ict --ict /nonexistent --out " + (tmp / "out").string()),
                       {"--ict /nonexistent", "ICT-FaceKit"});
  EXPECT_FALSE(fs::exists(tmp / "out"));
}

TEST(Cli, MeasurePrintsAllThirtyThreeAsTableOrCsv) {
  PARTFACE_REQUIRE_ICT(dir);
  const std::string mesh = (dir / "generic_neutral_mesh.obj").string();
  const CmdResult table = run("measure " + mesh);
  ASSERT_EQ(table.code, 0) << table.out;
  EXPECT_NE(table.out.find("reading it as centimetres"), std::string::npos);
  EXPECT_NE(table.out.find("LL     lip length"), std::string::npos) << table.out;
  EXPECT_EQ(table.out.find("outside the norm"), std::string::npos) << table.out;
  TempDir tmp;
  const CmdResult csv = run("measure --unit cm " + mesh + " --out " + (tmp / "m.csv").string());
  ASSERT_EQ(csv.code, 0) << csv.out;
  const std::string text = test::read_text(tmp / "m.csv");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 34);
  EXPECT_NE(text.find("OBW,orbits biocular width,89.1"), std::string::npos) << text;
}

TEST(Cli, MeasureFailuresAreOneLine) {
  TempDir tmp;
  expect_clean_failure(run("measure " + (tmp / "nope.obj").string()), {"nope.obj: file not found"});
  mesh::write_mesh(tmp / "small.obj", test::quad_grid(3, 3));
  expect_clean_failure(run("measure --unit mm " + (tmp / "small.obj").string()),
                       {"small.obj: has 16 vertices; the landmarks are for 11248"});
  expect_clean_failure(run("measure --unit furlong " + (tmp / "small.obj").string()),
                       {"unknown unit 'furlong'"});
  expect_clean_failure(
      run("measure --unit mm --landmarks " + (tmp / "lm.json").string() + " " + (tmp / "small.obj").string()),
      {"lm.json: file not found"});
}

TEST(Cli, RenderPartsWritesAPngOrNothing) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const CmdResult ok = run("render-parts --ict " + dir.string() + " --width 400 --height 200 --out " +
                           (tmp / "p.png").string());
  ASSERT_EQ(ok.code, 0) << ok.out;
  const std::string png = test::read_text(tmp / "p.png");
  ASSERT_GT(png.size(), 1000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  expect_clean_failure(
      run("render-parts --ict " + dir.string() + " --out " + (tmp / "missing_dir/p.png").string()),
      {"p.png: cannot write", "does not exist"});
  expect_clean_failure(
      run("render-parts --ict " + dir.string() + " --width 0 --out " + (tmp / "z.png").string()),
      {"figure size must be positive"});
  EXPECT_EQ(test::list_files(tmp.path()).size(), 1u);
}

TEST(Cli, UnknownSubcommandOrOptionIsAUsageError) {
  const CmdResult r = run("frobnicate");
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(run("check").code != 0, true);
}

// The main job on a small dataset: every image the page links exists and is a PNG, and headless Chromium
// loads the page with every image decoded (natural width > 0) and every table present.
TEST(Cli, ReportWritesAPageWhoseImagesAndTablesLoadInChromium) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const auto data = tmp / "data";
  ASSERT_EQ(
      run("sample-ict -q --ict " + dir.string() + " --train 14 --validation 3 --out " + data.string()).code,
      0);
  const auto out = tmp / "report";
  const CmdResult r = run("report --quiet --manifest " + (data / "manifest.csv").string() + " --out " +
                          out.string() + " --count 30 --splocs-components 6 --clusters 5");
  ASSERT_EQ(r.code, 0) << r.out;
  for (int s = 1; s <= 9; ++s)
    EXPECT_NE(r.out.find("[report " + std::to_string(s) + "/9]"), std::string::npos) << r.out;
  ASSERT_TRUE(fs::exists(out / "index.html"));
  ASSERT_TRUE(fs::exists(out / "index.md"));
  const std::string html = test::read_text(out / "index.html");
  // Every <img src="..."> exists and starts with the PNG signature.
  std::size_t pos = 0;
  int images = 0;
  while ((pos = html.find("<img src=\"", pos)) != std::string::npos) {
    pos += 10;
    const std::string src = html.substr(pos, html.find('"', pos) - pos);
    const std::string bytes = test::read_text(out / src);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << src;
    ++images;
  }
  EXPECT_GE(images, 10);
  const int tables = static_cast<int>([&] {
    int n = 0;
    for (std::size_t p = 0; (p = html.find("<table>", p)) != std::string::npos; ++p) ++n;
    return n;
  }());
  EXPECT_GE(tables, 8);
  // Headless Chromium: a copy of the page with a probe that records what the browser decoded.
  std::string probe = html;
  probe.insert(probe.rfind("</body>"),
               "<script>window.addEventListener('load',function(){var im=document.images,ok=0;"
               "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;}"
               "var d=document.createElement('div');d.id='probe';d.setAttribute('data-images',im.length);"
               "d.setAttribute('data-loaded',ok);d.setAttribute('data-tables',"
               "document.getElementsByTagName('table').length);document.body.appendChild(d);});</script>");
  test::write_text(out / "probe.html", probe);
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium not installed";
  const std::string cmd =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --allow-file-access-from-files "
      "--virtual-time-budget=10000 --dump-dom 'file://" +
      (out / "probe.html").string() + "' 2>/dev/null";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  std::string dom;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe)) dom += buf.data();
  ::pclose(pipe);
  const std::string expect = "<div id=\"probe\" data-images=\"" + std::to_string(images) +
                             "\" data-loaded=\"" + std::to_string(images) + "\" data-tables=\"" +
                             std::to_string(tables) + "\">";
  EXPECT_NE(dom.find(expect), std::string::npos) << "expected " << expect << " in the DOM:\n"
                                                 << dom.substr(0, 400);
}
