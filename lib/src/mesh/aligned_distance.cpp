#include "partface/mesh/aligned_distance.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "partface/base/error.hpp"

namespace partface::mesh {
namespace {

double vertex_distance(const DistanceTerms& d, Eigen::Index v) {
  double p0 = d.x[0][v], p1 = d.x[1][v], p2 = d.x[2][v];
  if (d.g[0]) {
    p0 = p0 + d.u * d.g[0][v];
    p1 = p1 + d.u * d.g[1][v];
    p2 = p2 + d.u * d.g[2][v];
  }
  const double r0 = d.R[0] * p0 + d.R[1] * p1 + d.R[2] * p2 - (d.t[0] + d.q[0][v]);
  const double r1 = d.R[3] * p0 + d.R[4] * p1 + d.R[5] * p2 - (d.t[1] + d.q[1][v]);
  const double r2 = d.R[6] * p0 + d.R[7] * p1 + d.R[8] * p2 - (d.t[2] + d.q[2][v]);
  const double dist = std::sqrt(r0 * r0 + r1 * r1 + r2 * r2);
  return d.w ? d.w[v] * dist : dist;
}

// Both paths compute the same sum the same way, so the result does not depend on the CPU: four lanes,
// lane j summing vertices 4i + j in order with vertex_distance's operations (IEEE, correctly rounded, no
// fused multiply-add: the build enables no FMA; a weight multiplies the root), then (l0 + l1) + (l2 + l3),
// then the last c mod 4 vertices in order. The AVX2 kernel runs the four lanes in one register, the portable
// loop one at a time.
double distance_sum_tail(const DistanceTerms& d, const double lanes[4]) {
  double s = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
  for (Eigen::Index v = d.c / 4 * 4; v < d.c; ++v) s += vertex_distance(d, v);
  return s;
}

#if defined(__x86_64__)
// Lane j of acc gains vertices v = lo + 4i + j < hi (lo, hi multiples of 4).
__attribute__((target("avx2"))) __m256d accumulate_avx2(const DistanceTerms& d, Eigen::Index lo,
                                                        Eigen::Index hi, __m256d acc) {
  __m256d R[9], t[3];
  for (int k = 0; k < 9; ++k) R[k] = _mm256_set1_pd(d.R[k]);
  for (int k = 0; k < 3; ++k) t[k] = _mm256_set1_pd(d.t[k]);
  const __m256d u = _mm256_set1_pd(d.u);
  for (Eigen::Index v = lo; v < hi; v += 4) {
    __m256d p0 = _mm256_loadu_pd(d.x[0] + v), p1 = _mm256_loadu_pd(d.x[1] + v),
            p2 = _mm256_loadu_pd(d.x[2] + v);
    if (d.g[0]) {
      p0 = _mm256_add_pd(p0, _mm256_mul_pd(u, _mm256_loadu_pd(d.g[0] + v)));
      p1 = _mm256_add_pd(p1, _mm256_mul_pd(u, _mm256_loadu_pd(d.g[1] + v)));
      p2 = _mm256_add_pd(p2, _mm256_mul_pd(u, _mm256_loadu_pd(d.g[2] + v)));
    }
    __m256d r2 = _mm256_setzero_pd();
    for (int a = 0; a < 3; ++a) {
      __m256d r = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(R[3 * a], p0), _mm256_mul_pd(R[3 * a + 1], p1)),
                                _mm256_mul_pd(R[3 * a + 2], p2));
      r = _mm256_sub_pd(r, _mm256_add_pd(t[a], _mm256_loadu_pd(d.q[a] + v)));
      r2 = a == 0 ? _mm256_mul_pd(r, r) : _mm256_add_pd(r2, _mm256_mul_pd(r, r));
    }
    const __m256d dist = _mm256_sqrt_pd(r2);
    acc = _mm256_add_pd(acc, d.w ? _mm256_mul_pd(_mm256_loadu_pd(d.w + v), dist) : dist);
  }
  return acc;
}

