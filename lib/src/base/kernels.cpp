#include "partface/base/kernels.hpp"

#include <algorithm>
#include <string>
#include <type_traits>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "partface/base/error.hpp"
#include "partface/base/parallel.hpp"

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
// AVX2 without FMA: x += w * c as a multiply, then an add (the loop's operations, so the bits are the same).
template <typename T>
struct Avx2Vector;
template <>
struct Avx2Vector<float> {
  using type = __m256;
};
template <>
struct Avx2Vector<double> {
  using type = __m256d;
};

template <typename Scalar>
struct Avx2 {
  using T = Scalar;
  using V = typename Avx2Vector<T>::type;
  static constexpr bool kFloat = std::is_same_v<T, float>;
  static constexpr int kLanes = 32 / static_cast<int>(sizeof(T));
  __attribute__((target("avx2"))) static V load(const T* p) {
    if constexpr (kFloat)
      return _mm256_loadu_ps(p);
    else
      return _mm256_loadu_pd(p);
  }
  __attribute__((target("avx2"))) static void store(T* p, V v) {
    if constexpr (kFloat)
      _mm256_storeu_ps(p, v);
    else
      _mm256_storeu_pd(p, v);
  }
  __attribute__((target("avx2"))) static V broadcast(T x) {
    if constexpr (kFloat)
      return _mm256_set1_ps(x);
    else
      return _mm256_set1_pd(x);
  }
  __attribute__((target("avx2"))) static V add_product(V x, V w, V c) {
    if constexpr (kFloat)
      return _mm256_add_ps(x, _mm256_mul_ps(w, c));
    else
      return _mm256_add_pd(x, _mm256_mul_pd(w, c));
  }
};

// Outputs j < J (J <= 4) at rows [r, r + 2 lanes) held in registers while every column streams by: each
// column is loaded once for the J outputs, and a column's next rows are prefetched (the columns are many
// streams, more than the hardware prefetcher follows). Each entry still sums its terms in column order.
template <class S, int J>
__attribute__((target("avx2"))) inline void weighted_tile(typename S::T* const* x, std::ptrdiff_t r,
                                                          const typename S::T* const* cols,
                                                          const typename S::T* w, std::size_t count) {
  using V = typename S::V;
  constexpr int L = S::kLanes;
  constexpr int kPrefetchBytes = 256;
  V acc[J][2];
  for (int j = 0; j < J; ++j) {
    acc[j][0] = S::load(x[j] + r);
    acc[j][1] = S::load(x[j] + r + L);
  }
  for (std::size_t k = 0; k < count; ++k) {
    const V c0 = S::load(cols[k] + r), c1 = S::load(cols[k] + r + L);
    _mm_prefetch(reinterpret_cast<const char*>(cols[k] + r) + kPrefetchBytes, _MM_HINT_T0);
    for (int j = 0; j < J; ++j) {
      const auto wk = w[static_cast<std::size_t>(j) * count + k];
      if (wk == 0) continue;
      const V b = S::broadcast(wk);
      acc[j][0] = S::add_product(acc[j][0], b, c0);
      acc[j][1] = S::add_product(acc[j][1], b, c1);
    }
  }
  for (int j = 0; j < J; ++j) {
    S::store(x[j] + r, acc[j][0]);
    S::store(x[j] + r + L, acc[j][1]);
  }
}

template <class S>
__attribute__((target("avx2"))) void weighted_columns_avx2(typename S::T* const* x, std::size_t m,
                                                           std::ptrdiff_t n, const typename S::T* const* cols,
                                                           const typename S::T* w, std::size_t count) {
  using T = typename S::T;
  constexpr std::ptrdiff_t kRows = 2 * S::kLanes;
  std::ptrdiff_t r = 0;
  for (; r + kRows <= n; r += kRows) {
    std::size_t j = 0;
    for (; j + 4 <= m; j += 4) weighted_tile<S, 4>(x + j, r, cols, w + j * count, count);
    switch (m - j) {
      case 3:
        weighted_tile<S, 3>(x + j, r, cols, w + j * count, count);
        break;
      case 2:
        weighted_tile<S, 2>(x + j, r, cols, w + j * count, count);
        break;
      case 1:
        weighted_tile<S, 1>(x + j, r, cols, w + j * count, count);
        break;
      default:
        break;
    }
  }
  if (r == n) return;
  std::vector<T*> xb(m);
  std::vector<const T*> cb(count);
  for (std::size_t j = 0; j < m; ++j) xb[j] = x[j] + r;
  for (std::size_t k = 0; k < count; ++k) cb[k] = cols[k] + r;
  weighted_columns_loop(xb.data(), m, n - r, cb.data(), w, count);
}

