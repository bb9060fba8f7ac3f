#pragma once
// A 64-bit content hash (FNV-1a) for cache keys: the same bytes give the same key on every machine.
#include <cstdint>
#include <filesystem>
#include <string_view>

namespace partface {

inline constexpr std::uint64_t kHashSeed = 14695981039346656037ULL;

std::uint64_t hash_bytes(std::string_view bytes, std::uint64_t seed = kHashSeed);

// The hash of a file's bytes; throws "FILE: cannot be read".
std::uint64_t hash_file(const std::filesystem::path& file, std::uint64_t seed = kHashSeed);

}  // namespace partface