// Every term's lanes over [lo, hi) clipped to its own c / 4 * 4; lanes[4 k .. 4 k + 3] are term k's.
__attribute__((target("avx2"))) void accumulate_all_avx2(const DistanceTerms* terms, std::size_t n,
                                                         Eigen::Index lo, Eigen::Index hi, double* lanes) {
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Index end = std::min(hi, terms[k].c / 4 * 4);
    if (end <= lo) continue;
    _mm256_storeu_pd(lanes + 4 * k, accumulate_avx2(terms[k], lo, end, _mm256_loadu_pd(lanes + 4 * k)));
  }
}
#endif

void accumulate_all_portable(const DistanceTerms* terms, std::size_t n, Eigen::Index lo, Eigen::Index hi,
                             double* lanes) {
  for (std::size_t k = 0; k < n; ++k) {
    const Eigen::Index end = std::min(hi, terms[k].c / 4 * 4);
    for (Eigen::Index v = lo; v < end; v += 4)
      for (int j = 0; j < 4; ++j)
        lanes[4 * k + static_cast<std::size_t>(j)] += vertex_distance(terms[k], v + j);
  }
}

// The sums of `n` terms, the vertices in blocks: each block of every term before the next block, so terms
// that share arrays (the faces of a selection step share each candidate's g) read them while they are in
// cache. A block is a multiple of 4 vertices, so every lane sums the same vertices in the same order as one
// pass.
void distance_sums_into(const DistanceTerms* terms, std::size_t n, Isa isa, double* out) {
  if (!cpu_runs(isa)) throw Error("distance_sum: this CPU cannot run the requested kernel");
  if (isa == Isa::best) isa = best_isa();
  constexpr Eigen::Index block = 512;
  Eigen::Index c_max = 0;
  for (std::size_t k = 0; k < n; ++k) c_max = std::max(c_max, terms[k].c);
  double few[32] = {};  // one call per face and part in the eigenvector selection: no allocation there
  std::vector<double> many(n > 8 ? 4 * n : 0, 0.0);
  double* const lanes = n > 8 ? many.data() : few;
  for (Eigen::Index lo = 0; lo < c_max / 4 * 4; lo += block) {
    const Eigen::Index hi = std::min(lo + block, c_max / 4 * 4);
#if defined(__x86_64__)
    if (isa == Isa::avx2) {
      accumulate_all_avx2(terms, n, lo, hi, lanes);
      continue;
    }
#endif
    accumulate_all_portable(terms, n, lo, hi, lanes);  // sse2 too: SSE2 packs no four lanes
  }
  for (std::size_t k = 0; k < n; ++k) out[k] = distance_sum_tail(terms[k], lanes + 4 * k);
}

}  // namespace

void set_alignment(DistanceTerms& d, const Eigen::Matrix3d& R, const Eigen::Vector3d& centre) {
  const Eigen::Vector3d t = R * centre;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) d.R[3 * a + b] = R(a, b);
    d.t[a] = t(a);
  }
}

DistanceTerms split_terms(const double* x, const double* g, double u, const double* q, Eigen::Index c) {
  DistanceTerms d;
  for (int a = 0; a < 3; ++a) {
    d.x[a] = x + a * c;
    d.g[a] = g ? g + a * c : nullptr;
    d.q[a] = q + a * c;
  }
  d.c = c;
  d.u = u;
  return d;
}

double distance_sum(const DistanceTerms& d, Isa isa) {
  double out = 0.0;
  distance_sums_into(&d, 1, isa, &out);
  return out;
}

std::vector<double> distance_sums(const std::vector<DistanceTerms>& terms, Isa isa) {
  std::vector<double> out(terms.size());
  distance_sums_into(terms.data(), terms.size(), isa, out.data());
  return out;
}

}  // namespace partface::mesh
