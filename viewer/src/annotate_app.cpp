#include "partface/viewer/annotate_app.hpp"

#include <vtkCallbackCommand.h>
#include <vtkCellPicker.h>
#include <vtkCommand.h>
#include <vtkCoordinate.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkRenderer.h>
#include <vtkTextActor.h>
#include <vtkTextProperty.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "partface/base/error.hpp"
#include "partface/viewer/key_table.hpp"
#include "partface/viewer/part_figure.hpp"
#include "partface/viewer/scene.hpp"
#include "partface/viewer/window.hpp"

namespace partface::viewer {

struct AnnotateApp::Impl {
  vtkSmartPointer<vtkRenderer> scene;
  MeshView view;
  vtkSmartPointer<vtkActor> landmarks;
  vtkSmartPointer<vtkTextActor> status;
  vtkSmartPointer<vtkCellPicker> picker;
  vtkSmartPointer<vtkCallbackCommand> key_cb, mouse_cb;
  bool painting = false, placing = false, pressed = false;
  std::string selected;  // the landmark a click places (landmark mode)
};

struct AnnotateCallbacks {
  using Binding = KeyBinding<AnnotateApp>;
  static void say(const std::string& text) { std::printf("%s\n", text.c_str()); }
  static void choose_part(AnnotateApp& a, parts::Part p) {
    a.session_.set_part(p);
    a.impl_->placing = false;
    a.impl_->painting = true;
  }
  static const std::vector<Binding>& bindings() {
    using C = AnnotateCallbacks;
    static const std::vector<Binding> table = {
        {{"p"},
         "p",
         "paint mode on / off (left drag paints instead of turning the camera)",
         [](AnnotateApp& a) {
           a.impl_->painting = !a.impl_->painting;
           a.impl_->placing = false;
         }},
        {{"1"}, "1", "paint eyes", [](AnnotateApp& a) { C::choose_part(a, parts::Part::eyes); }},
        {{"2"}, "2", "paint nose", [](AnnotateApp& a) { C::choose_part(a, parts::Part::nose); }},
        {{"3"}, "3", "paint mouth", [](AnnotateApp& a) { C::choose_part(a, parts::Part::mouth); }},
        {{"4"}, "4", "paint ears", [](AnnotateApp& a) { C::choose_part(a, parts::Part::ears); }},
        {{"5"},
         "5",
         "paint mask (erase a part)",
         [](AnnotateApp& a) { C::choose_part(a, parts::Part::mask); }},
        {{"plus", "equal", "KP_Add"},
         "+",
         "larger brush (x1.25)",
         [](AnnotateApp& a) { a.session_.set_radius(a.session_.radius() * 1.25); }},
        {{"minus", "KP_Subtract"},
         "-",
         "smaller brush (/1.25)",
         [](AnnotateApp& a) { a.session_.set_radius(a.session_.radius() / 1.25); }},
        {{"r"},
         "r",
         "mirror strokes across the symmetry plane on / off",
         [](AnnotateApp& a) { a.session_.set_mirror(!a.session_.mirror()); }},
        {{"l"},
         "l",
         "landmark mode: a click places the landmark the status names",
         [](AnnotateApp& a) {
           a.impl_->placing = !a.impl_->placing;
           a.impl_->painting = false;
           if (a.impl_->selected.empty()) a.impl_->selected = a.session_.next_landmark();
         }},
        {{"n"},
         "n",
         "next landmark of the guided list",
         [](AnnotateApp& a) {
           const auto& order = a.session_.landmark_order();
           auto it = std::find(order.begin(), order.end(), a.impl_->selected);
           a.impl_->selected = (it == order.end() || it + 1 == order.end()) ? order.front() : *(it + 1);
         }},
        {{"z"},
         "z",
         "undo (one stroke or one landmark)",
         [](AnnotateApp& a) {
           if (!a.session_.undo()) say("nothing to undo");
         }},
        {{"y"},
         "y",
         "redo",
         [](AnnotateApp& a) {
           if (!a.session_.redo()) say("nothing to redo");
         }},
        {{"s"},
         "s",
         "save the mask (and the landmarks once every one is placed)",
         [](AnnotateApp& a) {
           a.session_.save(a.options_.mask_out, a.options_.landmarks_out);
           say("wrote " + a.options_.mask_out.string() + " and " + a.options_.landmarks_out.string());
         }},
        {{"h"}, "h", "this help", [](AnnotateApp&) { std::printf("%s", AnnotateApp::help().c_str()); }},
        {{"q"}, "q", "quit", nullptr},
    };
    return table;
  }
  static const Binding* find_binding(const std::string& key) { return viewer::find_binding(bindings(), key); }
  static void refresh(AnnotateApp& a) {
    auto& I = *a.impl_;
    set_vertex_colors(I.view, part_vertex_colors(a.session_.mask()));
    if (I.landmarks) I.scene->RemoveActor(I.landmarks);
    const auto lm = a.session_.landmarks();
    Eigen::MatrixXd points(static_cast<Eigen::Index>(lm.items.size()), 3);
    for (std::size_t k = 0; k < lm.items.size(); ++k)
      points.row(static_cast<Eigen::Index>(k)) =
          lm.position(a.session_.mesh().V, lm.items[k].name).transpose();
    I.landmarks = lm.items.empty() ? nullptr : make_points_actor(points, 1.2, Eigen::Vector3d(0.9, 0.1, 0.1));
    if (I.landmarks) I.scene->AddActor(I.landmarks);
    I.status->SetInput(a.status().c_str());
    a.window_->Render();
  }
  static void on_char(vtkObject*, unsigned long, void* client, void*) {
    auto& app = *static_cast<AnnotateApp*>(client);
    const char* sym = app.interactor_->GetKeySym();
    const std::string key = sym ? sym : "";
    if (!find_binding(key)) return;
    app.impl_->key_cb->SetAbortFlag(1);
    app.key(key);
  }
  // Paint mode: a left drag paints one stroke; landmark mode: a left click places the selected landmark.
  // Both keep the event from the camera style. Otherwise the mouse turns the camera as usual.
  static void on_mouse(vtkObject*, unsigned long event, void* client, void*) {
    auto& app = *static_cast<AnnotateApp*>(client);
    auto& I = *app.impl_;
    if (!I.painting && !I.placing) return;
    const int* pos = app.interactor_->GetEventPosition();
    try {
      if (event == vtkCommand::LeftButtonPressEvent) {
        I.pressed = true;
        const int v = app.vertex_at(pos[0], pos[1]);
        if (I.painting) {
          app.session_.begin_stroke();
          app.session_.paint(v);
        } else if (v >= 0 && !I.selected.empty()) {
          app.session_.place_landmark(I.selected, v);
          I.selected = app.session_.next_landmark();
        }
      } else if (event == vtkCommand::MouseMoveEvent) {
        if (!I.pressed) return;
        if (I.painting) app.session_.paint(app.vertex_at(pos[0], pos[1]));
      } else if (event == vtkCommand::LeftButtonReleaseEvent) {
        I.pressed = false;
        app.session_.end_stroke();
      }
    } catch (const Error& e) {
      std::fprintf(stderr, "partface-view: %s\n", e.what());
    }
    I.mouse_cb->SetAbortFlag(1);
    refresh(app);
  }
};

AnnotateApp::AnnotateApp(annotate::AnnotationSession& session, const AnnotateOptions& o)
    : impl_(std::make_unique<Impl>()), session_(session), options_(o) {
  auto& I = *impl_;
  require_display();
  window_ = make_window();
  window_->SetSize(o.width, o.height);
  window_->SetWindowName("partface-view --annotate");
  if (o.offscreen) window_->SetOffScreenRendering(1);
  I.scene = vtkSmartPointer<vtkRenderer>::New();
  I.scene->SetBackground(1, 1, 1);
  window_->AddRenderer(I.scene);
  interactor_ = vtkSmartPointer<vtkRenderWindowInteractor>::New();
  interactor_->SetRenderWindow(window_);
  interactor_->SetInteractorStyle(vtkSmartPointer<vtkInteractorStyleTrackballCamera>::New());
  I.picker = vtkSmartPointer<vtkCellPicker>::New();
  I.picker->SetTolerance(0.0005);
  interactor_->SetPicker(I.picker);
  I.view = make_mesh_view(session.mesh());
  I.scene->AddActor(I.view.actor);
  I.picker->PickFromListOn();  // the surface only: never a landmark dot's own points
  I.picker->AddPickList(I.view.actor);
  I.status = vtkSmartPointer<vtkTextActor>::New();
  I.status->GetPositionCoordinate()->SetCoordinateSystemToNormalizedViewport();
  I.status->GetPositionCoordinate()->SetValue(0.02, 0.9);
  I.status->GetTextProperty()->SetFontSize(15);
  I.status->GetTextProperty()->SetColor(0.1, 0.1, 0.1);
  I.scene->AddActor2D(I.status);
  add_text(I.scene,
           "h: keys  p: paint  1-5: part  +/-: brush  r: mirror  l: landmarks  z/y: undo/redo  s: save", 0.02,
           0.02, 12);
  set_camera(I.scene, CameraView::front, 1.0);
  I.key_cb = vtkSmartPointer<vtkCallbackCommand>::New();
  I.key_cb->SetCallback(&AnnotateCallbacks::on_char);
  I.key_cb->SetClientData(this);
  interactor_->AddObserver(vtkCommand::CharEvent, I.key_cb, 1.0);
  I.mouse_cb = vtkSmartPointer<vtkCallbackCommand>::New();
  I.mouse_cb->SetCallback(&AnnotateCallbacks::on_mouse);
  I.mouse_cb->SetClientData(this);
  for (const auto e :
       {vtkCommand::LeftButtonPressEvent, vtkCommand::MouseMoveEvent, vtkCommand::LeftButtonReleaseEvent})
    interactor_->AddObserver(e, I.mouse_cb, 1.0);
  I.selected = session.next_landmark();
  interactor_->Initialize();
  AnnotateCallbacks::refresh(*this);
}

AnnotateApp::~AnnotateApp() = default;

void AnnotateApp::start() {
  std::printf("%s", help().c_str());
  window_->Render();
  interactor_->Start();
}

void AnnotateApp::key(const std::string& k) {
  try {
    if (const auto* b = AnnotateCallbacks::find_binding(k)) b->action(*this);
  } catch (const Error& e) {
    std::fprintf(stderr, "partface-view: %s\n", e.what());
  }
  AnnotateCallbacks::refresh(*this);
}

int AnnotateApp::vertex_at(int x, int y) const {
  auto& I = *impl_;
  if (!I.picker->Pick(x, y, 0, I.scene) || I.picker->GetPointId() < 0) return -1;
  return static_cast<int>(I.picker->GetPointId());
}

std::array<double, 2> AnnotateApp::display_position(int vertex) const {
  auto c = vtkSmartPointer<vtkCoordinate>::New();
  c->SetCoordinateSystemToWorld();
  const auto& p = session_.mesh().V.row(vertex);
  c->SetValue(p(0), p(1), p(2));
  const double* d = c->GetComputedDoubleDisplayValue(impl_->scene);
  return {d[0], d[1]};
}

bool AnnotateApp::painting() const {
  return impl_->painting;
}
bool AnnotateApp::placing_landmarks() const {
  return impl_->placing;
}
const std::string& AnnotateApp::selected_landmark() const {
  return impl_->selected;
}

std::string AnnotateApp::status() const {
  const auto& s = session_;
  char buf[512];
  const auto missing = s.missing_landmarks().size();
  std::snprintf(buf, sizeof buf, "%s | part %s | brush %.1f mm%s\nlandmarks: %zu of %zu placed%s%s",
                impl_->painting  ? "PAINT"
                : impl_->placing ? "LANDMARKS"
                                 : "camera",
                parts::part_names()[static_cast<int>(s.part())].c_str(), s.radius(),
                s.mirror() ? ", mirrored" : "", s.landmark_order().size() - missing,
                s.landmark_order().size(), impl_->selected.empty() ? "" : "; next: ",
                impl_->selected.empty()
                    ? ""
                    : (impl_->selected + " (" + measure::farkas_term(impl_->selected) + ")").c_str());
  return buf;
}

std::string AnnotateApp::help() {
  return key_help("partface-view --annotate keys (mouse: rotate / pan / zoom unless painting or placing)",
                  AnnotateCallbacks::bindings(), 5);
}

}  // namespace partface::viewer
