#pragma once
// Many raw scans registered for a build (partface build --register MODEL): in parallel, each cached beside
// its scan so that a rerun registers only what changed.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "partface/base/progress.hpp"
#include "partface/build/build.hpp"
#include "partface/registration/register_scan.hpp"

namespace partface::registration {

struct RegisterScansOptions {
  double to_mm = 1.0;  // the scans' unit
  int threads = 2;     // scans registered at once (each on one thread: the result does not depend on it)
  bool accept_poor = false;  // false: a scan the quality gate refuses stops the whole with its line
  bool use_cache = true;
  RegisterOptions registration;  // landmarks ignored; threads set to 1
};

struct RegisteredScans {
  std::vector<mesh::Vertices> faces;  // per scan, #V by 3: the template fitted to it, the model's frame, mm
  std::vector<std::filesystem::path> cache;  // per scan, its cached face
  int registered = 0, from_cache = 0;
  std::vector<std::string> warnings;  // "SCAN: ..." (poor registrations accepted, reversed normals, seams)
};

// The cache file of one scan: SCAN_STEM.registered-KEY.ply beside it, KEY (16 hex digits) a hash of the scan
// file's bytes, model_key and the version of the registration; a face read from it is bit for bit the face
// the registration gave (coordinates are rounded to float before they are used or written).
std::filesystem::path registration_cache_path(const std::filesystem::path& scan, std::uint64_t model_key);

// model_key: a hash of the model file (hash_file), so that another model registers again. Each scan's
// registration is register_scan's, posed back into the model's frame. Throws naming the scan for a scan that
// cannot be read or registered, or that the gate refuses (unless accept_poor).
RegisteredScans register_scans(const model::MorphableModel& model, std::uint64_t model_key,
                               const std::vector<std::filesystem::path>& scans,
                               const RegisterScansOptions& options = {}, const Reporter& reporter = {});

}  // namespace partface::registration
