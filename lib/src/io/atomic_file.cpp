#include "partface/io/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>

#include "partface/core/error.hpp"
#include "partface/io/staged_outputs.hpp"

namespace fs = std::filesystem;

namespace partface::io {

fs::path temporary_sibling(const fs::path& target) {
  static std::atomic<unsigned> counter{0};
  const std::string stem = target.stem().string();
  const std::string name = "." + stem + ".tmp" + std::to_string(::getpid()) + "_" +
                           std::to_string(counter++) + target.extension().string();
  return target.parent_path() / name;
}

void write_atomically(const fs::path& target, const std::function<void(const fs::path&)>& write) {
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  std::error_code ec;
  // One rule for every command: a missing output folder is created.
  if (!fs::is_directory(dir, ec)) {
    fs::create_directories(dir, ec);
    if (!fs::is_directory(dir, ec))
      throw file_error(target.string(), "cannot write: folder '" + dir.string() + "' cannot be created (" +
                                            (ec ? ec.message() : std::string("not a folder")) + ")");
  }
  if (::access(dir.c_str(), W_OK) != 0) {
    throw file_error(target.string(), "cannot write: folder '" + dir.string() + "' is not writable");
  }
  remove_stale_temporaries(target);  // of an earlier, killed run writing the same file
  const fs::path tmp = temporary_sibling(target);
  try {
    write(tmp);
    fs::rename(tmp, target);
  } catch (const fs::filesystem_error& e) {
    fs::remove(tmp, ec);
    throw file_error(target.string(), std::string("cannot write: ") + e.code().message());
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

void write_text_atomically(const fs::path& target, const std::string& text) {
  write_atomically(target, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw file_error(target.string(), "cannot open for writing");
    out << text;
    out.close();
    if (!out) throw file_error(target.string(), "write failed (disk full?)");
  });
}

std::string read_text(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw file_error(file.string(), "file not found");
  if (fs::is_directory(file, ec)) throw file_error(file.string(), "is a folder, not a file");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw file_error(file.string(), "cannot be read");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

namespace {

// Same file: both exist and are one inode (links included), or, when one is missing, the same absolute path
// once links in the existing part are resolved.
bool same_file(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(fs::absolute(a), ec) == fs::weakly_canonical(fs::absolute(b), ec);
}

}  // namespace

void refuse_overwriting_inputs(const NamedPaths& inputs, const NamedPaths& outputs) {
  for (std::size_t o = 0; o < outputs.size(); ++o) {
    const auto& [out_role, out] = outputs[o];
    if (out.empty()) continue;
    for (const auto& [in_role, in] : inputs) {
      if (!in.empty() && same_file(out, in))
        throw file_error(out.string(), "the output (" + out_role + ") is the input " + in.string() + " (" +
                                           in_role + "); refusing to write over an input");
    }
    for (std::size_t p = 0; p < o; ++p) {
      if (!outputs[p].second.empty() && same_file(out, outputs[p].second))
        throw file_error(out.string(), "given as two outputs (" + outputs[p].first + " and " + out_role +
                                           "); name two files");
    }
  }
}

void ensure_writable_dir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw file_error(dir.string(), "cannot create output folder (" + ec.message() + ")");
  }
  if (::access(dir.c_str(), W_OK) != 0) throw file_error(dir.string(), "output folder is not writable");
}

}  // namespace partface::io
