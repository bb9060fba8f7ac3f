// viewer: offscreen rendering produces the picture it claims (real pixels, run under xvfb-run).
#include <gtest/gtest.h>

#include <vtkCallbackCommand.h>
#include <vtkCellArray.h>
#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkImageData.h>
#include <vtkIntArray.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkXMLPolyDataReader.h>

#include <algorithm>

#include "partface/annotate/annotation_session.hpp"
#include "partface/base/error.hpp"
#include "partface/build/build.hpp"
#include "partface/data/ict.hpp"
#include "partface/edit/face_editor.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/io.hpp"
#include "partface/parts/mask.hpp"
#include "partface/viewer/annotate_app.hpp"
#include "partface/viewer/figure.hpp"
#include "partface/viewer/heatmap.hpp"
#include "partface/viewer/part_figure.hpp"
#include "partface/viewer/view_app.hpp"
#include "partface/viewer/window.hpp"
#include "support/test_support.hpp"

// Last: X11's macros (Success, None, Bool) would break the headers above.
#include <X11/Xlib.h>
#include <X11/Xutil.h>

using namespace partface;
using partface::test::TempDir;

namespace {

// A key as the window's interactor receives it (a character event).
void press_key(vtkRenderWindowInteractor* iren, char code, const char* sym) {
  iren->SetKeyEventInformation(0, 0, code, 1, sym);
  iren->InvokeEvent(vtkCommand::CharEvent);
}

struct Image {
  int w = 0, h = 0;
  std::vector<Eigen::Vector3d> rgb;  // row-major from the bottom (VTK order)
  Eigen::Vector3d at(int x, int y) const { return rgb[static_cast<std::size_t>(y * w + x)]; }
};

Image read_png(const std::filesystem::path& file) {
  auto reader = vtkSmartPointer<vtkPNGReader>::New();
  reader->SetFileName(file.c_str());
  reader->Update();
  vtkImageData* img = reader->GetOutput();
  int dims[3];
  img->GetDimensions(dims);
  Image out;
  out.w = dims[0];
  out.h = dims[1];
  for (int y = 0; y < out.h; ++y)
    for (int x = 0; x < out.w; ++x) {
      auto* p = static_cast<unsigned char*>(img->GetScalarPointer(x, y, 0));
      out.rgb.emplace_back(p[0] / 255.0, p[1] / 255.0, p[2] / 255.0);
    }
  return out;
}

// Pixels whose hue is close to `c` (shading scales brightness, so compare normalised colours).
int count_like(const Image& img, const Eigen::Vector3d& c, int x0, int x1, int y1 = -1) {
  int n = 0;
  const Eigen::Vector3d target = c / c.norm();
  for (int y = 0; y < (y1 < 0 ? img.h : y1); ++y)
    for (int x = x0; x < x1; ++x) {
      const Eigen::Vector3d p = img.at(x, y);
      if (p.norm() < 0.2) continue;
      if ((p / p.norm() - target).norm() < 0.08) ++n;
    }
  return n;
}

bool is_red(const Eigen::Vector3d& p) {
  return p(0) > 0.55 && p(1) < 0.3 * p(0) && p(2) < 0.3 * p(0);
}

// One front view of `m` coloured per vertex, lighting off (flat colours: the image is the colour field).
void render_flat(const mesh::Mesh& m, const Eigen::MatrixXd& rgb, const std::filesystem::path& png) {
  viewer::MeshView view = viewer::make_mesh_view(m);
  viewer::set_vertex_colors(view, rgb);
  view.actor->GetProperty()->SetAmbient(1.0);
  view.actor->GetProperty()->SetDiffuse(0.0);
  view.actor->GetProperty()->SetSpecular(0.0);
  viewer::Panel p;
  p.renderer = vtkSmartPointer<vtkRenderer>::New();
  p.renderer->SetBackground(1, 1, 1);
  p.renderer->AddActor(view.actor);
  viewer::set_camera(p.renderer, viewer::CameraView::front, 1.3);
  viewer::render_png({p}, 400, 400, png);
}

}  // namespace

