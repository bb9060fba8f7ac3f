// The partface command end to end: exit codes, one-line errors, nothing half-written, reproducible output.
#include <gtest/gtest.h>

#include <random>

#include <sys/wait.h>
#include <array>
#include <chrono>
#include <cstdio>

#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "commands.hpp"
#include "partface/base/hash.hpp"
#include "partface/base/version.hpp"
#include "partface/build/build.hpp"
#include "partface/data/ict.hpp"
#include "partface/data/raw_scan.hpp"
#include "partface/experiments/tables.hpp"
#include "partface/io/hdf5.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/align.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"
#include "partface/model/model_file.hpp"
#include "partface/parts/mask.hpp"
#include "partface/registration/register_scan.hpp"
#include "partface/registration/register_scans.hpp"
#include "partface/viewer/figure.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::TempDir;
namespace fs = std::filesystem;

namespace {

struct CmdResult {
  int code;
  std::string out;  // stdout and stderr
};

// Runs a shell command line; its stdout and stderr, and its exit code (128 + signal when killed).
CmdResult run_shell(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe)) out += buf.data();
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status), out};
}

CmdResult run(const std::string& args) {
  return run_shell(std::string(PARTFACE_CLI) + " " + args);
}

// ICT faces sampled into tmp/data (train + 2 validation) and, unless build_flags is "-", a model built from
// them at tmp/model.h5. Returns the manifest.
fs::path sample_and_build(const fs::path& ict, const fs::path& tmp, int train,
                          const std::string& build_flags) {
  const fs::path data = tmp / "data";
  const CmdResult s = run("sample-ict -q --ict " + ict.string() + " --train " + std::to_string(train) +
                          " --validation 2 --out " + data.string());
  EXPECT_EQ(s.code, 0) << s.out;
  if (build_flags != "-") {
    const CmdResult b = run("build -q " + build_flags + " " + (data / "manifest.csv").string() + " --out " +
                            (tmp / "model.h5").string());
    EXPECT_EQ(b.code, 0) << b.out;
  }
  return data / "manifest.csv";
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
  int k = 0;
  for (const char* n : {"a.obj", "b.obj", "c.obj"}) {
    mesh::Mesh g = test::quad_grid(3, 3);
    g.V(5, 2) = 0.01 * ++k;  // three different faces (a copy would be refused)
    mesh::write_mesh(tmp / n, g);
  }
  test::write_text(tmp / "m.csv", std::string(kHead) + "a.obj,f,train\nb.obj,f,validation\nc.obj,m,train\n");
  const CmdResult r = run("check -q " + (tmp / "m.csv").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("3 meshes, one topology: 16 vertices, 9 polygons"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cohort f            train    1  validation    1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("x [-1.5, 1.5]"), std::string::npos) << r.out;
}

// A copy of a train face listed again (here as a validation face, through a hard link) is refused by check,
// naming both rows (build refuses it in io::load_faces, test_io); the same mesh in another cohort is not a
// leak.
TEST(Cli, CheckAndBuildRefuseACopiedFace) {
  TempDir tmp;
  mesh::Mesh a = test::quad_grid(3, 3), b = a;
  b.V(5, 2) = 0.3;
  mesh::write_mesh(tmp / "a.obj", a);
  mesh::write_mesh(tmp / "b.obj", b);
  mesh::write_mesh(tmp / "c.ply", a);  // the same face in another format
  mesh::write_mesh(tmp / "d.obj", a);
  fs::create_hard_link(tmp / "b.obj", tmp / "link.obj");
  test::write_text(tmp / "m.csv",
                   std::string(kHead) +
                       "a.obj,f,train\nb.obj,f,train\nc.ply,f,validation\nlink.obj,f,validation\n"
                       "d.obj,m,train\n");
  const CmdResult r = run("check -q " + (tmp / "m.csv").string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find((tmp / "c.ply").string() + ": the same vertices as " + (tmp / "a.obj").string() +
                       " (manifest line 4, train)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find((tmp / "link.obj").string() + ": the same vertices as " + (tmp / "b.obj").string()),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("2 of 5 meshes failed the check"), std::string::npos) << r.out;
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
  EXPECT_NE(table.out.find("a head in cm"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("LL     lip length"), std::string::npos) << table.out;
  EXPECT_EQ(table.out.find("outside the norm"), std::string::npos) << table.out;
  TempDir tmp;
  const CmdResult csv = run("measure --unit cm " + mesh + " --out " + (tmp / "m.csv").string());
  ASSERT_EQ(csv.code, 0) << csv.out;
  const std::string text = test::read_text(tmp / "m.csv");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 34);
  EXPECT_NE(text.find("OBW,orbits biocular width,89.1"), std::string::npos) << text;
  // The same head in metres and in millimetres reads the same under --unit auto; a size no unit explains
  // fails.
  mesh::Mesh head = mesh::read_mesh(mesh);
  const auto ob = [&](const mesh::Mesh& m, const std::string& name) {
    mesh::write_mesh(tmp / name, m);
    const CmdResult r = run("measure --csv " + (tmp / name).string());
    EXPECT_EQ(r.code, 0) << r.out;
    return r.out.substr(r.out.find("OBW,"), 34);
  };
  mesh::Mesh metres = head, millimetres = head, odd = head;
  metres.V *= 0.01;
  millimetres.V *= 10.0;
  // 3 units across: 3 mm, 3 cm or 3 m is no head.
  odd.V *= 3.0 / (head.V.colwise().maxCoeff() - head.V.colwise().minCoeff()).norm();
  const std::string in_cm = ob(head, "cm.obj");
  EXPECT_EQ(ob(metres, "m.obj"), in_cm);
  EXPECT_EQ(ob(millimetres, "mm.obj"), in_cm);
  mesh::write_mesh(tmp / "odd.obj", odd);
  const CmdResult bad = run("measure " + (tmp / "odd.obj").string());
  expect_clean_failure(bad, {"odd.obj: bounding box", "no head's size in mm, cm or m", "--unit"});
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
  test::write_text(tmp / "plain", "a file, not a folder");
  expect_clean_failure(run("render-parts --ict " + dir.string() + " --out " + (tmp / "plain/p.png").string()),
                       {"p.png: cannot write", "cannot be created"});
  expect_clean_failure(
      run("render-parts --ict " + dir.string() + " --width 0 --out " + (tmp / "z.png").string()),
      {"figure size must be positive"});
  // No display: one line saying how to run it, not VTK's crash.
  expect_clean_failure(run_shell("env -u DISPLAY " + std::string(PARTFACE_CLI) + " render-parts --ict " +
                                 dir.string() + " --out " + (tmp / "q.png").string()),
                       {"no X display", "xvfb-run -a"});
  EXPECT_EQ(test::list_files(tmp.path()).size(), 2u);  // p.png and plain
}

TEST(Cli, UnknownSubcommandOrOptionIsAUsageError) {
  const CmdResult r = run("frobnicate");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("frobnicate"), std::string::npos) << r.out;
  const CmdResult option = run("check --frobnicate manifest.csv");
  EXPECT_NE(option.code, 0);
  EXPECT_NE(option.out.find("--frobnicate"), std::string::npos) << option.out;
  EXPECT_NE(run("check").code, 0);  // the manifest is required
}

// The heavy commands start again on transparent huge pages, but only those, only when the kernel has them
// and only when the user did not set glibc's tunable; the user's other tunables are kept, and the second
// start gets them back exactly (unset stays unset).
TEST(Cli, HugePageRestartKeepsTheUsersTunables) {
  const std::string madvise = "always [madvise] never";
  const auto r = app::huge_page_restart("report", nullptr, madvise);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->tunables, "glibc.malloc.hugetlb=1");
  EXPECT_FALSE(app::tunables_before_restart(r->marker).has_value());  // was unset: unset again
  const auto kept = app::huge_page_restart("build", "glibc.malloc.check=3", madvise);
  ASSERT_TRUE(kept.has_value());
  EXPECT_EQ(kept->tunables, "glibc.malloc.check=3:glibc.malloc.hugetlb=1");
  EXPECT_EQ(app::tunables_before_restart(kept->marker), std::optional<std::string>("glibc.malloc.check=3"));
  const auto empty = app::huge_page_restart("experiment", "", madvise);  // set but empty: set but empty again
  ASSERT_TRUE(empty.has_value());
  EXPECT_EQ(empty->tunables, "glibc.malloc.hugetlb=1");
  EXPECT_EQ(app::tunables_before_restart(empty->marker), std::optional<std::string>(""));
  EXPECT_FALSE(app::huge_page_restart("figure", "glibc.malloc.hugetlb=0", madvise));  // the user's choice
  EXPECT_FALSE(app::huge_page_restart("report", nullptr, "always madvise [never]"));  // no huge pages
  EXPECT_FALSE(app::huge_page_restart("report", nullptr, ""));                        // no such file
  EXPECT_TRUE(app::huge_page_restart("edit", nullptr, madvise));  // a dense template's edit reads 0.3 GB
  for (const char* light : {"measure", "check", "info", "--version"})
    EXPECT_FALSE(app::huge_page_restart(light, nullptr, madvise)) << light;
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
  // --dge vertex, the paper's D_GE: on 14 train faces the area-weighted selection leaves out Fig. 12's BB.
  const CmdResult r = run("report --manifest " + (data / "manifest.csv").string() + " --out " + out.string() +
                          " --count 30 --splocs-components 6 --clusters 5 --dge vertex");
  ASSERT_EQ(r.code, 0) << r.out;
  for (int s = 1; s <= 13; ++s)
    EXPECT_NE(r.out.find("[report " + std::to_string(s) + "/13]"), std::string::npos) << r.out;
  // The work beside the stages shows its progress when a stage waits for it, at the least its end (on a
  // pipe: the final line), named after the work; so do the locality figures (each a render of every head).
  for (const char* done : {"[Table 3's variants: selection study] 100% (15/15)",
                           "[Fig. 15: random edits (open and closed loop)] 100% (30/30)",
                           "[Fig. 15 at ours' budget: random edits (open loop)] 100% (30/30)",
                           "[the model with every eigenvector: random edits (open loop)] 100% (30/30)",
                           "[locality figures] 100% (3/3)", "[faces, shaded] 100% (3/3)"})
    EXPECT_NE(r.out.find(done), std::string::npos) << done << " missing:\n" << r.out;
  ASSERT_TRUE(fs::exists(out / "index.html"));
  // The shaded figures (Fig. 4, 7, 13, the close-ups beside Fig. 9-12) are on the page, and each regenerates
  // from its state file byte for byte.
  for (const char* name :
       {"fig4_generated_parts", "fig7_all_measurements", "fig13_random_faces", "fig9_lip_length_closeup",
        "fig10_nose_breadth_closeup", "fig12_bizygomatic_breadth_closeup"}) {
    SCOPED_TRACE(name);
    const fs::path png = out / "figures" / (std::string(name) + ".png");
    EXPECT_NE(test::read_text(out / "index.html").find(std::string("figures/") + name + ".png"),
              std::string::npos);
    const CmdResult again =
        run("figure --state " + (out / "figures" / (std::string(name) + ".json")).string() + " --out " +
            (tmp / "again.png").string());
    ASSERT_EQ(again.code, 0) << again.out;
    EXPECT_TRUE(test::read_text(png) == test::read_text(tmp / "again.png")) << "not the same bytes";
  }
  // The locality fields carry the crease field; the locality section lists every measurement alone.
  EXPECT_NE(test::read_text(out / "tables/locality_every.csv")
                .find("measurement,home,method,share_outside_home,share_beyond_face\n"),
            std::string::npos);
  ASSERT_TRUE(fs::exists(out / "index.md"));
  const std::string html = test::read_text(out / "index.html");
  // Table 3 three ways (in-sample, held out, landmark noise), each variant's rows in its CSV; SPLOCS says
  // which rest shape and extent rule it used.
  EXPECT_NE(html.find("Table 3 held out, and with landmark noise"), std::string::npos);
  EXPECT_EQ(test::read_text(out / "tables/table3_variants.csv").find("variant,part,count,stop_reason"), 0u);
  EXPECT_NE(html.find("rest shape the mean of the train faces"), std::string::npos);
  EXPECT_NE(html.find("largest bounding-box extent of any train face"), std::string::npos);
  // Fig. 15 again at ours' coefficient budget: one row per budgeted baseline, named with the budget.
  const std::string budget = test::read_text(out / "tables/fig15_equal_budget_summary.csv");
  for (const char* m : {"global-", "splocs-local-", "splocs-local-refit-", "cpca-"})
    EXPECT_NE(budget.find(std::string(",") + m), std::string::npos) << m << " missing:\n" << budget;
  // The differences with the paper, each row with its evidence: Table 1, the error at 0 eigenvectors,
  // Table 3, Fig. 6 / 14, Fig. 15.
  EXPECT_NE(html.find("Where this differs from the paper"), std::string::npos);
  const std::string differences = test::read_text(out / "tables/differences.csv");
  for (const char* what : {"Table 1: mask eigenvectors", "error at 0 eigenvectors", "Table 3", "Fig. 6",
                           "Fig. 15 (open loop): ranking"})
    EXPECT_NE(differences.find(std::string("\n") + what), std::string::npos) << what << ":\n" << differences;
  // Table 1 under both D_GE weightings, the model's said.
  EXPECT_NE(html.find("This model's D_GE weighs the vertices by vertex (the paper's, --dge vertex)"),
            std::string::npos);
  EXPECT_NE(html.find("its part PCAs weighing the vertices alike (the paper's)"), std::string::npos);
  const std::string weighting = test::read_text(out / "tables/table1_weighting.csv");
  EXPECT_EQ(
      weighting.find("weighting,eyes,nose,mouth,ears,mask,error_at_zero_mm,final_error_mm,stop\nvertex,"), 0u)
      << weighting;
  EXPECT_NE(weighting.find("\narea,"), std::string::npos) << weighting;
  // The run-time table also times the work done beside the stages (Table 3's variants, the model with
  // every eigenvector), which the stages' own rows no longer hold.
  for (const char* what : {"| beside the stages: Table 3's variants |",
                           "| beside the stages: Fig. 15's edits (both protocols) |",
                           "| beside the stages: the model with every eigenvector and its edits |"})
    EXPECT_NE(test::read_text(out / "index.md").find(what), std::string::npos) << what;
  EXPECT_NE(test::read_text(out / "index.md")
                .find("--skip held-out,equal-budget,every-eigenvector leaves them out"),
            std::string::npos);  // the run-time section says how to leave the checks out
  // The drawing stages run while Fig. 15's edits do, each into a page of its own: the sections still come
  // in the page's order.
  std::size_t at = 0;
  for (const char* section :
       {"<h2>Fig. 15: 30 random edits", "<h2>Fig. 15 at one coefficient budget", "<h2>Locality: Fig. 9-12",
        "<h2>Fig. 16:", "<h2>Faces, shaded", "<h2>Parts, transition rings",
        "<h2>Where this differs from the paper", "<h2>Run time"}) {
    const std::size_t found = html.find(section, at);
    EXPECT_NE(found, std::string::npos) << section << " missing or out of order";
    if (found != std::string::npos) at = found;
  }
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

// --skip leaves out the work that checks the paper (Table 3 held out, Fig. 15 at one budget, the model with
// every eigenvector): none of it runs (no progress line, no table), the page says so where it would be, and
// the rest of the report is written; an unknown name is a usage error that writes nothing.
TEST(Cli, ReportSkipsTheCheckingWorkItIsAskedTo) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path manifest = sample_and_build(dir, tmp.path(), 8, "-");
  const fs::path out = tmp / "report";
  const CmdResult r = run("report --manifest " + manifest.string() + " --out " + out.string() +
                          " --count 10 --splocs-components 4 --clusters 3"
                          " --skip held-out,every-eigenvector --skip equal-budget");
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* work :
       {"[Table 3's variants", "[Fig. 15 at ours' budget", "[the model with every eigenvector"})
    EXPECT_EQ(r.out.find(work), std::string::npos) << work << " ran:\n" << r.out;
  EXPECT_NE(r.out.find("[Fig. 15: random edits (open and closed loop)] 100% (10/10)"), std::string::npos)
      << r.out;
  for (const char* stage :
       {"[report 5/13] Table 3 held out and with landmark noise (not run: --skip held-out)",
        "[report 12/13] Fig. 15 at one coefficient budget (not run: --skip equal-budget)"})
    EXPECT_NE(r.out.find(stage), std::string::npos) << stage << " missing:\n" << r.out;
  for (const char* gone : {"table3_variants.csv", "measurement_selection_curves.csv",
                           "fig15_equal_budget.csv", "fig15_equal_budget_summary.csv"})
    EXPECT_FALSE(fs::exists(out / "tables" / gone)) << gone;
  for (const char* kept :
       {"table1.csv", "table3.csv", "fig15_random_edits.csv", "locality_mean.csv", "differences.csv"})
    EXPECT_TRUE(fs::exists(out / "tables" / kept)) << kept;
  const std::string md = test::read_text(out / "index.md");
  for (const char* said : {"Not run (--skip held-out).", "Not run (--skip equal-budget).",
                           "Fig. 15 with every eigenvector kept: not run (--skip every-eigenvector).",
                           "Table 3 and Fig. 6: no row", "Fig. 15's ranking: no row"})
    EXPECT_NE(md.find(said), std::string::npos) << said;
  for (const char* row : {"| beside the stages: Table 3's variants |",
                          "| beside the stages: the baselines at ours' budget and their edits |",
                          "| beside the stages: the model with every eigenvector and its edits |"})
    EXPECT_EQ(md.find(row), std::string::npos) << row;
  EXPECT_NE(md.find("| beside the stages: Fig. 15's edits (both protocols) |"), std::string::npos);
  EXPECT_EQ(md.find("leaves them out"), std::string::npos);  // they are left out already
  // The rows whose evidence did run stay.
  const std::string differences = test::read_text(out / "tables/differences.csv");
  EXPECT_NE(differences.find("\nTable 1: mask eigenvectors"), std::string::npos) << differences;
  EXPECT_NE(md.find("This model's D_GE weighs the vertices by area (the default)"), std::string::npos);
  EXPECT_NE(md.find("its part PCAs weighing the vertices by area (the default with area)"), std::string::npos)
      << md;
  EXPECT_TRUE(fs::exists(out / "tables/table1_weighting.csv"));
  const CmdResult bad = run("report --manifest " + manifest.string() + " --out " + (tmp / "bad").string() +
                            " --skip held-out,nose");
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("--skip: nose not in"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(tmp / "bad"));
}

