#pragma once
// The distance pass of the selections (a third of a build): the sum over a part's vertices of
// |R (x_v + u g_v) - t - q_v|, the aligned distance of a candidate's reconstruction to the truth. Every
// kernel returns the same bits on any CPU: four lanes, lane j summing vertices 4i + j in order with the
// same IEEE operations (no fused multiply-add), then (l0 + l1) + (l2 + l3), then the last c mod 4
// vertices in order. The AVX2 kernel holds the four lanes in one register; without AVX2 (Isa::sse2,
// portable) a loop takes a vertex at a time.
#include <Eigen/Core>
#include <vector>

#include "partface/base/kernels.hpp"

namespace partface::mesh {

// Per coordinate a, x[a], g[a] and q[a] point at c values each (vertex v at [v]); g may be all null
// (u g = 0); R row-major 3 x 3; t a 3-vector.
struct DistanceTerms {
  const double *x[3] = {}, *g[3] = {}, *q[3] = {};
  const double* w = nullptr;  // c per-vertex weights of the distances (null: 1 each)
  Eigen::Index c = 0;
  double u = 0.0;
  double R[9] = {}, t[3] = {};
};

// Sets the alignment: R and t = R centre (the rotation about the part's centroid, then onto the centred
// truth).
void set_alignment(DistanceTerms& d, const Eigen::Matrix3d& R, const Eigen::Vector3d& centre);

// The terms for coordinates stored split (3c values: all x, then all y, then all z); g may be null.
DistanceTerms split_terms(const double* x, const double* g, double u, const double* q, Eigen::Index c);

// sum_v w_v |R (x_v + u g_v) - t - q_v| (mm when the inputs are). Throws when the CPU cannot run `isa`.
double distance_sum(const DistanceTerms& d, Isa isa = Isa::best);

// distance_sum of each term, the same bits, in one pass over the vertices in blocks (every term's block
// before the next block): terms that share arrays, ordered so that the sharers are near, read them from
// cache. A selection step's candidates over its faces.
std::vector<double> distance_sums(const std::vector<DistanceTerms>& terms, Isa isa = Isa::best);

}  // namespace partface::mesh
