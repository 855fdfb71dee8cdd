#pragma once
/// \file eigensolver.h
/// \brief Leading eigenvector of the affinity operator (Lanczos, Spectra::SymEigsSolver).

#include <spectral_corr/exceptions.h>

#include <Eigen/Dense>
#include <Spectra/SymEigsSolver.h>
#include <algorithm>
#include <string>

namespace spectral_corr {

/// Options of leading_eigenvector.
struct EigenOptions {
  int max_iterations = 1000;   ///< restarts of the implicitly restarted Lanczos method
  double tolerance = 1e-10;    ///< relative tolerance on the Ritz value
  int subspace_size = 20;      ///< Lanczos basis size (ncv), clamped to [2, n]
  int dense_below = 8;         ///< use a dense eigensolver for operators smaller than this
};

/// Result of leading_eigenvector.
struct LeadingEigen {
  Eigen::VectorXd vector;   ///< #P unit-length, signed so that its entries are non-negative
  double value = 0.0;       ///< the largest eigenvalue
  int iterations = 0;       ///< Lanczos restarts used (0 for the dense path)
  int operator_products = 0;
  double residual = 0.0;    ///< |M v - lambda v|
};

/// \brief Principal eigenvector of a symmetric, non-negative operator.
///
/// \tparam Op  Spectra operator: `Scalar`, `rows()`, `cols()`, `perform_op(const double*, double*) const`
/// The start vector is the constant vector, which is never orthogonal to the Perron vector of
/// a non-negative matrix, and makes the result deterministic. The sign is fixed so the sum is
/// positive; tiny negative entries (round-off) are clamped to 0.
/// \throw SolverError when Lanczos does not converge or returns a non-finite vector
template <class Op>
LeadingEigen leading_eigenvector(const Op& op, const EigenOptions& options = {}) {
  const Eigen::Index n = op.rows();
  if (n < 1) throw InvalidInputError("leading_eigenvector: empty operator");
  LeadingEigen out;
  auto apply = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd y(n);
    op.perform_op(x.data(), y.data());
    return y;
  };
  if (n < std::max(3, options.dense_below)) {
    Eigen::MatrixXd M(n, n);
    for (Eigen::Index j = 0; j < n; ++j) M.col(j) = apply(Eigen::VectorXd::Unit(n, j));
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(0.5 * (M + M.transpose()));
    if (eig.info() != Eigen::Success) throw SolverError("leading_eigenvector: dense eigensolver failed");
    out.vector = eig.eigenvectors().col(n - 1);
    out.value = eig.eigenvalues()(n - 1);
  } else {
    const Eigen::Index ncv = std::min<Eigen::Index>(n, std::max(3, options.subspace_size));
    Op solver_op(op);  // Spectra keeps a non-const reference; operators are cheap handles
    Spectra::SymEigsSolver<Op> eigs(solver_op, 1, ncv);
    const Eigen::VectorXd start = Eigen::VectorXd::Constant(n, 1.0 / std::sqrt(double(n)));
    eigs.init(start.data());
    eigs.compute(Spectra::SortRule::LargestAlge, options.max_iterations, options.tolerance);
    if (eigs.info() != Spectra::CompInfo::Successful)
      throw SolverError("leading_eigenvector: Lanczos did not converge (n=" + std::to_string(n) +
                        ", ncv=" + std::to_string(ncv) + ", after " + std::to_string(eigs.num_iterations()) +
                        " restarts)");
    out.vector = eigs.eigenvectors().col(0);
    out.value = eigs.eigenvalues()(0);
    out.iterations = static_cast<int>(eigs.num_iterations());
    out.operator_products = static_cast<int>(eigs.num_operations());
  }
  if (out.vector.sum() < 0) out.vector = -out.vector;
  if (!out.vector.allFinite()) throw SolverError("leading_eigenvector: non-finite eigenvector");
  out.residual = (apply(out.vector) - out.value * out.vector).norm();
  out.vector = out.vector.cwiseMax(0.0);
  return out;
}

}  // namespace spectral_corr
