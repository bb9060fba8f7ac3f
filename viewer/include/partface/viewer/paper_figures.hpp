#pragma once
// The paper's comparison figures as files (PNG, the JSON state `partface figure --state` redraws, the
// numbers behind each): the locality figure (Fig. 9-12 layout) and the figures of faces, shaded (Fig. 4, 7,
// 13). Used by `partface figure` and `partface report`.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "partface/experiments/comparison.hpp"
#include "partface/experiments/registration_study.hpp"
#include "partface/mapping/anthropometry.hpp"
#include "partface/viewer/heatmap.hpp"

namespace partface::viewer {

// The locality comparison figure (`figure locality`, `report`).
struct LocalityFigureOptions {
  std::string edit = "LL=+5mm", view = "front", out = "fig.png";
  int face = -1, width = 2400, height = 620;
  mapping::Coupling coupling = mapping::Coupling::dependent;
  ColorMap colormap = ColorMap::paper;
  std::optional<ColorRange> range;  // default: 0 to the largest displacement over the methods
  std::string landmarks;            // landmark JSON drawn as dots (absolute path), empty: none
  bool with_faces = false;
  // Also a close-up figure (<out stem>_closeup.png and .json): per method, the edited region before and
  // after, shaded, and the crease field (dihedral-angle change, degrees) as a heat map.
  bool closeups = false;
  double crease_range = 30;  // degrees at the top of the crease colour bar
};
struct LocalityFigure {
  std::filesystem::path png, state_file;
  std::filesystem::path closeup_png, closeup_state;  // empty without closeups
  int face = 0;
  ColorRange range;
  std::vector<experiments::LocalityRow> rows;
};
LocalityFigure write_locality_figure(const experiments::Context& context, const experiments::Methods& methods,
                                     const LocalityFigureOptions& options);
// The paper's figures of faces, shaded (experiments/face_figures.hpp): kind "generated-parts" (Fig. 4),
// "all-measurements" (Fig. 7) or "random-faces" (Fig. 13). Writes the PNG, its state beside it (.json, so
// `partface figure --state` regenerates it) and the meshes in <stem>_meshes/; returns the numbers behind it
// as a table (header, rows).
struct FaceFigure {
  std::filesystem::path png, state_file;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
const std::vector<std::string>& face_figure_kinds();
FaceFigure write_face_figure(const experiments::Context& context, const std::string& kind,
                             const std::filesystem::path& png, unsigned seed);

// The heat map of a registration study's correspondence error: per template vertex, the mean over the
// scans, on the model's mean face, front and side; beside the PNG its state (figure --state regenerates it)
// and the field (<stem>.vtp: mean and 95th percentile, part labels, the face region scored).
void write_registration_figure(const model::PartModel& model,
                               const std::vector<experiments::RegistrationRow>& rows,
                               const std::filesystem::path& png, const std::string& title);

}  // namespace partface::viewer
