#pragma once
// The ring blend of a local edit (lib/README.md §7): the vertices of a moved set's transition rings that no
// part pins ("unknowns" U) take the least-squares solution over every Laplacian row an unknown reaches (the
// rows R: the unknowns, and the pinned and fixed vertices next to them), as in Eq. 5, so the rows of the
// boundary vertices keep the transition smooth on both sides. Precompute once per moved set (the normal
// equations L_RU^T L_RU factored), solve once per field.
#include <Eigen/Sparse>
#include <memory>
#include <vector>

namespace partface::blend {

class RingSolver {
 public:
  // L: the template's Laplacian (#V by #V); unknown: the unknowns' vertex ids (none: every solve is empty).
  RingSolver(const Eigen::SparseMatrix<double>& L, const std::vector<int>& unknown);
  ~RingSolver();
  RingSolver(RingSolver&&) noexcept;
  RingSolver& operator=(RingSolver&&) noexcept;

  // R: the Laplacian rows (vertex ids) the unknowns reach, in the order solve() takes them.
  const std::vector<int>& rows() const { return rows_; }
  // argmin_X ||L_RU X - rhs||: rhs #R by c (the target Laplacian less the known vertices' part on each row);
  // returns #U by c, in `unknown` order. Throws when the solve fails.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) const;

 private:
  std::vector<int> rows_;
  Eigen::SparseMatrix<double> L_RU_;
  struct Factor;
  std::unique_ptr<Factor> factor_;
};

}  // namespace partface::blend
