#pragma once
// Subcommand registration for the `partface` front end. Each cmd_*.cpp adds its subcommands.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "partface/base/progress.hpp"
#include "partface/experiments/comparison.hpp"
#include "partface/mesh/mesh.hpp"
#include "partface/registration/register_scan.hpp"
#include "partface/viewer/heatmap.hpp"

namespace partface::app {

void add_data_commands(CLI::App& app);      // check, sample-ict, repair
void add_annotate_commands(CLI::App& app);  // measure, make-landmarks, make-mask, transfer-annotations,
                                            // render-parts
void add_build_commands(CLI::App& app);     // build
void add_model_commands(
    CLI::App& app);  // build, reconstruct, blend-convergence, export-modes, export-statismo, info
void add_edit_commands(CLI::App& app);        // edit
void add_register_commands(CLI::App& app);    // register
void add_experiment_commands(CLI::App& app);  // experiment measurements, random-edits, locality, nose-height

void add_figure_commands(CLI::App& app);  // figure [--state], figure locality
void add_report_commands(CLI::App& app);  // report

// partface build (also run by the report): per cohort, the model file and its tables beside it
// (MODEL.table1.csv, .selection.csv, .table3.csv, .table3.md, .measurement_selection.csv).
struct BuildArgs {
  std::string manifest, mask = "scans/ict/mask.json", landmarks = "scans/ict/landmarks.json",
                        out = "model.h5";
  bool no_measurements = false, all_measurements = false;
  double threshold = 1.0;
  std::uint64_t seed = 1;
  int max_steps = 500, threads = 2;
  bool all = false, quiet = false, allow_outliers = false;
  // D_GE's vertex weights (--dge area|vertex): the template's vertex areas, or the paper's per-vertex means.
  model::ErrorWeighting dge = model::ErrorWeighting::area;
  std::optional<model::Alignment> align;     // --align every-vertex|face-parts (unset: follows --dge)
  std::optional<model::ErrorWeighting> pca;  // --pca area|vertex (unset: follows --dge)
  // The transition zone's width in mm (0: the mask's own: three rings unless the mask file gives a width).
  double transition_mm = 0;
  // Raw scans: every manifest row registered to this model's template (its mask and landmarks), cached
  // beside each scan.
  std::string register_model;
  bool accept_poor = false, no_cache = false;
};
int run_build(const BuildArgs& args);
// What run_build passes to build::build_part_model for these arguments (landmarks: null without
// measurements).
build::BuildOptions build_options(const BuildArgs& args, const measure::Landmarks* landmarks);

// The library's progress and notes on stderr (a bar on a terminal, a line per 10% on a pipe); silent when
// quiet.
Reporter terminal_reporter(bool quiet);

// The heavy commands' restart on transparent huge pages (partface_main.cpp): glibc reads its tunable
// glibc.malloc.hugetlb only at start. For the command word `command`, the user's GLIBC_TUNABLES (null:
// unset) and the kernel's THP mode line (/sys/kernel/mm/transparent_hugepage/enabled), the environment of
// the second start; nothing when there is none (a light command, the user's own hugetlb setting, THP off).
// Heavy: build, edit, experiment, figure, report.
inline constexpr const char* kHugePageMarker = "PARTFACE_RESTARTED_FOR_HUGE_PAGES";
struct HugePageRestart {
  std::string tunables;  // GLIBC_TUNABLES of the second start
  std::string marker;    // kHugePageMarker's value: "-" (was unset) or "+" and the user's value
};
std::optional<HugePageRestart> huge_page_restart(const std::string& command, const char* tunables,
                                                 const std::string& thp_mode);
// On the second start, from the marker: GLIBC_TUNABLES as the user had it (nothing: unset).
std::optional<std::string> tunables_before_restart(const std::string& marker);

std::pair<int, int> parse_size(const std::string& text);  // "1800x640"
viewer::ColorRange parse_range(const std::string& text);  // "0,8.5" (locked)
// --dge area|vertex into dge (model::ErrorWeighting).
void add_dge_option(CLI::App& command, model::ErrorWeighting& dge);

// A file of the project's own data (scans/...): as given when it exists relative to the working directory,
// else in the source tree.
std::filesystem::path project_file(const std::string& relative);

// The ICT data folder: --ict FLAG, $PARTFACE_ICT_DIR, ../shared/ict-facekit here or beside the source tree.
std::filesystem::path find_ict(const std::string& flag);

// Reads a mesh and converts it to mm: unit "mm", "cm", "m", or "auto": the unit in which the bounding-box
// diagonal is a head's or a face's, 100-800 mm (said on stderr when not mm); a size no unit explains throws.
// scale (optional): the factor applied (mm per file unit).
// registration::register_scan of `scan` (mm) to the model, its errors naming the scan's file; a registration
// the quality gate refuses is one line, "FILE: registration refused: ...; nothing written (--accept-poor
// ACCEPT_DOES)", unless accept_poor; its warnings go to stderr.
registration::RegisterResult register_or_refuse(const model::MorphableModel& model, const mesh::Mesh& scan,
                                                const std::string& file,
                                                const registration::RegisterOptions& options,
                                                bool accept_poor, const std::string& accept_does,
                                                const Reporter& reporter);

mesh::Mesh read_mesh_mm(const std::filesystem::path& file, const std::string& unit, double* scale = nullptr);

}  // namespace partface::app
