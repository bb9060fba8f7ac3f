#pragma once
// A small seeded generator (splitmix64) whose stream is the same on every platform and standard library,
// so the same seed gives the same tables everywhere.
#include <cmath>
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

// Standard normal deviates by Box-Muller from two uniforms of `rng`: the cosine, then the sine of the
// same pair (the stream sample_identity_weights has always drawn).
class NormalDeviates {
 public:
  explicit NormalDeviates(SplitMix64& rng) : rng_(rng) {}
  double operator()() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = rng_.uniform01(), u2 = rng_.uniform01();
    const double r = std::sqrt(-2.0 * std::log(u1)), a = 2.0 * 3.14159265358979323846 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  SplitMix64& rng_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace partface
