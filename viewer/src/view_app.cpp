#include "partface/viewer/view_app.hpp"

#include <vtkCallbackCommand.h>
#include <vtkCamera.h>
#include <vtkCellArray.h>
#include <vtkCellPicker.h>
#include <vtkCommand.h>
#include <vtkCoordinate.h>
#include <vtkDoubleArray.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper2D.h>
#include <vtkProperty.h>
#include <vtkProperty2D.h>
#include <vtkScalarBarActor.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/io/vtp.hpp"
#include "partface/measure/measurements.hpp"
#include "partface/mesh/geometry.hpp"
#include "partface/mesh/io.hpp"
#include "partface/viewer/figure.hpp"
#include "partface/viewer/key_table.hpp"
#include "partface/viewer/scene.hpp"
#include "partface/viewer/window.hpp"

namespace partface::viewer {
namespace {

constexpr int kSlidersPerPage = 8;
constexpr double kPanelWidth = 0.3;  // normalised width of the slider panel

// The slider panel's grey, drawn on the backdrop: a rectangle over the left `width` of the window
// (normalised), in the colour the panel's own background had.
vtkSmartPointer<vtkActor2D> make_panel_backdrop(double width) {
  auto points = vtkSmartPointer<vtkPoints>::New();
  for (const auto& [x, y] : {std::pair{0.0, 0.0}, {width, 0.0}, {width, 1.0}, {0.0, 1.0}})
    points->InsertNextPoint(x, y, 0);
  auto quad = vtkSmartPointer<vtkCellArray>::New();
  const vtkIdType ids[] = {0, 1, 2, 3};
  quad->InsertNextCell(4, ids);
  auto pd = vtkSmartPointer<vtkPolyData>::New();
  pd->SetPoints(points);
  pd->SetPolys(quad);
  auto coordinate = vtkSmartPointer<vtkCoordinate>::New();
  coordinate->SetCoordinateSystemToNormalizedViewport();
  auto mapper = vtkSmartPointer<vtkPolyDataMapper2D>::New();
  mapper->SetInputData(pd);
  mapper->SetTransformCoordinate(coordinate);
  auto actor = vtkSmartPointer<vtkActor2D>::New();
  actor->SetMapper(mapper);
  actor->GetProperty()->SetColor(0.96, 0.96, 0.95);
  return actor;
}

}  // namespace

struct ViewApp::Impl {
  vtkSmartPointer<vtkRenderer> backdrop, scene, panel;  // drawn in this order
  MeshView view;
  MeshLod lod;  // the coarse head a drag draws (empty: ViewOptions::drag_keep is 1)
  vtkSmartPointer<vtkScalarBarActor> bar;
  vtkSmartPointer<vtkTextActor> readout, panel_title;
  vtkSmartPointer<vtkCellPicker> picker;  // first surface hit along the ray, then its nearest vertex
  vtkSmartPointer<vtkCallbackCommand> click_cb;
  int press_x = -1000, press_y = -1000;  // where the left button went down (a click selects a part)
  vtkSmartPointer<vtkCallbackCommand> key_cb, slider_cb;
  std::vector<int> slider_measurements;
  std::vector<double> shown_values;  // per slider, the value its title shows
  int page = 0, last_measurement = -1;
  mesh::Vertices shown;
  bool typing = false;  // `t`: the keys type an exact edit ("NB=+3mm") shown in the readout
  std::string typed;
  std::chrono::steady_clock::time_point text_at{};  // when the text was last redrawn
  std::string shown_readout;                        // the text the readout shows
  Display display = Display::displacement;
  Eigen::VectorXd drawn_field;  // the scalar the drawn vertices show (empty when shaded)
};

struct ViewCallbacks {
  // The view's points and colours: the shown face's rows (all of them, or those `ids` names) and their
  // displacement's colours.
  static void show(ViewApp& app, MeshView& view, const std::vector<vtkIdType>* ids) {
    auto& I = *app.impl_;
    const auto& s = app.session_;
    // The scalar shown: the displacement, or the crease field of this edit (one pass over the edges).
    Eigen::VectorXd all;
    if (I.display == Display::crease)
      all = mesh::dihedral_change_field(s.unedited(), s.edited(), s.editor().edges());
    const Eigen::VectorXd& d = I.display == Display::crease ? all : s.displacement();
    vtkPoints* pts = view.data->GetPoints();
    const vtkIdType n = view.data->GetNumberOfPoints();
    Eigen::VectorXd field(n);
    for (vtkIdType k = 0; k < n; ++k) {
      const auto v = static_cast<Eigen::Index>(ids ? (*ids)[static_cast<std::size_t>(k)] : k);
      pts->SetPoint(k, I.shown(v, 0), I.shown(v, 1), I.shown(v, 2));
      field(k) = d(v);
    }
    pts->Modified();
    vtkProperty* prop = view.actor->GetProperty();
    if (I.display == Display::shaded) {
      // Smooth normals of the shown face (the drawn vertices' rows), the skin material, no scalars.
      const mesh::Mesh face{I.shown, s.file().model.reference.F};
      const mesh::Vertices N = (mesh::signed_volume(face) >= 0 ? 1.0 : -1.0) * mesh::vertex_normals(face);
      auto normals = vtkSmartPointer<vtkDoubleArray>::New();
      normals->SetNumberOfComponents(3);
      normals->SetNumberOfTuples(n);
      for (vtkIdType k = 0; k < n; ++k) {
        const auto v = static_cast<Eigen::Index>(ids ? (*ids)[static_cast<std::size_t>(k)] : k);
        normals->SetTuple3(k, N(v, 0), N(v, 1), N(v, 2));
      }
      view.data->GetPointData()->SetNormals(normals);
      view.mapper->ScalarVisibilityOff();
      prop->SetColor(0.87, 0.70, 0.60);
      prop->SetSpecular(0.30);
      prop->SetSpecularPower(28);
      I.drawn_field.resize(0);
      return;
    }
    view.data->GetPointData()->SetNormals(nullptr);
    view.mapper->ScalarVisibilityOn();
    prop->SetSpecular(0.15);
    prop->SetSpecularPower(20);
    const ColorRange crease_range{0.0, ViewApp::kCreaseRangeDeg, true};
    set_scalar_field(view, field, app.options_.colormap,
                     I.display == Display::crease ? crease_range : app.options_.range);
    I.drawn_field = std::move(field);
  }

