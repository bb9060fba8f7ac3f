#pragma once
// A small seeded generator (splitmix64) whose stream is the same on every platform and standard library,
// so the same seed gives the same tables everywhere.
#include <cstdint>

namespace partface {

class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  // Uniform in (0, 1], 53 random bits.
  double uniform01() { return (static_cast<double>(next() >> 11) + 1.0) * (1.0 / 9007199254740992.0); }

 private:
  std::uint64_t state_;
};

}  // namespace partface
