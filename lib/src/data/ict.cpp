#include "partface/data/ict.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>

#include "partface/base/error.hpp"
#include "partface/base/progress.hpp"
#include "partface/base/random.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/surface.hpp"
#include "partface/mesh/topology.hpp"

namespace fs = std::filesystem;

namespace partface::data {
namespace {

const char* kWhere =
    "get the ICT-FaceKit light model from the public ICT-FaceKit repository (USC ICT, MIT License) and point "
    "--ict or $PARTFACE_ICT_DIR at the folder holding generic_neutral_mesh.obj and identity/, or at its "
    "FaceXModel/";

struct Layout {
  std::string name;
  fs::path neutral;
  std::function<fs::path(int)> identity;
};

std::optional<Layout> detect(const fs::path& dir) {
  std::error_code ec;
  auto id_name = [](int k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "identity%03d.obj", k);
    return std::string(buf);
  };
  if (fs::exists(dir / "generic_neutral_mesh.obj", ec) && fs::is_directory(dir / "identity", ec)) {
    return Layout{"light", dir / "generic_neutral_mesh.obj",
                  [dir, id_name](int k) { return dir / "identity" / id_name(k); }};
  }
  for (const fs::path& facex : {dir / "FaceXModel", dir}) {
    if (fs::exists(facex / "generic_neutral_mesh.obj", ec) && fs::exists(facex / "identity000.obj", ec)) {
      return Layout{"facex", facex / "generic_neutral_mesh.obj",
                    [facex, id_name](int k) { return facex / id_name(k); }};
    }
  }
  return std::nullopt;
}

mesh::Mesh read_skin(const fs::path& file) {
  mesh::Mesh m = mesh::read_mesh(file);
  if (m.num_vertices() == kIctFullVertices || m.num_vertices() > kIctSkinVertices)
    m = cut_to_skin(m, file.string());
  if (m.num_vertices() != kIctSkinVertices || m.num_polygons() != kIctSkinPolygons) {
    throw file_error(file.string(), "not an ICT skin mesh: " + std::to_string(m.num_vertices()) +
                                        " vertices and " + std::to_string(m.num_polygons()) +
                                        " polygons, expected " + std::to_string(kIctSkinVertices) + " and " +
                                        std::to_string(kIctSkinPolygons));
  }
  m.V *= kIctUnitToMm;
  return m;
}

}  // namespace

fs::path locate_ict(const std::optional<fs::path>& flag, const std::vector<fs::path>& defaults) {
  std::vector<fs::path> tried;
  if (flag) {
    if (detect(*flag)) return *flag;
    throw Error("--ict " + flag->string() + ": no ICT Face Model data there; " + kWhere);
  }
  if (const char* env = std::getenv(kIctEnvVar); env && *env) {
    if (detect(env)) return fs::path(env);
    throw Error(std::string("$") + kIctEnvVar + "=" + env + ": no ICT Face Model data there; " + kWhere);
  }
  for (const fs::path& p : defaults) {
    if (detect(p)) return fs::weakly_canonical(p);
    tried.push_back(p);
  }
  throw Error("no ICT Face Model data found (looked in ../shared/ict-facekit); " + std::string(kWhere));
}

mesh::Mesh cut_to_skin(const mesh::Mesh& full, const std::string& src) {
  if (full.num_vertices() < kIctSkinVertices || full.num_polygons() < kIctSkinPolygons) {
    throw file_error(src,
                     "too small to be an ICT mesh (" + std::to_string(full.num_vertices()) + " vertices)");
  }
  mesh::Mesh skin;
  skin.V = full.V.topRows(kIctSkinVertices);
  skin.F.assign(full.F.begin(), full.F.begin() + kIctSkinPolygons);
  for (std::size_t f = 0; f < skin.F.size(); ++f)
    for (int v : skin.F[f])
      if (v >= kIctSkinVertices)
        throw file_error(src, "polygon " + std::to_string(f) + " leaves the skin surface");
  return skin;
}

mesh::Mesh load_ict_neutral(const fs::path& dir) {
  auto layout = detect(dir);
  if (!layout) throw Error(dir.string() + ": no ICT Face Model data there; " + kWhere);
  return read_skin(layout->neutral);
}

IctModel load_ict(const fs::path& dir, const Reporter& report) {
  auto layout = detect(dir);
  if (!layout) throw Error(dir.string() + ": no ICT Face Model data there; " + kWhere);
  IctModel model;
  model.dir = dir;
  model.layout = layout->name;
  model.neutral = read_skin(layout->neutral);
  Progress progress(report, "load ICT identities", kIctIdentityModes);
  for (int k = 0; k < kIctIdentityModes; ++k) {
    const fs::path file = layout->identity(k);
    mesh::Mesh id = read_skin(file);
    if (id.F != model.neutral.F) throw file_error(file.string(), "polygons differ from the neutral mesh");
    model.identity_deltas.push_back(id.V - model.neutral.V);
    progress.step();
  }
  return model;
}

Eigen::MatrixXd sample_identity_weights(int count, int modes, std::uint64_t seed) {
  SplitMix64 rng(seed);
  Eigen::MatrixXd W(count, modes);
  for (int i = 0; i < count; ++i) {
    NormalDeviates normal(rng);  // a fresh pair per face: an odd mode count drops the last sine
    for (int k = 0; k < modes; ++k) W(i, k) = normal();
  }
  return W;
}

mesh::Vertices synthesize_face(const IctModel& model, const Eigen::VectorXd& w) {
  mesh::Vertices V = model.neutral.V;
  for (Eigen::Index k = 0; k < w.size() && k < static_cast<Eigen::Index>(model.identity_deltas.size()); ++k) {
    V += w(k) * model.identity_deltas[static_cast<std::size_t>(k)];
  }
  return V;
}

IctModel remesh_ict(const IctModel& model, double edge_mm) {
  IctModel out;
  out.dir = model.dir;
  out.layout = model.layout + ", remeshed";
  out.neutral = mesh::isotropic_remesh(model.neutral, edge_mm);
  const mesh::Triangles tri = mesh::triangulate(model.neutral.F, model.neutral.V);
  const auto at = mesh::closest_surface_points(model.neutral.V, tri, out.neutral.V);
  out.identity_deltas.reserve(model.identity_deltas.size());
  for (const auto& d : model.identity_deltas) out.identity_deltas.push_back(mesh::interpolate(tri, d, at));
  return out;
}

}  // namespace partface::data
