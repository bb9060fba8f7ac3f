#include "partface/core/kernels.hpp"

#include <algorithm>
#include <vector>

#include "partface/core/error.hpp"

namespace partface {
namespace {

// The loop every path compiles: the vectoriser runs it across r, so every x[j][r] sees the same sequence.
template <typename T>
inline void weighted_columns_loop(T* const* x, std::size_t m, std::ptrdiff_t n, const T* const* cols,
                                  const T* w, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k) {
    const T* __restrict col = cols[k];
    for (std::size_t j = 0; j < m; ++j) {
      const T wk = w[j * count + k];
      if (wk == 0) continue;
      T* __restrict out = x[j];
      for (std::ptrdiff_t r = 0; r < n; ++r) out[r] += wk * col[r];
    }
  }
}

#if defined(__x86_64__)
template <typename T>
__attribute__((target("avx2"))) void weighted_columns_avx2(T* const* x, std::size_t m, std::ptrdiff_t n,
                                                           const T* const* cols, const T* w,
                                                           std::size_t count) {
  weighted_columns_loop(x, m, n, cols, w, count);
}
#endif

// Rows in blocks, so that the outputs' block stays in cache while the columns stream by (an entry's sum is
// the same in any block).
template <typename T>
void weighted_columns(T* const* x, std::size_t m, std::ptrdiff_t n, const T* const* cols, const T* w,
                      std::size_t count, Isa isa) {
  if (!cpu_runs(isa)) throw Error("add_weighted_columns: this CPU cannot run the requested kernel");
  if (isa == Isa::best) isa = best_isa();
  const std::ptrdiff_t block =
      std::max<std::ptrdiff_t>(64, (std::ptrdiff_t(48) << 10) / std::ptrdiff_t(sizeof(T) * (m + 1)));
  std::vector<T*> xb(m);
  std::vector<const T*> cb(count);
  for (std::ptrdiff_t r0 = 0; r0 < n; r0 += block) {
    const std::ptrdiff_t len = std::min(block, n - r0);
    for (std::size_t j = 0; j < m; ++j) xb[j] = x[j] + r0;
    for (std::size_t k = 0; k < count; ++k) cb[k] = cols[k] + r0;
#if defined(__x86_64__)
    if (isa == Isa::avx2) {
      weighted_columns_avx2(xb.data(), m, len, cb.data(), w, count);
      continue;
    }
#endif
    weighted_columns_loop(xb.data(), m, len, cb.data(), w, count);
  }
}

}  // namespace

bool cpu_runs(Isa isa) {
#if defined(__x86_64__)
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return isa != Isa::avx2 || avx2;
#else
  return isa == Isa::best || isa == Isa::portable;
#endif
}

Isa best_isa() {
#if defined(__x86_64__)
  return cpu_runs(Isa::avx2) ? Isa::avx2 : Isa::sse2;
#else
  return Isa::portable;
#endif
}

void add_weighted_columns(double* const* x, std::size_t m, std::ptrdiff_t n, const double* const* cols,
                          const double* w, std::size_t count, Isa isa) {
  weighted_columns(x, m, n, cols, w, count, isa);
}

void add_weighted_columns(float* const* x, std::size_t m, std::ptrdiff_t n, const float* const* cols,
                          const float* w, std::size_t count, Isa isa) {
  weighted_columns(x, m, n, cols, w, count, isa);
}

}  // namespace partface