// The bad-input catalogue: every case runs the real command and must exit 1 with one
// line "partface: error: FILE: problem" (or the option and the problem), no crash, and leave no output.
// Each case's message is printed, so the catalogue in the notes comes from this run. The inputs (ICT faces,
// a model built from them, bad files made from good ones) are made once per test run and shared.
namespace {

fs::path catalogue_inputs(const fs::path& ict) {
  return test::shared_fixture("bad_input", test::modification_key(PARTFACE_CLI), [&](const fs::path& in) {
    const fs::path data = in / "data";
    const CmdResult sampled =
        run("sample-ict -q --ict " + ict.string() + " --train 10 --validation 2 --out " + data.string());
    if (sampled.code != 0) throw std::runtime_error(sampled.out);
    // The same faces as raw scans (their truth, with the scans' detail, in rawdata/faces).
    const CmdResult raw = run("sample-ict -q --raw --raw-edge 3 --ict " + ict.string() +
                              " --train 10 --validation 2 --out " + (in / "rawdata").string());
    if (raw.code != 0) throw std::runtime_error(raw.out);
    const std::string manifest = (data / "manifest.csv").string();
    const CmdResult built = run("build -q " + manifest + " --out " + (in / "model.h5").string());
    if (built.code != 0) throw std::runtime_error(built.out);
    // Bad meshes made from a good one.
    const mesh::Mesh good = mesh::read_mesh(data / "faces/validation_000.ply");
    std::string obj;
    for (Eigen::Index v = 0; v < good.V.rows(); ++v)
      obj += v == 7 ? std::string("v 0 nan 0\n")
                    : "v " + std::to_string(good.V(v, 0)) + " " + std::to_string(good.V(v, 1)) + " " +
                          std::to_string(good.V(v, 2)) + "\n";
    for (const auto& f : good.F) {
      obj += "f";
      for (int i : f) obj += " " + std::to_string(i + 1);
      obj += "\n";
    }
    test::write_text(in / "nan.obj", obj);
    mesh::Mesh swapped = good;
    std::rotate(swapped.F[0].begin(), swapped.F[0].begin() + 1,
                swapped.F[0].end());  // same quad, other start
    mesh::write_mesh(in / "polygons.ply", swapped);
    mesh::write_mesh(in / "small.ply", test::quad_grid(4, 4));
    mesh::Mesh zero = test::quad_grid(2, 2);
    zero.V.row(4) = zero.V.row(0);  // polygons around vertex 0 and 4 collapse
    zero.V.row(1) = zero.V.row(0);
    mesh::write_mesh(in / "zero.obj", zero);
    test::write_text(in / "empty.obj", "");
    test::write_text(
        in / "huge.ply",
        "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty "
        "float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n");
    test::write_text(in / "empty.csv", "");
    // Bad manifests.
    // Paths relative to the manifest: the folder is made under another name and renamed when complete.
    const std::string train0 = "data/faces/train_000.ply", train1 = "data/faces/train_001.ply";
    const std::string two = train0 + ",ict,train\n" + train1 + ",ict,train\n";
    const auto manifest_with = [&](const std::string& name, const std::string& rows) {
      test::write_text(in / name, std::string(kHead) + rows);
    };
    manifest_with("zero.csv", "zero.obj,x,train\n");
    manifest_with("dup.csv", two + train0 + ",ict,validation\n");
    manifest_with("split.csv", two + train0 + ",ict,holdout\n");
    manifest_with("noval.csv", two);
    manifest_with("one.csv", train0 + ",ict,train\n" + train1 + ",ict,validation\n");
    // Bad masks and landmarks from the committed ones.
    const auto json_with = [&](const std::string& from, const std::string& name,
                               const std::function<void(nlohmann::json&)>& edit) {
      auto j = nlohmann::json::parse(test::read_text(test::source_dir() / from));
      edit(j);
      test::write_text(in / name, j.dump());
    };
    const std::string mask = "scans/ict/mask.json", lm = "scans/ict/landmarks.json";
    json_with(mask, "m1.json", [](auto& j) { j["zones"]["rings"]["nose"][0].push_back(99999); });
    json_with(mask, "m2.json", [](auto& j) { j["labels"][0] = 7; });
    json_with(mask, "m3.json", [](auto& j) {
      for (auto& l : j["labels"])
        if (l == 1) l = 4;
    });
    json_with(mask, "m4.json", [](auto& j) { j["version"] = 3; });
    json_with(mask, "m5.json", [](auto& j) { j["version"] = 2; });  // a width mask without its width
    json_with(lm, "l1.json", [](auto& j) { j["landmarks"][0]["vertices"][0] = 123456; });
    json_with(lm, "l2.json", [](auto& j) { j["landmarks"][0]["name"] = "chin_tip"; });
    // Bad model files, a file where a folder is needed, a figure state of another version.
    const std::string bytes = test::read_text(in / "model.h5");
    test::write_text(in / "truncated.h5", bytes.substr(0, bytes.size() / 3));
    test::write_text(in / "junk.h5", std::string(4096, 'x'));
    test::write_text(in / "a_file", "not a folder");
    test::write_text(in / "state.json", "{\"format\": \"partface-figure\", \"version\": 9}");
    // Scans that are no face, or too little of one (registration), and too few landmarks.
    mesh::write_mesh(in / "sphere.ply", test::uv_sphere(60, 120, 100.0));
    mesh::write_mesh(in / "box.ply", test::box(20, 80.0, 100.0, 60.0));  // 2,402 vertices, mm
    // A manifest of raw scans (partface build --register) with a sphere among them.
    test::write_text(in / "raw_with_sphere.csv",
                     "# partface-manifest 1\n# unit: auto\nfile,cohort,split\nsphere.ply,a,train\n"
                     "rawdata/raw/train_000_raw.ply,a,train\nrawdata/raw/train_001_raw.ply,a,train\n"
                     "rawdata/raw/validation_000_raw.ply,a,validation\nrawdata/raw/validation_001_raw.ply,a,"
                     "validation\n");
    {
      std::vector<char> keep(static_cast<std::size_t>(good.num_vertices()));
      const Eigen::RowVector3d tip = good.V.row(4841);  // the pronasale of the ICT template
      for (Eigen::Index v = 0; v < good.V.rows(); ++v)
        keep[static_cast<std::size_t>(v)] = (good.V.row(v) - tip).norm() < 25;
      mesh::write_mesh(in / "nose_only.ply", mesh::submesh(good, keep));
    }
    {
      // Half a face (one side of the pronasale): a face, but under 70% of the face region finds the scan.
      std::vector<char> keep(static_cast<std::size_t>(good.num_vertices()));
      const double x0 = good.V(4841, 0);
      for (Eigen::Index v = 0; v < good.V.rows(); ++v) keep[static_cast<std::size_t>(v)] = good.V(v, 0) < x0;
      mesh::write_mesh(in / "half_face.ply", mesh::submesh(good, keep));
      // A face under bumps the model cannot follow (3 mm along z, a 60 mm wave in x and y): it still finds
      // the scan, but the model's fit stays over 2 mm away at the 95th percentile.
      mesh::Mesh rough = good;
      for (Eigen::Index v = 0; v < rough.V.rows(); ++v)
        rough.V(v, 2) +=
            3.0 * std::sin(2 * M_PI * rough.V(v, 0) / 60.0) * std::sin(2 * M_PI * rough.V(v, 1) / 60.0);
      mesh::write_mesh(in / "rough_face.ply", rough);
    }
    {
      // More vertices than a registration takes (5,000,001; a binary PLY of points on a line, one triangle).
      std::ofstream ply(in / "huge_scan.ply", std::ios::binary);
      const int n = 5'000'001;
      ply << "ply\nformat binary_little_endian 1.0\nelement vertex " << n
          << "\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
             "property list uchar int vertex_indices\nend_header\n";
      std::vector<float> xyz(3 * static_cast<std::size_t>(n), 0.0f);
      for (int v = 0; v < n; ++v) xyz[3 * static_cast<std::size_t>(v)] = 1e-4f * static_cast<float>(v);
      xyz[3 * 2 + 1] = 1.0f;
      ply.write(reinterpret_cast<const char*>(xyz.data()), static_cast<std::streamsize>(xyz.size() * 4));
      const unsigned char three = 3;
      const int corners[3] = {0, 1, 2};
      ply.write(reinterpret_cast<const char*>(&three), 1);
      ply.write(reinterpret_cast<const char*>(corners), sizeof corners);
    }
    test::write_text(in / "four.csv",
                     "name,x,y,z\nprn,0,0,130\nsn,0,-15,115\nen_r,-15,35,95\nen_l,15,35,95\n");
  });
}

// One row of the catalogue. In args and must_not_exist, {in} is the shared inputs' folder and {out} the
// case's own empty output folder.
struct BadInput {
  std::string id, what, args;
  std::vector<std::string> fragments;
  std::string must_not_exist;
  bool check_report = false;  // `check` reports every problem of a dataset, one per line, then exits 1
};

std::string expand(std::string text, const fs::path& in, const fs::path& out) {
  for (const auto& [key, value] :
       {std::pair<std::string, std::string>{"{in}", in.string()}, {"{out}", out.string()}})
    for (std::size_t at; (at = text.find(key)) != std::string::npos;) text.replace(at, key.size(), value);
  return text;
}

const std::string kBuild = "build -q --out {out}/m.h5 ", kEdit = "edit {in}/model.h5 --out {out}/e.obj ",
                  kManifest = "{in}/data/manifest.csv";

const std::vector<BadInput>& bad_inputs() {
  static const std::vector<BadInput> cases = {
      {"missing_file", "missing file", kBuild + "{in}/nope.csv", {"nope.csv: file not found"}, "{out}/m.h5"},
      {"empty_manifest", "empty manifest file", kBuild + "{in}/empty.csv", {"empty.csv"}, "{out}/m.h5"},
      {"empty_mesh",
       "empty mesh",
       "reconstruct {in}/model.h5 --face {in}/empty.obj --out {out}/e.obj",
       {"empty.obj"},
       "{out}/e.obj"},
      {"other_vertex_count",
       "mesh with another vertex count",
       kEdit + "--unit mm --face {in}/small.ply --set NB=+1mm",
       {"small.ply", "vertex count 25, expected 11248"},
       "{out}/e.obj"},
      {"other_polygons",
       "mesh with other polygons",
       kEdit + "--face {in}/polygons.ply --set NB=+1mm",
       {"polygons.ply", "polygon"},
       "{out}/e.obj"},
      {"nan_coordinate",
       "NaN coordinate",
       kEdit + "--face {in}/nan.obj --set NB=+1mm",
       {"nan.obj", "NaN or Inf", "vertex 7"},
       "{out}/e.obj"},
      {"zero_area_polygons",
       "zero-area polygons (check)",
       "check -q {in}/zero.csv",
       {"zero.obj", "zero-area"},
       "",
       true},
      {"manifest_duplicate_entry",
       "manifest duplicate entry",
       kBuild + "{in}/dup.csv",
       {"dup.csv", "duplicate entry"},
       "{out}/m.h5"},
      {"manifest_unknown_split",
       "manifest unknown split",
       kBuild + "{in}/split.csv",
       {"split.csv", "unknown split 'holdout'"},
       "{out}/m.h5"},
      {"manifest_without_validation",
       "manifest without validation faces",
       kBuild + "{in}/noval.csv",
       {"noval.csv", "validation"},
       "{out}/m.h5"},
      {"too_few_train_faces",
       "fewer train faces than the model needs",
       kBuild + "{in}/one.csv",
       {"one.csv", "train"},
       "{out}/m.h5"},
      {"mask_vertex_out_of_range",
       "mask: out-of-range vertex",
       kBuild + kManifest + " --mask {in}/m1.json",
       {"m1.json", "ring vertex 99999 is out of range"},
       "{out}/m.h5"},
      {"mask_unknown_label",
       "mask: unknown label",
       kBuild + kManifest + " --mask {in}/m2.json",
       {"m2.json", "unknown label 7"},
       "{out}/m.h5"},
      {"mask_missing_part",
       "mask: missing part",
       kBuild + kManifest + " --mask {in}/m3.json",
       {"m3.json", "part 'nose' has no vertex"},
       "{out}/m.h5"},
      {"mask_unsupported_version",
       "mask: unsupported version",
       kBuild + kManifest + " --mask {in}/m4.json",
       {"m4.json", "unsupported mask file version 3"},
       "{out}/m.h5"},
      {"mask_width_missing",
       "mask: version 2 without its width",
       kBuild + kManifest + " --mask {in}/m5.json",
       {"m5.json", "version 2 needs \"transition_mm\""},
       "{out}/m.h5"},
      {"landmarks_index_out_of_range",
       "landmarks: out-of-range index",
       kBuild + kManifest + " --landmarks {in}/l1.json",
       {"l1.json", "vertex index 123456 out of range"},
       "{out}/m.h5"},
      {"landmarks_unknown_name",
       "landmarks: unknown name",
       kBuild + kManifest + " --landmarks {in}/l2.json",
       {"l2.json", "unknown landmark name 'chin_tip'"},
       "{out}/m.h5"},
      {"truncated_model_file",
       "truncated model file",
       "edit {in}/truncated.h5 --set NB=+1mm --out {out}/e.obj",
       {"truncated.h5"},
       "{out}/e.obj"},
      {"corrupt_model_file",
       "corrupt model file",
       "edit {in}/junk.h5 --set NB=+1mm --out {out}/e.obj",
       {"junk.h5"},
       "{out}/e.obj"},
      {"unknown_measurement",
       "unknown measurement",
       kEdit + "--set XX=+3mm",
       {"unknown measurement 'XX'"},
       "{out}/e.obj"},
      {"unknown_part",
       "unknown part",
       kEdit + "--set NB=+1mm --part chin",
       {"unknown part 'chin'"},
       "{out}/e.obj"},
      {"part_that_cannot_move_the_measurement",
       "a part that is not LL's home, holds none of its landmarks and did not select it",
       kEdit + "--set LL=+1mm --part nose",
       {"part nose cannot move LL", "--part can be: mouth)"},
       "{out}/e.obj"},
      {"part_that_cannot_reach_the_target",
       "a part that may move NB (its selected set holds it) but does not reach the alare",
       kEdit + "--set NB=+1mm --part mouth",
       {"NB changed by +0.000 of the requested +1.000 mm on the written mesh: part mouth cannot reach it",
        "--part nose reaches it", "nothing written (--accept-partial writes the partial edit)"},
       "{out}/e.obj"},
      {"calibration_outside_paper_mode",
       "calibration outside the paper mode",
       kEdit + "--set NB=+1mm --calibrate parts",
       {"--calibrate applies to --mode paper"},
       "{out}/e.obj"},
      {"unknown_edit_mode",
       "unknown edit mode",
       kEdit + "--set NB=+1mm --mode fast",
       {"unknown edit mode 'fast'"},
       "{out}/e.obj"},
      {"measurement_set_twice",
       "one measurement set twice",
       kEdit + "--set NB=+1mm --set NB=+2mm",
       {"NB is set twice"},
       "{out}/e.obj"},
      {"hexadecimal_value",
       "hexadecimal value",
       kEdit + "--set NB=0x1p1",
       {"'0x1p1' is not a decimal number"},
       "{out}/e.obj"},
      {"ply_header_claiming_4e9_vertices",
       "PLY header claiming 4e9 vertices",
       "measure {in}/huge.ply",
       {"huge.ply: the header declares 4000000000 vertex elements"},
       ""},
      {"unknown_method",
       "unknown method",
       "experiment random-edits {in}/model.h5 " + kManifest + " --methods ours-local,pca --out {out}",
       {"unknown method 'pca'"},
       "{out}/fig15_random_edits.csv"},
      {"edit_outside_the_train_range",
       "edit outside the train range (refused)",
       kEdit + "--set NB=+90mm",
       {"outside the train range", "--clamp"},
       "{out}/e.obj"},
      {"output_folder_not_writable",
       "output folder that cannot be written",
       "build -q " + kManifest + " --out {in}/a_file/m.h5",
       {"a_file"},
       "{in}/a_file/m.h5"},
      {"figure_state_of_another_version",
       "figure state of another version",
       "figure --state {in}/state.json --out {out}/state.png",
       {"state.json", "version 9"},
       "{out}/state.png"},
      {"register_a_sphere",
       "registering a sphere (no face)",
       "register -q {in}/model.h5 --scan {in}/sphere.ply --out {out}/r.ply",
       {"sphere.ply", "does not look like a face", "nothing written"},
       "{out}/r.ply"},
      {"register_a_box",
       "registering a box (no face)",
       "register -q {in}/model.h5 --scan {in}/box.ply --unit mm --out {out}/r.ply",
       {"box.ply", "does not look like a face", "nothing written"},
       "{out}/r.ply"},
      {"register_a_nose_alone",
       "registering less than a fifth of a face",
       "register -q {in}/model.h5 --scan {in}/nose_only.ply --out {out}/r.ply --unit mm",
       {"nose_only.ply", "too little of a face"},
       "{out}/r.ply"},
      {"register_half_a_face",
       "registering half a face (under 70% of the face region matched)",
       "register -q {in}/model.h5 --scan {in}/half_face.ply --unit mm --out {out}/r.ply",
       {"half_face.ply", "of the template's face region found a match, under the 70% needed",
        "nothing written"},
       "{out}/r.ply"},
      {"register_a_rough_face",
       "registering a face under 3 mm bumps (95th percentile over 2 mm)",
       "register -q {in}/model.h5 --scan {in}/rough_face.ply --unit mm --out {out}/r.ply",
       {"rough_face.ply", "95th-percentile surface distance", "over the 2.00 mm allowed", "nothing written"},
       "{out}/r.ply"},
      {"register_five_million_vertices",
       "registering a scan of over 5 million vertices",
       "register -q {in}/model.h5 --scan {in}/huge_scan.ply --unit mm --out {out}/r.ply",
       {"huge_scan.ply: 5000001 vertices, more than the 5000000 registration takes: decimate it first"},
       "{out}/r.ply"},
      {"register_with_four_landmarks",
       "registering with four landmarks",
       "register -q {in}/model.h5 --scan {in}/rawdata/raw/validation_000_raw.ply --unit mm --landmarks "
       "{in}/four.csv --out {out}/r.ply",
       {"at least 5 landmarks; 4 given"},
       "{out}/r.ply"},
      {"register_unknown_frame",
       "registration frame unknown",
       "register -q {in}/model.h5 --scan {in}/rawdata/raw/validation_000_raw.ply --unit mm --frame head "
       "--out "
       "{out}/r.ply",
       {"--frame must be scan or model"},
       "{out}/r.ply"},
      {"build_from_raw_scans_with_a_sphere",
       "building from raw scans, one of them no face",
       "build -q {in}/raw_with_sphere.csv --register {in}/model.h5 --no-cache --threads 1 --out {out}/m.h5",
       {"sphere.ply: registration refused: does not look like a face", "--accept-poor"},
       "{out}/m.h5"},
      {"edit_a_scan_into_another_format",
       "editing a raw scan into another format",
       "edit {in}/model.h5 --scan {in}/rawdata/raw/validation_000_raw.ply --set NB=+3mm --out {out}/e.obj",
       {"e.obj", "the scan's own format (.ply)"},
       "{out}/e.obj"},
      {"report_without_faces",
       "report without faces",
       "report --quiet --manifest {in}/nope.csv --out {out}/rep",
       {"nope.csv: file not found"},
       "{out}/rep/index.html"},
  };
  return cases;
}

void PrintTo(const BadInput& c, std::ostream* os) {
  *os << c.id;
}

class BadInputCatalogue : public ::testing::TestWithParam<BadInput> {};

}  // namespace

