#include "fuzz_support.hpp"

#include <unistd.h>

#include <fstream>

namespace partface::fuzz {

std::filesystem::path as_file(const std::uint8_t* data, std::size_t size, const char* extension) {
  const auto path =
      std::filesystem::temp_directory_path() / ("partface_fuzz_" + std::to_string(::getpid()) + extension);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

const mesh::Mesh& fuzz_grid() {
  static const mesh::Mesh grid = [] {
    mesh::Mesh m;
    const int nx = 12, ny = 10;
    m.V.resize((nx + 1) * (ny + 1), 3);
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.V.row(j * (nx + 1) + i) << i, j, 0.1 * ((i * 7 + j * 3) % 5);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int a = j * (nx + 1) + i;
        m.F.push_back({a, a + 1, a + nx + 2, a + nx + 1});
      }
    return m;
  }();
  return grid;
}

}  // namespace partface::fuzz
