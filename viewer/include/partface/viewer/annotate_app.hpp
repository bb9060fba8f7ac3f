#pragma once
// partface-view --annotate: paint the parts of a template with a brush and place its landmarks by clicking,
// over an annotate::AnnotationSession. Keys (one table drives them and the help):
//   p paint mode (left drag paints instead of turning the camera), 1-5 eyes / nose / mouth / ears / mask,
//   + - brush radius, r mirror across the symmetry plane, l landmark mode (a click places the landmark
//   the status names), n next landmark, z undo, y redo, s save, h help, q quit.
#include <vtkRenderWindow.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkSmartPointer.h>

#include <array>
#include <filesystem>
#include <memory>
#include <string>

#include "partface/annotate/annotation_session.hpp"

namespace partface::viewer {

struct AnnotateOptions {
  int width = 1200, height = 800;
  std::filesystem::path mask_out = "mask.json", landmarks_out = "landmarks.json";
  bool offscreen = false;  // tests
};

class AnnotateApp {
 public:
  AnnotateApp(annotate::AnnotationSession& session, const AnnotateOptions& options);
  ~AnnotateApp();

  void start();  // the interactive loop

  // For tests and scripting.
  vtkRenderWindowInteractor* interactor() const { return interactor_; }
  void key(const std::string& keysym);                       // as if the key was pressed
  int vertex_at(int x, int y) const;                         // vertex under display (x, y), -1 if none
  std::array<double, 2> display_position(int vertex) const;  // where a vertex is drawn (pixels)
  bool painting() const;
  bool placing_landmarks() const;
  const std::string& selected_landmark() const;
  std::string status() const;
  static std::string help();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  annotate::AnnotationSession& session_;
  AnnotateOptions options_;
  vtkSmartPointer<vtkRenderWindow> window_;
  vtkSmartPointer<vtkRenderWindowInteractor> interactor_;
  friend struct AnnotateCallbacks;
};

}  // namespace partface::viewer