  // s: displacement -> shaded -> crease -> displacement; the scalar bar follows.
  static void next_display(ViewApp& a) {
    auto& I = *a.impl_;
    I.display = I.display == Display::displacement ? Display::shaded
                : I.display == Display::shaded     ? Display::crease
                                                   : Display::displacement;
    const bool crease = I.display == Display::crease;
    const ColorRange range = crease ? ColorRange{0.0, ViewApp::kCreaseRangeDeg, true} : a.options_.range;
    I.bar->SetLookupTable(make_lookup_table(a.options_.colormap, range));
    I.bar->SetTitle(crease ? "crease: dihedral-angle change (deg)"
                           : "displacement from the unedited face (mm)");
    I.bar->SetVisibility(I.display != Display::shaded);
    say("display: " + display_name(I.display));
    refresh(a);
  }

  // Shows the session's face, colours and (unless a drag's text is not due) text, and redraws. A drag
  // redraws its text at most every options_.drag_text_seconds: FreeType rasterises it on the CPU, about 3 ms
  // of a frame (bench_view), and numbers changing at every mouse move cannot be read anyway.
  static void refresh(ViewApp& app, bool dragging = false) {
    auto& I = *app.impl_;
    const auto& s = app.session_;
    const auto now = std::chrono::steady_clock::now();
    const bool text =
        !dragging || std::chrono::duration<double>(now - I.text_at).count() >= app.options_.drag_text_seconds;
    I.shown = s.edited();
    // A drag draws the coarse head (ViewOptions::drag_keep), anything else the full one.
    const bool coarse = dragging && !I.lod.ids.empty();
    if (coarse) {
      show(app, I.lod.view, &I.lod.ids);
    } else {
      show(app, I.view, nullptr);
    }
    if (I.lod.view.actor) {
      I.lod.view.actor->SetVisibility(coarse);
      I.view.actor->SetVisibility(!coarse);
    }
    if (!text) {
      app.window_->Render();
      return;
    }
    I.text_at = now;
    I.shown_readout = app.readout();
    I.readout->SetInput(I.shown_readout.c_str());
    for (std::size_t k = 0; k < app.sliders_.size(); ++k) {
      auto* rep = vtkSliderRepresentation2D::SafeDownCast(app.sliders_[k]->GetRepresentation());
      const int m = I.slider_measurements[k];
      const auto it = s.settings().deltas.find(m);
      const double v = it == s.settings().deltas.end() ? 0.0 : it->second;
      if (k < I.shown_values.size() && I.shown_values[k] == v)
        continue;  // text re-rasterises: skip unchanged
      if (I.shown_values.size() <= k) I.shown_values.resize(k + 1, std::nan(""));
      I.shown_values[k] = v;
      rep->SetValue(v);
      // The value goes in the title (one text line per slider: nothing overlaps the next slider).
      const auto& def = measure::measurement_table()[static_cast<std::size_t>(m)];
      const std::string name = def.name.size() > 24 ? def.name.substr(0, 22) + ".." : def.name;
      char t[160];
      std::snprintf(t, sizeof t, "%s %s: %+.2f %s", def.abbr.c_str(), name.c_str(), v,
                    measure::unit_symbol(def.unit));
      rep->SetTitleText(t);
    }
    app.window_->Render();
  }

