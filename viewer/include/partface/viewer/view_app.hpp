#pragma once
// partface-view's window: the edited face as a heat map of its displacement from the unedited face, a page
// of sliders for the selected part's measurements, a readout (locality, largest displacement outside the
// part), picking and keys. Composes VTK objects around an EditSession; the front end (apps/partface_view)
// only parses options and calls start(). Tests drive it through its interactor without start().
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkSliderRepresentation2D.h>
#include <vtkSliderWidget.h>
#include <vtkSmartPointer.h>
#include <vtkTextActor.h>

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "partface/viewer/edit_session.hpp"
#include "partface/viewer/heatmap.hpp"

namespace partface::viewer {

// What the head shows (key s cycles): the displacement heat map, the face shaded as skin, or the crease
// field (the largest dihedral-angle change at each vertex, degrees; mesh::dihedral_change_field).
enum class Display { displacement, shaded, crease };
std::string display_name(Display d);

struct ViewOptions {
  int width = 1400, height = 860;
  ColorRange range{0.0, 5.0, true};
  ColorMap colormap = ColorMap::paper;
  std::filesystem::path output_dir = ".";  // where the save keys write
  std::filesystem::path preset = "partface-preset.json";
  int multisamples = 0;  // MSAA samples; software rendering (xvfb) pays for each
  // While a slider is dragged, its text (readout, slider title) is redrawn at most once per this many
  // seconds (FreeType rasterises it on the CPU); the surface follows every move, the release shows the text.
  double drag_text_seconds = 0.1;
  // While a slider is dragged the head is drawn with this share of its triangles (a decimated copy, software
  // GL pays per triangle); the release draws the full mesh. 1: always the full mesh.
  double drag_keep = 0.5;
  // ... and aims at no more than this many (a dense template's drag draws what a coarse one's does:
  // software GL's frame grows with the triangles; the decimation keeps boundaries and topology, so a small
  // mesh may keep more).
  int drag_max_triangles = 40000;
  bool timings = false;
  bool offscreen = false;  // tests
};

class ViewApp {
 public:
  ViewApp(EditSession& session, const ViewOptions& options);
  ~ViewApp();

  void start();  // the interactive loop (returns when the window closes); prints the timing summary

  // For tests and scripting.
  vtkRenderWindowInteractor* interactor() const { return interactor_; }
  vtkRenderWindow* window() const { return window_; }
  const mesh::Vertices& displayed() const;  // the vertices the surface shows now (#V by 3)
  // Slider k of the current page: its measurement and its handle's track in display pixels.
  int slider_count() const { return static_cast<int>(sliders_.size()); }
  int slider_measurement(int k) const;
  std::array<double, 4> slider_track_pixels(int k) const;  // x0, y0, x1, y1 of the track
  void key(const std::string& keysym);                     // as if the key was pressed
  // While typing (after `t`): one key of the exact edit; Return applies it, Escape cancels, BackSpace erases.
  void type_key(const std::string& keysym, char code);
  bool typing() const;
  static std::string help();                                 // the key table as text
  void select_part_at(int x, int y);                         // the part of the vertex under display (x, y)
  int vertex_at(int x, int y) const;                         // vertex under display (x, y), -1 if none
  std::array<double, 2> display_position(int vertex) const;  // where a vertex is drawn (pixels)
  const std::vector<double>& edit_times() const { return times_; }  // seconds per slider move, with redraw
  const std::vector<double>& session_edit_times() const { return edit_only_; }  // the same, plan + blend only
  std::string readout() const;               // the readout's text for the session as it is now
  const std::string& shown_readout() const;  // the text the window shows (a drag redraws it at 10 Hz)
  // The head's surface as drawn now: its vertices (#D by 3) and the face's vertex each one is (a drag draws
  // the coarse copy, a subset of the vertices; otherwise every vertex in order).
  struct DrawnSurface {
    Eigen::MatrixXd V;
    std::vector<int> ids;
  };
  DrawnSurface drawn_surface() const;
  Display display() const;
  // The scalar each drawn vertex is coloured by (#D, drawn_surface's order): displacement (mm) or crease
  // (degrees); empty when shaded.
  const Eigen::VectorXd& drawn_field() const;
  static constexpr double kCreaseRangeDeg = 30;  // the crease field's colour range, 0 to this

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  EditSession& session_;
  ViewOptions options_;
  vtkSmartPointer<vtkRenderWindow> window_;
  vtkSmartPointer<vtkRenderWindowInteractor> interactor_;
  std::vector<vtkSmartPointer<vtkSliderWidget>> sliders_;
  std::vector<double> times_, edit_only_;
  friend struct ViewCallbacks;
};

}  // namespace partface::viewer
