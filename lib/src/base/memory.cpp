#include "partface/base/memory.hpp"

#include <sys/resource.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <cstdio>
#include <fstream>
#include <sstream>

namespace partface {
namespace {

// A "Key:   123 kB" line of a /proc file, in bytes (0 when absent).
std::uint64_t proc_kb(const char* file, const std::string& key) {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, key.size(), key) != 0 || line.size() <= key.size() || line[key.size()] != ':')
      continue;
    std::istringstream s(line.substr(key.size() + 1));
    std::uint64_t kb = 0;
    s >> kb;
    return kb * 1024;
  }
  return 0;
}

}  // namespace

MemoryRoom memory_room() {
  MemoryRoom room;
  rlimit lim{};
  if (::getrlimit(RLIMIT_AS, &lim) == 0 && lim.rlim_cur != RLIM_INFINITY) {
    const std::uint64_t mapped = proc_kb("/proc/self/status", "VmSize");
    const std::uint64_t limit = lim.rlim_cur;
    room.bytes = limit > mapped ? limit - mapped : 0;
    room.limited_by = "the address-space limit (ulimit -v)";
  }
  if (const std::uint64_t available = proc_kb("/proc/meminfo", "MemAvailable");
      available > 0 && available < room.bytes) {
    room.bytes = available;
    room.limited_by = "available memory";
  }
  return room;
}

std::string format_bytes(std::uint64_t bytes) {
  char b[32];
  const double gb = static_cast<double>(bytes) / 1e9;
  if (gb >= 1.0)
    std::snprintf(b, sizeof b, "%.2f GB", gb);
  else
    std::snprintf(b, sizeof b, "%.0f MB", static_cast<double>(bytes) / 1e6);
  return b;
}

void release_free_memory() {
#if defined(__GLIBC__)
  ::malloc_trim(0);
#endif
}

}  // namespace partface
