#include "partface/viewer/figure.hpp"

#include <vtkCellArray.h>
#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkProperty.h>
#include <vtkRenderer.h>
#include <vtkXMLPolyDataReader.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/json_read.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/mesh/io.hpp"
#include "partface/parts/mask.hpp"

namespace partface::viewer {
namespace fs = std::filesystem;

nlohmann::json figure_to_json(const FigureState& s) {
  nlohmann::json panels = nlohmann::json::array();
  for (const auto& p : s.panels)
    panels.push_back({{"title", p.title},
                      {"subtitle", p.subtitle},
                      {"mesh", p.mesh},
                      {"field", p.field},
                      {"labels", p.labels},
                      {"shaded", p.shaded},
                      {"camera", p.camera}});
  return {{"format", "partface-figure"},
          {"version", kFigureStateVersion},
          {"title", s.title},
          {"size", {s.width, s.height}},
          {"columns", s.columns},
          {"colormap", color_map_name(s.colormap)},
          {"range", range_to_json(s.range)},
          {"unit", s.unit},
          {"camera", s.camera},
          {"transparent", s.transparent},
          {"outlines", s.outlines},
          {"scalar_bar", s.scalar_bar},
          {"landmarks", s.landmarks},
          {"panels", panels}};
}

FigureState figure_from_json(const nlohmann::json& j) {
  io::json_format_version(j, "partface-figure", "figure state", 1, kFigureStateVersion);
  FigureState s;
  try {
    s.title = j.value("title", "");
    if (j.contains("size")) {
      s.width = io::json_int(j["size"].at(0), "size");
      s.height = io::json_int(j["size"].at(1), "size");
    }
    s.columns = j.contains("columns") ? io::json_int(j["columns"], "columns") : 0;
    s.colormap = color_map_from_name(j.value("colormap", "paper"));
    s.range = range_from_json(j.at("range"));
    s.unit = j.value("unit", s.unit);
    if (j.contains("camera")) s.camera = j["camera"];
    s.transparent = j.value("transparent", false);
    s.outlines = j.value("outlines", true);
    s.scalar_bar = j.value("scalar_bar", true);
    s.landmarks = j.value("landmarks", "");
    for (const auto& p : j.at("panels")) {
      FigurePanel fp;
      fp.title = p.value("title", "");
      fp.subtitle = p.value("subtitle", "");
      fp.mesh = p.at("mesh").get<std::string>();
      fp.field = p.value("field", "");
      fp.labels = p.value("labels", "part");
      fp.shaded = p.value("shaded", false);
      if (p.contains("camera")) fp.camera = p["camera"];
      s.panels.push_back(fp);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("malformed figure state: ") + e.what());
  }
  if (s.panels.empty()) throw Error("figure state has no panels");
  if (s.width <= 0 || s.height <= 0) throw Error("figure size must be positive");
  return s;
}

FigureState read_figure_state(const fs::path& file) {
  const std::string text = partface::read_text(file);
  try {
    return figure_from_json(nlohmann::json::parse(text));
  } catch (const nlohmann::json::parse_error& e) {
    throw file_error(file.string(), std::string("not JSON (") + e.what() + ")");
  } catch (const Error& e) {
    throw file_error(file.string(), e.what());
  }
}

void write_figure_state(const fs::path& file, const FigureState& s) {
  partface::write_text_atomically(file, figure_to_json(s).dump(2) + "\n");
}

LoadedMesh load_mesh_with_fields(const fs::path& file) {
  LoadedMesh out;
  if (file.extension() != ".vtp") {
    out.mesh = mesh::read_mesh(file);
    return out;
  }
  if (!fs::exists(file)) throw file_error(file.string(), "file not found");
  auto reader = vtkSmartPointer<vtkXMLPolyDataReader>::New();
  reader->SetFileName(file.c_str());
  reader->Update();
  vtkPolyData* pd = reader->GetOutput();
  if (reader->GetErrorCode() != 0 || !pd || pd->GetNumberOfPoints() == 0)
    throw file_error(file.string(), "not a readable VTK PolyData file");
  out.mesh.V.resize(pd->GetNumberOfPoints(), 3);
  for (vtkIdType i = 0; i < pd->GetNumberOfPoints(); ++i) {
    double p[3];
    pd->GetPoint(i, p);
    out.mesh.V.row(i) << p[0], p[1], p[2];
  }
  vtkCellArray* polys = pd->GetPolys();
  polys->InitTraversal();
  vtkIdType n;
  const vtkIdType* ids;
  while (polys->GetNextCell(n, ids)) {
    std::vector<int> f;
    for (vtkIdType k = 0; k < n; ++k) f.push_back(static_cast<int>(ids[k]));
    out.mesh.F.push_back(f);
  }
  vtkPointData* data = pd->GetPointData();
  for (int a = 0; a < data->GetNumberOfArrays(); ++a) {
    vtkDataArray* arr = data->GetArray(a);
    if (!arr || arr->GetNumberOfComponents() != 1 || !arr->GetName()) continue;
    Eigen::VectorXd v(arr->GetNumberOfTuples());
    for (vtkIdType i = 0; i < arr->GetNumberOfTuples(); ++i) v(i) = arr->GetTuple1(i);
    out.scalars.emplace_back(arr->GetName(), v);
  }
  return out;
}

void render_figure(const FigureState& s, const fs::path& base, const fs::path& png) {
  const int n = static_cast<int>(s.panels.size());
  const int columns = s.columns > 0 ? std::min(s.columns, n) : n;
  const int rows = (n + columns - 1) / columns;
  const double bar_h = s.scalar_bar ? 0.13 : 0.0, title_h = s.title.empty() ? 0.0 : 0.07;
  const double cell_w = 1.0 / columns, cell_h = (1.0 - bar_h - title_h) / rows;
  std::vector<Panel> panels;
  std::vector<MeshView> views;   // kept alive until rendered
  nlohmann::json shared_camera;  // the figure's camera as the first panel resolved it
  std::vector<std::pair<nlohmann::json, nlohmann::json>> own_cameras;  // a panel's camera, resolved
  std::optional<measure::Landmarks> landmarks;
  if (!s.landmarks.empty())
    landmarks = measure::read_landmarks(fs::path(s.landmarks).is_absolute() ? fs::path(s.landmarks)
                                                                            : base / s.landmarks);
  for (int i = 0; i < n; ++i) {
    const auto& p = s.panels[static_cast<std::size_t>(i)];
    const fs::path file = fs::path(p.mesh).is_absolute() ? fs::path(p.mesh) : base / p.mesh;
    const LoadedMesh lm = load_mesh_with_fields(file);
    MeshView view = make_mesh_view(lm.mesh);
    const Eigen::VectorXd* field = nullptr;
    const Eigen::VectorXd* labels = nullptr;
    for (const auto& [name, v] : lm.scalars) {
      if (name == p.field) field = &v;
      if (name == p.labels) labels = &v;
    }
    Panel panel;
    panel.renderer = vtkSmartPointer<vtkRenderer>::New();
    panel.renderer->SetBackground(1, 1, 1);
    if (!p.field.empty()) {
      if (!field) throw file_error(file.string(), "has no point array '" + p.field + "'");
      set_scalar_field(view, *field, s.colormap, s.range);
    } else if (p.shaded) {
      set_skin_material(view, lm.mesh);
      add_key_and_fill_lights(panel.renderer);
    } else {
      view.actor->GetProperty()->SetColor(0.85, 0.82, 0.78);
    }
    panel.renderer->AddActor(view.actor);
    if (s.outlines && labels) {
      std::vector<int> lab(static_cast<std::size_t>(labels->size()));
      for (Eigen::Index v = 0; v < labels->size(); ++v)
        lab[static_cast<std::size_t>(v)] = static_cast<int>(std::lround((*labels)(v)));
      panel.renderer->AddActor(make_outline_actor(lm.mesh, lab, static_cast<int>(parts::Part::mask),
                                                  Eigen::Vector3d(0.15, 0.15, 0.15)));
    }
    if (landmarks) {
      if (landmarks->vertex_count != lm.mesh.num_vertices())
        throw file_error(s.landmarks, "landmarks are for " + std::to_string(landmarks->vertex_count) +
                                          " vertices, " + file.string() + " has " +
                                          std::to_string(lm.mesh.num_vertices()));
      Eigen::MatrixXd P(static_cast<Eigen::Index>(landmarks->items.size()), 3);
      for (std::size_t k = 0; k < landmarks->items.size(); ++k)
        P.row(static_cast<Eigen::Index>(k)) =
            landmarks->position(lm.mesh.V, landmarks->items[k].name).transpose();
      panel.renderer->AddActor(make_points_actor(P, 1.0, Eigen::Vector3d(0.1, 0.1, 0.1)));
    }
    // The figure's camera is resolved on the first panel that uses it and shared; a panel's own camera is
    // resolved once per distinct camera and shared by the panels that give the same one.
    if (p.camera.is_null()) {
      if (shared_camera.is_null()) {
        apply_camera(panel.renderer, s.camera);
        shared_camera = camera_to_json(panel.renderer);
      } else {
        apply_camera(panel.renderer, shared_camera);
      }
    } else {
      auto at = std::find_if(own_cameras.begin(), own_cameras.end(),
                             [&](const auto& c) { return c.first == p.camera; });
      if (at == own_cameras.end()) {
        apply_camera(panel.renderer, p.camera);
        own_cameras.emplace_back(p.camera, camera_to_json(panel.renderer));
      } else {
        apply_camera(panel.renderer, at->second);
      }
    }
    const int r = i / columns, c = i % columns;
    const double y1 = 1.0 - title_h - r * cell_h;
    panel.viewport = {c * cell_w, y1 - cell_h, (c + 1) * cell_w, y1};
    // Title above the head, the score line under it, so neither covers the surface.
    add_text(panel.renderer, p.title, 0.03, 0.93, 18);
    if (!p.subtitle.empty())
      add_text(panel.renderer, p.subtitle, 0.03, 0.015, 14, Eigen::Vector3d(0.25, 0.25, 0.25));
    panels.push_back(panel);
    views.push_back(std::move(view));
  }
  if (s.scalar_bar) {
    Panel bar;
    bar.renderer = vtkSmartPointer<vtkRenderer>::New();
    bar.renderer->SetBackground(1, 1, 1);
    bar.renderer->AddActor2D(make_scalar_bar(s.colormap, s.range, s.unit));
    bar.viewport = {0.0, 0.0, 1.0, bar_h};
    panels.push_back(bar);
  }
  if (!s.title.empty()) {
    Panel t;
    t.renderer = vtkSmartPointer<vtkRenderer>::New();
    t.renderer->SetBackground(1, 1, 1);
    add_text(t.renderer, s.title, 0.01, 0.25, 20);
    t.viewport = {0.0, 1.0 - title_h, 1.0, 1.0};
    panels.push_back(t);
  }
  render_png(panels, s.width, s.height, png, s.transparent);
}

}  // namespace partface::viewer
