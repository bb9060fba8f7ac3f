#pragma once
// A nested-dissection fill-reducing ordering (METIS, through CHOLMOD) for the sparse Cholesky factorisations
// of mesh-shaped systems. On a surface mesh it leaves less fill than the minimum-degree ordering Eigen uses
// by default (the non-rigid ICP system of the default template, 37,876 unknowns: 3.45 against 4.37 million
// factor entries, 0.19 against 0.32 s per factorisation with Eigen's SimplicialLDLT); the ordering costs
// about one factorisation, so it pays where a pattern is factored several times or solved many times.
// Deterministic (METIS' fixed default seed).
#include <Eigen/Core>
#include <Eigen/SparseCore>

namespace partface::numerics {

using Permutation = Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int>;

// A: #n by #n, symmetric (its lower triangle is read, values ignored). Returns the order in Eigen's ordering
// convention: perm.indices()(k) is the row eliminated k-th. Falls back to minimum degree (AMD) where METIS
// declines (it does for a matrix without off-diagonal entries).
Permutation nested_dissection_order(const Eigen::SparseMatrix<double>& A);

// The ordering as Eigen's sparse Cholesky solvers take it:
//   Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, NestedDissectionOrdering>
struct NestedDissectionOrdering {
  using PermutationType = Permutation;
  void operator()(const Eigen::SparseMatrix<double>& A, Permutation& perm) const {
    perm = nested_dissection_order(A);
  }
};

}  // namespace partface::numerics
