// partface: the command-line front end (subcommands in cmd_*.cpp).
#include <cstdio>
#include <iostream>

#include "commands.hpp"
#include "partface/core/error.hpp"
#include "partface/mesh/io.hpp"

namespace fs = std::filesystem;

namespace partface::app {

fs::path project_file(const std::string& relative) {
  std::error_code ec;
  if (fs::exists(relative, ec)) return relative;
  const fs::path in_source = fs::path(PARTFACE_SOURCE_DIR) / relative;
  if (fs::exists(in_source, ec)) return in_source;
  return relative;  // let the reader report it missing
}

mesh::Mesh read_mesh_mm(const fs::path& file, const std::string& unit) {
  mesh::Mesh m = mesh::read_mesh(file);
  double scale = 1.0;
  if (unit == "mm")
    scale = 1.0;
  else if (unit == "cm")
    scale = 10.0;
  else if (unit == "m")
    scale = 1000.0;
  else if (unit == "auto") {
    const double diag = (m.V.colwise().maxCoeff() - m.V.colwise().minCoeff()).norm();
    if (diag < 100.0) {
      scale = 10.0;
      std::fprintf(stderr,
                   "%s: bounding box %.1f units across, reading it as centimetres (--unit to override)\n",
                   file.string().c_str(), diag);
    }
  } else {
    throw Error("unknown unit '" + unit + "' (use mm, cm, m or auto)");
  }
  m.V *= scale;
  return m;
}

}  // namespace partface::app

int main(int argc, char** argv) {
  CLI::App app{"PartFace: part-based 3D face morphable models with anthropometric local control"};
  app.require_subcommand(1);
  partface::app::add_data_commands(app);
  partface::app::add_annotate_commands(app);
  partface::app::add_model_commands(app);
  partface::app::add_edit_commands(app);
  partface::app::add_experiment_commands(app);
  partface::app::add_figure_commands(app);
  partface::app::add_report_commands(app);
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
