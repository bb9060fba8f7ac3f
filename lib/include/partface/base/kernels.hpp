#pragma once
// Inner loops run in AVX2 where the CPU has it and SSE2 otherwise, with the same bits either way: each
// output entry is computed with the same IEEE operations in the same order (the vectors only run across
// entries; the build enables no fused multiply-add), so tables do not depend on the machine.
#include <Eigen/Core>
#include <cstddef>

namespace partface {

// Which path a kernel takes: the CPU's best, or one named (tests compare them). sse2 is the x86-64
// baseline; portable is plain C++ (on x86-64 compiled to SSE2 as well).
enum class Isa { best, avx2, sse2, portable };

// Whether this CPU runs `isa` (best and portable: always).
bool cpu_runs(Isa isa);

// The path `best` stands for on this CPU.
Isa best_isa();

// For each output j < m: x[j][r] += w_j0 cols[0][r], then += w_j1 cols[1][r], ... (in column order), for
// r < n, where w_jk = w[j * count + k]; terms whose weight is 0 are skipped. Each column is read once for
// all outputs. Throws when the CPU cannot run `isa`.
void add_weighted_columns(double* const* x, std::size_t m, std::ptrdiff_t n, const double* const* cols,
                          const double* w, std::size_t count, Isa isa = Isa::best);
// The same in single precision (the fast blend's float32 responses).
void add_weighted_columns(float* const* x, std::size_t m, std::ptrdiff_t n, const float* const* cols,
                          const float* w, std::size_t count, Isa isa = Isa::best);

// A x (A #rows by #cols, x #cols) as add_weighted_columns sums it: each entry in column order, a column of
// weight 0 skipped; one pass over A in the best path (Eigen's product would run its SSE2 build).
Eigen::VectorXd weighted_column_sum(const Eigen::MatrixXd& A, const Eigen::VectorXd& x);

// A X (A #rows by k, X k by m): column j is weighted_column_sum(A, X.col(j)), the same bits, with A read once
// for all m columns; its rows in `threads` blocks (an entry's sum does not depend on the block).
Eigen::MatrixXd weighted_column_sums(const Eigen::MatrixXd& A, const Eigen::MatrixXd& X, int threads = 1);

}  // namespace partface
