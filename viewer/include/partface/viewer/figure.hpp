#pragma once
// Comparison figures (the layout of the paper's Fig. 9-12): one viewport per panel, one shared camera, one
// shared colour range and one scalar bar. A figure is fully described by a JSON state file, so
// `partface figure --state fig.json` regenerates it offscreen.
//
// State (version 2; version 1 files, without "shaded", "camera" per panel and "scalar_bar", read too):
// { "format": "partface-figure", "version": 1, "title": "...", "size": [w, h], "columns": 6,
//   "colormap": "paper", "range": {"min": 0, "max": 8.5, "locked": true}, "unit": "displacement (mm)",
//   "camera": {"view": "front", "zoom": 1.3}, "transparent": false, "outlines": true,
//   "landmarks": "scans/ict/landmarks.json" (optional: dots at the landmarks),
//   "scalar_bar": true,
//   "panels": [{"title": "ours-local", "subtitle": "locality 22%", "mesh": "fields/ll_ours.vtp",
//               "field": "displacement_mm", "labels": "part", "shaded": false, "camera": null}] }
// Paths are relative to the state file. A panel without "field" is drawn in plain grey (input or edited
// face), or shaded as skin ("shaded": true: smooth normals, a specular highlight, a key and a fill light);
// "labels" names the vtp's part-label array for the outlines. A panel's own "camera" replaces the figure's
// (panels with equal cameras frame alike: a row of close-ups shares one); null: the figure's.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "partface/viewer/heatmap.hpp"

namespace partface::viewer {

inline constexpr int kFigureStateVersion = 2;

struct FigurePanel {
  std::string title, subtitle;
  std::string mesh;   // .vtp (fields), or .obj / .ply / .off (geometry only)
  std::string field;  // point array to colour by; empty: plain grey
  std::string labels = "part";
  bool shaded = false;    // no field: skin shading instead of plain grey
  nlohmann::json camera;  // null: the figure's camera
};

struct FigureState {
  std::string title;
  int width = 1800, height = 640;
  int columns = 0;  // 0: every panel in one row
  ColorMap colormap = ColorMap::paper;
  ColorRange range;
  std::string unit = "displacement (mm)";
  nlohmann::json camera = {{"view", "front"}, {"zoom", 1.3}};
  bool transparent = false, outlines = true, scalar_bar = true;
  std::string landmarks;  // landmark JSON to draw as dots (relative to the state file); empty: none
  std::vector<FigurePanel> panels;
};

nlohmann::json figure_to_json(const FigureState& state);
FigureState figure_from_json(const nlohmann::json& j);  // throws partface::Error naming what is wrong
FigureState read_figure_state(const std::filesystem::path& file);  // "FILE: problem" on failure
void write_figure_state(const std::filesystem::path& file, const FigureState& state);  // atomic

// Renders to PNG (atomic). `base` resolves relative panel paths (the state file's folder).
void render_figure(const FigureState& state, const std::filesystem::path& base,
                   const std::filesystem::path& png);

// A mesh with its point arrays read through VTK (.vtp) or the core's mesh IO (other formats).
struct LoadedMesh {
  mesh::Mesh mesh;
  std::vector<std::pair<std::string, Eigen::VectorXd>> scalars;  // 1-component point arrays
};
LoadedMesh load_mesh_with_fields(const std::filesystem::path& file);

}  // namespace partface::viewer
