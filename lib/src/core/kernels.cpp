#include "partface/core/kernels.hpp"

#include "partface/core/error.hpp"

namespace partface {
namespace {

// The loop both paths compile: the vectoriser runs it across r, so every x[j][r] sees the same sequence.
inline void add_weighted_columns_loop(double* const* x, std::size_t m, std::ptrdiff_t n,
                                      const double* const* cols, const double* w, std::size_t count) {
  for (std::size_t k = 0; k < count; ++k) {
    const double* __restrict col = cols[k];
    for (std::size_t j = 0; j < m; ++j) {
      const double wk = w[j * count + k];
      if (wk == 0) continue;
      double* __restrict out = x[j];
      for (std::ptrdiff_t r = 0; r < n; ++r) out[r] += wk * col[r];
    }
  }
}

#if defined(__x86_64__)
__attribute__((target("avx2"))) void add_weighted_columns_avx2(double* const* x, std::size_t m,
                                                               std::ptrdiff_t n, const double* const* cols,
                                                               const double* w, std::size_t count) {
  add_weighted_columns_loop(x, m, n, cols, w, count);
}
#endif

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
  if (!cpu_runs(isa)) throw Error("add_weighted_columns: this CPU cannot run the requested kernel");
  if (isa == Isa::best) isa = best_isa();
#if defined(__x86_64__)
  if (isa == Isa::avx2) return add_weighted_columns_avx2(x, m, n, cols, w, count);
#endif
  add_weighted_columns_loop(x, m, n, cols, w, count);
}

}  // namespace partface
