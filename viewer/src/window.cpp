#include "partface/viewer/window.hpp"

#include <vtkRenderingOpenGLConfigure.h>

#ifdef VTK_USE_X
#include <vtkObjectFactory.h>
#include <vtkOpenGLFramebufferObject.h>
#include <vtkOpenGLState.h>
#include <vtkXOpenGLRenderWindow.h>
#include <vtk_glew.h>
#endif

namespace partface::viewer {

#ifdef VTK_USE_X
namespace {

// vtkXOpenGLRenderWindow whose frame blits the display framebuffer's colour to the back buffer and
// nothing else (VTK's BlitDisplayFramebuffersToHardware also writes its depth through a texture pass).
class ColourFrameWindow : public vtkXOpenGLRenderWindow {
 public:
  static ColourFrameWindow* New();
  vtkTypeMacro(ColourFrameWindow, vtkXOpenGLRenderWindow);

  void BlitDisplayFramebuffersToHardware() override {
    if (this->StereoRender || !this->DisplayFramebuffer) {
      Superclass::BlitDisplayFramebuffersToHardware();
      return;
    }
    auto* state = this->GetState();
    state->PushFramebufferBindings();
    state->vtkglViewport(0, 0, this->Size[0], this->Size[1]);
    state->vtkglScissor(0, 0, this->Size[0], this->Size[1]);
    state->vtkglBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    state->vtkglDrawBuffer(this->DoubleBuffer ? GL_BACK_LEFT : GL_FRONT_LEFT);
    this->DisplayFramebuffer->Bind(GL_READ_FRAMEBUFFER);
    this->DisplayFramebuffer->ActivateReadBuffer(0);
    state->vtkglBlitFramebuffer(0, 0, this->Size[0], this->Size[1], 0, 0, this->Size[0], this->Size[1],
                                GL_COLOR_BUFFER_BIT, GL_NEAREST);
    state->PopFramebufferBindings();
  }

 protected:
  ColourFrameWindow() = default;
  ~ColourFrameWindow() override = default;
};
vtkStandardNewMacro(ColourFrameWindow);

}  // namespace
#endif

vtkSmartPointer<vtkRenderWindow> make_window() {
#ifdef VTK_USE_X
  // Only where VTK's own factory would make an X window too (not an EGL or OSMesa override).
  auto probe = vtkSmartPointer<vtkRenderWindow>::New();
  if (vtkXOpenGLRenderWindow::SafeDownCast(probe)) return vtkSmartPointer<ColourFrameWindow>::New();
  return probe;
#else
  return vtkSmartPointer<vtkRenderWindow>::New();
#endif
}

}  // namespace partface::viewer
