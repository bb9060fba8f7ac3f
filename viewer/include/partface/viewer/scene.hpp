#pragma once
// The VTK layer's building blocks: one small struct per displayed mesh, cameras, offscreen PNG output.
#include <vtkActor.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>

#include <filesystem>
#include <string>
#include <vector>

#include "partface/mesh/mesh.hpp"

namespace partface::viewer {

// A mesh on screen: its data, mapper and actor.
struct MeshView {
  vtkSmartPointer<vtkPolyData> data;
  vtkSmartPointer<vtkPolyDataMapper> mapper;
  vtkSmartPointer<vtkActor> actor;
};

vtkSmartPointer<vtkPolyData> to_polydata(const mesh::Mesh& mesh);
MeshView make_mesh_view(const mesh::Mesh& mesh);

// A coarser copy of a mesh view to draw while the mesh changes under the mouse (software GL pays per
// triangle): vtkDecimatePro of its triangles down to `keep` of them, topology and boundary kept, no vertex
// split, so the coarse vertices are a subset of the view's. ids: the view's vertex of each coarse vertex.
// The actor shares the view's property.
struct MeshLod {
  MeshView view;
  std::vector<vtkIdType> ids;
};
MeshLod make_mesh_lod(const MeshView& full, double keep);

// Shaded display (the faces of the paper's figures; how an artist judges an edit): smooth vertex normals
// (pointing out whichever way the template winds) and a skin-like material with a specular highlight.
void set_skin_material(MeshView& view, const mesh::Mesh& mesh);
// A key light (upper left) and a fill light (right), both following the camera, replacing the default one.
void add_key_and_fill_lights(vtkRenderer* renderer);

// Per-vertex RGB colours (#V by 3, 0-1) shown directly.
void set_vertex_colors(MeshView& view, const Eigen::MatrixXd& rgb);

// Small spheres at `points` (#P by 3).
vtkSmartPointer<vtkActor> make_points_actor(const Eigen::MatrixXd& points, double radius,
                                            const Eigen::Vector3d& rgb);

enum class CameraView { front, side, three_quarter };
CameraView camera_view_from_name(const std::string& name);

// Points the renderer's camera at the bounds of what it shows from the given direction (y up, z forward).
void set_camera(vtkRenderer* renderer, CameraView view, double zoom = 1.0);

// One panel of a figure: a renderer in a normalised viewport [x0, y0, x1, y1].
struct Panel {
  vtkSmartPointer<vtkRenderer> renderer;
  std::array<double, 4> viewport{0, 0, 1, 1};
};

// Renders panels offscreen (anti-aliased) and writes a PNG atomically.
// This VTK renders through X, also offscreen: throws partface::Error ("run under xvfb-run -a") when no
// display is set, instead of the crash VTK gives. Every window and figure calls it first.
void require_display();

void render_png(const std::vector<Panel>& panels, int width, int height, const std::filesystem::path& png,
                bool transparent_background = false);

// Grabs what the window shows (after a Render) and writes it as PNG, atomically.
void write_window_png(vtkRenderWindow* window, const std::filesystem::path& png, bool rgba = false);

// Adds a line of text in normalised viewport coordinates.
void add_text(vtkRenderer* renderer, const std::string& text, double x, double y, int font_size,
              const Eigen::Vector3d& rgb = Eigen::Vector3d(0.1, 0.1, 0.1));

}  // namespace partface::viewer
