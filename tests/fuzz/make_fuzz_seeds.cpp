// Writes the fuzzers' seed corpora into DIR/<target>/: valid files of each format (and a few near misses),
// made from a small synthetic grid, so no data set is needed and nothing binary is versioned.
//   make_fuzz_seeds DIR
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fuzz_support.hpp"
#include "partface/base/atomic_file.hpp"
#include "partface/base/error.hpp"
#include "partface/base/random.hpp"
#include "partface/build/build.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/model/model_file.hpp"
#include "partface/parts/mask.hpp"

namespace fs = std::filesystem;
using namespace partface;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fuzz_seeds DIR\n");
    return 2;
  }
  try {
    const fs::path dir(argv[1]);
    for (const char* t : {"manifest", "mask", "landmarks", "model_file"}) fs::create_directories(dir / t);
    partface::write_text_atomically(
        dir / "manifest/good.csv",
        "# partface-manifest 1\n# unit: mm\nfile,cohort,split\na.obj,f,train\nb.obj,f,train\n"
        "c.obj,f,validation\n");
    partface::write_text_atomically(
        dir / "manifest/quoted.csv",
        "# partface-manifest 1\n# unit: cm\nfile,cohort,split\n\"a b.ply\",m,train\n");
    partface::write_text_atomically(dir / "manifest/bad_version.csv",
                                    "# partface-manifest 7\nfile,cohort,split\n");

    const mesh::Mesh& grid = fuzz::fuzz_grid();
    // Parts as blocks: eyes two squares, nose the middle, mouth below it, ears the side columns, mask the
    // rest.
    std::vector<int> labels(static_cast<std::size_t>(grid.num_vertices()),
                            static_cast<int>(parts::Part::mask));
    for (int v = 0; v < grid.num_vertices(); ++v) {
      const double x = grid.V(v, 0), y = grid.V(v, 1);
      if (x <= 0.5 || x >= 11.5)
        labels[static_cast<std::size_t>(v)] = static_cast<int>(parts::Part::ears);
      else if (y >= 7 && y <= 8 && ((x >= 3 && x <= 4) || (x >= 8 && x <= 9)))
        labels[static_cast<std::size_t>(v)] = static_cast<int>(parts::Part::eyes);
      else if (y >= 4 && y <= 5 && x >= 6 && x <= 6)
        labels[static_cast<std::size_t>(v)] = static_cast<int>(parts::Part::nose);
      else if (y >= 1 && y <= 1 && x >= 5 && x <= 7)
        labels[static_cast<std::size_t>(v)] = static_cast<int>(parts::Part::mouth);
    }
    const auto mask = parts::make_mask(labels, grid.F, "fuzz seed: blocks on a 12 x 10 grid");
    parts::write_mask(dir / "mask/grid.json", mask);

    measure::Landmarks lm;
    lm.vertex_count = grid.num_vertices();
    int k = 0;
    for (const auto& name : measure::landmark_names())
      lm.items.push_back({name, {(k++ * 37) % grid.num_vertices()}, "fuzz seed"});
    measure::write_landmarks(dir / "landmarks/grid.json", lm);

    // A model of the grid: random faces, every eigenvector, no measurements.
    SplitMix64 rng(1);
    model::CohortFaces faces;
    faces.cohort = "fuzz";
    for (int i = 0; i < 8; ++i) {
      mesh::Vertices V = grid.V;
      for (Eigen::Index j = 0; j < V.size(); ++j) V.data()[j] += 0.05 * (rng.uniform01() - 0.5);
      (i < 6 ? faces.train : faces.validation).push_back(V);
    }
    build::BuildOptions opt;
    opt.run_selection = false;
    const auto built = build::build_part_model(faces, grid.F, mask, opt);
    model::save_part_model(dir / "model_file/grid.h5", built.file);
    std::printf("seeds written to %s\n", dir.string().c_str());
  } catch (const Error& e) {
    std::fprintf(stderr, "make_fuzz_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