TEST(HeatMap, AFieldOnTheNoseIsRedOnlyWhereTheNoseIs) {
  PARTFACE_REQUIRE_ICT(dir);
  const mesh::Mesh neutral = data::load_ict_neutral(dir);
  const auto mask = parts::read_mask(test::source_dir() / "scans/ict/mask.json", neutral);
  Eigen::VectorXd field = Eigen::VectorXd::Zero(neutral.num_vertices());
  Eigen::MatrixXd nose_rgb = Eigen::MatrixXd::Zero(neutral.num_vertices(), 3);
  for (int v = 0; v < neutral.num_vertices(); ++v)
    if (mask.labels[static_cast<std::size_t>(v)] == static_cast<int>(parts::Part::nose)) {
      field(v) = 5.0;
      nose_rgb.row(v) << 0, 1, 0;
    }
  TempDir tmp;
  viewer::ColorRange range;
  range.max = 5.0;
  render_flat(neutral, viewer::field_colors(field, viewer::ColorMap::paper, range), tmp / "heat.png");
  render_flat(neutral, nose_rgb, tmp / "nose.png");  // where the nose is on screen, same camera
  const Image heat = read_png(tmp / "heat.png"), nose = read_png(tmp / "nose.png");
  int red_on_nose = 0, red_elsewhere = 0, nose_pixels = 0;
  for (int y = 0; y < heat.h; ++y)
    for (int x = 0; x < heat.w; ++x) {
      // The nose's screen region, grown by 2 pixels for the anti-aliased rim.
      bool in_nose = false;
      for (int dy = -2; dy <= 2 && !in_nose; ++dy)
        for (int dx = -2; dx <= 2 && !in_nose; ++dx) {
          const int xx = std::clamp(x + dx, 0, heat.w - 1), yy = std::clamp(y + dy, 0, heat.h - 1);
          const auto q = nose.at(xx, yy);
          in_nose = q(1) > 0.5 && q(0) < 0.3 && q(2) < 0.3;
        }
      nose_pixels += in_nose;
      if (is_red(heat.at(x, y))) (in_nose ? red_on_nose : red_elsewhere) += 1;
    }
  EXPECT_GT(nose_pixels, 500);
  EXPECT_GT(red_on_nose, nose_pixels / 3) << "the nose should be red";
  EXPECT_EQ(red_elsewhere, 0) << "red outside the nose";
  // The zero field elsewhere is the map's blue.
  const Eigen::Vector3d blue = viewer::map_color(viewer::ColorMap::paper, 0.0);
  EXPECT_LT((blue - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
}

TEST(HeatMap, ColourMapsRangesAndCamerasRoundTrip) {
  EXPECT_LT(
      (viewer::map_color(viewer::ColorMap::diverging, 0.5) - Eigen::Vector3d(0.969, 0.969, 0.969)).norm(),
      0.01);
  const auto r = viewer::shared_range({Eigen::Vector3d(1, -4, 2), Eigen::Vector2d(3, 0)}, true);
  EXPECT_DOUBLE_EQ(r.min, -4.0);
  EXPECT_DOUBLE_EQ(r.max, 4.0);
  const auto s = viewer::shared_range({Eigen::Vector3d(1, 2, 7)}, false);
  EXPECT_DOUBLE_EQ(s.min, 0.0);
  EXPECT_DOUBLE_EQ(s.max, 7.0);
  EXPECT_THROW(viewer::range_from_json({{"min", 2}, {"max", 1}}), Error);
  EXPECT_THROW(viewer::color_map_from_name("jet"), Error);
  auto ren = vtkSmartPointer<vtkRenderer>::New();
  viewer::MeshView v = viewer::make_mesh_view(test::uv_sphere(8, 16));
  ren->AddActor(v.actor);
  viewer::apply_camera(ren, {{"view", "three-quarter"}, {"zoom", 1.1}});
  const auto j = viewer::camera_to_json(ren);
  auto ren2 = vtkSmartPointer<vtkRenderer>::New();
  viewer::apply_camera(ren2, j);
  EXPECT_EQ(viewer::camera_to_json(ren2), j);
}

// The faces turned away from the camera are culled whichever way the template winds (a head's back shows
// through its eye sockets otherwise).
// The .vtp writer's output as VTK reads it: the points, a scalar and a vector field to the last bit (the
// values are stored raw, not printed), the labels, and mixed polygons with their vertex order.
TEST(Vtp, VtkReadsThePointsFieldsLabelsAndPolygonsExactly) {
  test::TempDir tmp;
  mesh::Mesh m;
  m.V.resize(5, 3);
  m.V << 0.1, 0.2, 0.3, 1.0 / 3.0, 0, 0, 1, 1, 0, 0, 1, 2e-17, -7.25, 3.5, 1e5;
  m.F = {{0, 1, 2, 3}, {1, 4, 2}};
  Eigen::VectorXd scalar(5);
  scalar << 1.0 / 7.0, 2, std::sqrt(2.0), -0.0, 123456.789012345;
  Eigen::MatrixXd vector = m.V * 2.0 / 3.0;
  io::write_vtp(tmp / "m.vtp", m, {{"s", scalar}, {"v", vector}}, {{"part", {4, 3, 2, 1, 0}}});
  auto reader = vtkSmartPointer<vtkXMLPolyDataReader>::New();
  reader->SetFileName((tmp / "m.vtp").c_str());
  reader->Update();
  vtkPolyData* pd = reader->GetOutput();
  ASSERT_EQ(pd->GetNumberOfPoints(), 5);
  for (vtkIdType i = 0; i < 5; ++i) {
    double p[3];
    pd->GetPoint(i, p);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(p[c], m.V(i, c)) << "point " << i;
  }
  vtkDataArray* s = pd->GetPointData()->GetArray("s");
  vtkDataArray* v = pd->GetPointData()->GetArray("v");
  auto* part = vtkIntArray::SafeDownCast(pd->GetPointData()->GetArray("part"));
  ASSERT_TRUE(s && v && part);
  ASSERT_EQ(v->GetNumberOfComponents(), 3);
  for (vtkIdType i = 0; i < 5; ++i) {
    EXPECT_EQ(s->GetComponent(i, 0), scalar(i)) << "scalar " << i;
    for (int c = 0; c < 3; ++c) EXPECT_EQ(v->GetComponent(i, c), vector(i, c)) << "vector " << i;
    EXPECT_EQ(part->GetValue(i), 4 - i);
  }
  ASSERT_EQ(pd->GetNumberOfPolys(), 2);
  auto polys = pd->GetPolys();
  polys->InitTraversal();
  vtkIdType count = 0;
  const vtkIdType* ids = nullptr;
  for (const auto& f : m.F) {
    ASSERT_TRUE(polys->GetNextCell(count, ids));
    ASSERT_EQ(count, static_cast<vtkIdType>(f.size()));
    for (vtkIdType k = 0; k < count; ++k) EXPECT_EQ(ids[k], f[static_cast<std::size_t>(k)]);
  }
}

TEST(Scene, CullsTheFacesTurnedAwayForEitherWinding) {
  const auto sphere = test::uv_sphere(8, 16);
  mesh::Mesh flipped = sphere;
  for (auto& p : flipped.F) std::reverse(p.begin(), p.end());
  ASSERT_GT(mesh::signed_volume(sphere), 0.0);
  ASSERT_LT(mesh::signed_volume(flipped), 0.0);
  const auto out = viewer::make_mesh_view(sphere), in = viewer::make_mesh_view(flipped);
  EXPECT_TRUE(out.actor->GetProperty()->GetBackfaceCulling());
  EXPECT_FALSE(out.actor->GetProperty()->GetFrontfaceCulling());
  EXPECT_TRUE(in.actor->GetProperty()->GetFrontfaceCulling());
  EXPECT_FALSE(in.actor->GetProperty()->GetBackfaceCulling());
}

// The interactive window shows what VTK rendered: its frame copies only colour to the screen (make_window
// skips VTK's depth copy), so the X window's own pixels, read back from the server, are the two renderers'
// backgrounds where each renderer is. A frame that copied nothing, or the wrong buffer, shows neither.
TEST(Window, TheScreenShowsTheRenderedColours) {
  auto window = viewer::make_window();
  window->SetSize(96, 64);
  const double colours[2][3] = {{1.0, 0.0, 0.0}, {0.0, 0.0, 1.0}};
  for (int k = 0; k < 2; ++k) {
    auto r = vtkSmartPointer<vtkRenderer>::New();
    r->SetBackground(colours[k][0], colours[k][1], colours[k][2]);
    r->SetViewport(0.5 * k, 0, 0.5 * (k + 1), 1);
    window->AddRenderer(r);
  }
  for (int frame = 0; frame < 2; ++frame) window->Render();  // a second frame: the swap chain's other buffer
  auto* display = static_cast<Display*>(window->GetGenericDisplayId());
  const auto drawable = reinterpret_cast<Window>(window->GetGenericWindowId());
  ASSERT_NE(display, nullptr);
  XSync(display, False);
  XImage* image = XGetImage(display, drawable, 0, 0, 96, 64, AllPlanes, ZPixmap);
  ASSERT_NE(image, nullptr);
  const auto channel = [&](unsigned long pixel, unsigned long mask) {
    int shift = 0;
    while (mask && !(mask & 1)) {
      mask >>= 1;
      ++shift;
    }
    return static_cast<int>((pixel >> shift) & mask);
  };
  for (int k = 0; k < 2; ++k)
    for (int y : {5, 32, 58}) {
      const int x = k == 0 ? 20 : 76;
      const unsigned long pixel = XGetPixel(image, x, y);
      EXPECT_EQ(channel(pixel, image->red_mask), k == 0 ? 255 : 0) << "x " << x << ", y " << y;
      EXPECT_EQ(channel(pixel, image->green_mask), 0) << "x " << x << ", y " << y;
      EXPECT_EQ(channel(pixel, image->blue_mask), k == 0 ? 0 : 255) << "x " << x << ", y " << y;
    }
  XDestroyImage(image);
}

// The coarse copy a drag draws: about the asked share of the triangles, each of its vertices one of the
// full mesh's at the same place (the index each carries), the full mesh's property.
TEST(Scene, ACoarseCopyKeepsASubsetOfTheVertices) {
  const auto sphere = test::uv_sphere(24, 48);
  const auto full = viewer::make_mesh_view(sphere);
  const auto lod = viewer::make_mesh_lod(full, 0.5);
  std::size_t triangles = 0;
  for (const auto& f : sphere.F) triangles += f.size() - 2;
  const auto coarse = static_cast<std::size_t>(lod.view.data->GetNumberOfPolys());
  EXPECT_GT(coarse, triangles * 4 / 10);
  EXPECT_LT(coarse, triangles * 6 / 10);
  ASSERT_EQ(lod.ids.size(), static_cast<std::size_t>(lod.view.data->GetNumberOfPoints()));
  EXPECT_LT(lod.ids.size(), static_cast<std::size_t>(sphere.num_vertices()));
  std::vector<char> seen(static_cast<std::size_t>(sphere.num_vertices()), 0);
  for (std::size_t k = 0; k < lod.ids.size(); ++k) {
    const auto v = lod.ids[k];
    ASSERT_GE(v, 0);
    ASSERT_LT(v, sphere.num_vertices());
    EXPECT_FALSE(seen[static_cast<std::size_t>(v)]) << "vertex " << v << " twice";
    seen[static_cast<std::size_t>(v)] = 1;
    double p[3];
    lod.view.data->GetPoint(static_cast<vtkIdType>(k), p);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(p[c], sphere.V(v, c)) << "coarse vertex " << k;
  }
  EXPECT_EQ(lod.view.actor->GetProperty(), full.actor->GetProperty());
  EXPECT_THROW(viewer::make_mesh_lod(full, 0.0), Error);
}

// A figure of three panels whose fields differ by a factor: one viewport per panel, each coloured through
// the same range (so the panel with the largest field is the only one reaching red), and one scalar bar.
TEST(Figure, OneViewportPerPanelSharedRangeAndOneScalarBar) {
  TempDir tmp;
  const auto sphere = test::uv_sphere(24, 48, 50.0);
  viewer::FigureState s;
  s.width = 900;
  s.height = 400;
  s.range.max = 3.0;
  s.range.locked = true;
  s.outlines = false;
  for (int k = 1; k <= 3; ++k) {
    Eigen::VectorXd f = Eigen::VectorXd::Constant(sphere.num_vertices(), static_cast<double>(k));
    io::write_vtp(tmp / ("p" + std::to_string(k) + ".vtp"), sphere, {{"displacement_mm", f}});
    s.panels.push_back({"panel " + std::to_string(k), "", "p" + std::to_string(k) + ".vtp", "displacement_mm",
                        "part", false, nullptr});
  }
  viewer::write_figure_state(tmp / "fig.json", s);
  const auto back = viewer::read_figure_state(tmp / "fig.json");
  EXPECT_EQ(viewer::figure_to_json(back), viewer::figure_to_json(s));
  viewer::render_figure(back, tmp.path(), tmp / "fig.png");
  const Image img = read_png(tmp / "fig.png");
  ASSERT_EQ(img.w, 900);
  ASSERT_EQ(img.h, 400);
  // Count field-coloured pixels per third, above the scalar bar strip (bottom 13%).
  const int bar_top = static_cast<int>(0.13 * img.h) + 2;
  std::array<int, 3> red{}, coloured{};
  for (int y = bar_top; y < img.h; ++y)
    for (int x = 0; x < img.w; ++x) {
      const auto p = img.at(x, y);
      if (p.minCoeff() > 0.9) continue;  // background and text anti-aliasing on white
      const int third = std::min(2, x * 3 / img.w);
      ++coloured[static_cast<std::size_t>(third)];
      red[static_cast<std::size_t>(third)] += is_red(p);
    }
  for (int k = 0; k < 3; ++k) EXPECT_GT(coloured[static_cast<std::size_t>(k)], 5000) << "viewport " << k;
  EXPECT_EQ(red[0], 0);
  EXPECT_EQ(red[1], 0);
  EXPECT_GT(red[2], 2000);
  // The scalar bar: both ends of the map in the bottom strip.
  int bar_blue = 0, bar_red = 0;
  for (int y = 0; y < bar_top; ++y)
    for (int x = 0; x < img.w; ++x) {
      const auto p = img.at(x, y);
      bar_red += is_red(p);
      bar_blue += p(2) > 0.8 && p(0) < 0.2 && p(1) < 0.2;
    }
  EXPECT_GT(bar_blue, 50);
  EXPECT_GT(bar_red, 50);
  // Landmark dots: a state naming a landmark file draws them (dark pixels appear on the bright heads).
  {
    measure::Landmarks lm;
    lm.vertex_count = sphere.num_vertices();
    int k = 0;
    for (const auto& name : measure::landmark_names())
      lm.items.push_back({name, {(k++ * 7) % 400}, "test", {}});
    measure::write_landmarks(tmp / "lm.json", lm);
    viewer::FigureState with = s;
    with.landmarks = "lm.json";
    with.range.max = 100.0;  // every head deep blue-ish: the dark dots stand out by luminance
    viewer::FigureState without = with;
    without.landmarks.clear();
    viewer::render_figure(with, tmp.path(), tmp / "with.png");
    viewer::render_figure(without, tmp.path(), tmp / "without.png");
    const auto dark = [&](const Image& im) {
      int n = 0;
      for (int y = bar_top; y < im.h; ++y)
        for (int x = 0; x < im.w; ++x) n += im.at(x, y).maxCoeff() < 0.15;
      return n;
    };
    EXPECT_GT(dark(read_png(tmp / "with.png")), dark(read_png(tmp / "without.png")) + 100);
  }
  // A state naming a missing field fails with the file and the array.
  s.panels[0].field = "nope";
  viewer::write_figure_state(tmp / "bad.json", s);
  try {
    viewer::render_figure(viewer::read_figure_state(tmp / "bad.json"), tmp.path(), tmp / "bad.png");
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("p1.vtp: has no point array 'nope'"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(tmp / "bad.png"));
}

// Shaded panels (state version 2): a skin material with a highlight, each panel's own camera, no scalar bar;
// a version 1 state still reads and renders as before; a newer version is refused; a render is the same
// bytes every time.
TEST(Figure, ShadedPanelsWithTheirOwnCamerasAndVersionOneStates) {
  TempDir tmp;
  const auto sphere = test::uv_sphere(24, 48, 50.0);
  io::write_vtp(tmp / "s.vtp", sphere,
                {{"displacement_mm", Eigen::VectorXd::Constant(sphere.num_vertices(), 1.0)}});
  viewer::FigureState s;
  s.width = 800;
  s.height = 400;
  s.outlines = false;
  s.scalar_bar = false;
  s.panels.push_back({"front", "", "s.vtp", "", "part", true, nullptr});
  // The second panel looks from far away: the sphere is small in it.
  s.panels.push_back({"far",
                      "",
                      "s.vtp",
                      "",
                      "part",
                      true,
                      {{"position", {0.0, 0.0, 2000.0}},
                       {"focal_point", {0.0, 0.0, 0.0}},
                       {"view_up", {0.0, 1.0, 0.0}},
                       {"view_angle", 30.0}}});
  viewer::write_figure_state(tmp / "fig.json", s);
  const auto back = viewer::read_figure_state(tmp / "fig.json");
  EXPECT_EQ(viewer::figure_to_json(back), viewer::figure_to_json(s));
  EXPECT_EQ(viewer::figure_to_json(back)["version"], 2);
  viewer::render_figure(back, tmp.path(), tmp / "a.png");
  viewer::render_figure(back, tmp.path(), tmp / "b.png");
  EXPECT_EQ(test::read_text(tmp / "a.png"), test::read_text(tmp / "b.png")) << "a render is not reproducible";
  const Image img = read_png(tmp / "a.png");
  std::array<int, 2> skin{}, highlight{};
  for (int y = 0; y < img.h; ++y)
    for (int x = 0; x < img.w; ++x) {
      const auto p = img.at(x, y);
      const int half = x * 2 / img.w;
      // Skin: warm (red over green over blue) and not white; a highlight: the specular white lifts blue far
      // above what the diffuse skin (blue 0.60 at most before lighting) reaches.
      skin[static_cast<std::size_t>(half)] += p(0) > p(1) + 0.04 && p(1) > p(2) + 0.02 && p(2) < 0.85;
      highlight[static_cast<std::size_t>(half)] += p(0) > p(2) + 0.01 && p(2) > 0.75;
    }
  EXPECT_GT(skin[0], 20000) << "the shaded sphere is not skin-coloured";
  EXPECT_GT(highlight[0], 20) << "no specular highlight";
  EXPECT_LT(skin[1], skin[0] / 10) << "the far camera was not the second panel's own";
  EXPECT_GT(skin[1], 50);
  // Version 1 (no "shaded", per-panel "camera" or "scalar_bar"): read, the new keys at their defaults.
  auto v1 = viewer::figure_to_json(s);
  v1["version"] = 1;
  v1.erase("scalar_bar");
  for (auto& p : v1["panels"]) {
    p.erase("shaded");
    p.erase("camera");
  }
  const auto old = viewer::figure_from_json(v1);
  EXPECT_TRUE(old.scalar_bar);
  EXPECT_FALSE(old.panels[0].shaded);
  EXPECT_TRUE(old.panels[1].camera.is_null());
  v1["version"] = 3;
  EXPECT_NE(test::error_of([&] {
              viewer::figure_from_json(v1);
            }).find("unsupported figure state version 3 (this build reads 1 to"),
            std::string::npos);
}

TEST(PartFigure, FrontAndSideViewsShowThePartsWhereTheyAre) {
  PARTFACE_REQUIRE_ICT(dir);
  const mesh::Mesh neutral = data::load_ict_neutral(dir);
  const auto mask = parts::read_mask(test::source_dir() / "scans/ict/mask.json", neutral);
  TempDir tmp;
  viewer::render_parts_png(neutral, mask, nullptr, 800, 400, tmp / "parts.png");
  const Image img = read_png(tmp / "parts.png");
  ASSERT_EQ(img.w, 800);
  ASSERT_EQ(img.h, 400);
  const auto& colors = viewer::part_colors();
  const int nose_front = count_like(img, colors[1], 0, 400), nose_side = count_like(img, colors[1], 400, 800);
  const int ears_front = count_like(img, colors[3], 0, 400), ears_side = count_like(img, colors[3], 400, 800);
  EXPECT_GT(nose_front, 300);
  EXPECT_GT(nose_side, 100);
  EXPECT_GT(ears_side, ears_front);  // the auricle faces sideways
  EXPECT_GT(ears_side, 500);
  // In the front view the nose is in the middle columns: none of its colour in the outer thirds (below the
  // legend, which takes the top of the left panel).
  EXPECT_EQ(count_like(img, colors[1], 0, 120, 260) + count_like(img, colors[1], 280, 400, 260), 0);
  // The background stays white.
  EXPECT_GT(img.at(2, 2).minCoeff(), 0.98);
}

// The ICT fixture of the window tests: a 24-face model with anthropometry, and an edit session on a face.
class ViewApp : public ::testing::Test {
 protected:
  void SetUp() override {
    built_ = test::ict_model(24, 6);
    if (!built_) GTEST_SKIP() << "ICT data not found";
  }
  const build::BuildResult& built() const { return *built_; }
  viewer::EditSession session_on(const mesh::Vertices& face) const {
    return viewer::EditSession(std::make_shared<const model::MorphableModel>(built_->file), face);
  }
  const build::BuildResult* built_ = nullptr;
};

// partface-view driven by an event stream on its interactor (mouse press on a slider's handle, drag to the
// track's end, release): the displayed surface moves on the selected part and nowhere outside the blend
// region; undo brings it back; a preset round-trips.
TEST_F(ViewApp, DraggingASliderMovesThePartAndNotTheRest) {
  viewer::EditSession session = session_on(built().data.validation[0]);
  TempDir tmp;
  viewer::ViewOptions o;
  o.width = 1000;
  o.height = 700;
  o.output_dir = tmp.path();
  o.preset = tmp / "preset.json";
  o.drag_text_seconds = 1e9;
  viewer::ViewApp app(session, o);
  ASSERT_GT(app.slider_count(), 0);
  const mesh::Vertices before = app.displayed();
  const auto track = app.slider_track_pixels(0);
  const int y = static_cast<int>(std::lround(track[1]));
  const int x_mid = static_cast<int>(std::lround(0.5 * (track[0] + track[2])));
  vtkRenderWindowInteractor* iren = app.interactor();
  const auto event = [&](int x, unsigned long id) {
    iren->SetEventInformation(x, y, 0, 0);
    iren->InvokeEvent(id);
  };
  event(x_mid, vtkCommand::MouseMoveEvent);
  event(x_mid, vtkCommand::LeftButtonPressEvent);
  // Each move of the held slider draws the window once (the app's frame; not again by the widget).
  int frames = 0, moves = 0;
  auto count = vtkSmartPointer<vtkCallbackCommand>::New();
  count->SetClientData(&frames);
  count->SetCallback([](vtkObject*, unsigned long, void* n, void*) { ++*static_cast<int*>(n); });
  const unsigned long tag = app.window()->AddObserver(vtkCommand::StartEvent, count);
  for (int x = x_mid; x <= static_cast<int>(track[2]); x += 10, ++moves) event(x, vtkCommand::MouseMoveEvent);
  app.window()->RemoveObserver(tag);
  EXPECT_EQ(frames, moves);
  // No drag text is due in this test (drag_text_seconds above): the window still shows the readout from
  // before the drag; the release shows the final one.
  EXPECT_NE(app.shown_readout(), app.readout());
  // The drag draws the coarse head, at the edited face's vertices; the release the full one.
  const auto check_drawn = [&](bool coarse) {
    const auto drawn = app.drawn_surface();
    ASSERT_EQ(drawn.ids.size(), static_cast<std::size_t>(drawn.V.rows()));
    if (coarse) {
      EXPECT_LT(drawn.V.rows(), app.displayed().rows() * 6 / 10);
    } else {
      ASSERT_EQ(drawn.V.rows(), app.displayed().rows());
    }
    double worst = 0;
    for (std::size_t k = 0; k < drawn.ids.size(); ++k) {
      if (!coarse) {
        EXPECT_EQ(drawn.ids[k], static_cast<int>(k));
      }
      worst = std::max(
          worst, (drawn.V.row(static_cast<Eigen::Index>(k)) - app.displayed().row(drawn.ids[k])).norm());
    }
    EXPECT_EQ(worst, 0.0) << (coarse ? "coarse" : "full") << " surface is not the edited face";
  };
  check_drawn(true);
  event(static_cast<int>(track[2]), vtkCommand::LeftButtonReleaseEvent);
  EXPECT_EQ(app.shown_readout(), app.readout());
  check_drawn(false);
  const int m = app.slider_measurement(0);
  ASSERT_EQ(session.settings().deltas.count(m), 1u) << "the drag did not reach the slider";
  EXPECT_GT(session.settings().deltas.at(m), 0.0);
  EXPECT_FALSE(app.edit_times().empty());
  const Eigen::VectorXd moved = (app.displayed() - before).rowwise().norm();
  // The nose page lists the measurements at home on the nose alone first: the first slider edits the nose.
  const int nose = static_cast<int>(parts::Part::nose);
  const auto home = edit::home_parts({m});
  ASSERT_EQ(home, std::vector<int>{nose}) << measure::measurement_table()[static_cast<std::size_t>(m)].abbr;
  const auto zone = edit::part_zone(built().file.model.mask, home);
  double part_max = 0, outside_max = 0;
  for (Eigen::Index v = 0; v < moved.size(); ++v) {
    if (built().file.model.mask.labels[static_cast<std::size_t>(v)] == nose)
      part_max = std::max(part_max, moved(v));
    if (!zone[static_cast<std::size_t>(v)]) outside_max = std::max(outside_max, moved(v));
  }
  EXPECT_GT(part_max, 0.05) << "the nose did not move";
  EXPECT_EQ(outside_max, 0.0) << "vertices outside the nose and its rings moved";
  // The readout lists the edit with its requested and achieved change, and they agree.
  ASSERT_EQ(session.readout().size(), 1u);
  EXPECT_EQ(session.readout()[0].measurement, m);
  EXPECT_NEAR(session.readout()[0].achieved, session.readout()[0].requested,
              std::max(0.01 * std::abs(session.readout()[0].requested), 1e-4));
  EXPECT_NE(app.readout().find(" of "), std::string::npos) << app.readout();
  // A click (press and release on the same pixel) on the mouth selects the mouth; the slider page follows.
  {
    const int sto = built().file.anthropometry.landmarks.at("sto").vertices.front();
    ASSERT_EQ(built().file.model.mask.labels[static_cast<std::size_t>(sto)],
              static_cast<int>(parts::Part::mouth));
    const auto p = app.display_position(sto);
    const int px = static_cast<int>(std::lround(p[0])), py = static_cast<int>(std::lround(p[1]));
    EXPECT_EQ(built().file.model.mask.labels[static_cast<std::size_t>(app.vertex_at(px, py))],
              static_cast<int>(parts::Part::mouth));
    const auto before_part = session.settings().part;
    iren->SetEventInformation(px, py, 0, 0);
    iren->InvokeEvent(vtkCommand::LeftButtonPressEvent);
    iren->SetEventInformation(px + 40, py, 0, 0);  // a drag turns the camera and selects nothing
    iren->InvokeEvent(vtkCommand::MouseMoveEvent);
    iren->InvokeEvent(vtkCommand::LeftButtonReleaseEvent);
    EXPECT_EQ(session.settings().part, before_part);
    app.key("z");  // undo nothing of the drag above: the camera is not an edit
    app.key("y");
    const auto q = app.display_position(sto);
    const int qx = static_cast<int>(std::lround(q[0])), qy = static_cast<int>(std::lround(q[1]));
    const mesh::Vertices edited_before_click = app.displayed();
    const auto deltas_before_click = session.settings().deltas;
    iren->SetEventInformation(qx, qy, 0, 0);
    iren->InvokeEvent(vtkCommand::LeftButtonPressEvent);
    iren->InvokeEvent(vtkCommand::LeftButtonReleaseEvent);
    EXPECT_EQ(session.settings().part, parts::Part::mouth);
    // Selecting a part changes the slider page, never an edit already made: the nose edit stays as it was.
    EXPECT_EQ(session.settings().deltas, deltas_before_click);
    EXPECT_EQ((app.displayed() - edited_before_click).cwiseAbs().maxCoeff(), 0.0);
    // The mouth's page starts with a measurement at home on the mouth.
    std::size_t owned = 0;
    const auto page = session.part_measurements(&owned);
    ASSERT_GT(owned, 0u);
    ASSERT_GT(app.slider_count(), 0);
    EXPECT_EQ(app.slider_measurement(0), page.front());
    const auto home0 = edit::home_parts({page.front()});
    EXPECT_NE(std::find(home0.begin(), home0.end(), static_cast<int>(parts::Part::mouth)), home0.end());
    app.key("z");  // the part change is an undo step too
    EXPECT_EQ(session.settings().part, before_part);
  }
  // One drag is one undo step.
  app.key("z");
  EXPECT_TRUE(session.settings().deltas.empty());
  EXPECT_LT((app.displayed() - before).cwiseAbs().maxCoeff(), 1e-12);
  app.key("y");
  EXPECT_EQ(session.settings().deltas.count(m), 1u);
  // Presets and the save keys.
  app.key("w");
  const auto saved = session.settings();
  app.key("n");
  EXPECT_TRUE(session.settings().deltas.empty());
  app.key("l");
  EXPECT_TRUE(session.settings() == saved);
  app.key("o");
  app.key("f");
  app.key("j");
  for (const char* f :
       {"partface_edited.obj", "partface_edited.vtp", "partface_view_figure.json", "preset.json"})
    EXPECT_TRUE(std::filesystem::exists(tmp / f)) << f;
  // The saved mesh is the input face plus the edit, in the input's frame.
  const auto saved_mesh = mesh::read_mesh(tmp / "partface_edited.obj");
  EXPECT_LT((saved_mesh.V - session.written()).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_NO_THROW(viewer::read_figure_state(tmp / "partface_view_figure.json"));
}

// A drag draws at most ViewOptions::drag_max_triangles (a dense template's drag costs what a coarse one's
// does): on the ICT skin (about 22k triangles) a budget of 3,000 draws a head of far fewer vertices than
// the share alone (a half, about 5,600).
TEST_F(ViewApp, ADragDrawsAtMostItsTriangleBudget) {
  viewer::EditSession session = session_on(built().data.validation[0]);
  const auto drag_vertices = [&](int budget) {
    viewer::ViewOptions o;
    o.width = 800;
    o.height = 600;
    o.drag_max_triangles = budget;
    viewer::ViewApp app(session, o);
    const auto track = app.slider_track_pixels(0);
    const int y = static_cast<int>(std::lround(track[1]));
    const int x = static_cast<int>(std::lround(0.5 * (track[0] + track[2])));
    vtkRenderWindowInteractor* iren = app.interactor();
    for (const auto& [at, id] : {std::pair<int, unsigned long>{x, vtkCommand::MouseMoveEvent},
                                 {x, vtkCommand::LeftButtonPressEvent},
                                 {x + 10, vtkCommand::MouseMoveEvent}}) {
      iren->SetEventInformation(at, y, 0, 0);
      iren->InvokeEvent(id);
    }
    const auto n = app.drawn_surface().V.rows();
    iren->InvokeEvent(vtkCommand::LeftButtonReleaseEvent);
    app.key("n");  // the edits reset: the next window's handle is where this one's started
    return n;
  };
  const auto full = built().file.model.reference.V.rows();
  const auto by_share = drag_vertices(1 << 30), by_budget = drag_vertices(3000);
  std::printf("a drag draws %ld of %ld vertices by the share, %ld with a budget of 3,000 triangles\n",
              static_cast<long>(by_share), static_cast<long>(full), static_cast<long>(by_budget));
  EXPECT_GT(by_share, full * 4 / 10);
  EXPECT_LT(by_share, full * 6 / 10);
  // The decimation keeps the boundaries (eyes, mouth, neck) and the topology, so it stops short of the
  // budget on a mesh this small: 2,143 vertices measured.
  EXPECT_LT(by_budget, by_share / 2);
  EXPECT_GT(by_budget, 1000);
}

// `t` types an exact edit in the window (not the terminal): the keys go to the text, shown in the readout,
// while typing no key acts (z types a z), Return applies, Escape cancels, a bad edit is said and changes
// nothing. Driven through the interactor's key events.
TEST_F(ViewApp, AnExactEditTypedInTheWindowIsApplied) {
  viewer::EditSession session = session_on(built().data.validation[0]);
  viewer::ViewOptions o;
  o.width = 800;
  o.height = 600;
  {
    // A coarse head that cannot be made (here an impossible share of triangles) is only a lost speed-up:
    // the window opens and draws the full mesh.
    viewer::ViewOptions no_lod = o;
    no_lod.drag_keep = 0.0;
    std::unique_ptr<viewer::ViewApp> opened;
    EXPECT_NO_THROW(opened = std::make_unique<viewer::ViewApp>(session, no_lod));
    if (opened) {
      EXPECT_EQ(opened->drawn_surface().V.rows(), opened->displayed().rows());
    }
  }
  viewer::ViewApp app(session, o);
  vtkRenderWindowInteractor* iren = app.interactor();
  const auto press = [&](char code, const char* sym) { press_key(iren, code, sym); };
  const auto type = [&](const std::string& text) {
    for (char c : text) press(c, std::string(1, c).c_str());
  };
  const int nb = measure::measurement_index("NB");
  press('t', "t");
  ASSERT_TRUE(app.typing());
  type("NB=+1.5zz");
  press('\b', "BackSpace");
  press('\b', "BackSpace");
  type("mm");
  EXPECT_NE(app.readout().find("type an edit: NB=+1.5mm_"), std::string::npos) << app.readout();
  EXPECT_TRUE(session.settings().deltas.empty()) << "nothing applies before Return";
  press('\r', "Return");
  EXPECT_FALSE(app.typing());
  ASSERT_EQ(session.settings().deltas.count(nb), 1u);
  EXPECT_DOUBLE_EQ(session.settings().deltas.at(nb), 1.5);
  EXPECT_EQ(app.readout().find("type an edit"), std::string::npos);
  // Escape cancels; a bad edit changes nothing; the window goes on.
  press('t', "t");
  type("NB=+3mm");
  press(27, "Escape");
  EXPECT_DOUBLE_EQ(session.settings().deltas.at(nb), 1.5);
  press('t', "t");
  type("XX=+1mm");
  press('\r', "Return");
  EXPECT_FALSE(app.typing());
  EXPECT_EQ(session.settings().deltas.size(), 1u);
  // Outside typing the table's keys act: z undoes the typed edit.
  press('z', "z");
  EXPECT_TRUE(session.settings().deltas.empty());
  // The help is the table: every key with its text.
  const std::string help = viewer::ViewApp::help();
  for (const char* line : {"  t ", "type an exact edit", "  z ", "undo", "  q ", "quit"})
    EXPECT_NE(help.find(line), std::string::npos) << line << " missing in\n" << help;
}

// Edits compose in the window: NB +3 mm typed, then LL +4 mm typed (the interactor's key events), and the
// nose's core is that of NB +3 mm alone, the mouth's that of LL +4 mm alone (within 1e-6 mm); the readout
// says what else moved.
TEST_F(ViewApp, EditsTypedOnTwoPartsCompose) {
  const mesh::Vertices& face = built().data.validation[1];
  viewer::EditSession session = session_on(face);
  viewer::ViewOptions o;
  o.width = 800;
  o.height = 600;
  viewer::ViewApp app(session, o);
  vtkRenderWindowInteractor* iren = app.interactor();
  const auto press = [&](char code, const char* sym) { press_key(iren, code, sym); };
  const auto type = [&](const std::string& text) {
    press('t', "t");
    for (char c : text) press(c, std::string(1, c).c_str());
    press('\r', "Return");
  };
  type("NB=+3mm");
  type("LL=+4mm");
  ASSERT_EQ(session.settings().deltas.size(), 2u);
  const auto alone = [&](const char* text) {
    mapping::EditRequest r;
    r.changes.push_back(mapping::parse_change(text));
    r.range = mapping::RangePolicy::clamp;  // as the window edits
    return session.editor().edit(face, r).written;
  };
  const mesh::Vertices nb = alone("NB=+3mm"), ll = alone("LL=+4mm"), both = session.written();
  const auto& mask = built().file.model.mask;
  for (const auto& [part, one] : {std::pair{parts::Part::nose, &nb}, std::pair{parts::Part::mouth, &ll}}) {
    double worst = 0, moved = 0;
    for (int v : mask.zones.members[static_cast<int>(part)]) {
      worst = std::max(worst, (both.row(v) - one->row(v)).norm());
      moved = std::max(moved, (both.row(v) - face.row(v)).norm());
    }
    EXPECT_LE(worst, 1e-6) << parts::part_names()[static_cast<int>(part)];
    EXPECT_GT(moved, 0.3) << parts::part_names()[static_cast<int>(part)] << " did not move";
  }
  // The displayed face is the session's edit, and the readout names what else moved and where.
  EXPECT_NE(app.readout().find("what else moved: "), std::string::npos) << app.readout();
  EXPECT_NE(app.readout().find("largest displacement"), std::string::npos) << app.readout();
  EXPECT_NE(app.readout().find("outside the home parts and their rings: max 0.00 mm"), std::string::npos)
      << app.readout();
}

// Key s: the displacement heat map, then the face shaded, then the crease field (its maximum the session's
// crease number), then the heat map again.
TEST_F(ViewApp, TheDisplayKeySwitchesHeatMapShadingAndCrease) {
  viewer::EditSession session = session_on(built().data.validation[2]);
  session.set_delta(measure::measurement_index("NB"), 2.0);
  viewer::ViewOptions o;
  o.width = 800;
  o.height = 600;
  viewer::ViewApp app(session, o);
  ASSERT_EQ(app.display(), viewer::Display::displacement);
  EXPECT_EQ(app.drawn_field(), session.displacement());
  app.key("s");
  EXPECT_EQ(app.display(), viewer::Display::shaded);
  EXPECT_EQ(app.drawn_field().size(), 0);
  app.key("s");
  EXPECT_EQ(app.display(), viewer::Display::crease);
  ASSERT_EQ(app.drawn_field().size(), session.displacement().size());
  EXPECT_NEAR(app.drawn_field().maxCoeff(), session.crease_deg(), 1e-9);
  EXPECT_GT(session.crease_deg(), 0.0);
  app.key("s");
  EXPECT_EQ(app.display(), viewer::Display::displacement);
  EXPECT_EQ(app.drawn_field(), session.displacement());
  EXPECT_NE(viewer::ViewApp::help().find("  s "), std::string::npos);
}

// partface-view --annotate, through the interactor's events on the synthetic template (no ICT data): a drag
// in paint mode paints the part around the vertices it passes, mirrored on request; undo and redo restore and
// repeat it; in landmark mode a click places the landmark the status names; s saves files the readers take.
TEST(AnnotateApp, PaintPickUndoAndSaveThroughTheInteractor) {
  const auto& s = test::synthetic_faces();
  measure::Landmarks partial = s.landmarks;
  partial.items.erase(
      std::find_if(partial.items.begin(), partial.items.end(), [](const auto& l) { return l.name == "sn"; }));
  annotate::AnnotationSession session(s.reference, s.mask.labels, partial);
  TempDir tmp;
  viewer::AnnotateOptions o;
  o.width = 900;
  o.height = 700;
  o.offscreen = true;
  o.mask_out = tmp / "mask.json";
  o.landmarks_out = tmp / "landmarks.json";
  viewer::AnnotateApp app(session, o);
  vtkRenderWindowInteractor* iren = app.interactor();
  const auto press = [&](char code, const char* sym) { press_key(iren, code, sym); };
  const auto mouse = [&](const std::array<double, 2>& p, unsigned long id, int dx = 0) {
    iren->SetEventInformation(static_cast<int>(std::lround(p[0])) + dx, static_cast<int>(std::lround(p[1])),
                              0, 0);
    iren->InvokeEvent(id);
  };
  constexpr int nx = 61;
  const int forehead = 40 * nx + 30, left = 40 * nx + 10, right = 40 * nx + 50;
  const int nose = static_cast<int>(parts::Part::nose);
  ASSERT_EQ(s.mask.labels[forehead], static_cast<int>(parts::Part::mask));
  press('p', "p");
  press('2', "2");
  ASSERT_TRUE(app.painting());
  EXPECT_NE(app.status().find("PAINT | part nose"), std::string::npos) << app.status();
  const auto at = app.display_position(forehead);
  mouse(at, vtkCommand::LeftButtonPressEvent);
  for (int dx = 0; dx <= 20; dx += 5) mouse(at, vtkCommand::MouseMoveEvent, dx);
  mouse(at, vtkCommand::LeftButtonReleaseEvent, 20);
  const auto painted = session.labels();
  EXPECT_EQ(painted[forehead], nose);
  int changed = 0;
  for (std::size_t v = 0; v < painted.size(); ++v) {
    if (painted[v] == s.mask.labels[v]) continue;
    ++changed;
    EXPECT_LT((s.reference.V.row(static_cast<Eigen::Index>(v)) - s.reference.V.row(forehead)).norm(), 30.0)
        << "vertex " << v << " far from the stroke was painted";
  }
  EXPECT_GT(changed, 10);
  press('z', "z");
  EXPECT_EQ(session.labels(), s.mask.labels) << "undo restores the stroke as a whole";
  press('y', "y");
  EXPECT_EQ(session.labels(), painted);
  press('z', "z");
  // Mirrored: a dab on the left paints the right too.
  press('r', "r");
  const auto l = app.display_position(left);
  mouse(l, vtkCommand::LeftButtonPressEvent);
  mouse(l, vtkCommand::LeftButtonReleaseEvent);
  EXPECT_EQ(session.labels()[left], nose);
  EXPECT_EQ(session.labels()[right], nose);
  press('z', "z");
  EXPECT_EQ(session.labels(), s.mask.labels);
  // Landmark mode: the status names the missing landmark, a click places it.
  press('l', "l");
  ASSERT_TRUE(app.placing_landmarks());
  EXPECT_EQ(app.selected_landmark(), "sn");
  const int sn = s.landmarks.at("sn").vertices.front();
  const auto p = app.display_position(sn);
  mouse(p, vtkCommand::LeftButtonPressEvent);
  mouse(p, vtkCommand::LeftButtonReleaseEvent);
  const int placed = session.landmark_vertex("sn");
  ASSERT_GE(placed, 0);
  EXPECT_LT((s.reference.V.row(placed) - s.reference.V.row(sn)).norm(), 2.1);
  EXPECT_TRUE(session.missing_landmarks().empty());
  press('s', "s");
  const auto mask = parts::read_mask(tmp / "mask.json", s.reference);
  EXPECT_EQ(mask.labels, s.mask.labels);
  const auto lm = measure::read_landmarks(tmp / "landmarks.json");
  EXPECT_EQ(lm.at("sn").vertices.front(), placed);
  // The help is the key table.
  for (const char* k : {"  p ", "  r ", "  l ", "  s ", "  z "})
    EXPECT_NE(viewer::AnnotateApp::help().find(k), std::string::npos) << k;
}
