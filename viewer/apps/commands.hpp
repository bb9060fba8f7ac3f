#pragma once
// Subcommand registration for the `partface` front end. Each cmd_*.cpp adds its subcommands.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <optional>
#include <string>

#include "partface/mesh/mesh.hpp"

namespace partface::app {

void add_data_commands(CLI::App& app);      // check, sample-ict
void add_annotate_commands(CLI::App& app);  // measure, make-landmarks, make-mask, render-parts
void add_model_commands(CLI::App& app);     // build, reconstruct, blend-convergence, export-modes
void add_edit_commands(CLI::App& app);      // edit
void add_experiment_commands(CLI::App& app);  // experiment measurements, random-edits, locality, nose-height

// A file of the project's own data (scans/...): as given when it exists relative to the working directory,
// else in the source tree.
std::filesystem::path project_file(const std::string& relative);

// Reads a mesh and converts it to mm: unit "mm", "cm", "m", or "auto" (a bounding-box diagonal under 100
// units means cm — a head is about 250 mm tall — said on stderr).
mesh::Mesh read_mesh_mm(const std::filesystem::path& file, const std::string& unit);

}  // namespace partface::app
