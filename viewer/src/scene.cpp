#include "partface/viewer/scene.hpp"

#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkDecimatePro.h>
#include <vtkDoubleArray.h>
#include <vtkGlyph3D.h>
#include <vtkIdTypeArray.h>
#include <vtkLight.h>
#include <vtkPNGWriter.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkProperty.h>
#include <vtkRenderWindow.h>

#include <vtkSphereSource.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>
#include <vtkTriangleFilter.h>
#include <vtkUnsignedCharArray.h>
#include <vtkWindowToImageFilter.h>
#include <cstdlib>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/mesh/geometry.hpp"

namespace partface::viewer {

vtkSmartPointer<vtkPolyData> to_polydata(const mesh::Mesh& m) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->SetNumberOfPoints(m.V.rows());
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) points->SetPoint(i, m.V(i, 0), m.V(i, 1), m.V(i, 2));
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  for (const auto& p : m.F) {
    polys->InsertNextCell(static_cast<vtkIdType>(p.size()));
    for (int v : p) polys->InsertCellPoint(v);
  }
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetPolys(polys);
  return pd;
}

namespace {

// The mapper and actor that show `data`.
MeshView view_of(vtkSmartPointer<vtkPolyData> data) {
  MeshView v;
  v.data = std::move(data);
  v.mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  v.mapper->SetInputData(v.data);
  v.actor = vtkSmartPointer<vtkActor>::New();
  v.actor->SetMapper(v.mapper);
  return v;
}

}  // namespace

MeshView make_mesh_view(const mesh::Mesh& m) {
  MeshView v = view_of(to_polydata(m));
  v.actor->GetProperty()->SetInterpolationToGouraud();
  v.actor->GetProperty()->SetSpecular(0.15);
  v.actor->GetProperty()->SetSpecularPower(20);
  // A head is a closed-looking surface with open eye sockets and mouth: without culling, the inside of the
  // back of the head shows (and is coloured) through them, and software GL shades both sides. The faces
  // that look away from the viewer go, whichever way the template winds.
  if (mesh::signed_volume(m) >= 0) {
    v.actor->GetProperty()->BackfaceCullingOn();
  } else {
    v.actor->GetProperty()->FrontfaceCullingOn();
  }
  return v;
}

void set_skin_material(MeshView& view, const mesh::Mesh& m) {
  const double out = mesh::signed_volume(m) >= 0 ? 1.0 : -1.0;
  const mesh::Vertices N = out * mesh::vertex_normals(m);
  auto normals = vtkSmartPointer<vtkDoubleArray>::New();
  normals->SetNumberOfComponents(3);
  normals->SetNumberOfTuples(N.rows());
  for (Eigen::Index i = 0; i < N.rows(); ++i) normals->SetTuple3(i, N(i, 0), N(i, 1), N(i, 2));
  view.data->GetPointData()->SetNormals(normals);
  view.mapper->ScalarVisibilityOff();
  vtkProperty* p = view.actor->GetProperty();
  p->SetInterpolationToPhong();
  p->SetColor(0.87, 0.70, 0.60);
  p->SetAmbient(0.12);
  p->SetDiffuse(0.80);
  p->SetSpecular(0.30);
  p->SetSpecularPower(28);
  p->SetSpecularColor(1.0, 0.96, 0.92);
}

void add_key_and_fill_lights(vtkRenderer* renderer) {
  renderer->AutomaticLightCreationOff();
  renderer->RemoveAllLights();
  // Camera lights: positions in the camera's frame (camera at (0, 0, 1) looking at the origin, y up).
  const auto light = [&](double x, double y, double z, double intensity) {
    auto l = vtkSmartPointer<vtkLight>::New();
    l->SetLightTypeToCameraLight();
    l->SetPosition(x, y, z);
    l->SetFocalPoint(0, 0, 0);
    l->SetIntensity(intensity);
    renderer->AddLight(l);
  };
  light(-0.8, 0.9, 1.0, 0.85);
  light(1.0, -0.1, 0.8, 0.35);
}

