// partface check, partface sample-ict, partface repair
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"
#include "partface/base/random.hpp"
#include "partface/data/ict.hpp"
#include "partface/data/raw_scan.hpp"
#include "partface/data/screen.hpp"
#include "partface/io/dataset.hpp"
#include "partface/io/staged_outputs.hpp"
#include "partface/mesh/io.hpp"
#include "partface/parts/mask.hpp"

namespace fs = std::filesystem;

namespace partface::app {
namespace {

struct CheckArgs {
  std::string manifest, mask, reference;
  bool quiet = false, allow_outliers = false;
};

int run_check(const CheckArgs& a) {
  const io::Manifest manifest = io::read_manifest(a.manifest);
  std::optional<mesh::Mesh> reference;
  if (!a.reference.empty()) reference = read_mesh_mm(a.reference, manifest.unit);
  // The mask is checked against the reference topology before any mesh, so a wrong mask fails fast.
  std::optional<parts::PartMask> mask;
  std::optional<mesh::Mesh> mask_reference;
  if (!a.mask.empty()) {
    mask_reference = reference ? *reference : io::read_reference(manifest);
    mask = parts::read_mask(a.mask, *mask_reference);
  }
  const io::DatasetReport report = io::check_dataset(manifest, reference, terminal_reporter(a.quiet));
  for (const auto& p : report.problems) std::cout << p.file << ": " << p.problem << "\n";
  if (!report.problems.empty()) {
    std::cout << report.problems.size() << " of " << manifest.entries.size() << " meshes failed the check\n";
    return 1;
  }
  // Faces that pass the topology check but would poison a model (far vertex, scale, scrambled order).
  const mesh::Mesh first = reference ? *reference : io::read_reference(manifest);
  const auto outliers = data::screen_faces(manifest, io::load_faces(manifest, first));
  for (const auto& o : outliers)
    std::cout << manifest.entries[o.index].file.string() << ": outlier: " << o.problem << "\n";
  if (!outliers.empty()) {
    std::cout << outliers.size() << " of " << manifest.entries.size() << " meshes are outliers"
              << (a.allow_outliers ? " (kept: --allow-outliers)" : " (--allow-outliers keeps them)") << "\n";
    if (!a.allow_outliers) return 1;
  }
  std::printf("%zu meshes, one topology: %d vertices, %d polygons\n", manifest.entries.size(),
              first.num_vertices(), first.num_polygons());
  for (const auto& [cohort, c] : manifest.counts()) {
    std::printf("  cohort %-12s train %4d  validation %4d\n", cohort.c_str(),
                c.count("train") ? c.at("train") : 0, c.count("validation") ? c.at("validation") : 0);
  }
  std::printf(
      "unit: %s (%s); bounding box over all meshes (mm): x [%.1f, %.1f] y [%.1f, %.1f] z [%.1f, %.1f]\n",
      manifest.unit.c_str(),
      manifest.to_mm > 0 ? format("read as mm x %.0f", manifest.to_mm).c_str() : "each mesh's from its size",
      report.bbox_min(0), report.bbox_max(0), report.bbox_min(1), report.bbox_max(1), report.bbox_min(2),
      report.bbox_max(2));
  if (mask) {
    const mesh::Mesh& ref = *mask_reference;
    std::printf("mask %s:\n", a.mask.c_str());
    int total = 0;
    for (int d = 0; d < parts::kNumParts; ++d) {
      const auto comps = parts::part_components(*mask, ref, static_cast<parts::Part>(d));
      total += static_cast<int>(mask->zones.members[d].size());
      std::printf("  %-6s %6zu vertices in %zu component(s)\n", parts::part_names()[d].c_str(),
                  mask->zones.members[d].size(), comps.size());
    }
    std::printf("  every vertex has a part: %s (%d of %d)\n", total == ref.num_vertices() ? "yes" : "no",
                total, ref.num_vertices());
    std::printf("  blend region %zu vertices, fixed zone %zu vertices\n", mask->zones.blend_region.size(),
                mask->zones.fixed_zone.size());
  }
  return 0;
}

struct SampleArgs {
  std::string ict, out = "data/ict", format = "ply";
  int train = 135, validation = 19;
  std::uint64_t seed = 1;
  bool quiet = false;
  double remesh = 0;  // > 0: the faces on an isotropic remeshing of the neutral (edge length, mm)
  bool raw = false;   // also raw scans of the faces (data/raw_scan.hpp), the faces being their truth
  double raw_edge = 1.0;
};

int run_sample(const SampleArgs& a) {
  if (a.train < 1 || a.validation < 0) throw Error("sample-ict: --train must be >= 1 and --validation >= 0");
  if (a.format != "obj" && a.format != "ply") throw Error("sample-ict: --format must be obj or ply");
  const fs::path dir = find_ict(a.ict);
  const fs::path out(a.out);
  partface::ensure_writable_dir(out / "faces");
  data::IctModel model = data::load_ict(dir, terminal_reporter(a.quiet));
  if (a.raw && a.remesh > 0)
    throw Error("sample-ict: --raw draws the truth on the ICT topology; not with --remesh");
  if (a.remesh > 0) {
    // Another topology of the same faces: the template is written beside them, for annotating or transfer.
    model = data::remesh_ict(model, a.remesh);
    mesh::write_mesh(out / "template.obj", model.neutral);
    std::printf("remeshed the neutral to %d vertices, %zu triangles (edge about %g mm): %s\n",
                model.neutral.num_vertices(), model.neutral.F.size(), a.remesh,
                (out / "template.obj").string().c_str());
  }
  const int count = a.train + a.validation;
  const Eigen::MatrixXd W = data::sample_identity_weights(count, data::kIctIdentityModes, a.seed);
  io::Manifest manifest, raw_manifest;
  manifest.unit = "mm";
  raw_manifest.unit = "auto";  // the raw scans come in mm, cm or m
  const Reporter reporter = terminal_reporter(a.quiet);
  std::optional<data::ScanTopology> scan_topology;
  std::string scans_csv = data::raw_scan_list_header();
  if (a.raw) {
    partface::ensure_writable_dir(out / "raw");
    reporter.say(format("remeshing the front of the neutral at %g mm for the raw scans", a.raw_edge));
    scan_topology = data::make_scan_topology(model.neutral, a.raw_edge);
  }
  Progress progress(reporter, a.raw ? "write faces and raw scans" : "write faces",
                    static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const bool train = i < a.train;
    char name[64];
    std::snprintf(name, sizeof name, "%s_%03d.%s", train ? "train" : "validation", train ? i : i - a.train,
                  a.format.c_str());
    mesh::Mesh face{data::synthesize_face(model, W.row(i).transpose()), model.neutral.F};
    if (scan_topology) {
      // The raw scan, and its truth: the face with the scan's detail (seeded per face).
      const auto raw = data::make_raw_scan(model.neutral, *scan_topology, face.V,
                                           SplitMix64(a.seed ^ (0x9E3779B97F4A7C15ULL * (i + 1))).next());
      face.V = raw.truth;
      const std::string scan_name =
          std::string(name).substr(0, std::string(name).rfind('.')) + "_raw." + a.format;
      mesh::write_mesh(out / "raw" / scan_name, raw.scan);
      scans_csv += data::raw_scan_list_row(scan_name, std::string("../faces/") + name, raw);
      raw_manifest.entries.push_back(
          {out / "raw" / scan_name, "ict", train ? io::Split::train : io::Split::validation, 0});
    }
    mesh::write_mesh(out / "faces" / name, face);
    manifest.entries.push_back(
        {out / "faces" / name, "ict", train ? io::Split::train : io::Split::validation, 0});
    progress.step();
  }
  progress.done();
  // The weights, so every face can be traced back to the model.
  std::string csv = "face";
  for (int k = 0; k < data::kIctIdentityModes; ++k) csv += ",w" + std::to_string(k);
  csv += "\n";
  for (int i = 0; i < count; ++i) {
    csv += manifest.entries[static_cast<std::size_t>(i)].file.filename().string();
    for (int k = 0; k < data::kIctIdentityModes; ++k) {
      char buf[32];
      std::snprintf(buf, sizeof buf, ",%.17g", W(i, k));
      csv += buf;
    }
    csv += "\n";
  }
  partface::write_text_atomically(out / "weights.csv", csv);
  if (a.raw) {
    partface::write_text_atomically(out / "raw" / "scans.csv", scans_csv);
    io::write_manifest(out / "raw" / "manifest.csv", raw_manifest);  // partface build --register MODEL
  }
  io::write_manifest(out / "manifest.csv", manifest);
  std::printf("wrote %d faces (%d train, %d validation, seed %llu, mm) from %s (%s layout) to %s\n", count,
              a.train, a.validation, static_cast<unsigned long long>(a.seed), dir.string().c_str(),
              model.layout.c_str(), (out / "manifest.csv").string().c_str());
  return 0;
}

// Finishes the commits a killed build left in FOLDER (the model reader refuses the files they name).
int run_repair(const std::string& folder) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw file_error(folder, "not a folder");
  const int n = io::complete_interrupted_commits(folder);
  if (n == 0)
    std::printf("%s: nothing to repair\n", folder.c_str());
  else
    std::printf("%s: finished %d interrupted commit%s (the killed run's new outputs are in place)\n",
                folder.c_str(), n, n == 1 ? "" : "s");
  return 0;
}

}  // namespace

