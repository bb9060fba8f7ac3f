#include "partface/base/hash.hpp"

#include <fstream>
#include <vector>

#include "partface/base/error.hpp"

namespace partface {

std::uint64_t hash_bytes(std::string_view bytes, std::uint64_t h) {
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return h;
}

std::uint64_t hash_file(const std::filesystem::path& file, std::uint64_t h) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw file_error(file.string(), "cannot be read");
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    h = hash_bytes(std::string_view(buffer.data(), static_cast<std::size_t>(in.gcount())), h);
  }
  if (in.bad()) throw file_error(file.string(), "cannot be read");
  return h;
}

}  // namespace partface
