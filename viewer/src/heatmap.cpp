#include "partface/viewer/heatmap.hpp"

#include <vtkCamera.h>
#include <vtkContourFilter.h>
#include <vtkDoubleArray.h>
#include <vtkPointData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "partface/base/error.hpp"

namespace partface::viewer {
namespace {

using Stops = std::vector<Eigen::Vector3d>;

Eigen::Vector3d hex(unsigned rgb) {
  return Eigen::Vector3d(((rgb >> 16) & 255) / 255.0, ((rgb >> 8) & 255) / 255.0, (rgb & 255) / 255.0);
}

const Stops& stops(ColorMap m) {
  static const Stops viridis = {hex(0x440154), hex(0x3b528b), hex(0x21918c), hex(0x5ec962), hex(0xfde725)};
  static const Stops diverging = {hex(0x2166ac), hex(0x67a9cf), hex(0xf7f7f7), hex(0xef8a62), hex(0xb2182b)};
  static const Stops paper = {hex(0x0000ff), hex(0x00ffff), hex(0x00ff00), hex(0xffff00), hex(0xff0000)};
  switch (m) {
    case ColorMap::viridis:
      return viridis;
    case ColorMap::diverging:
      return diverging;
    case ColorMap::paper:
      break;
  }
  return paper;
}

std::array<double, 3> as_array(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    throw Error(std::string("camera: '") + key + "' must be an array of 3 numbers");
  }
  std::array<double, 3> a{};
  for (int i = 0; i < 3; ++i) {
    if (!j[key][i].is_number()) throw Error(std::string("camera: '") + key + "' must hold numbers");
    a[i] = j[key][i].get<double>();
  }
  return a;
}

}  // namespace

ColorMap color_map_from_name(const std::string& name) {
  if (name == "viridis") return ColorMap::viridis;
  if (name == "diverging") return ColorMap::diverging;
  if (name == "paper") return ColorMap::paper;
  throw Error("unknown colour map '" + name + "' (use viridis, diverging or paper)");
}

std::string color_map_name(ColorMap m) {
  switch (m) {
    case ColorMap::viridis:
      return "viridis";
    case ColorMap::diverging:
      return "diverging";
    case ColorMap::paper:
      break;
  }
  return "paper";
}

Eigen::Vector3d map_color(ColorMap m, double t) {
  const Stops& s = stops(m);
  if (!std::isfinite(t)) t = 0;
  t = std::clamp(t, 0.0, 1.0) * static_cast<double>(s.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(t), s.size() - 2);
  const double f = t - static_cast<double>(i);
  return (1 - f) * s[i] + f * s[i + 1];
}

ColorRange shared_range(const std::vector<Eigen::VectorXd>& fields, bool is_signed) {
  double m = 0;
  for (const auto& f : fields)
    for (Eigen::Index i = 0; i < f.size(); ++i)
      if (std::isfinite(f(i))) m = std::max(m, is_signed ? std::abs(f(i)) : f(i));
  if (!(m > 0)) m = 1.0;
  ColorRange r;
  r.min = is_signed ? -m : 0.0;
  r.max = m;
  return r;
}

nlohmann::json range_to_json(const ColorRange& r) {
  return {{"min", r.min}, {"max", r.max}, {"locked", r.locked}};
}

ColorRange range_from_json(const nlohmann::json& j) {
  if (!j.is_object() || !j.contains("min") || !j.contains("max") || !j["min"].is_number() ||
      !j["max"].is_number())
    throw Error("range: needs numbers 'min' and 'max'");
  ColorRange r;
  r.min = j["min"].get<double>();
  r.max = j["max"].get<double>();
  r.locked = j.value("locked", false);
  if (!(r.max > r.min)) throw Error("range: 'max' must exceed 'min'");
  return r;
}

Eigen::MatrixXd field_colors(const Eigen::VectorXd& values, ColorMap map, const ColorRange& range) {
  Eigen::MatrixXd rgb(values.size(), 3);
  const double span = range.max - range.min;
  for (Eigen::Index i = 0; i < values.size(); ++i)
    rgb.row(i) = map_color(map, span > 0 ? (values(i) - range.min) / span : 0.0).transpose();
  return rgb;
}

void set_scalar_field(MeshView& view, const Eigen::VectorXd& values, ColorMap map, const ColorRange& range) {
  if (values.size() != view.data->GetNumberOfPoints())
    throw Error("heat map: " + std::to_string(values.size()) + " values for " +
                std::to_string(view.data->GetNumberOfPoints()) + " vertices");
  set_vertex_colors(view, field_colors(values, map, range));
}

