#pragma once
// Shared by the fuzz targets: the input as a file (the readers take paths, as the commands do), and the
// small synthetic mesh the mask seeds are made for.
#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "partface/mesh/mesh.hpp"

namespace partface::fuzz {

// Writes the bytes to a per-process file and returns its path (overwritten on every call).
std::filesystem::path as_file(const std::uint8_t* data, std::size_t size, const char* extension);

// A 12 x 10 quad grid (143 vertices): the reference the mask fuzzer checks masks against.
const mesh::Mesh& fuzz_grid();

}  // namespace partface::fuzz