void add_data_commands(CLI::App& app) {
  auto check_args = std::make_shared<CheckArgs>();
  auto* check =
      app.add_subcommand("check", "Validate a dataset manifest: every mesh has the reference topology");
  check->add_option("manifest", check_args->manifest, "Manifest CSV (file,cohort,split)")->required();
  check->add_option("--mask", check_args->mask, "Part mask JSON to check against the topology and report");
  check->add_option("--reference", check_args->reference, "Reference mesh (default: the first mesh listed)");
  check->add_flag("--quiet,-q", check_args->quiet, "No progress output");
  check->add_flag("--allow-outliers", check_args->allow_outliers,
                  "Report faces far from the cohort (robust screen) without failing");
  check->callback([check_args] {
    if (const int rc = run_check(*check_args)) throw CLI::RuntimeError(rc);
  });

  auto sample_args = std::make_shared<SampleArgs>();
  auto* sample =
      app.add_subcommand("sample-ict", "Draw seeded faces from the ICT-FaceKit light model into a manifest");
  sample->add_option("--ict", sample_args->ict,
                     "ICT data folder (default: $PARTFACE_ICT_DIR or ../shared/ict-facekit)");
  sample->add_option("--out", sample_args->out, "Output folder (git-ignored data/ by default)")
      ->capture_default_str();
  sample->add_option("--train", sample_args->train, "Number of train faces")->capture_default_str();
  sample->add_option("--validation", sample_args->validation, "Number of validation faces")
      ->capture_default_str();
  sample->add_option("--seed", sample_args->seed, "Random seed")->capture_default_str();
  sample->add_option("--format", sample_args->format, "Mesh format: ply (binary, fast to read) or obj")
      ->capture_default_str();
  sample->add_flag("--quiet,-q", sample_args->quiet, "No progress output");
  sample->add_flag("--raw", sample_args->raw,
                   "Also write each face as a raw scan (raw/, with raw/scans.csv: unit and pose): another "
                   "topology, the back of the head and the neck cut, holes, noise, a random pose and unit, "
                   "and detail the model cannot express, which the face (its truth) gets too");
  sample->add_option("--raw-edge", sample_args->raw_edge, "Edge length of the raw scans' topology (mm)")
      ->capture_default_str();
  sample->add_option("--remesh", sample_args->remesh,
                     "Draw the faces on an isotropic remeshing of the neutral with this edge length (mm), "
                     "written as template.obj beside them");
  sample->callback([sample_args] { run_sample(*sample_args); });

  auto repair_folder = std::make_shared<std::string>();
  auto* repair = app.add_subcommand(
      "repair",
      "Finish the outputs a killed build left half replaced in a folder (models refuse to load then)");
  repair->add_option("folder", *repair_folder, "The model's folder")->required();
  repair->callback([repair_folder] { run_repair(*repair_folder); });
}

}  // namespace partface::app
