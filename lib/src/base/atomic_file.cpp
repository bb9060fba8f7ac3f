#include "partface/base/atomic_file.hpp"

#include <unistd.h>

#include <signal.h>

#include <atomic>
#include <cerrno>
#include <fstream>
#include <sstream>

#include "partface/base/error.hpp"

namespace fs = std::filesystem;

namespace partface {

namespace {

// A killed process whose parent has not reaped it yet (a zombie: `timeout -s KILL` kills itself too, and the
// orphan waits for init) writes nothing more: it counts as gone.
bool process_alive_impl(long pid) {
  if (pid <= 0) return false;
  if (pid == static_cast<long>(::getpid())) return true;
  if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno != EPERM) return false;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const std::size_t close = line.rfind(')');  // "PID (COMM) STATE ...", COMM may hold spaces
  return close == std::string::npos || close + 2 >= line.size() ||
         (line[close + 2] != 'Z' && line[close + 2] != 'X');
}

// "123" or "123_4" -> 123; anything else -> nullopt.
std::optional<long> pid_of(const std::string& s) {
  const std::size_t us = s.find('_');
  const std::string a = s.substr(0, us), b = us == std::string::npos ? "1" : s.substr(us + 1);
  const auto digits = [](const std::string& t) {
    return !t.empty() && t.size() < 12 && t.find_first_not_of("0123456789") == std::string::npos;
  };
  if (!digits(a) || !digits(b)) return std::nullopt;
  return std::stol(a);
}

bool starts_with(const std::string& s, const std::string& p) {
  return s.rfind(p, 0) == 0;
}
bool ends_with(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

}  // namespace

bool process_running(long pid) {
  return process_alive_impl(pid);
}

std::optional<long> temporary_owner(const std::string& name, const std::string& prefix,
                                    const std::string& suffix) {
  if (name.size() <= prefix.size() + suffix.size() || !starts_with(name, prefix) || !ends_with(name, suffix))
    return std::nullopt;
  return pid_of(name.substr(prefix.size(), name.size() - prefix.size() - suffix.size()));
}

void remove_stale_temporaries(const fs::path& target) {
  const fs::path dir = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const std::string prefix = "." + target.stem().string() + ".tmp", ext = target.extension().string();
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const auto pid = temporary_owner(name, prefix, ext);
    if (pid && !process_running(*pid) && it->is_regular_file()) {
      std::error_code rm;
      fs::remove(it->path(), rm);
    }
  }
}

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

}  // namespace partface