#endif

// The portable path takes the rows in blocks, so that the outputs' block stays in cache while the columns
// stream by (an entry's sum is the same in any block); the AVX2 path keeps its outputs in registers.
template <typename T>
void weighted_columns(T* const* x, std::size_t m, std::ptrdiff_t n, const T* const* cols, const T* w,
                      std::size_t count, Isa isa) {
  if (!cpu_runs(isa)) throw Error("add_weighted_columns: this CPU cannot run the requested kernel");
  if (isa == Isa::best) isa = best_isa();
#if defined(__x86_64__)
  if (isa == Isa::avx2) {
    weighted_columns_avx2<Avx2<T>>(x, m, n, cols, w, count);
    return;
  }
#endif
  const std::ptrdiff_t block =
      std::max<std::ptrdiff_t>(64, (std::ptrdiff_t(48) << 10) / std::ptrdiff_t(sizeof(T) * (m + 1)));
  std::vector<T*> xb(m);
  std::vector<const T*> cb(count);
  for (std::ptrdiff_t r0 = 0; r0 < n; r0 += block) {
    const std::ptrdiff_t len = std::min(block, n - r0);
    for (std::size_t j = 0; j < m; ++j) xb[j] = x[j] + r0;
    for (std::size_t k = 0; k < count; ++k) cb[k] = cols[k] + r0;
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

Eigen::VectorXd weighted_column_sum(const Eigen::MatrixXd& A, const Eigen::VectorXd& x) {
  if (x.size() != A.cols())
    throw Error("weighted_column_sum: " + std::to_string(A.cols()) + " columns, " + std::to_string(x.size()) +
                " weights");
  Eigen::VectorXd y = Eigen::VectorXd::Zero(A.rows());
  std::vector<const double*> cols(static_cast<std::size_t>(A.cols()));
  for (Eigen::Index j = 0; j < A.cols(); ++j) cols[static_cast<std::size_t>(j)] = A.col(j).data();
  double* out = y.data();
  add_weighted_columns(&out, 1, A.rows(), cols.data(), x.data(), cols.size());
  return y;
}

Eigen::MatrixXd weighted_column_sums(const Eigen::MatrixXd& A, const Eigen::MatrixXd& X, int threads) {
  if (X.rows() != A.cols())
    throw Error("weighted_column_sums: " + std::to_string(A.cols()) + " columns, " +
                std::to_string(X.rows()) + " weights per output");
  const Eigen::Index n = A.rows();
  const auto m = static_cast<std::size_t>(X.cols()), k = static_cast<std::size_t>(A.cols());
  Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, X.cols());
  if (m == 0 || n == 0) return Y;
  const int blocks = static_cast<int>(std::max<Eigen::Index>(1, std::min<Eigen::Index>(threads, n / 64)));
  parallel_for(blocks, blocks, [&](int b) {
    const Eigen::Index lo = n * b / blocks, hi = n * (b + 1) / blocks;
    std::vector<double*> y(m);
    std::vector<const double*> cols(k);
    for (std::size_t j = 0; j < m; ++j) y[j] = Y.col(static_cast<Eigen::Index>(j)).data() + lo;
    for (std::size_t j = 0; j < k; ++j) cols[j] = A.col(static_cast<Eigen::Index>(j)).data() + lo;
    // X's column j is output j's k weights, contiguous: the kernel's w[j * count + k] layout.
    add_weighted_columns(y.data(), m, hi - lo, cols.data(), X.data(), k);
  });
  return Y;
}

}  // namespace partface