MeshLod make_mesh_lod(const MeshView& full, double keep) {
  if (!(keep > 0.0 && keep <= 1.0)) {
    char v[32];
    std::snprintf(v, sizeof v, "%g", keep);
    throw Error(std::string("mesh level of detail: keep must be in (0, 1], got ") + v);
  }
  // Each vertex carries its index through the filters (kept vertices copy their point data).
  auto input = vtkSmartPointer<vtkPolyData>::New();
  input->SetPoints(full.data->GetPoints());
  input->SetPolys(full.data->GetPolys());
  auto index = vtkSmartPointer<vtkIdTypeArray>::New();
  index->SetName("full_vertex");
  index->SetNumberOfTuples(input->GetNumberOfPoints());
  for (vtkIdType v = 0; v < input->GetNumberOfPoints(); ++v) index->SetValue(v, v);
  input->GetPointData()->AddArray(index);
  auto triangles = vtkSmartPointer<vtkTriangleFilter>::New();
  triangles->SetInputData(input);
  auto decimate = vtkSmartPointer<vtkDecimatePro>::New();
  decimate->SetInputConnection(triangles->GetOutputPort());
  decimate->SetTargetReduction(1.0 - keep);
  decimate->PreserveTopologyOn();
  decimate->SplittingOff();
  decimate->BoundaryVertexDeletionOff();
  decimate->SetOutputPointsPrecision(vtkAlgorithm::DOUBLE_PRECISION);
  decimate->Update();
  vtkPolyData* out = decimate->GetOutput();
  auto* ids = vtkIdTypeArray::SafeDownCast(out->GetPointData()->GetArray("full_vertex"));
  if (!ids || ids->GetNumberOfTuples() != out->GetNumberOfPoints())
    throw Error("mesh level of detail: the decimation lost the vertex indices");
  MeshLod lod;
  lod.ids.resize(static_cast<std::size_t>(out->GetNumberOfPoints()));
  for (vtkIdType k = 0; k < out->GetNumberOfPoints(); ++k)
    lod.ids[static_cast<std::size_t>(k)] = ids->GetValue(k);
  auto data = vtkSmartPointer<vtkPolyData>::New();
  auto points = vtkSmartPointer<vtkPoints>::New();
  points->SetDataTypeToDouble();
  points->DeepCopy(out->GetPoints());
  data->SetPoints(points);
  auto polys = vtkSmartPointer<vtkCellArray>::New();
  polys->DeepCopy(out->GetPolys());
  data->SetPolys(polys);
  lod.view = view_of(data);
  lod.view.actor->SetProperty(full.actor->GetProperty());
  return lod;
}

void set_vertex_colors(MeshView& view, const Eigen::MatrixXd& rgb) {
  auto colors = vtkSmartPointer<vtkUnsignedCharArray>::New();
  colors->SetName("colors");
  colors->SetNumberOfComponents(3);
  colors->SetNumberOfTuples(rgb.rows());
  for (Eigen::Index i = 0; i < rgb.rows(); ++i) {
    for (int c = 0; c < 3; ++c) {
      colors->SetComponent(i, c, std::clamp(std::round(255.0 * rgb(i, c)), 0.0, 255.0));
    }
  }
  view.data->GetPointData()->SetScalars(colors);
  view.mapper->SetColorModeToDirectScalars();
  view.mapper->ScalarVisibilityOn();
}

vtkSmartPointer<vtkActor> make_points_actor(const Eigen::MatrixXd& P, double radius,
                                            const Eigen::Vector3d& rgb) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  for (Eigen::Index i = 0; i < P.rows(); ++i) points->InsertNextPoint(P(i, 0), P(i, 1), P(i, 2));
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  auto sphere = vtkSmartPointer<vtkSphereSource>::New();
  sphere->SetRadius(radius);
  sphere->SetThetaResolution(16);
  sphere->SetPhiResolution(12);
  auto glyph = vtkSmartPointer<vtkGlyph3D>::New();
  glyph->SetInputData(pd);
  glyph->SetSourceConnection(sphere->GetOutputPort());
  glyph->ScalingOff();
  auto mapper = vtkSmartPointer<vtkPolyDataMapper>::New();
  mapper->SetInputConnection(glyph->GetOutputPort());
  auto actor = vtkSmartPointer<vtkActor>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(rgb(0), rgb(1), rgb(2));
  return actor;
}

