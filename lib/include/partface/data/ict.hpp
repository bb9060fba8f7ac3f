#pragma once
// the ICT-FaceKit light model (ICT-FaceKit, MIT): locating it, loading it in millimetres, sampling faces
// (lib/README.md §1).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/mesh/mesh.hpp"

namespace partface::data {

inline constexpr int kIctSkinVertices = 11248;  // vertices 0-11247 of the full model
inline constexpr int kIctSkinPolygons = 11144;  // polygons 0-11143
inline constexpr int kIctFullVertices = 26719;  // ICT-FaceKit's FaceXModel meshes
inline constexpr int kIctIdentityModes = 100;
inline constexpr double kIctUnitToMm = 10.0;  // the model is in centimetres
inline constexpr const char* kIctEnvVar = "PARTFACE_ICT_DIR";

// The folder to read: `flag` if given, else $PARTFACE_ICT_DIR, else the first of `defaults` that holds the
// data (the command line adds the one beside its source tree). Throws, saying where to get the data, when
// none does.
std::filesystem::path locate_ict(const std::optional<std::filesystem::path>& flag,
                                 const std::vector<std::filesystem::path>& defaults = {
                                     "../shared/ict-facekit"});

struct IctModel {
  std::filesystem::path dir;
  std::string layout;  // "light" (generic_neutral_mesh.obj + identity/) or "facex" (FaceXModel/)
  mesh::Mesh neutral;  // skin surface, mm
  std::vector<mesh::Vertices> identity_deltas;  // identity_k - neutral, mm, #V by 3 each
};

// Loads the neutral mesh and the identity targets, cutting full FaceXModel meshes to the skin surface.
IctModel load_ict(const std::filesystem::path& dir, const Reporter& report = {});

// Only the neutral skin mesh (mm).
mesh::Mesh load_ict_neutral(const std::filesystem::path& dir);

// Cut a full 26,719-vertex ICT mesh to its skin surface (vertices 0-11247, polygons 0-11143).
mesh::Mesh cut_to_skin(const mesh::Mesh& full, const std::string& source_name);

// Identity weights of `count` faces, each w_k ~ N(0,1), from one seed (splitmix64 + Box-Muller, so the
// same seed gives the same faces on every platform). Row i = face i (#faces by #modes).
Eigen::MatrixXd sample_identity_weights(int count, int modes, std::uint64_t seed);

// The model on another topology of the same surface (a second template for tests and demonstrations): the
// neutral isotropically remeshed to about edge_mm (mesh::isotropic_remesh), each identity delta carried to
// the new vertices by barycentric interpolation at their closest points on the original neutral.
IctModel remesh_ict(const IctModel& model, double edge_mm);

// neutral + sum_k w_k delta_k (#V by 3, mm).
mesh::Vertices synthesize_face(const IctModel& model, const Eigen::VectorXd& weights);

}  // namespace partface::data
