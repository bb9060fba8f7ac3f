#pragma once
// The interactive windows' render window.
#include <vtkRenderWindow.h>
#include <vtkSmartPointer.h>

namespace partface::viewer {

// An on-screen render window whose frame copies only colour to the screen. VTK 9.1 ends every frame by
// copying its framebuffer's colour and depth to the window; nothing draws into our windows after VTK, so
// the depth copy (a full-window shader pass in software GL, a third of a frame's fixed cost) is skipped.
// Where VTK does not render through X (another windowing backend) it is VTK's own window.
vtkSmartPointer<vtkRenderWindow> make_window();

}  // namespace partface::viewer
