// partface: the command-line front end (subcommands in cmd_*.cpp).
#include <cstdio>
#include <iostream>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "commands.hpp"
#include "partface/core/error.hpp"
#include "partface/core/version.hpp"

int main(int argc, char** argv) {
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
  partface::app::add_model_commands(app);
  partface::app::add_edit_commands(app);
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
  } catch (const std::exception& e) {
    std::cerr << "partface: internal error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
