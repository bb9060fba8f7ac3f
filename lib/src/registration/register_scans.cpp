#include "partface/registration/register_scans.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

#include "partface/base/error.hpp"
#include "partface/base/hash.hpp"
#include "partface/base/parallel.hpp"
#include "partface/io/units.hpp"
#include "partface/mesh/io.hpp"
#include "partface/mesh/topology.hpp"

namespace partface::registration {
namespace {

namespace fs = std::filesystem;

// Changes whenever the registration's steps or defaults change what a scan registers to.
constexpr const char* kRegistrationVersion = "partface-registration 7";

}  // namespace

fs::path registration_cache_path(const fs::path& scan, std::uint64_t model_key) {
  std::uint64_t h = hash_file(scan);
  h = hash_bytes(std::string_view(reinterpret_cast<const char*>(&model_key), sizeof model_key), h);
  h = hash_bytes(kRegistrationVersion, h);
  char key[17];
  std::snprintf(key, sizeof key, "%016llx", static_cast<unsigned long long>(h));
  return scan.parent_path() / (scan.stem().string() + ".registered-" + key + ".ply");
}

RegisteredScans register_scans(const model::MorphableModel& built, std::uint64_t model_key,
                               const std::vector<fs::path>& scans, const RegisterScansOptions& o,
                               const Reporter& reporter) {
  const auto& m = built.model;
  const measure::Landmarks* landmarks =
      built.anthropometry.landmarks.items.empty() ? nullptr : &built.anthropometry.landmarks;
  RegisteredScans out;
  out.faces.resize(scans.size());
  out.cache.resize(scans.size());
  std::vector<char> cached(scans.size(), 0);
  for (std::size_t k = 0; k < scans.size(); ++k) {
    out.cache[k] = registration_cache_path(scans[k], model_key);
    if (!o.use_cache || !fs::exists(out.cache[k])) continue;
    // A cache file that does not read back as the template is registered again.
    try {
      mesh::Mesh face = mesh::read_polygon_soup(out.cache[k]);
      if (!mesh::topology_difference(m.reference, face)) {
        out.faces[k] = std::move(face.V);
        cached[k] = 1;
        ++out.from_cache;
      }
    } catch (const Error&) {
    }
  }
  Progress progress(reporter, "register scans", scans.size() - static_cast<std::size_t>(out.from_cache));
  std::mutex lock;
  RegisterOptions ro = o.registration;
  ro.landmarks.clear();
  ro.threads = 1;
  std::atomic<bool> failed{false};  // after one scan fails, the others are not started
  parallel_for(static_cast<int>(scans.size()), o.threads, [&](int i) {
    const auto k = static_cast<std::size_t>(i);
    if (cached[k] || failed) return;
    struct Guard {
      std::atomic<bool>& failed;
      bool ok = false;
      ~Guard() {
        if (!ok) failed = true;
      }
    } guard{failed};
    const std::string name = scans[k].string();
    RegisterResult r;
    try {
      mesh::Mesh scan = mesh::read_mesh(scans[k]);
      scan.V *= o.to_mm > 0 ? o.to_mm : io::detect_head_unit(scan.V, name);
      r = register_scan(m, landmarks, scan, ro);
    } catch (const Error& e) {
      const std::string what = e.what();
      throw file_error(name, what.rfind(name, 0) == 0 ? what.substr(name.size() + 2) : what);
    }
    if (!r.refusal.empty() && !o.accept_poor)
      throw file_error(name, "registration refused: " + r.refusal + " (--accept-poor builds with it)");
    // The model's frame (R^T (x - t), row-wise), rounded to float: the cache's precision.
    const mesh::Vertices face = inverse_rigid_transform(r.pose, r.V).cast<float>().cast<double>();
    if (o.use_cache) mesh::write_mesh(out.cache[k], mesh::Mesh{face, m.reference.F});
    std::lock_guard<std::mutex> hold(lock);
    for (const auto& w : r.warnings) out.warnings.push_back(name + ": " + w);
    if (!r.refusal.empty()) out.warnings.push_back(name + ": poor registration kept: " + r.refusal);
    out.faces[k] = std::move(face);
    ++out.registered;
    progress.step();
    guard.ok = true;
  });
  progress.done();
  return out;
}

}  // namespace partface::registration
