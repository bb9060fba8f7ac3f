#include "partface/mesh/aligned_distance.hpp"

#include <cmath>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include "partface/core/error.hpp"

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
__attribute__((target("avx2"))) double distance_sum_avx2(const DistanceTerms& d) {
  const Eigen::Index c = d.c;
  __m256d R[9], t[3];
  for (int k = 0; k < 9; ++k) R[k] = _mm256_set1_pd(d.R[k]);
  for (int k = 0; k < 3; ++k) t[k] = _mm256_set1_pd(d.t[k]);
  const __m256d u = _mm256_set1_pd(d.u);
  __m256d acc = _mm256_setzero_pd();
  for (Eigen::Index v = 0; v + 4 <= c; v += 4) {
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
  double lanes[4];
  _mm256_storeu_pd(lanes, acc);
  return distance_sum_tail(d, lanes);
}

#endif

double distance_sum_portable(const DistanceTerms& d) {
  double lanes[4] = {0, 0, 0, 0};
  for (Eigen::Index v = 0; v + 4 <= d.c; v += 4)
    for (int j = 0; j < 4; ++j) lanes[j] += vertex_distance(d, v + j);
  return distance_sum_tail(d, lanes);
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
  if (!cpu_runs(isa)) throw Error("distance_sum: this CPU cannot run the requested kernel");
  if (isa == Isa::best) isa = best_isa();
#if defined(__x86_64__)
  if (isa == Isa::avx2) return distance_sum_avx2(d);
#endif
  return distance_sum_portable(d);  // sse2 too: a vertex at a time (SSE2 packs no four lanes)
}

}  // namespace partface::mesh