INSTANTIATE_TEST_SUITE_P(Catalogue, BadInputCatalogue, ::testing::ValuesIn(bad_inputs()),
                         [](const auto& info) { return info.param.id; });

TEST_P(BadInputCatalogue, FailsWithOneLineAndWritesNothing) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  const BadInput& c = GetParam();
  const CmdResult r = run(expand(c.args, in, out.path()));
  if (c.check_report) {
    EXPECT_EQ(r.code, 1) << r.out;
  } else {
    expect_clean_failure(r, std::initializer_list<std::string>{});
  }
  for (const auto& f : c.fragments) EXPECT_NE(r.out.find(f), std::string::npos) << r.out;
  if (!c.must_not_exist.empty()) {
    const fs::path never = expand(c.must_not_exist, in, out.path());
    EXPECT_FALSE(fs::exists(never)) << never;
  }
  std::string line = r.out.substr(0, r.out.find('\n'));
  for (const auto& p : {in.string() + "/", out.path().string() + "/"})
    for (std::size_t at; (at = line.find(p)) != std::string::npos;) line.erase(at, p.size());
  std::printf("[catalogue] %-42s -> %s\n", c.what.c_str(), line.c_str());
}

// Clamping instead of refusing: exit 0, one warning naming the clamp, the mesh written.
TEST(Cli, AnOutOfRangeEditWithClampWarnsAndWrites) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  const CmdResult clamped = run(expand(kEdit + "--set NB=+90mm --clamp", in, out.path()));
  EXPECT_EQ(clamped.code, 0) << clamped.out;
  EXPECT_NE(clamped.out.find("partface: warning: NB target"), std::string::npos) << clamped.out;
  EXPECT_NE(clamped.out.find("clamped to"), std::string::npos) << clamped.out;
  EXPECT_TRUE(fs::exists(out / "e.obj"));
}