CameraView camera_view_from_name(const std::string& name) {
  if (name == "front") return CameraView::front;
  if (name == "side") return CameraView::side;
  if (name == "three-quarter" || name == "three_quarter") return CameraView::three_quarter;
  throw Error("unknown view '" + name + "' (use front, side or three-quarter)");
}

void set_camera(vtkRenderer* renderer, CameraView view, double zoom) {
  vtkCamera* cam = renderer->GetActiveCamera();
  cam->SetFocalPoint(0, 0, 0);
  switch (view) {
    case CameraView::front:
      cam->SetPosition(0, 0, 1);
      break;
    case CameraView::side:
      cam->SetPosition(-1, 0, 0);
      break;  // the subject's right profile
    case CameraView::three_quarter:
      cam->SetPosition(-0.7, 0.1, 0.7);
      break;
  }
  cam->SetViewUp(0, 1, 0);
  cam->SetViewAngle(20);
  renderer->ResetCamera();
  cam->Zoom(zoom);
  renderer->ResetCameraClippingRange();
}

void require_display() {
  const char* d = std::getenv("DISPLAY");
  if (!d || !*d)
    throw Error(
        "no X display (DISPLAY is not set); figures and windows render through X: run under xvfb-run -a");
}

void render_png(const std::vector<Panel>& panels, int width, int height, const std::filesystem::path& png,
                bool transparent) {
  if (width <= 0 || height <= 0)
    throw Error("figure size must be positive, got " + std::to_string(width) + "x" + std::to_string(height));
  require_display();
  auto window = vtkSmartPointer<vtkRenderWindow>::New();
  window->SetOffScreenRendering(1);
  window->SetMultiSamples(8);
  window->SetAlphaBitPlanes(transparent ? 1 : 0);
  window->SetSize(width, height);
  for (const auto& p : panels) {
    p.renderer->SetViewport(p.viewport[0], p.viewport[1], p.viewport[2], p.viewport[3]);
    if (transparent) p.renderer->SetBackgroundAlpha(0.0);
    window->AddRenderer(p.renderer);
  }
  window->Render();
  write_window_png(window, png, transparent);
}

void write_window_png(vtkRenderWindow* window, const std::filesystem::path& png, bool rgba) {
  auto grab = vtkSmartPointer<vtkWindowToImageFilter>::New();
  grab->SetInput(window);
  if (rgba) grab->SetInputBufferTypeToRGBA();
  grab->ReadFrontBufferOff();
  grab->Update();
  partface::write_atomically(png, [&](const std::filesystem::path& tmp) {
    auto writer = vtkSmartPointer<vtkPNGWriter>::New();
    writer->SetFileName(tmp.c_str());
    // zlib level 1: the same pixels, files about 15% larger than VTK's default 5, in half the time (a
    // 3600 x 680 figure: 47 against 105 ms of deflate).
    writer->SetCompressionLevel(1);
    writer->SetInputConnection(grab->GetOutputPort());
    writer->Write();
    if (writer->GetErrorCode() != 0) throw file_error(png.string(), "cannot write PNG");
  });
}

void add_text(vtkRenderer* renderer, const std::string& text, double x, double y, int font_size,
              const Eigen::Vector3d& rgb) {
  auto actor = vtkSmartPointer<vtkTextActor>::New();
  actor->SetInput(text.c_str());
  actor->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  actor->GetPositionCoordinate()->SetValue(x, y);
  actor->GetTextProperty()->SetFontSize(font_size);
  actor->GetTextProperty()->SetColor(rgb(0), rgb(1), rgb(2));
  renderer->AddActor2D(actor);
}

}  // namespace partface::viewer
