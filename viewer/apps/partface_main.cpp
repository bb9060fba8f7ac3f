// partface: the command-line front end (subcommands in cmd_*.cpp).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <new>
#include <optional>
#include <string>
#if defined(__GLIBC__)
#include <malloc.h>
#include <unistd.h>
#endif

#include "commands.hpp"
#include "partface/base/error.hpp"
#include "partface/base/memory.hpp"
#include "partface/base/version.hpp"

// Sanitizer builds allocate through the sanitizer, not glibc (GCC says so with __SANITIZE_*, clang with
// __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define PARTFACE_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
#define PARTFACE_SANITIZED 1
#endif
#endif

namespace {

#if defined(__GLIBC__) && !defined(PARTFACE_SANITIZED)
// The experiments stream bases and fields of tens of MB: on 4 kB pages each pass misses the TLB and the
// first touch of the report's 1.5 GB faults 600k times. glibc backs its heaps with transparent huge pages
// when its tunable glibc.malloc.hugetlb is 1, read only at start: the heavy commands start again once
// with it set (about 0.1 s; app::huge_page_restart decides). The second start puts GLIBC_TUNABLES back as
// it was, for the processes it starts.
void put_tunables_back(const std::optional<std::string>& tunables) {
  if (tunables)
    setenv("GLIBC_TUNABLES", tunables->c_str(), 1);
  else
    unsetenv("GLIBC_TUNABLES");
  unsetenv(partface::app::kHugePageMarker);
}

void start_again_with_huge_pages(int argc, char** argv) {
  if (const char* marker = std::getenv(partface::app::kHugePageMarker)) {
    put_tunables_back(partface::app::tunables_before_restart(marker));
    return;
  }
  if (argc < 2) return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  std::string thp;
  std::getline(std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled"), thp);
  const auto restart = partface::app::huge_page_restart(argv[1], tunables, thp);
  if (!restart) return;
  // The program's own path (not /proc/self/exe, which would name the process "exe").
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return;
  self[n] = '\0';
  if (setenv(partface::app::kHugePageMarker, restart->marker.c_str(), 1) == 0 &&
      setenv("GLIBC_TUNABLES", restart->tunables.c_str(), 1) == 0)
    execv(self, argv);
  // Could not start again: go on as we are, with the environment as it was.
  put_tunables_back(partface::app::tunables_before_restart(restart->marker));
}
#else
void start_again_with_huge_pages(int, char**) {}
#endif

}  // namespace

int main(int argc, char** argv) {
  start_again_with_huge_pages(argc, argv);
#if defined(__GLIBC__)
  // The experiments allocate and free many faces (#V by 3, a few hundred kB each) on several threads; by
  // default glibc hands freed blocks back to the kernel (mmap above a threshold, trimmed heaps) and faults
  // their pages in again at the next allocation: 5-7% of the report's time. Keep freed memory in the
  // process instead (the report's peak memory rises by about a tenth). A refused value keeps glibc's own.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
  CLI::App app{"PartFace: part-based 3D face morphable models with anthropometric local control"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "partface " + partface::version());
  partface::app::add_data_commands(app);
  partface::app::add_annotate_commands(app);
  partface::app::add_build_commands(app);
  partface::app::add_model_commands(app);
  partface::app::add_edit_commands(app);
  partface::app::add_register_commands(app);
  partface::app::add_experiment_commands(app);
  partface::app::add_figure_commands(app);
  partface::app::add_report_commands(app);
  // An unknown command word is named (CLI11 would only say that a subcommand is required).
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    for (const auto* sub : app.get_subcommands({})) known |= sub->check_name(argv[1]);
    if (!known) {
      std::cerr << "partface: unknown command '" << argv[1] << "' (partface --help lists them)\n";
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const partface::Error& e) {
    std::cerr << "partface: error: " << e.what() << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    // Outputs are staged or written atomically: nothing half-written stays behind.
    const auto room = partface::memory_room();
    std::cerr << "partface: error: out of memory: the data need more than this process may take ("
              << (room.limited_by.empty() ? std::string("no limit known")
                                          : room.limited_by + " leaves " + partface::format_bytes(room.bytes))
              << ")\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "partface: internal error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