// partface register on a raw scan of sample-ict --raw (another topology at 3 mm, cut, holed, posed, in a
// random unit): the template's topology comes back in the scan's frame and unit, near the truth; --frame
// model gives the same surface in the model's frame; a scan whose polygons wind the other way gives the same
// surface with a warning; the field carries the residual and the labels.
TEST(Cli, RegisterBringsARawScanToTheTemplate) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  const auto entries = data::read_raw_scan_list(in / "rawdata/raw/scans.csv");
  ASSERT_EQ(entries.size(), 12u);
  const data::RawScanEntry& e = entries[10];  // validation_000
  ASSERT_EQ(e.truth.filename(), "validation_000.ply");
  const std::string base = "register " + (in / "model.h5").string() + " -q --scan ";
  const CmdResult r = run(base + e.scan.string() + " --out " + (out / "r.ply").string() + " --field " +
                          (out / "r.vtp").string());
  ASSERT_EQ(r.code, 0) << r.out;
  std::printf("%s", r.out.c_str());
  EXPECT_NE(r.out.find("% of the face region matched"), std::string::npos) << r.out;
  const mesh::Mesh reg = mesh::read_mesh(out / "r.ply");
  const auto built = model::load_part_model(in / "model.h5");
  EXPECT_FALSE(mesh::topology_difference(built.model.reference, reg).has_value());
  EXPECT_TRUE(fs::exists(out / "r.vtp"));
  EXPECT_NE(test::read_text(out / "r.vtp").find("residual_mm"), std::string::npos);
  // Near the truth, in the scan's frame and unit (a 10-face model: its prior cannot hold all of a validation
  // face, and the scan is coarse).
  const mesh::Rigid pose = mesh::rigid_of(e.pose);
  const mesh::Vertices truth = mesh::apply(pose, mesh::read_mesh(e.truth).V);
  std::vector<double> err;
  const int ears = static_cast<int>(parts::Part::ears);
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    if (built.model.mask.labels[static_cast<std::size_t>(v)] != ears && truth.rows() == reg.V.rows())
      err.push_back((reg.V.row(v) * e.to_mm - truth.row(v)).norm());
  std::sort(err.begin(), err.end());
  ASSERT_FALSE(err.empty());
  std::printf("correspondence error over the non-ear parts: median %.2f mm\n", err[err.size() / 2]);
  EXPECT_LT(err[err.size() / 2], 3.0);  // measured 2.29
  // The model's frame: the same surface, moved rigidly.
  const CmdResult m = run(base + e.scan.string() + " --frame model --out " + (out / "m.ply").string());
  ASSERT_EQ(m.code, 0) << m.out;
  const mesh::Mesh in_model = mesh::read_mesh(out / "m.ply");
  const mesh::Vertices scan_mm = reg.V * e.to_mm;
  const mesh::Vertices moved = mesh::apply(mesh::kabsch(scan_mm, in_model.V), scan_mm);
  EXPECT_LT((moved - in_model.V).rowwise().norm().maxCoeff(), 0.01);
  EXPECT_GT((scan_mm - in_model.V).rowwise().norm().maxCoeff(), 1.0) << "the two frames differ";
  // Polygons that wind the other way, and seams (300 polygons' first corners moved onto fresh copies of their
  // vertices, the same positions): reversed, with a warning; one warning with the seams' number; the same
  // result. (One registration for both: each is 10 s.)
  EXPECT_EQ(r.out.find("repeat another's position"), std::string::npos) << r.out;
  mesh::Mesh flipped = mesh::read_mesh(e.scan);
  for (auto& f : flipped.F) std::reverse(f.begin(), f.end());
  const Eigen::Index n0 = flipped.V.rows();
  flipped.V.conservativeResize(n0 + 300, 3);
  for (int k = 0; k < 300; ++k) {
    auto& f = flipped.F[static_cast<std::size_t>(k)];
    flipped.V.row(n0 + k) = flipped.V.row(f[0]);
    f[0] = static_cast<int>(n0 + k);
  }
  mesh::write_mesh(out / "flipped.ply", flipped);
  const CmdResult f = run(base + (out / "flipped.ply").string() + " --out " + (out / "f.ply").string());
  ASSERT_EQ(f.code, 0) << f.out;
  EXPECT_NE(f.out.find("normals point inwards"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("flipped.ply: 300 of the scan's " + std::to_string(n0 + 300) +
                       " vertices repeat another's position (seams); kept"),
            std::string::npos)
      << f.out;
  // As good a registration (without the reversal every pair fails the normal test and nothing registers;
  // the scan's triangles come back from OpenMesh in another corner order, so the iterations differ in the
  // last bits and the result by a little).
  const mesh::Vertices fv = mesh::read_mesh(out / "f.ply").V;
  std::vector<double> ferr;
  for (Eigen::Index v = 0; v < truth.rows(); ++v)
    if (built.model.mask.labels[static_cast<std::size_t>(v)] != ears)
      ferr.push_back((fv.row(v) * e.to_mm - truth.row(v)).norm());
  std::sort(ferr.begin(), ferr.end());
  std::printf("flipped winding, seams: median %.3f mm (as given: %.3f)\n", ferr[ferr.size() / 2],
              err[err.size() / 2]);
  EXPECT_NEAR(ferr[ferr.size() / 2], err[err.size() / 2], 0.1);
}

// partface build --register: raw scans registered to a model's template and built from, each registration
// cached beside its scan; a rerun reads the cache (the same model), a changed scan registers again.
TEST(Cli, ABuildFromRawScansRegistersEachOnceAndReusesTheCache) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  fs::create_directories(out / "scans");
  std::string manifest = "# partface-manifest 1\n# unit: auto\nfile,cohort,split\n";
  for (const char* name : {"train_000", "train_001", "validation_000", "validation_001"}) {
    const std::string file = std::string(name) + "_raw.ply";
    fs::copy_file(in / "rawdata/raw" / file, out / "scans" / file);
    manifest += "scans/" + file + ",a," + (name[0] == 't' ? "train" : "validation") + "\n";
  }
  test::write_text(out / "manifest.csv", manifest);
  const std::string base = "build " + (out / "manifest.csv").string() + " --register " +
                           (in / "model.h5").string() +
                           " --no-measurements --all --accept-poor --out ";  // a 10-face model, 3 mm scans
  const CmdResult first = run(base + (out / "m1.h5").string());
  ASSERT_EQ(first.code, 0) << first.out;
  EXPECT_NE(first.out.find("registered 4 scan(s), 0 from the cache"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("[register scans]"), std::string::npos) << "progress shown";
  int cached = 0;
  for (const auto& f : fs::directory_iterator(out / "scans"))
    cached += f.path().filename().string().find(".registered-") != std::string::npos;
  EXPECT_EQ(cached, 4);
  const CmdResult again = run(base + (out / "m2.h5").string());
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_NE(again.out.find("registered 0 scan(s), 4 from the cache"), std::string::npos) << again.out;
  const auto m1 = model::load_part_model(out / "m1.h5"), m2 = model::load_part_model(out / "m2.h5");
  EXPECT_EQ(m1.model.reference.V, m2.model.reference.V) << "the cache holds the registration's own bits";
  for (int d = 0; d < parts::kNumParts; ++d) EXPECT_EQ(m1.model.parts[d].basis, m2.model.parts[d].basis);
  // The cache's faces are the registrations: the template near each scan's truth (model frame, mm).
  const auto entries = data::read_raw_scan_list(in / "rawdata/raw/scans.csv");
  const mesh::Mesh cache0 = mesh::read_mesh(
      registration::registration_cache_path(out / "scans/train_000_raw.ply", hash_file(in / "model.h5")));
  const mesh::Mesh truth0 = mesh::read_mesh(entries[0].truth);
  std::vector<double> err;
  // (The model's frame is its aligned mean's, the truth's the ICT's: rigidly apart.)
  const mesh::Vertices placed = mesh::apply(mesh::kabsch(cache0.V, truth0.V), cache0.V);
  for (Eigen::Index v = 0; v < truth0.V.rows(); ++v) err.push_back((placed.row(v) - truth0.V.row(v)).norm());
  std::nth_element(err.begin(), err.begin() + static_cast<std::ptrdiff_t>(err.size() / 2), err.end());
  std::printf("train_000's cached registration: median %.2f mm from its truth\n", err[err.size() / 2]);
  EXPECT_LT(err[err.size() / 2], 3.0);
  // A changed scan registers again; the others come from the cache.
  mesh::Mesh changed = mesh::read_mesh(out / "scans/train_001_raw.ply");
  changed.V.row(0) += Eigen::RowVector3d(1e-4, 0, 0);
  mesh::write_mesh(out / "scans/train_001_raw.ply", changed);
  const CmdResult third = run(base + (out / "m3.h5").string());
  ASSERT_EQ(third.code, 0) << third.out;
  EXPECT_NE(third.out.find("registered 1 scan(s), 3 from the cache"), std::string::npos) << third.out;
}