vtkSmartPointer<vtkLookupTable> make_lookup_table(ColorMap map, const ColorRange& range) {
  auto lut = vtkSmartPointer<vtkLookupTable>::New();
  lut->SetNumberOfTableValues(256);
  lut->SetRange(range.min, range.max);
  for (int i = 0; i < 256; ++i) {
    const Eigen::Vector3d c = map_color(map, i / 255.0);
    lut->SetTableValue(i, c(0), c(1), c(2), 1.0);
  }
  lut->Build();
  return lut;
}

vtkSmartPointer<vtkScalarBarActor> make_scalar_bar(ColorMap map, const ColorRange& range,
                                                   const std::string& title) {
  auto bar = vtkSmartPointer<vtkScalarBarActor>::New();
  bar->SetLookupTable(make_lookup_table(map, range));
  bar->SetTitle(title.c_str());
  bar->SetOrientationToHorizontal();
  bar->SetNumberOfLabels(5);
  bar->SetLabelFormat("%.1f");
  bar->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  bar->GetPositionCoordinate()->SetValue(0.25, 0.1);
  bar->SetWidth(0.5);
  bar->SetHeight(0.8);
  bar->UnconstrainedFontSizeOn();
  for (auto* p : {bar->GetTitleTextProperty(), bar->GetLabelTextProperty()}) {
    p->SetColor(0.1, 0.1, 0.1);
    p->SetFontSize(16);
    p->ItalicOff();
    p->BoldOff();
    p->ShadowOff();
  }
  return bar;
}

vtkSmartPointer<vtkActor> make_outline_actor(const mesh::Mesh& m, const std::vector<int>& labels,
                                             int background, const Eigen::Vector3d& rgb) {
  if (labels.size() != static_cast<std::size_t>(m.num_vertices()))
    throw Error("outlines: one label per vertex expected");
  auto append = vtkSmartPointer<vtkPolyData>::New();
  auto lines = vtkSmartPointer<vtkCellArray>::New();
  auto points = vtkSmartPointer<vtkPoints>::New();
  const std::set<int> parts(labels.begin(), labels.end());
  for (int part : parts) {
    if (part == background) continue;
    auto pd = to_polydata(m);
    auto ind = vtkSmartPointer<vtkDoubleArray>::New();
    ind->SetName("inside");
    ind->SetNumberOfTuples(m.num_vertices());
    for (int v = 0; v < m.num_vertices(); ++v)
      ind->SetValue(v, labels[static_cast<std::size_t>(v)] == part ? 1.0 : 0.0);
    pd->GetPointData()->SetScalars(ind);
    auto contour = vtkSmartPointer<vtkContourFilter>::New();
    contour->SetInputData(pd);
    contour->SetValue(0, 0.5);
    contour->Update();
    vtkPolyData* out = contour->GetOutput();
    const vtkIdType base = points->GetNumberOfPoints();
    for (vtkIdType i = 0; i < out->GetNumberOfPoints(); ++i) points->InsertNextPoint(out->GetPoint(i));
    vtkCellArray* cl = out->GetLines();
    cl->InitTraversal();
    vtkIdType n;
    const vtkIdType* ids;
    while (cl->GetNextCell(n, ids)) {
      lines->InsertNextCell(n);
      for (vtkIdType k = 0; k < n; ++k) lines->InsertCellPoint(base + ids[k]);
    }
  }
  append->SetPoints(points);
  append->SetLines(lines);
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputData(append);
  mapper->SetResolveCoincidentTopologyToPolygonOffset();
  mapper->SetRelativeCoincidentTopologyLineOffsetParameters(0, -66000);
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(rgb(0), rgb(1), rgb(2));
  actor->GetProperty()->SetLineWidth(2.0);
  actor->GetProperty()->LightingOff();
  return actor;
}

nlohmann::json camera_to_json(vtkRenderer* renderer) {
  vtkCamera* c = renderer->GetActiveCamera();
  double p[3], f[3], u[3];
  c->GetPosition(p);
  c->GetFocalPoint(f);
  c->GetViewUp(u);
  return {{"position", {p[0], p[1], p[2]}},
          {"focal_point", {f[0], f[1], f[2]}},
          {"view_up", {u[0], u[1], u[2]}},
          {"view_angle", c->GetViewAngle()}};
}

void apply_camera(vtkRenderer* renderer, const nlohmann::json& j) {
  if (!j.is_object()) throw Error("camera: expected an object");
  if (j.contains("position")) {
    const auto p = as_array(j, "position"), f = as_array(j, "focal_point"), u = as_array(j, "view_up");
    vtkCamera* c = renderer->GetActiveCamera();
    c->SetPosition(p.data());
    c->SetFocalPoint(f.data());
    c->SetViewUp(u.data());
    c->SetViewAngle(j.value("view_angle", 20.0));
    renderer->ResetCameraClippingRange();
    return;
  }
  set_camera(renderer, camera_view_from_name(j.value("view", std::string("front"))), j.value("zoom", 1.3));
}

}  // namespace partface::viewer