  static void build_sliders(ViewApp& app) {
    auto& I = *app.impl_;
    for (auto& w : app.sliders_) w->EnabledOff();
    app.sliders_.clear();
    I.shown_values.clear();
    std::size_t owned = 0;
    const auto all = app.session_.part_measurements(&owned);
    const int pages = std::max(1, (static_cast<int>(all.size()) + kSlidersPerPage - 1) / kSlidersPerPage);
    I.page = std::clamp(I.page, 0, pages - 1);
    I.slider_measurements.assign(
        all.begin() + std::min<std::size_t>(all.size(), static_cast<std::size_t>(I.page) * kSlidersPerPage),
        all.begin() +
            std::min<std::size_t>(all.size(), static_cast<std::size_t>(I.page + 1) * kSlidersPerPage));
    const auto& table = measure::measurement_table();
    const auto& sd = app.session_.settings();
    char title[160];
    std::snprintf(title, sizeof title, "%s, page %d/%d: %zu on the part, %zu in grey",
                  parts::part_names()[static_cast<int>(sd.part)].c_str(), I.page + 1, pages, owned,
                  all.size() - owned);
    I.panel_title->SetInput(title);
    for (std::size_t k = 0; k < I.slider_measurements.size(); ++k) {
      const int m = I.slider_measurements[k];
      const auto& def = table[static_cast<std::size_t>(m)];
      // +-2 train standard deviations around the face's value.
      const double span = 2.0 * app.session_.file().anthropometry.standardizer.sd(m);
      auto rep = vtkSmartPointer<vtkSliderRepresentation2D>::New();
      rep->SetMinimumValue(-span);
      rep->SetMaximumValue(span);
      rep->SetValue(0.0);
      rep->SetTitleText(def.abbr.c_str());
      rep->ShowSliderLabelOff();
      const double y = 0.86 - 0.1 * static_cast<double>(k);
      rep->GetPoint1Coordinate()->SetCoordinateSystemToNormalizedDisplay();
      rep->GetPoint1Coordinate()->SetValue(0.03, y);
      rep->GetPoint2Coordinate()->SetCoordinateSystemToNormalizedDisplay();
      rep->GetPoint2Coordinate()->SetValue(kPanelWidth - 0.03, y);
      rep->SetSliderLength(0.02);
      rep->SetSliderWidth(0.03);
      rep->SetTubeWidth(0.008);
      rep->SetEndCapLength(0.01);
      rep->SetTitleHeight(0.022);
      rep->SetLabelHeight(0.022);
      // Measurements with a landmark on the part first (dark), then the rest of its selected set (grey).
      const bool own = static_cast<std::size_t>(I.page) * kSlidersPerPage + k < owned;
      rep->GetTitleProperty()->SetColor(own ? 0.1 : 0.45, own ? 0.1 : 0.45, own ? 0.1 : 0.45);
      rep->GetTitleProperty()->ShadowOff();
      rep->GetTitleProperty()->BoldOff();
      rep->GetLabelProperty()->SetColor(0.1, 0.1, 0.1);
      rep->GetLabelProperty()->ShadowOff();
      rep->GetSliderProperty()->SetColor(0.84, 0.37, 0.0);
      rep->GetTubeProperty()->SetColor(0.6, 0.6, 0.6);
      rep->GetCapProperty()->SetColor(0.4, 0.4, 0.4);
      auto w = vtkSmartPointer<vtkSliderWidget>::New();
      w->SetInteractor(app.interactor_);
      w->SetRepresentation(rep);
      w->SetDefaultRenderer(I.panel);
      w->SetCurrentRenderer(I.panel);
      w->SetAnimationModeToJump();
      w->AddObserver(vtkCommand::StartInteractionEvent, I.slider_cb);
      w->AddObserver(vtkCommand::InteractionEvent, I.slider_cb);
      w->AddObserver(vtkCommand::EndInteractionEvent, I.slider_cb);
      w->EnabledOn();
      app.sliders_.push_back(w);
    }
  }

