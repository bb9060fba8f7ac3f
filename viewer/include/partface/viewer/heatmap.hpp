#pragma once
// Heat maps: a per-vertex scalar (displacement in mm, or an error) coloured through a fixed, shared range.
// The range is always set by the caller (never auto-scaled per panel), so panels of one figure compare.
#include <vtkActor.h>
#include <vtkLookupTable.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "partface/viewer/scene.hpp"

namespace partface::viewer {

// viridis: colour-blind-safe sequential default; diverging: blue-white-red centred on 0 for signed fields;
// paper: the paper's blue (0) to red rainbow (Fig. 7-12).
enum class ColorMap { viridis, diverging, paper };
ColorMap color_map_from_name(const std::string& name);  // throws on an unknown name
std::string color_map_name(ColorMap map);

// t in [0, 1] (clamped) to RGB in [0, 1].
Eigen::Vector3d map_color(ColorMap map, double t);

struct ColorRange {
  double min = 0, max = 1;
  bool locked = false;  // a locked range is never changed by a caller that would fit it to data
};
// [0, max] over every field (sequential) or [-m, m] with m the largest |value| (signed); max > min always.
ColorRange shared_range(const std::vector<Eigen::VectorXd>& fields, bool is_signed);
nlohmann::json range_to_json(const ColorRange& r);
ColorRange range_from_json(const nlohmann::json& j);  // throws partface::Error on a malformed range

// #V by 3 colours for the values (#V) through the map and range.
Eigen::MatrixXd field_colors(const Eigen::VectorXd& values, ColorMap map, const ColorRange& range);
void set_scalar_field(MeshView& view, const Eigen::VectorXd& values, ColorMap map, const ColorRange& range);

vtkSmartPointer<vtkLookupTable> make_lookup_table(ColorMap map, const ColorRange& range);
// A horizontal scalar bar titled with the unit (e.g. "displacement (mm)").
vtkSmartPointer<vtkScalarBarActor> make_scalar_bar(ColorMap map, const ColorRange& range,
                                                   const std::string& title);

// Iso-lines between each part (label != `background`) and the rest, drawn over the surface.
vtkSmartPointer<vtkActor> make_outline_actor(const mesh::Mesh& mesh, const std::vector<int>& labels,
                                             int background, const Eigen::Vector3d& rgb);

// Cameras: {"view": "front"} or an explicit {"position", "focal_point", "view_up", "view_angle"}, plus
// "zoom". apply_camera resets to the view's bounds first, so a named view frames whatever is shown.
nlohmann::json camera_to_json(vtkRenderer* renderer);
void apply_camera(vtkRenderer* renderer, const nlohmann::json& camera);

}  // namespace partface::viewer