// partface edit --scan: the edit of the registered face carried to the raw scan's own vertices, the file
// rewritten with its topology, colours and the other vertices' bytes; registered again, the scan shows the
// edit.
TEST(Cli, AnEditedRawScanKeepsItsTopologyColoursAndBytesAwayFromTheEdit) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  const auto entries = data::read_raw_scan_list(in / "rawdata/raw/scans.csv");
  ASSERT_EQ(entries.size(), 12u);
  const data::RawScanEntry& e = entries[10];  // validation_000
  // The scan as an ASCII PLY with a colour per vertex and a comment.
  const mesh::Mesh raw = mesh::read_mesh(e.scan);
  std::string ply = "ply\nformat ascii 1.0\ncomment from a scanner\nelement vertex " +
                    std::to_string(raw.num_vertices()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty "
                    "uchar green\nproperty uchar blue\nelement face " +
                    std::to_string(raw.F.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  for (Eigen::Index v = 0; v < raw.V.rows(); ++v)
    ply += format("%.9g %.9g %.9g %d %d %d\n", raw.V(v, 0), raw.V(v, 1), raw.V(v, 2),
                  static_cast<int>(v % 251), static_cast<int>((7 * v) % 256), 200);
  for (const auto& f : raw.F) {
    ply += std::to_string(f.size());
    for (int i : f) ply += " " + std::to_string(i);
    ply += "\n";
  }
  test::write_text(out / "scan.ply", ply);
  const std::string model = (in / "model.h5").string();
  const CmdResult r = run("edit " + model + " --scan " + (out / "scan.ply").string() +
                          " --set NB=+3mm --out " + (out / "edited.ply").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("the others keep their bytes"), std::string::npos) << r.out;
  const auto lines = [](const std::string& text) {
    std::vector<std::string> out;
    std::istringstream is(text);
    for (std::string l; std::getline(is, l);) out.push_back(l);
    return out;
  };
  const auto a = lines(ply), b = lines(test::read_text(out / "edited.ply"));
  ASSERT_EQ(a.size(), b.size());
  const std::size_t header = 13;
  ASSERT_EQ(a[header - 1], "end_header");
  for (std::size_t k = 0; k < header; ++k) EXPECT_EQ(a[k], b[k]);
  // The nose tip of the truth, in the scan's frame and unit.
  const auto built = model::load_part_model(in / "model.h5");
  const mesh::Rigid pose = mesh::rigid_of(e.pose);
  const mesh::Vertices truth = mesh::apply(pose, mesh::read_mesh(e.truth).V) / e.to_mm;
  const Eigen::RowVector3d tip = built.anthropometry.landmarks.position(truth, "prn").transpose();
  const auto colour = [](const std::string& line) {  // the last three values
    std::istringstream is(line);
    std::vector<std::string> t;
    for (std::string w; is >> w;) t.push_back(w);
    return std::vector<std::string>(t.end() - std::min<std::ptrdiff_t>(3, t.size()), t.end());
  };
  int moved = 0, far_kept = 0;
  double reach = 0;
  for (Eigen::Index v = 0; v < raw.V.rows(); ++v) {
    const auto& x = a[header + static_cast<std::size_t>(v)];
    const auto& y = b[header + static_cast<std::size_t>(v)];
    EXPECT_EQ(colour(x), colour(y)) << "vertex " << v;
    const double from_tip = (raw.V.row(v) - tip).norm() * e.to_mm;
    if (x != y) {
      ++moved;
      reach = std::max(reach, from_tip);
    }
    // The zone is the nose part and its rings, up to the nasion: moved scan vertices reach 57 mm from the
    // tip on the default model's validation scan 9, 60.2 mm here (a coarser scan: a vertex moves when its
    // closest triangle of the registered face does).
    if (from_tip > 65) {
      EXPECT_EQ(x, y) << "vertex " << v << " is more than 65 mm from the nose tip";
      ++far_kept;
    }
  }
  for (std::size_t k = header + static_cast<std::size_t>(raw.V.rows()); k < a.size(); ++k)
    EXPECT_EQ(a[k], b[k]);
  EXPECT_GT(moved, 20);
  EXPECT_GT(far_kept, raw.V.rows() / 2);
  // Registered again, the edited scan's nose is 3 mm broader than the scan's.
  const auto nb = [&](const fs::path& scan) {
    mesh::Mesh s = mesh::read_mesh(scan);
    s.V *= e.to_mm;
    const auto reg = registration::register_scan(built.model, &built.anthropometry.landmarks, s);
    return measure::measure_all(reg.V, built.anthropometry.landmarks)(measure::measurement_index("NB"));
  };
  const double change = nb(out / "edited.ply") - nb(out / "scan.ply");
  std::printf(
      "NB registered again: %+.3f mm (requested +3; %d of %d scan vertices moved, up to %.1f mm from the "
      "nose tip)\n",
      change, moved, raw.num_vertices(), reach);
  // Two registrations to a 10-face model measure it: +2.92 mm with the faces aligned on every vertex,
  // +2.81 on the face parts (the default).
  EXPECT_NEAR(change, 3.0, 0.25);
  // Registered before: the same edit from --registered, and --face with --scan refused.
  ASSERT_EQ(run("register " + model + " -q --scan " + (out / "scan.ply").string() + " --out " +
                (out / "reg.ply").string())
                .code,
            0);
  const CmdResult g =
      run("edit " + model + " --scan " + (out / "scan.ply").string() + " --registered " +
          (out / "reg.ply").string() + " --set NB=+3mm --out " + (out / "edited2.ply").string());
  ASSERT_EQ(g.code, 0) << g.out;
  // The same registration in another rigid frame (the fit's pose there, a Kabsch fit of the face region
  // here): nearly the same edit.
  const mesh::Mesh e1 = mesh::read_mesh(out / "edited.ply"), e2 = mesh::read_mesh(out / "edited2.ply");
  const double largest = (e1.V - raw.V).rowwise().norm().maxCoeff();
  std::printf("edit from --registered: %.4f mm from the edit that registered (largest move %.3f mm)\n",
              (e2.V - e1.V).rowwise().norm().maxCoeff() * e.to_mm, largest * e.to_mm);
  EXPECT_LT((e2.V - e1.V).rowwise().norm().maxCoeff(), 0.1 * largest);
  const CmdResult both = run("edit " + model + " --scan " + (out / "scan.ply").string() + " --face " +
                             (out / "reg.ply").string() + " --set NB=+3mm --out " + (out / "x.ply").string());
  EXPECT_EQ(both.code, 1) << both.out;
  EXPECT_NE(both.out.find("exclude each other"), std::string::npos) << both.out;
  EXPECT_FALSE(fs::exists(out / "x.ply"));
  // A registration that does not overlay the scan (another frame) is refused, naming it.
  mesh::Mesh away = mesh::read_mesh(out / "reg.ply");
  away.V.rowwise() += Eigen::RowVector3d(50.0 / e.to_mm, 0, 0);
  mesh::write_mesh(out / "away.ply", away);
  const CmdResult off = run("edit " + model + " --scan " + (out / "scan.ply").string() + " --registered " +
                            (out / "away.ply").string() + " --set NB=+3mm --out " + (out / "x.ply").string());
  EXPECT_EQ(off.code, 1) << off.out;
  EXPECT_NE(off.out.find("away.ply: lies"), std::string::npos) << off.out;
  EXPECT_FALSE(fs::exists(out / "x.ply"));
}

// partface experiment registration: one row per scan of the list (the correspondence error against the
// truth, the data's floor, the gate's numbers) and a summary; a prefix that selects nothing is one line.
TEST(Cli, TheRegistrationExperimentComparesEachScanWithItsTruth) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  const std::string base = "experiment registration " + (in / "model.h5").string() + " " +
                           (in / "rawdata/raw/scans.csv").string() + " --quiet --out " +
                           (out / "t.csv").string();
  const CmdResult r = run(base + " --only validation_001 --figure " + (out / "err.png").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string table = test::read_text(out / "t.csv");
  // The heat map: its PNG, its state and its field (the mean error over the face region, 0 elsewhere).
  EXPECT_TRUE(fs::exists(out / "err.png"));
  EXPECT_TRUE(fs::exists(out / "err.json"));
  const std::string vtp = test::read_text(out / "err.vtp");
  EXPECT_NE(vtp.find("mean_error_mm"), std::string::npos);
  EXPECT_NE(vtp.find("face_region"), std::string::npos);
  EXPECT_EQ(table.rfind("scan,scan_vertices,yaw_deg,pitch_deg,roll_deg,truth_surface_median_mm,", 0), 0u)
      << table;
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 2) << table;
  EXPECT_NE(table.find("validation_001_raw.ply,"), std::string::npos) << table;
  // The numbers: the truth on its scan (the data's floor), and the registration near the truth and nearer
  // than its start (the mean placed rigidly), which a comparison in the wrong frame or against the wrong
  // truth fails.
  const std::string row = table.substr(table.find('\n') + 1);
  std::vector<double> f;
  std::stringstream fields(row);
  for (std::string x; std::getline(fields, x, ',') && f.size() < 10;)
    f.push_back(f.empty() ? 0.0 : std::atof(x.c_str()));
  ASSERT_EQ(f.size(), 10u) << row;
  const double floor = f[5], start = f[6], median = f[8];
  {
    // One scan: the field's median over the face region is the table's median.
    const auto loaded = viewer::load_mesh_with_fields(out / "err.vtp");
    std::vector<double> e;
    for (const auto& [name, values] : loaded.scalars)
      if (name == "mean_error_mm")
        for (Eigen::Index v = 0; v < values.size(); ++v)
          if (values(v) > 0) e.push_back(values(v));
    ASSERT_GT(e.size(), 1000u);
    std::nth_element(e.begin(), e.begin() + static_cast<std::ptrdiff_t>((e.size() - 1) / 2), e.end());
    EXPECT_NEAR(e[(e.size() - 1) / 2], median, 2e-4) << row;
  }
  EXPECT_LT(floor, 0.2) << row;
  EXPECT_LT(median, 4.0) << row;
  EXPECT_LT(median, 0.7 * start) << row;
  EXPECT_NE(r.out.find("1 scans (validation_001, 0 landmarks given): correspondence error median"),
            std::string::npos)
      << r.out;
  // --from-truth: the same scan started from its truth (its projection at its pose) ends at the objective's
  // floor: no farther from the truth than the automatic start's registration (this small model's fit from
  // either start ends within 0.01 mm), and far nearer than the mean placed rigidly; a start in another frame
  // finds no pairs or ends far off.
  const CmdResult ft = run(base + " --only validation_001 --from-truth");
  ASSERT_EQ(ft.code, 0) << ft.out;
  const std::string ft_table = test::read_text(out / "t.csv");
  std::stringstream ft_fields(ft_table.substr(ft_table.find('\n') + 1));
  std::vector<double> g;
  for (std::string x; std::getline(ft_fields, x, ',') && g.size() < 10;)
    g.push_back(g.empty() ? 0.0 : std::atof(x.c_str()));
  ASSERT_EQ(g.size(), 10u) << ft_table;
  std::printf("validation_001: median %.3f mm from the automatic start, %.3f from the truth\n", median, g[8]);
  EXPECT_LT(g[8], 1.05 * median) << ft_table;
  EXPECT_LT(g[8], 0.7 * start) << ft_table;
  const CmdResult none = run(base + " --only holdout");
  expect_clean_failure(none, {"scans.csv", "no scan whose truth's name starts with 'holdout'"});
}

// sample-ict --raw: per face a raw scan of another topology in a random unit and pose, listed with its truth
// (the face, written beside it), which lies on the scan (to within the noise) once posed; seeded.
TEST(Cli, SampleIctRawWritesScansWhoseTruthLiesOnThem) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  const auto entries = data::read_raw_scan_list(in / "rawdata/raw/scans.csv");
  ASSERT_EQ(entries.size(), 12u);
  std::set<std::string> units;
  for (const auto& e : entries) {
    units.insert(e.unit);
    const mesh::Mesh scan = mesh::read_mesh(e.scan), truth = mesh::read_mesh(e.truth);
    EXPECT_NE(scan.num_vertices(), truth.num_vertices()) << "another topology";
    const mesh::Rigid pose = mesh::rigid_of(e.pose);
    // The truth's front (the pronasale's neighbourhood, away from holes and cuts) on the scan.
    const mesh::Vertices posed = mesh::apply(pose, truth.V);
    std::vector<int> near;
    for (Eigen::Index v = 0; v < truth.V.rows(); ++v)
      if ((truth.V.row(v) - truth.V.row(4841)).norm() < 40) near.push_back(static_cast<int>(v));
    const auto c = mesh::closest_surface_points(scan.V * e.to_mm, mesh::triangulate(scan.F, scan.V),
                                                mesh::gather(posed, near));
    std::vector<double> d;
    for (const auto& p : c) d.push_back(p.distance);
    std::sort(d.begin(), d.end());
    EXPECT_LT(d[d.size() / 2], 0.2) << e.scan;  // noise 0.1 mm along the normal
  }
  EXPECT_GT(units.size(), 1u) << "random units";
  // The truth is the plain face (the same seed without --raw) plus the scans' detail: different, by at most
  // a few bumps' height.
  const mesh::Mesh plain = mesh::read_mesh(in / "data/faces/validation_001.ply"),
                   truth = mesh::read_mesh(in / "rawdata/faces/validation_001.ply");
  const double detail = (truth.V - plain.V).rowwise().norm().maxCoeff();
  EXPECT_GT(detail, 0.3);
  EXPECT_LT(detail, 5.0);
  const std::string lines = test::read_text(in / "rawdata/raw/scans.csv");
  EXPECT_EQ(lines.rfind("# partface-raw-scans 1\n", 0), 0u);
  // Seeded: the same seed writes the same scan list.
  TempDir again;
  const CmdResult s = run("sample-ict -q --raw --raw-edge 3 --ict " + dir.string() +
                          " --train 10 --validation 2 --out " + (again / "data").string());
  ASSERT_EQ(s.code, 0) << s.out;
  EXPECT_EQ(test::read_text(again / "data/raw/scans.csv"), lines);
  EXPECT_EQ(test::read_text(again / "data/raw/validation_001_raw.ply"),
            test::read_text(in / "rawdata/raw/validation_001_raw.ply"));
}

// partface-view fails the way partface does.
TEST(Cli, TheViewerRefusesACorruptModelWithOneLine) {
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  TempDir out;
  const CmdResult view = run_shell(std::string(PARTFACE_VIEW) + " " + (in / "junk.h5").string() +
                                   " --screenshot " + (out / "v.png").string());
  EXPECT_EQ(view.code, 1) << view.out;
  EXPECT_EQ(view.out.rfind("partface-view: error: ", 0), 0u) << view.out;
  EXPECT_NE(view.out.find("junk.h5"), std::string::npos) << view.out;
  EXPECT_FALSE(fs::exists(out / "v.png"));
}