  static void on_slider(vtkObject* caller, unsigned long event, void* client, void*) {
    auto& app = *static_cast<ViewApp*>(client);
    auto& I = *app.impl_;
    for (std::size_t k = 0; k < app.sliders_.size(); ++k) {
      if (app.sliders_[k].GetPointer() != caller) continue;
      const int m = I.slider_measurements[k];
      I.last_measurement = m;
      // While the slider is held the app draws each frame itself (refresh): the widget would redraw the
      // window again after every move (vtkSliderWidget::MoveAction renders through the interactor), a
      // second full frame showing nothing new.
      if (event == vtkCommand::StartInteractionEvent) {
        app.session_.begin_step();  // one drag = one undo step
        app.interactor_->EnableRenderOff();
        return;
      }
      if (event == vtkCommand::EndInteractionEvent) {
        app.interactor_->EnableRenderOn();  // the camera and the other widgets draw through it
        refresh(app);                       // the release: the final text
        return;
      }
      const double v =
          vtkSliderRepresentation2D::SafeDownCast(app.sliders_[k]->GetRepresentation())->GetValue();
      const auto t0 = std::chrono::steady_clock::now();
      try {
        app.session_.set_delta(m, v, false);
      } catch (const Error& e) {
        std::fprintf(stderr, "partface-view: %s\n", e.what());
      }
      refresh(app, true);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      app.times_.push_back(dt);
      app.edit_only_.push_back(app.session_.last_seconds());
      if (app.options_.timings)
        std::fprintf(stderr, "[timings] %s=%+.3f: edit+blend %.2f ms, with redraw %.2f ms\n",
                     measure::measurement_table()[static_cast<std::size_t>(m)].abbr.c_str(), v,
                     1e3 * app.session_.last_seconds(), 1e3 * dt);
      return;
    }
  }

  // A left click on the head (press and release within 3 pixels, not in the slider panel) selects the part
  // under it; a drag still turns the camera. The camera style grabs the mouse on press, so the release is
  // seen as the style's EndInteractionEvent.
  static void on_click(vtkObject*, unsigned long event, void* client, void*) {
    auto& app = *static_cast<ViewApp*>(client);
    auto& I = *app.impl_;
    const int* pos = app.interactor_->GetEventPosition();
    if (event == vtkCommand::LeftButtonPressEvent) {
      I.press_x = pos[0];
      I.press_y = pos[1];
      return;
    }
    const int* size = app.window_->GetSize();
    const bool in_scene = pos[0] > kPanelWidth * size[0];
    if (in_scene && std::abs(pos[0] - I.press_x) <= 3 && std::abs(pos[1] - I.press_y) <= 3)
      app.select_part_at(pos[0], pos[1]);
    I.press_x = I.press_y = -1000;
  }

  static void on_char(vtkObject*, unsigned long, void* client, void*) {
    auto& app = *static_cast<ViewApp*>(client);
    const char* sym = app.interactor_->GetKeySym();
    const std::string key = sym ? sym : "";
    if (app.impl_->typing) {
      app.impl_->key_cb->SetAbortFlag(1);  // while typing no key reaches the camera style (not even q)
      app.type_key(key, app.interactor_->GetKeyCode());
      return;
    }
    if (!find_binding(key)) return;
    app.impl_->key_cb->SetAbortFlag(1);
    app.key(key);
  }

