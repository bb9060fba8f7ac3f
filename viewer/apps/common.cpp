// Helpers shared by the partface and partface-view front ends.
#include <unistd.h>

#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "partface/base/error.hpp"
#include "partface/data/ict.hpp"
#include "partface/io/units.hpp"
#include "partface/mesh/io.hpp"
#include "partface/model/morphable_model.hpp"

namespace fs = std::filesystem;

namespace partface::app {

fs::path project_file(const std::string& relative) {
  std::error_code ec;
  if (fs::exists(relative, ec)) return relative;
  const fs::path in_source = fs::path(PARTFACE_SOURCE_DIR) / relative;
  if (fs::exists(in_source, ec)) return in_source;
  // An installed partface: BIN/../share/partface/scans/...
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "partface" / relative;
    if (fs::exists(installed, ec)) return installed;
  }
  return relative;  // let the reader report it missing
}

fs::path find_ict(const std::string& flag) {
  return data::locate_ict(flag.empty() ? std::nullopt : std::optional<fs::path>(flag),
                          {"../shared/ict-facekit", fs::path(PARTFACE_SOURCE_DIR) / "../shared/ict-facekit"});
}

registration::RegisterResult register_or_refuse(const model::MorphableModel& built, const mesh::Mesh& scan,
                                                const std::string& file,
                                                const registration::RegisterOptions& o, bool accept_poor,
                                                const std::string& accept_does, const Reporter& reporter) {
  const measure::Landmarks* landmarks =
      built.anthropometry.landmarks.items.empty() ? nullptr : &built.anthropometry.landmarks;
  registration::RegisterResult r;
  try {
    r = registration::register_scan(built.model, landmarks, scan, o, reporter);
  } catch (const Error& e) {
    throw file_error(file, e.what());
  }
  // A refused registration is one line (which test, by how much); the readout is for what is written.
  if (!r.refusal.empty() && !accept_poor)
    throw file_error(
        file, "registration refused: " + r.refusal + "; nothing written (--accept-poor " + accept_does + ")");
  for (const auto& w : r.warnings)
    std::fprintf(stderr, "partface: warning: %s: %s\n", file.c_str(), w.c_str());
  return r;
}

mesh::Mesh read_mesh_mm(const fs::path& file, const std::string& unit, double* scale_out) {
  mesh::Mesh m = mesh::read_mesh(file);
  double scale = 1.0;
  if (unit == "mm")
    scale = 1.0;
  else if (unit == "cm")
    scale = 10.0;
  else if (unit == "m")
    scale = 1000.0;
  else if (unit == "auto") {
    // A head (or a face) is 100-800 mm across its bounding box: the unit that puts the box in that range.
    scale = io::detect_head_unit(m.V, file.string());
    if (scale != 1.0) {
      const double diag = (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm();
      std::fprintf(stderr, "%s: bounding box %.4g units across: a head in %s (%.0f mm; --unit to override)\n",
                   file.string().c_str(), diag, io::unit_name(scale), diag * scale);
    }
  } else {
    throw Error("unknown unit '" + unit + "' (use mm, cm, m or auto)");
  }
  m.V *= scale;
  if (scale_out) *scale_out = scale;
  return m;
}

std::pair<int, int> parse_size(const std::string& text) {
  int w = 0, h = 0;
  char x = 0;
  if (std::sscanf(text.c_str(), "%d%c%d", &w, &x, &h) != 3 || (x != 'x' && x != 'X') || w <= 0 || h <= 0)
    throw Error("size '" + text + "': use WIDTHxHEIGHT, e.g. 1800x640");
  return {w, h};
}

viewer::ColorRange parse_range(const std::string& text) {
  viewer::ColorRange r;
  char comma = 0;
  if (std::sscanf(text.c_str(), "%lf%c%lf", &r.min, &comma, &r.max) != 3 || comma != ',' || !(r.max > r.min))
    throw Error("range '" + text + "': use MIN,MAX with MAX > MIN, e.g. 0,8.5");
  r.locked = true;
  return r;
}

void add_dge_option(CLI::App& command, model::ErrorWeighting& dge) {
  command
      .add_option_function<std::string>(
          "--dge", [&dge](const std::string& s) { dge = model::parse_error_weighting(s); },
          "D_GE's vertex weights: area (the template's vertex areas: the same model whatever the meshing) or "
          "vertex (the paper's per-vertex means)")
      ->check(CLI::IsMember({"area", "vertex"}))
      ->default_str("area");
}

Reporter terminal_reporter(bool quiet) {
  Reporter r;
  if (quiet) return r;
  const bool tty = ::isatty(::fileno(stderr)) != 0;
  auto last = std::make_shared<int>(-1);  // the last percentage drawn of the current stage
  r.progress = [tty, last](const std::string& stage, std::size_t done, std::size_t total) {
    const bool final_line = done >= total;
    if (total == 0) {
      std::fprintf(stderr, "[%s] done (%zu)\n", stage.c_str(), done);
      return;
    }
    const int percent = static_cast<int>(100.0 * static_cast<double>(done) / static_cast<double>(total));
    if (done == 0) *last = -1;
    // On a pipe, a line every 10% so that logs stay short.
    if (!tty && !final_line && *last >= 0 && percent / 10 == *last / 10) return;
    *last = final_line ? -1 : percent;
    if (tty) {
      constexpr int kWidth = 30;
      const int filled = percent * kWidth / 100;
      std::fprintf(stderr, "\r[%s] %3d%% |%.*s%*s| %zu/%zu%s", stage.c_str(), percent, filled,
                   "##############################", kWidth - filled, "", done, total,
                   final_line ? "\n" : "");
    } else {
      std::fprintf(stderr, "[%s] %3d%% (%zu/%zu)\n", stage.c_str(), percent, done, total);
    }
    std::fflush(stderr);
  };
  r.note = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  return r;
}

std::optional<HugePageRestart> huge_page_restart(const std::string& command, const char* tunables,
                                                 const std::string& thp_mode) {
  if (command != "build" && command != "edit" && command != "experiment" && command != "figure" &&
      command != "report")
    return {};
  if (tunables && std::string(tunables).find("glibc.malloc.hugetlb") != std::string::npos) return {};
  if (thp_mode.empty() || thp_mode.find("[never]") != std::string::npos) return {};
  const std::string old = tunables ? tunables : "";
  return HugePageRestart{(old.empty() ? "" : old + ":") + "glibc.malloc.hugetlb=1",
                         tunables ? "+" + old : std::string("-")};
}

std::optional<std::string> tunables_before_restart(const std::string& marker) {
  if (!marker.empty() && marker[0] == '+') return marker.substr(1);
  return {};
}

}  // namespace partface::app