// partface edit and partface-view --save-mesh write the same mesh for the same request; the edit reaches its
// target on the written file (measured by partface measure) and prints the crease measure.
TEST(Cli, EditAndViewWriteTheSameMesh) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path data = tmp / "data", model = tmp / "model.h5";
  sample_and_build(dir, tmp.path(), 16, "");
  ASSERT_TRUE(fs::exists(model));
  const std::string face = (data / "faces/validation_001.ply").string();
  const CmdResult e = run("edit " + model.string() + " --face " + face + " --set LL=+1mm --clamp --out " +
                          (tmp / "edit.ply").string());
  ASSERT_EQ(e.code, 0) << e.out;
  EXPECT_NE(e.out.find("mode: local"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("crease: largest dihedral-angle change"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("outside the home parts and their rings: max 0.000 mm, 0.0%"), std::string::npos)
      << e.out;
  const CmdResult view = run_shell(std::string(PARTFACE_VIEW) + " " + model.string() + " --face " + face +
                                   " --set LL=+1mm --save-mesh " + (tmp / "view.ply").string());
  ASSERT_EQ(view.code, 0) << view.out;
  EXPECT_EQ(test::read_text(tmp / "edit.ply"), test::read_text(tmp / "view.ply"));
  // The change shows on the file itself.
  const auto value = [&](const fs::path& mesh) {
    const CmdResult m = run("measure " + mesh.string() + " --csv");
    const auto at = m.out.find("\nLL,");
    EXPECT_NE(at, std::string::npos) << m.out;
    const auto a = m.out.find(',', m.out.find(',', at + 1) + 1);
    return std::stod(m.out.substr(a + 1));
  };
  const double before = value(face), after = value(tmp / "edit.ply");
  const auto requested = e.out.find("\nLL ");
  ASSERT_NE(requested, std::string::npos) << e.out;
  std::istringstream row(e.out.substr(requested + 1));
  std::string abbr;
  double f = 0, target = 0, change = 0;
  row >> abbr >> f >> target >> change;
  EXPECT_GT(std::abs(change), 0.3);
  EXPECT_NEAR(after - before, change, std::max(0.01 * std::abs(change), 0.02));
  // The paper's pipeline stays, by name.
  const CmdResult p =
      run("edit " + model.string() + " --face " + face +
          " --set LL=+1mm --clamp --mode paper --calibrate parts --out " + (tmp / "paper.ply").string());
  EXPECT_EQ(p.code, 0) << p.out;
  EXPECT_NE(p.out.find("mode: paper"), std::string::npos) << p.out;
}

// No command writes over one of its inputs (the same file, a symbolic or a hard link), nor writes two outputs
// into one file: each is refused before any work, with one line naming both, and the input stays as it was.
TEST(Cli, NeverWritesOverItsInputs) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path data = tmp / "data", model = tmp / "model.h5";
  const fs::path manifest = sample_and_build(dir, tmp.path(), 8, "--no-measurements");
  ASSERT_TRUE(fs::exists(model));
  const fs::path face = data / "faces/validation_000.ply";
  fs::create_symlink(face, tmp / "link.ply");
  fs::create_hard_link(face, tmp / "hard.ply");
  const std::string face_bytes = test::read_text(face), manifest_bytes = test::read_text(manifest),
                    model_bytes = test::read_text(model);
  const std::string f = face.string();
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"edit " + model.string() + " --face " + f + " --set NB=+1mm --out " + f, "is the input"},
      {"edit " + model.string() + " --face " + f + " --set NB=+1mm --out " + (tmp / "link.ply").string(),
       "is the input"},
      {"edit " + model.string() + " --face " + f + " --set NB=+1mm --out " + (tmp / "hard.ply").string(),
       "is the input"},
      {"edit " + model.string() + " --face " + f + " --set NB=+1mm --out " + model.string(), "is the input"},
      {"edit " + model.string() + " --face " + f + " --set NB=+1mm --out " + (tmp / "e.obj").string() +
           " --field " + (tmp / "e.obj").string(),
       "given as two outputs"},
      {"reconstruct " + model.string() + " --face " + f + " --out " + f, "is the input"},
      {"measure " + f + " --csv --out " + f, "is the input"},
      {"build -q " + manifest.string() + " --out " + manifest.string(), "is the input"},
      {"build -q " + manifest.string() + " --out " + (data / "faces/train_000.ply").string(), "is the input"},
  };
  for (const auto& [args, fragment] : cases) {
    SCOPED_TRACE(args);
    const CmdResult r = run(args);
    expect_clean_failure(r, {fragment});
  }
  EXPECT_EQ(test::read_text(face), face_bytes);
  EXPECT_EQ(test::read_text(manifest), manifest_bytes);
  EXPECT_EQ(test::read_text(model), model_bytes);
  EXPECT_EQ(test::read_text(data / "faces/train_000.ply").substr(0, 3), "ply");
  EXPECT_FALSE(fs::exists(tmp / "e.obj"));
}

// A full disk (here: a file-size limit, the same failed write) fails the command with one line, leaves no
// partial output under the final name and no temporary file, and an existing output stays as it was.
TEST(Cli, AFailedWriteLeavesNothingHalfWritten) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path data = tmp / "data", model = tmp / "model.h5";
  sample_and_build(dir, tmp.path(), 8, "--no-measurements");
  ASSERT_TRUE(fs::exists(model));
  const std::string face = (data / "faces/validation_000.ply").string();
  fs::create_directories(tmp / "out");
  test::write_text(tmp / "out/old.ply", "an existing file that must survive\n");
  for (const std::string out : {"new.obj", "old.ply"}) {
    SCOPED_TRACE(out);
    // 200 KB allowed per file; the mesh is larger. SIGXFSZ ignored, so the write fails with EFBIG.
    const CmdResult r =
        run_shell("bash -c \"trap '' XFSZ; ulimit -f 200; " + std::string(PARTFACE_CLI) + " reconstruct " +
                  model.string() + " --face " + face + " --out " + (tmp / "out" / out).string() + "\"");
    const std::string& text = r.out;
    EXPECT_EQ(r.code, 1) << text;
    EXPECT_NE(text.find("partface: error: " + (tmp / "out" / out).string()), std::string::npos) << text;
  }
  EXPECT_FALSE(fs::exists(tmp / "out/new.obj"));
  EXPECT_EQ(test::read_text(tmp / "out/old.ply"), "an existing file that must survive\n");
  EXPECT_EQ(test::list_files(tmp / "out").size(), 1u) << "a temporary file was left behind";
}

// A build that cannot fit says so before it starts: under an address-space limit too small for its
// faces, one line with what it needs and what the limit leaves, exit 1, nothing written. The same build
// without the limit succeeds (the refusal is the estimate's, not the machine's).
TEST(Cli, BuildUnderAnAddressSpaceLimitSaysHowMuchItNeeds) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path data = tmp / "data";
  sample_and_build(dir, tmp.path(), 18, "-");
  const std::string build = std::string(PARTFACE_CLI) + " build -q --no-measurements " +
                            (data / "manifest.csv").string() + " --out " + (tmp / "out/model.h5").string();
  const CmdResult r = run_shell("bash -c \"ulimit -v 300000; " + build + "\"");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("partface: error: the build of 20 faces of 11248 vertices needs about "),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("the address-space limit (ulimit -v) leaves "), std::string::npos) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_FALSE(fs::exists(tmp / "out/model.h5"));
  const CmdResult ok = run_shell(build);
  EXPECT_EQ(ok.code, 0) << ok.out;
  EXPECT_TRUE(fs::exists(tmp / "out/model.h5"));
}

// The transition zone as a width: the model keeps it, `info` says it, and a nose edit moves the band of that
// width (beyond the three rings) and nothing outside it.
TEST(Cli, ATransitionWidthInMmIsTheModelsBand) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path manifest = sample_and_build(dir, tmp.path(), 18, "--transition-mm 10");
  const fs::path model = tmp / "model.h5";
  const model::MorphableModel f = model::load_part_model(model);
  const auto& m = f.model;
  EXPECT_DOUBLE_EQ(m.mask.transition_mm, 10.0);
  const parts::Zones want = parts::compute_zones(m.mask.labels, m.reference, 10.0);
  EXPECT_EQ(m.mask.zones.blend_region, want.blend_region);
  EXPECT_TRUE(m.mask.zones.beta.isApprox(want.beta));
  const parts::Zones rings = parts::compute_zones(m.mask.labels, m.reference.F);
  EXPECT_GT(m.mask.zones.blend_region.size(), rings.blend_region.size());
  // The build fitted the parts on those zones (the band on the model's reference, the mean face, not on the
  // first face it read): each part's PCA domain is the one the loaded mask gives.
  for (int d = 0; d < parts::kNumParts; ++d) EXPECT_EQ(m.parts[d].domain, want.pca_domain[d]) << d;
  const CmdResult info = run("info " + model.string());
  ASSERT_EQ(info.code, 0) << info.out;
  EXPECT_NE(info.out.find("transition     10.00 mm wide"), std::string::npos) << info.out;
  // (This one with Euclidean part PCAs, the paper's: `info` says so, the file is version 1 without weights.)
  const CmdResult b = run("build -q --no-measurements --pca vertex " + manifest.string() + " --out " +
                          (tmp / "rings.h5").string());
  ASSERT_EQ(b.code, 0) << b.out;
  EXPECT_EQ(io::h5::File::open_read((tmp / "rings.h5").string()).read_int("/partface/formatVersion"), 1);
  EXPECT_EQ(model::load_part_model(tmp / "rings.h5").model.parts[1].weights.size(), 0);
  EXPECT_NE(info.out.find(", part PCAs by vertex area\n"), std::string::npos) << info.out;
  const CmdResult bad =
      run("build -q --pca volume " + manifest.string() + " --out " + (tmp / "never.h5").string());
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.out.find("--pca: volume not in {area,vertex}"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(tmp / "never.h5"));
  // The build says it too, on the same face.
  const auto said = b.out.find("transition zone: three rings, ");
  ASSERT_NE(said, std::string::npos) << b.out;
  const CmdResult ri = run("info " + (tmp / "rings.h5").string());
  EXPECT_NE(ri.out.find(", part PCAs by vertex (the paper's)\n"), std::string::npos) << ri.out;
  // Measured on the model's mean face (the ICT rings: 6.93 mm on the neutral, 6.91 on the mean of the
  // default faces).
  const auto at = ri.out.find("transition     three rings (");
  ASSERT_NE(at, std::string::npos) << ri.out;
  const double width = std::stod(ri.out.substr(at + 28));
  EXPECT_GT(width, 6.0);
  EXPECT_LT(width, 8.0);
  EXPECT_NE(ri.out.find(" mm wide on this template)", at), std::string::npos) << ri.out;
  char line[96];
  std::snprintf(line, sizeof line, "transition zone: three rings, %.2f mm wide on the mean face", width);
  EXPECT_EQ(b.out.find(line), said) << b.out;

  const fs::path face = manifest.parent_path() / "faces/validation_000.ply";
  ASSERT_TRUE(fs::exists(face)) << face;
  const mesh::Mesh input = mesh::read_mesh(face);
  const CmdResult e = run("edit " + model.string() + " --face " + face.string() + " --set NB=+2mm --out " +
                          (tmp / "e.ply").string());
  ASSERT_EQ(e.code, 0) << e.out;
  const mesh::Mesh written = mesh::read_mesh(tmp / "e.ply");
  const int nose = static_cast<int>(parts::Part::nose);
  int beyond_rings = 0, outside = 0;
  for (Eigen::Index v = 0; v < input.V.rows(); ++v) {
    if ((written.V.row(v).array() == input.V.row(v).array()).all()) continue;
    outside += want.beta(v, nose) == 0;
    beyond_rings += rings.beta(v, nose) == 0;
  }
  EXPECT_EQ(outside, 0);
  EXPECT_GT(beyond_rings, 20);
}

// check and build screen the faces: a face scaled x10 passes the topology check but is an outlier.
TEST(Cli, CheckAndBuildRefuseAnOutlierUnlessAllowed) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path data = tmp / "data";
  sample_and_build(dir, tmp.path(), 8, "-");
  mesh::Mesh m = mesh::read_mesh(data / "faces/train_003.ply");
  m.V *= 10.0;
  mesh::write_mesh(data / "faces/train_003.ply", m);
  const std::string manifest = (data / "manifest.csv").string();
  const CmdResult c = run("check -q " + manifest);
  EXPECT_EQ(c.code, 1) << c.out;
  EXPECT_NE(c.out.find("train_003.ply: outlier: its size"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("1 of 10 meshes are outliers"), std::string::npos) << c.out;
  EXPECT_EQ(run("check -q --allow-outliers " + manifest).code, 0);
  const CmdResult b =
      run("build -q --no-measurements --all " + manifest + " --out " + (tmp / "x.h5").string());
  expect_clean_failure(b, {"train_003.ply: outlier", "--allow-outliers"});
  EXPECT_FALSE(fs::exists(tmp / "x.h5"));
}

// measure checks the mesh's polygons against the landmark file's template: the same surface with renumbered
// vertices (polygons rewired to match) is refused instead of measured.
TEST(Cli, MeasureRefusesAnotherNumberingOfTheSurface) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  mesh::Mesh m = mesh::read_mesh(dir / "generic_neutral_mesh.obj");
  ASSERT_GE(m.num_vertices(), 11248);
  // Keep the skin surface (the template), then swap two vertices and rewire the polygons to match.
  m.V.conservativeResize(11248, 3);
  m.F.resize(11144);
  ASSERT_EQ(run("measure --unit cm " +
                [&] {
                  mesh::write_mesh(tmp / "skin.obj", m);
                  return (tmp / "skin.obj").string();
                }())
                .code,
            0);
  mesh::Mesh r = m;
  r.V.row(10) = m.V.row(20);
  r.V.row(20) = m.V.row(10);
  for (auto& p : r.F)
    for (int& v : p) v = v == 10 ? 20 : (v == 20 ? 10 : v);
  mesh::write_mesh(tmp / "renumbered.obj", r);
  expect_clean_failure(run("measure --unit cm " + (tmp / "renumbered.obj").string()),
                       {"renumbered.obj: its polygons are not the landmark file's template"});
}