  // The key table: it drives both the dispatch and the help text.
  using Binding = KeyBinding<ViewApp>;
  static const std::vector<Binding>& bindings() {
    using C = ViewCallbacks;
    static const std::vector<Binding> table = {
        {{"p"}, "click, p", "select the part under the mouse", &C::pick_part},
        {{"v"}, "v", "displacement at the vertex under the mouse", &C::probe_vertex},
        {{"s"}, "s", "display: displacement heat map -> shaded -> crease field", &C::next_display},
        {{"bracketleft", "["}, "[", "previous page of sliders", [](ViewApp& a) { C::turn_page(a, -1); }},
        {{"bracketright", "]"}, "]", "next page of sliders", [](ViewApp& a) { C::turn_page(a, +1); }},
        {{"t"},
         "t",
         "type an exact edit in the window (NB=+3mm, NB=36mm; Enter applies, Esc cancels)",
         [](ViewApp& a) {
           a.impl_->typing = true;
           a.impl_->typed.clear();
         }},
        {{"g"},
         "g",
         "home parts <-> also the parts holding its landmarks or its selection",
         [](ViewApp& a) { C::change(a, [](EditSettings& s) { s.global = !s.global; }); }},
        {{"c"},
         "c",
         "coupling: dependent -> correlated -> hold",
         [](ViewApp& a) {
           C::change(a, [](EditSettings& s) {
             s.coupling = s.coupling == mapping::Coupling::dependent    ? mapping::Coupling::correlated
                          : s.coupling == mapping::Coupling::correlated ? mapping::Coupling::hold
                                                                        : mapping::Coupling::dependent;
           });
         }},
        {{"e"},
         "e",
         "edit mode: local <-> paper",
         [](ViewApp& a) {
           C::change(a, [](EditSettings& s) {
             s.mode = s.mode == edit::Mode::local ? edit::Mode::paper : edit::Mode::local;
           });
         }},
        {{"k"},
         "k",
         "paper mode: calibration on / off",
         [](ViewApp& a) { C::change(a, [](EditSettings& s) { s.calibrate = !s.calibrate; }); }},
        {{"m"}, "m", "next method (ours, baselines)", &C::next_method},
        {{"z"},
         "z",
         "undo (one drag is one step)",
         [](ViewApp& a) {
           if (!a.session_.undo()) say("nothing to undo");
         }},
        {{"y"},
         "y",
         "redo",
         [](ViewApp& a) {
           if (!a.session_.redo()) say("nothing to redo");
         }},
        {{"0"},
         "0",
         "reset the last slider",
         [](ViewApp& a) {
           if (a.impl_->last_measurement >= 0) a.session_.reset_delta(a.impl_->last_measurement);
         }},
        {{"n"}, "n", "reset all sliders", [](ViewApp& a) { a.session_.reset_all(); }},
        {{"o"}, "o", "save the edited mesh (.obj)", &C::save_mesh},
        {{"f"}, "f", "save the displacement field (.vtp)", [](ViewApp& a) { C::save_field(a, false); }},
        {{"j"},
         "j",
         "save the field and the figure state (.json)",
         [](ViewApp& a) { C::save_field(a, true); }},
        {{"x"}, "x", "screenshot (.png)", &C::screenshot},
        {{"w"},
         "w",
         "save the preset (.json)",
         [](ViewApp& a) {
           a.session_.save_preset(a.options_.preset);
           say("wrote " + a.options_.preset.string());
         }},
        {{"l"},
         "l",
         "load the preset",
         [](ViewApp& a) {
           a.session_.load_preset(a.options_.preset);
           a.impl_->page = 0;
           C::build_sliders(a);
           say("loaded " + a.options_.preset.string());
         }},
        {{"h"}, "h", "this help", [](ViewApp&) { std::printf("%s", help().c_str()); }},
        {{"q"}, "q", "quit", nullptr},
    };
    return table;
  }
  static const Binding* find_binding(const std::string& key) { return viewer::find_binding(bindings(), key); }
  static std::string help() {
    return key_help("partface-view keys (mouse: rotate / pan / zoom as usual)", bindings(), 9);
  }

