#include "partface/numerics/sparse_order.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/OrderingMethods>
#include <vector>

#include "partface/base/error.hpp"

namespace partface::numerics {

Permutation nested_dissection_order(const Eigen::SparseMatrix<double>& A) {
  if (A.rows() != A.cols()) throw Error("sparse ordering: the matrix is not square");
  const Eigen::Index n = A.rows();
  Permutation perm(n);
  if (n == 0) return perm;
  Eigen::SparseMatrix<double> lower = A.triangularView<Eigen::Lower>();
  lower.makeCompressed();
  if (lower.nonZeros() > n) {
    cholmod_common common;
    cholmod_start(&common);
    common.print = 0;  // CHOLMOD prints nothing; a failure falls back below
    cholmod_sparse view = Eigen::viewAsCholmod(lower);
    view.stype = -1;  // symmetric, the lower triangle stored
    std::vector<int> order(static_cast<std::size_t>(n));
    const int ok = cholmod_metis(&view, nullptr, 0, 1, order.data(), &common);
    const bool done = ok && common.status == CHOLMOD_OK;
    cholmod_finish(&common);
    if (done) {
      for (Eigen::Index k = 0; k < n; ++k) perm.indices()(k) = order[static_cast<std::size_t>(k)];
      return perm;
    }
  }
  Eigen::SparseMatrix<double> full = A.selfadjointView<Eigen::Lower>();
  Eigen::AMDOrdering<int>()(full, perm);
  return perm;
}

}  // namespace partface::numerics