namespace {

// The outputs of a build in `dir`: every file by name with its content, the model by the eigenvector counts
// it holds (HDF5 files carry timestamps), read the way every command reads a model. Hidden (temporary) files
// are left out: see hidden_files.
std::map<std::string, std::string> build_outputs(const fs::path& dir) {
  std::map<std::string, std::string> m;
  // A commit the kill interrupted: the reader refuses the model naming `partface repair`, which finishes it.
  if (!io::interrupted_commits(dir).empty()) {
    const CmdResult repair = run("repair " + dir.string());
    EXPECT_EQ(repair.code, 0) << repair.out;
  }
  if (fs::exists(dir / "model.h5"))
    m["model.h5"] = experiments::table1_csv(model::load_part_model(dir / "model.h5").model.selected);
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name[0] != '.' && name != "model.h5") m[name] = test::read_text(e.path());
  }
  return m;
}

std::vector<std::string> hidden_files(const fs::path& dir) {
  std::vector<std::string> h;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string()[0] == '.') h.push_back(e.path().filename().string());
  return h;
}

}  // namespace

// kill -9 of `build` at moments spread over its run (0.5 s on these faces in Release): a reader then finds
// the old model with its tables or the new model with its tables, never a mix, and the next build leaves no
// temporary file. The old build is --all (no selection table), the new one selects (a selection table): a new
// model beside the old tables, or an old selection table beside a new model, would both show.
TEST(Cli, AKilledBuildLeavesTheOldOutputsOrTheNewOnes) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path manifest = sample_and_build(dir, tmp.path(), 8, "-");
  const fs::path out = tmp / "m";
  const std::string old_build =
      "build -q --no-measurements --all " + manifest.string() + " --out " + (out / "model.h5").string();
  const std::string new_build = "build -q --no-measurements --max-steps 3 " + manifest.string() + " --out " +
                                (out / "model.h5").string();
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run(new_build).code, 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto new_outputs = build_outputs(out);
  ASSERT_EQ(run(old_build).code, 0);
  const auto old_outputs = build_outputs(out);
  ASSERT_EQ(old_outputs.size(), 2u);
  ASSERT_EQ(new_outputs.size(), 3u);
  ASSERT_NE(old_outputs.at("model.table1.csv"), new_outputs.at("model.table1.csv"));
  int old_seen = 0, new_seen = 0;
  // Kills at 5%, 10%, ... 100% of the build's own time, then later ones until a run finishes (a loaded
  // machine runs slower than the timed run).
  std::vector<int> moments;
  for (int percent = 5; percent <= 100; percent += 5) moments.push_back(percent);
  for (int percent : {150, 200, 300, 500, 1000}) moments.push_back(percent);
  for (int percent : moments) {
    if (percent > 100 && new_seen > 0) break;
    SCOPED_TRACE(percent);
    const CmdResult k = run_shell("timeout -s KILL " + std::to_string(seconds * percent / 100.0) + " " +
                                  std::string(PARTFACE_CLI) + " " + new_build);
    const auto seen = build_outputs(out);
    if (seen == old_outputs)
      ++old_seen;
    else if (seen == new_outputs)
      ++new_seen;
    else {
      std::string which;  // each file: as the old run, the new one, or neither wrote it
      for (const auto& [name, text] : seen) {
        const auto o = old_outputs.find(name), n = new_outputs.find(name);
        which += " " + name +
                 (o != old_outputs.end() && o->second == text   ? " (old)"
                  : n != new_outputs.end() && n->second == text ? " (new)"
                                                                : " (neither)");
      }
      ADD_FAILURE() << "a mix after a kill at " << percent << "% (exit " << k.code << "):" << which;
    }
    ASSERT_EQ(run(old_build).code, 0);
    EXPECT_EQ(build_outputs(out), old_outputs);
    EXPECT_EQ(hidden_files(out), std::vector<std::string>{}) << "a temporary file outlived the next run";
  }
  std::printf("build %.2f s; kill -9 at %zu moments: %d left the old outputs, %d the new ones, no mix\n",
              seconds, moments.size(), old_seen, new_seen);
  EXPECT_GT(old_seen, 0);
  EXPECT_GT(new_seen, 0);
  // Killed inside the commit, after each of its renames: reading the model is refused, naming `partface
  // repair`, and changes nothing on disk; repair leaves the new outputs.
  for (int n = 0; n <= 3; ++n) {
    SCOPED_TRACE(n);
    EXPECT_EQ(run_shell("PARTFACE_TEST_KILL_AFTER_RENAMES=" + std::to_string(n) + " " +
                        std::string(PARTFACE_CLI) + " " + new_build)
                  .code,
              128 + 9);
    const auto before = hidden_files(out);
    ASSERT_FALSE(before.empty()) << "the killed commit's journal";
    const CmdResult info = run("info " + (out / "model.h5").string());
    expect_clean_failure(
        info, {"model.h5: a build was killed while replacing it", "`partface repair " + out.string() + "`"});
    EXPECT_EQ(hidden_files(out), before) << "the reader changed the folder";
    EXPECT_EQ(build_outputs(out), new_outputs);
    EXPECT_EQ(hidden_files(out), std::vector<std::string>{});
    ASSERT_EQ(run(old_build).code, 0);
  }
  const CmdResult nothing = run("repair " + out.string());
  EXPECT_EQ(nothing.code, 0) << nothing.out;
  EXPECT_NE(nothing.out.find("nothing to repair"), std::string::npos) << nothing.out;
  expect_clean_failure(run("repair " + (out / "model.h5").string()), {"model.h5: not a folder"});
}

// A multi-cohort build that fails on its second cohort leaves the first cohort's earlier model as it was:
// every cohort is written, then all are renamed.
TEST(Cli, AMultiCohortBuildThatFailsPartWayWritesNothing) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path manifest = sample_and_build(dir, tmp.path(), 8, "-");
  // Two cohorts: a (train 0-3, validation 0) and b (train 4-7, validation 1).
  std::string text = kHead;
  for (int i = 0; i < 8; ++i)
    text += "faces/train_00" + std::to_string(i) + ".ply," + (i < 4 ? "a" : "b") + ",train\n";
  text += "faces/validation_000.ply,a,validation\nfaces/validation_001.ply,b,validation\n";
  test::write_text(manifest.parent_path() / "two.csv", text);
  const std::string build = "build -q --no-measurements --all " +
                            (manifest.parent_path() / "two.csv").string() + " --out " +
                            (tmp / "m" / "model.h5").string();
  ASSERT_EQ(run(build).code, 0) << run(build).out;
  ASSERT_TRUE(fs::exists(tmp / "m" / "model.a.h5"));
  const std::string a_bytes = test::read_text(tmp / "m" / "model.a.h5");
  // Cohort b's model cannot be written (a folder holds its name): the run fails after cohort a was built.
  fs::remove(tmp / "m" / "model.b.h5");
  fs::create_directories(tmp / "m" / "model.b.h5");
  const CmdResult r = run(build);
  expect_clean_failure(r, {"model.b.h5", "it is a folder"});
  EXPECT_EQ(test::read_text(tmp / "m" / "model.a.h5"), a_bytes);
  EXPECT_EQ(hidden_files(tmp / "m"), std::vector<std::string>{});
}

// kill -9 of `report` half-way leaves the previous report as it was (never a folder mixing two runs); the
// next run removes the killed run's staging folder, keeps a --model that lies inside the report folder, and
// a folder that holds something other than a report is refused, not replaced.
TEST(Cli, AKilledReportLeavesThePreviousReport) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path manifest = sample_and_build(dir, tmp.path(), 8, "-");
  const fs::path rep = tmp / "rep";
  const std::string args = "report --quiet --manifest " + manifest.string() + " --out " + rep.string() +
                           " --count 10 --splocs-components 4 --clusters 3" +
                           " --skip held-out,equal-budget,every-eigenvector";  // what is checked is the files
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(run(args).code, 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto first = test::list_files(rep);
  const std::string first_page = test::read_text(rep / "index.html");
  const CmdResult k = run_shell("timeout -s KILL " + std::to_string(seconds / 2) + " " +
                                std::string(PARTFACE_CLI) + " " + args);
  EXPECT_EQ(k.code, 128 + 9) << k.out;
  EXPECT_EQ(test::list_files(rep), first);
  EXPECT_EQ(test::read_text(rep / "index.html"), first_page);
  EXPECT_EQ(hidden_files(tmp.path()).size(), 1u) << "the killed run's staging folder";
  const CmdResult again = run(args + " --model " + (rep / "model.h5").string());
  ASSERT_EQ(again.code, 0) << again.out;
  EXPECT_EQ(hidden_files(tmp.path()), std::vector<std::string>{});
  EXPECT_NE(test::read_text(rep / "index.html"), first_page);  // a new run (its run-time table differs)
  EXPECT_EQ(model::load_part_model(rep / "model.h5").model.selected.size(), 5u);
  fs::create_directories(tmp / "docs");
  test::write_text(tmp / "docs" / "thesis.tex", "precious");
  const CmdResult refused =
      run("report --quiet --manifest " + manifest.string() + " --out " + (tmp / "docs").string());
  expect_clean_failure(refused, {"docs: is a folder that holds no report"});
  EXPECT_EQ(test::read_text(tmp / "docs" / "thesis.tex"), "precious");
}

// One rule for every command: a missing output folder is created (build always did; edit and reconstruct
// refused).
TEST(Cli, EveryCommandCreatesItsOutputFolder) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const fs::path manifest = sample_and_build(dir, tmp.path(), 8, "");
  const std::string face = (tmp / "data/faces/validation_000.ply").string(),
                    model = (tmp / "model.h5").string();
  const std::vector<std::pair<std::string, fs::path>> cases = {
      {"edit " + model + " --face " + face + " --set NB=+1mm --clamp --out " + (tmp / "a/x/e.obj").string() +
           " --field " + (tmp / "a/y/e.vtp").string(),
       tmp / "a/y/e.vtp"},
      {"reconstruct " + model + " --face " + face + " --out " + (tmp / "b/x/r.ply").string(),
       tmp / "b/x/r.ply"},
      {"measure " + face + " --csv --out " + (tmp / "c/x/m.csv").string(), tmp / "c/x/m.csv"},
      {"build -q --no-measurements --all " + manifest.string() + " --out " + (tmp / "d/x/m.h5").string(),
       tmp / "d/x/m.h5"},
      {"export-statismo " + model + " --part mask --out " + (tmp / "e/x/mask.h5").string(),
       tmp / "e/x/mask.h5"},
  };
  for (const auto& [args, file] : cases) {
    SCOPED_TRACE(args);
    const CmdResult r = run(args);
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_TRUE(fs::exists(file));
  }
  EXPECT_TRUE(fs::exists(tmp / "a/x/e.obj"));
}