  static void say(const std::string& text) { std::printf("%s\n", text.c_str()); }
  template <class F>
  static void change(ViewApp& a, F&& f) {
    auto st = a.session_.settings();
    f(st);
    a.session_.set(st);
  }
  static void pick_part(ViewApp& a) {
    const int* pos = a.interactor_->GetEventPosition();
    a.select_part_at(pos[0], pos[1]);
  }
  static void probe_vertex(ViewApp& a) {
    const int* pos = a.interactor_->GetEventPosition();
    const int v = a.vertex_at(pos[0], pos[1]);
    if (v < 0) return say("nothing under the mouse");
    char buf[160];
    std::snprintf(
        buf, sizeof buf, "vertex %d (%s): displacement %.3f mm", v,
        parts::part_names()[a.session_.file().model.mask.labels[static_cast<std::size_t>(v)]].c_str(),
        a.session_.displacement()(v));
    say(buf);
  }
  static void turn_page(ViewApp& a, int step) {
    a.impl_->page += step;
    build_sliders(a);
  }
  static void next_method(ViewApp& a) {
    const auto names = a.session_.methods();
    change(a, [&](EditSettings& s) {
      auto it = std::find(names.begin(), names.end(), s.method);
      s.method = (it == names.end() || it + 1 == names.end()) ? names.front() : *(it + 1);
    });
  }
  static void save_mesh(ViewApp& a) {
    const auto file = a.options_.output_dir / "partface_edited.obj";
    mesh::write_mesh(file, {a.session_.written(), a.session_.file().model.reference.F});
    say("wrote " + file.string());
  }
  static void save_field(ViewApp& a, bool with_state) {
    const auto& model = a.session_.file().model;
    const auto vtp = a.options_.output_dir / "partface_edited.vtp";
    io::write_vtp(vtp, {a.session_.edited(), model.reference.F},
                  {{"displacement_mm", a.session_.displacement()},
                   {"displacement", a.session_.edited() - a.session_.unedited()}},
                  {{"part", model.mask.labels}});
    say("wrote " + vtp.string());
    if (!with_state) return;
    FigureState state;
    state.title = a.readout().substr(0, a.readout().find('\n'));
    state.range = a.options_.range;
    state.colormap = a.options_.colormap;
    state.camera = camera_to_json(a.impl_->scene);
    state.width = 900;
    state.height = 800;
    state.panels.push_back({a.session_.settings().method, "", vtp.filename().string(), "displacement_mm",
                            "part", false, nullptr});
    const auto json = a.options_.output_dir / "partface_view_figure.json";
    write_figure_state(json, state);
    say("wrote " + json.string() + " (partface figure --state renders it)");
  }
  static void screenshot(ViewApp& a) {
    const auto png = a.options_.output_dir / "partface_view.png";
    a.window_->Render();
    write_window_png(a.window_, png);
    say("wrote " + png.string());
  }
};

ViewApp::ViewApp(EditSession& session, const ViewOptions& o)
    : impl_(std::make_unique<Impl>()), session_(session), options_(o) {
  auto& I = *impl_;
  require_display();
  window_ = make_window();
  window_->SetSize(o.width, o.height);
  window_->SetWindowName("partface-view");
  window_->SetMultiSamples(o.multisamples);
  if (o.offscreen) window_->SetOffScreenRendering(1);
  // One clear of the whole window, then the head and the panel draw without clearing their viewports: a
  // software GL clears part of a window as a shader pass over it (a scissored glClear), about 1.5 ms per
  // renderer at this size (bench_view), the whole window as a plain fill.
  I.backdrop = vtkSmartPointer<vtkRenderer>::New();
  I.backdrop->SetBackground(1, 1, 1);
  I.backdrop->InteractiveOff();
  I.backdrop->AddActor2D(make_panel_backdrop(kPanelWidth));
  I.scene = vtkSmartPointer<vtkRenderer>::New();
  I.scene->SetViewport(kPanelWidth, 0, 1, 1);
  I.scene->EraseOff();
  I.panel = vtkSmartPointer<vtkRenderer>::New();
  I.panel->SetViewport(0, 0, kPanelWidth, 1);
  I.panel->EraseOff();
  window_->AddRenderer(I.backdrop);
  window_->AddRenderer(I.scene);
  window_->AddRenderer(I.panel);
  interactor_ = vtkSmartPointer<vtkRenderWindowInteractor>::New();
  interactor_->SetRenderWindow(window_);
  auto style = vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New();
  interactor_->SetInteractorStyle(style);
  I.picker = vtkSmartPointer<vtkCellPicker>::New();
  I.picker->SetTolerance(0.0005);
  interactor_->SetPicker(I.picker);

  const auto& model = session.file().model;
  I.shown = session.edited();
  I.view = make_mesh_view(mesh::Mesh{I.shown, model.reference.F});
  I.scene->AddActor(I.view.actor);
  double triangles = 0;  // a polygon of n corners draws n - 2
  for (const auto& f : model.reference.F) triangles += std::max<double>(0, static_cast<double>(f.size()) - 2);
  const double drag_keep = std::min(o.drag_keep, o.drag_max_triangles / std::max(1.0, triangles));
  if (drag_keep < 1.0) {
    try {  // only a speed-up: without it a drag draws the full mesh
      I.lod = make_mesh_lod(I.view, drag_keep);
      I.lod.view.actor->VisibilityOff();
      I.scene->AddActor(I.lod.view.actor);
    } catch (const Error& e) {
      I.lod = {};
      std::fprintf(stderr, "partface-view: warning: %s; drags draw the full mesh\n", e.what());
    }
  }
  I.picker->PickFromListOn();  // the head only: never a point of the part outlines
  I.picker->AddPickList(I.view.actor);
  I.scene->AddActor(make_outline_actor(model.reference, model.mask.labels,
                                       static_cast<int>(parts::Part::mask),
                                       Eigen::Vector3d(0.15, 0.15, 0.15)));
  I.bar = make_scalar_bar(o.colormap, o.range, "displacement from the unedited face (mm)");
  I.bar->GetPositionCoordinate()->SetValue(0.2, 0.02);
  I.bar->SetHeight(0.09);
  I.bar->SetWidth(0.6);
  I.scene->AddActor2D(I.bar);
  I.readout = vtkSmartPointer<vtkTextActor>::New();
  I.readout->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  I.readout->GetPositionCoordinate()->SetValue(0.02, 0.87);
  I.readout->GetTextProperty()->SetFontSize(15);
  I.readout->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
  I.scene->AddActor2D(I.readout);
  I.panel_title = vtkSmartPointer<vtkTextActor>::New();
  I.panel_title->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  I.panel_title->GetPositionCoordinate()->SetValue(0.05, 0.95);
  I.panel_title->GetTextProperty()->SetFontSize(16);
  I.panel_title->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
  I.panel->AddActor2D(I.panel_title);
  add_text(I.panel, "h: keys  p: pick part  g: global  c: coupling  z/y: undo/redo", 0.05, 0.02, 12);
  set_camera(I.scene, CameraView::front, 1.0);

  I.key_cb = vtkSmartPointer<vtkCallbackCommand>::New();
  I.key_cb->SetCallback(&ViewCallbacks::on_char);
  I.key_cb->SetClientData(this);
  interactor_->AddObserver(vtkCommand::CharEvent, I.key_cb, 1.0);
  I.click_cb = vtkSmartPointer<vtkCallbackCommand>::New();
  I.click_cb->SetCallback(&ViewCallbacks::on_click);
  I.click_cb->SetClientData(this);
  interactor_->AddObserver(vtkCommand::LeftButtonPressEvent, I.click_cb, 1.0);
  style->AddObserver(vtkCommand::EndInteractionEvent, I.click_cb, 1.0);
  I.slider_cb = vtkSmartPointer<vtkCallbackCommand>::New();
  I.slider_cb->SetCallback(&ViewCallbacks::on_slider);
  I.slider_cb->SetClientData(this);
  interactor_->Initialize();
  ViewCallbacks::build_sliders(*this);
  ViewCallbacks::refresh(*this);
}

ViewApp::~ViewApp() = default;

const mesh::Vertices& ViewApp::displayed() const {
  return impl_->shown;
}

std::string display_name(Display d) {
  switch (d) {
    case Display::displacement:
      return "displacement heat map";
    case Display::shaded:
      return "shaded";
    case Display::crease:
      break;
  }
  return "crease field";
}

Display ViewApp::display() const {
  return impl_->display;
}

const Eigen::VectorXd& ViewApp::drawn_field() const {
  return impl_->drawn_field;
}

ViewApp::DrawnSurface ViewApp::drawn_surface() const {
  const auto& I = *impl_;
  const bool coarse = I.lod.view.actor && I.lod.view.actor->GetVisibility();
  const MeshView& view = coarse ? I.lod.view : I.view;
  DrawnSurface out;
  const vtkIdType n = view.data->GetNumberOfPoints();
  out.V.resize(n, 3);
  for (vtkIdType k = 0; k < n; ++k) {
    double p[3];
    view.data->GetPoint(k, p);
    out.V.row(k) << p[0], p[1], p[2];
    out.ids.push_back(coarse ? static_cast<int>(I.lod.ids[static_cast<std::size_t>(k)])
                             : static_cast<int>(k));
  }
  return out;
}

const std::string& ViewApp::shown_readout() const {
  return impl_->shown_readout;
}

int ViewApp::slider_measurement(int k) const {
  return impl_->slider_measurements.at(static_cast<std::size_t>(k));
}

std::array<double, 4> ViewApp::slider_track_pixels(int k) const {
  auto* rep =
      vtkSliderRepresentation2D::SafeDownCast(sliders_.at(static_cast<std::size_t>(k))->GetRepresentation());
  const int* size = window_->GetSize();
  const double* p1 = rep->GetPoint1Coordinate()->GetValue();
  const double* p2 = rep->GetPoint2Coordinate()->GetValue();
  return {p1[0] * size[0], p1[1] * size[1], p2[0] * size[0], p2[1] * size[1]};
}

std::string ViewApp::readout() const {
  const auto& s = session_;
  const auto& st = s.settings();
  char buf[1024];
  std::string deltas;
  for (const auto& [k, v] : st.deltas) {
    char d[64];
    std::snprintf(d, sizeof d, "%s%s %+.2f", deltas.empty() ? "" : ", ",
                  measure::measurement_table()[static_cast<std::size_t>(k)].abbr.c_str(), v);
    deltas += d;
  }
  (void)deltas;
  std::string edits;
  for (const auto& e : s.readout()) {
    const auto& def = measure::measurement_table()[static_cast<std::size_t>(e.measurement)];
    char d[96];
    std::snprintf(d, sizeof d, "%s%s %+.2f of %+.2f %s%s", edits.empty() ? "" : "; ", def.abbr.c_str(),
                  e.achieved, e.requested, measure::unit_symbol(def.unit), e.reached ? "" : " (NOT REACHED)");
    edits += d;
  }
  std::snprintf(buf, sizeof buf,
                "method %s | mode %s%s | %s | showing part %s | coupling %s\n"
                "edits (achieved of requested): %s\n"
                "max displacement %.2f mm; outside the home parts and their rings: max %.2f mm, locality "
                "%.1f%%; crease %.1f deg\n"
                "%s\n"
                "last re-edit %.2f ms",
                st.method.c_str(), edit::mode_name(st.mode).c_str(),
                st.mode == edit::Mode::paper ? (st.calibrate ? ", calibrated" : ", not calibrated") : "",
                st.global ? "home + landmarks + holders" : "home parts",
                parts::part_names()[static_cast<int>(st.part)].c_str(),
                mapping::coupling_name(st.coupling).c_str(), edits.empty() ? "none" : edits.c_str(),
                s.displacement().maxCoeff(), s.max_outside_mm(), 100.0 * s.locality(), s.crease_deg(),
                edit::side_effects_text(s.side_effects()).c_str(), 1e3 * s.last_seconds());
  std::string out = buf;
  for (const auto& w : s.warnings()) out += "\nwarning: " + w;
  if (impl_->typing) out += "\ntype an edit: " + impl_->typed + "_   (Enter applies, Esc cancels)";
  return out;
}

int ViewApp::vertex_at(int x, int y) const {
  auto& I = *impl_;
  if (!I.picker->Pick(x, y, 0, I.scene) || I.picker->GetPointId() < 0) return -1;
  return static_cast<int>(I.picker->GetPointId());
}

void ViewApp::select_part_at(int x, int y) {
  const int v = vertex_at(x, y);
  if (v < 0) {
    std::printf("nothing under the mouse\n");
    return;
  }
  auto st = session_.settings();
  st.part = static_cast<parts::Part>(session_.file().model.mask.labels[static_cast<std::size_t>(v)]);
  try {
    session_.set(st);
  } catch (const Error& e) {
    std::fprintf(stderr, "partface-view: %s\n", e.what());
  }
  impl_->page = 0;
  ViewCallbacks::build_sliders(*this);
  ViewCallbacks::refresh(*this);
  std::printf("selected part %s\n", parts::part_names()[static_cast<int>(st.part)].c_str());
}

std::array<double, 2> ViewApp::display_position(int vertex) const {
  auto c = vtkSmartPointer<vtkCoordinate>::New();
  c->SetCoordinateSystemToWorld();
  const auto& p = session_.edited().row(vertex);
  c->SetValue(p(0), p(1), p(2));
  const double* d = c->GetComputedDoubleDisplayValue(impl_->scene);
  return {d[0], d[1]};
}

void ViewApp::key(const std::string& k) {
  try {
    if (const auto* b = ViewCallbacks::find_binding(k)) b->action(*this);
  } catch (const Error& e) {
    std::fprintf(stderr, "partface-view: %s\n", e.what());
  }
  ViewCallbacks::refresh(*this);
}

void ViewApp::type_key(const std::string& keysym, char code) {
  auto& I = *impl_;
  if (keysym == "Escape") {
    I.typing = false;
  } else if (keysym == "BackSpace") {
    if (!I.typed.empty()) I.typed.pop_back();
  } else if (keysym == "Return" || keysym == "KP_Enter") {
    I.typing = false;
    try {
      const auto c = mapping::parse_change(I.typed);
      session_.set_delta(c.measurement, c.relative ? c.value : c.value - session_.measured()(c.measurement));
      I.last_measurement = c.measurement;
    } catch (const Error& e) {
      std::fprintf(stderr, "partface-view: %s\n", e.what());
    }
  } else if (code >= 32 && code < 127) {
    I.typed += code;
  }
  ViewCallbacks::refresh(*this);
}

bool ViewApp::typing() const {
  return impl_->typing;
}

std::string ViewApp::help() {
  return ViewCallbacks::help();
}

void ViewApp::start() {
  std::printf("%s", help().c_str());
  window_->Render();
  interactor_->Start();
  if (!times_.empty()) {
    std::vector<double> t = times_;
    std::sort(t.begin(), t.end());
    std::printf("[timings] %zu slider re-edits: median %.2f ms, max %.2f ms (edit + blend + redraw)\n",
                t.size(), 1e3 * t[t.size() / 2], 1e3 * t.back());
  }
}

}  // namespace partface::viewer