// --version on both front ends; `info` summarises a model as its file holds it, with the version that wrote
// it.
TEST(Cli, VersionAndInfoDescribeTheModel) {
  const CmdResult v = run("--version");
  EXPECT_EQ(v.code, 0) << v.out;
  EXPECT_EQ(v.out.rfind("partface " + partface::version(), 0), 0u) << v.out;
  const CmdResult vv = run_shell(std::string(PARTFACE_VIEW) + " --version");
  EXPECT_EQ(vv.code, 0) << vv.out;
  EXPECT_EQ(vv.out.rfind("partface-view " + partface::version(), 0), 0u) << vv.out;
  PARTFACE_REQUIRE_ICT(dir);
  const fs::path in = catalogue_inputs(dir);
  const CmdResult r = run("info " + (in / "model.h5").string());
  ASSERT_EQ(r.code, 0) << r.out;
  const model::MorphableModel f = model::load_part_model(in / "model.h5");
  EXPECT_EQ(f.written_by, "partface " + partface::version());
  EXPECT_NE(r.out.find("written by     partface " + partface::version()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cohort         ict, 10 train faces"), std::string::npos) << r.out;
  for (int d = 0; d < parts::kNumParts; ++d) {
    std::string names;
    for (int k : f.anthropometry.parts[d].measurements)
      names += (names.empty() ? "" : " ") + measure::measurement_table()[static_cast<std::size_t>(k)].abbr;
    char want[512];
    std::snprintf(want, sizeof want, "    %-6s %s\n", parts::part_names()[d].c_str(), names.c_str());
    EXPECT_NE(r.out.find(want), std::string::npos) << parts::part_names()[d] << " line missing:\n" << r.out;
  }
  expect_clean_failure(run("info " + (in / "junk.h5").string()), {"junk.h5"});
}

// Your own template (no ICT data): a mask from per-vertex labels and landmarks from points, through the CLI;
// the files they write are read by the other commands (measure), and a bad file fails with one line.
TEST(Cli, MakeMaskAndLandmarksFromYourOwnFiles) {
  const auto& s = test::synthetic_faces();
  TempDir tmp;
  mesh::write_mesh(tmp / "template.obj", s.reference);
  std::string labels = "vertex,part\n";
  for (std::size_t v = 0; v < s.mask.labels.size(); ++v)
    labels += std::to_string(v) + "," + parts::part_names()[s.mask.labels[v]] + "\n";
  test::write_text(tmp / "labels.csv", labels);
  std::ostringstream points;
  points.precision(17);
  points << "name,x,y,z\n";
  for (const auto& l : s.landmarks.items) {
    const Eigen::RowVector3d p = s.reference.V.row(l.vertices[0]);
    points << l.name << "," << p(0) + 0.2 << "," << p(1) << "," << p(2) << "\n";
  }
  test::write_text(tmp / "points.csv", points.str());
  const std::string mesh = (tmp / "template.obj").string();
  const CmdResult mk = run("make-mask " + mesh + " --labels " + (tmp / "labels.csv").string() +
                           " --unit mm --out " + (tmp / "mask.json").string());
  ASSERT_EQ(mk.code, 0) << mk.out;
  const auto mask = parts::read_mask(tmp / "mask.json", mesh::read_mesh(tmp / "template.obj"));
  EXPECT_EQ(mask.labels, s.mask.labels);
  const CmdResult lm = run("make-landmarks " + mesh + " --points " + (tmp / "points.csv").string() +
                           " --unit mm --out " + (tmp / "landmarks.json").string());
  ASSERT_EQ(lm.code, 0) << lm.out;
  EXPECT_NE(lm.out.find("largest 0.20 mm"), std::string::npos) << lm.out;
  const CmdResult me = run("measure --unit mm " + mesh + " --landmarks " + (tmp / "landmarks.json").string());
  ASSERT_EQ(me.code, 0) << me.out;
  EXPECT_NE(me.out.find("nose breadth"), std::string::npos) << me.out;
  // One line per problem, nothing written.
  test::write_text(tmp / "bad.csv", "vertex,part\n0,chin\n");
  expect_clean_failure(run("make-mask " + mesh + " --labels " + (tmp / "bad.csv").string() +
                           " --unit mm --out " + (tmp / "bad.json").string()),
                       {"bad.csv: line 2: unknown part 'chin'"});
  EXPECT_FALSE(fs::exists(tmp / "bad.json"));
  expect_clean_failure(run("make-mask " + mesh + " --unit mm --out " + (tmp / "x.json").string()),
                       {"MESH and --labels go together"});
}

// Your own template, end to end on a second topology: the ICT faces drawn on a 4 mm
// isotropic remeshing, the ICT annotations transferred to it, and the remeshed neutral measures like the ICT
// neutral: every distance within 2%.
TEST(Cli, AnnotationsTransferredToARemeshedTemplateMeasureLikeTheIctNeutral) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  const CmdResult s = run("sample-ict -q --ict " + dir.string() +
                          " --remesh 4 --train 3 --validation 1 --out " + (tmp / "data").string());
  ASSERT_EQ(s.code, 0) << s.out;
  const mesh::Mesh t = mesh::read_mesh(tmp / "data/template.obj");
  EXPECT_NE(t.num_vertices(), 11248);
  const CmdResult c = run("check -q " + (tmp / "data/manifest.csv").string());
  ASSERT_EQ(c.code, 0) << c.out;
  const CmdResult tr = run("transfer-annotations --ict " + dir.string() + " --to-mesh " +
                           (tmp / "data/template.obj").string() + " --out " + (tmp / "ann").string());
  ASSERT_EQ(tr.code, 0) << tr.out;
  EXPECT_NE(tr.out.find("mixed labels"), std::string::npos) << tr.out;
  const auto mask = parts::read_mask(tmp / "ann/mask.json", t);  // consistent with the new topology
  EXPECT_EQ(static_cast<int>(mask.labels.size()), t.num_vertices());
  const auto lm = measure::read_landmarks(tmp / "ann/landmarks.json");
  const mesh::Mesh ict = data::load_ict_neutral(dir);  // mm
  // The band in mm comes along: the width of the ICT mask's three rings on the ICT neutral, not three edges
  // of the new template; --rings keeps three rings of the new template.
  const auto ict_mask = parts::read_mask(test::source_dir() / "scans/ict/mask.json", ict);
  EXPECT_NEAR(mask.transition_mm, parts::transition_width_mm(ict_mask, ict), 1e-12);
  EXPECT_GT(mask.transition_mm, 5.0);
  char width[64];
  std::snprintf(width, sizeof width, "transition zone: %.2f mm wide, the source's", mask.transition_mm);
  EXPECT_NE(tr.out.find(width), std::string::npos) << tr.out;
  const CmdResult rings = run("transfer-annotations --rings --ict " + dir.string() + " --to-mesh " +
                              (tmp / "data/template.obj").string() + " --out " + (tmp / "rings").string());
  ASSERT_EQ(rings.code, 0) << rings.out;
  const auto ring_mask = parts::read_mask(tmp / "rings/mask.json", t);
  EXPECT_EQ(ring_mask.transition_mm, 0.0);
  EXPECT_EQ(ring_mask.labels, mask.labels);
  EXPECT_NE(ring_mask.zones.blend_region, mask.zones.blend_region);  // 4 mm edges: three rings are wider
  const auto ict_lm = measure::read_landmarks(test::source_dir() / "scans/ict/landmarks.json");
  const Eigen::VectorXd want = measure::measure_all(ict.V, ict_lm), got = measure::measure_all(t.V, lm);
  const auto& table = measure::measurement_table();
  double worst = 0;
  for (std::size_t k = 0; k < table.size(); ++k) {
    if (table[k].unit != measure::Unit::mm) continue;
    const double rel = std::abs(got(static_cast<Eigen::Index>(k)) - want(static_cast<Eigen::Index>(k))) /
                       want(static_cast<Eigen::Index>(k));
    EXPECT_LT(rel, 0.02) << table[k].abbr;
    worst = std::max(worst, rel);
  }
  std::printf("remeshed template: %d vertices; largest distance difference to the ICT neutral %.2f%%\n",
              t.num_vertices(), 100 * worst);
}

// The home part belongs to the measurement, not to the template: on your own template (the synthetic surface,
// no ICT data) whose alare were placed on the mask, NB's home is still the nose. The nose cannot move them,
// so the default edit says so in one line, names the part that would reach it and writes nothing; --part
// mask reaches it; --accept-partial writes the partial edit. NH (nasion on the mask, subnasale on the nose)
// moves the nose alone: every vertex outside the nose and its rings is the input's. The rule before (the
// parts holding a landmark move) moved the mask in both.
TEST(Cli, ADefaultEditMovesTheHomePartOnYourOwnTemplate) {
  const auto& s = test::synthetic_faces();
  measure::Landmarks lm = s.landmarks;
  for (auto& l : lm.items) {
    if (l.name == "al_r") l.vertices = lm.at("go_r").vertices;
    if (l.name == "al_l") l.vertices = lm.at("go_l").vertices;
  }
  const int mask_part = static_cast<int>(parts::Part::mask), nose = static_cast<int>(parts::Part::nose);
  ASSERT_EQ(s.mask.labels[static_cast<std::size_t>(lm.at("al_r").vertices[0])], mask_part);
  ASSERT_EQ(s.mask.zones.beta(lm.at("al_r").vertices[0], nose), 0.0)
      << "the alare must be off the nose's zone";
  model::CohortFaces faces{"synthetic", s.train, s.validation, {}, {}};
  build::BuildOptions opt;
  opt.run_selection = false;
  opt.landmarks = &lm;
  const auto built = build::build_part_model(faces, s.reference.F, s.mask, opt);
  TempDir tmp;
  const fs::path model = tmp / "model.h5", face = tmp / "face.ply", out = tmp / "e.ply";
  model::save_part_model(model, built.file);
  mesh::write_mesh(face, mesh::Mesh{s.validation[0], s.reference.F});
  const mesh::Mesh input = mesh::read_mesh(face);
  // A change inside the train range, half a standard deviation.
  const auto& st = built.file.anthropometry.standardizer;
  const auto set = [&](const char* abbr) {
    const int m = measure::measurement_index(abbr);
    const double f = measure::measure_all(input.V, lm)(m);
    const double t = f + 0.5 * st.sd(m) <= st.max(m) ? f + 0.5 * st.sd(m) : f - 0.5 * st.sd(m);
    char buf[64];
    std::snprintf(buf, sizeof buf, " --set %s=%.6fmm", abbr, t);
    return std::string(buf);
  };
  const std::string edit = "edit " + model.string() + " --unit mm --face " + face.string();
  expect_clean_failure(run(edit + set("NB") + " --out " + out.string()),
                       {"edit: NB changed by +0.000 of the requested", "its home part (nose) cannot reach it",
                        "--part mask reaches it", "nothing written"});
  EXPECT_FALSE(fs::exists(out));
  const CmdResult on_mask = run(edit + set("NB") + " --part mask --out " + out.string());
  EXPECT_EQ(on_mask.code, 0) << on_mask.out;
  EXPECT_EQ(on_mask.out.find("(not reached)"), std::string::npos) << on_mask.out;
  EXPECT_NE(on_mask.out.find("moved parts: mask; home parts: nose"), std::string::npos) << on_mask.out;
  fs::remove(out);
  const CmdResult partial = run(edit + set("NB") + " --accept-partial --out " + out.string());
  EXPECT_EQ(partial.code, 0) << partial.out;
  EXPECT_NE(partial.out.find("partface: warning: NB changed by"), std::string::npos) << partial.out;
  EXPECT_NE(partial.out.find("(not reached)"), std::string::npos) << partial.out;
  EXPECT_TRUE(fs::exists(out));
  // NH: the nose moves, nothing outside its zone does (bit for bit), and the readout says what else moved.
  const CmdResult nh = run(edit + set("NH") + " --out " + out.string());
  ASSERT_EQ(nh.code, 0) << nh.out;
  EXPECT_NE(nh.out.find("moved parts: nose; home parts: nose"), std::string::npos) << nh.out;
  EXPECT_NE(nh.out.find("what else moved: "), std::string::npos) << nh.out;
  EXPECT_NE(nh.out.find("largest displacement"), std::string::npos) << nh.out;
  const mesh::Mesh written = mesh::read_mesh(out);
  int inside = 0, outside = 0;
  for (Eigen::Index v = 0; v < input.V.rows(); ++v) {
    const bool moved = (written.V.row(v).array() != input.V.row(v).array()).any();
    (s.mask.zones.beta(v, nose) > 0 ? inside : outside) += moved;
  }
  EXPECT_GT(inside, 10);
  EXPECT_EQ(outside, 0);
  // The table belongs to the measurement: `measure` and `info` print it for this template too.
  measure::write_landmarks(tmp / "lm.json", lm);
  const CmdResult csv =
      run("measure --unit mm " + face.string() + " --csv --landmarks " + (tmp / "lm.json").string());
  ASSERT_EQ(csv.code, 0) << csv.out;
  EXPECT_NE(csv.out.find("abbr,name,value,unit,norm_min,norm_max,in_norm,home\n"), std::string::npos);
  EXPECT_NE(csv.out.find(",mouth+mask\n"), std::string::npos) << csv.out;
  const auto nb_row = csv.out.find("\nNB,");
  ASSERT_NE(nb_row, std::string::npos);
  EXPECT_EQ(csv.out.substr(csv.out.find('\n', nb_row + 1) - 5, 5), ",nose");
  const CmdResult info = run("info " + model.string());
  ASSERT_EQ(info.code, 0) << info.out;
  EXPECT_NE(info.out.find("home parts"), std::string::npos) << info.out;
  EXPECT_NE(info.out.find("    BWFH   eyes+mask   "), std::string::npos) << info.out;
}

// Edits compose through the CLI: NB +3 mm with LL +4 mm writes the nose's core of NB +3 mm alone and the
// mouth's core of LL +4 mm alone (within 1e-6 mm on the written files).
TEST(Cli, EditsOnTwoPartsComposeOnTheWrittenMesh) {
  PARTFACE_REQUIRE_ICT(dir);
  TempDir tmp;
  sample_and_build(dir, tmp.path(), 16, "");
  const std::string edit = "edit " + (tmp / "model.h5").string() + " --clamp --face " +
                           (tmp / "data/faces/validation_001.ply").string();
  for (const auto& [sets, file] :
       std::vector<std::pair<std::string, std::string>>{{" --set NB=+3mm", "nb.ply"},
                                                        {" --set LL=+4mm", "ll.ply"},
                                                        {" --set NB=+3mm --set LL=+4mm", "both.ply"}}) {
    const CmdResult r = run(edit + sets + " --out " + (tmp / file).string());
    ASSERT_EQ(r.code, 0) << r.out;
  }
  const auto nb = mesh::read_mesh(tmp / "nb.ply"), ll = mesh::read_mesh(tmp / "ll.ply"),
             both = mesh::read_mesh(tmp / "both.ply"),
             in = mesh::read_mesh(tmp / "data/faces/validation_001.ply");
  const auto mask = parts::read_mask(test::source_dir() / "scans/ict/mask.json", in);
  for (const auto& [part, alone] : {std::pair{parts::Part::nose, &nb}, std::pair{parts::Part::mouth, &ll}}) {
    double worst = 0, moved = 0;
    for (int v : mask.zones.members[static_cast<int>(part)]) {
      worst = std::max(worst, (both.V.row(v) - alone->V.row(v)).norm());
      moved = std::max(moved, (both.V.row(v) - in.V.row(v)).norm());
    }
    EXPECT_LE(worst, 1e-6) << parts::part_names()[static_cast<int>(part)];
    EXPECT_GT(moved, 0.1) << parts::part_names()[static_cast<int>(part)] << " did not move";
  }
}
