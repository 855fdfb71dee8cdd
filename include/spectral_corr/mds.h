#pragma once
/// \file mds.h
/// \brief Classical multidimensional scaling (Torgerson): a pose-invariant embedding of base vertices.

#include <spectral_corr/exceptions.h>

#include <Eigen/Dense>
#include <string>

namespace spectral_corr {

/// Result of classical_mds.
struct MdsEmbedding {
  Eigen::MatrixXd points;       ///< #N by dims coordinates, centred, axes by decreasing variance
  Eigen::VectorXd eigenvalues;  ///< dims leading eigenvalues of the double-centred Gram matrix
};

/// \brief Classical MDS of a distance matrix: B = -1/2 J D∘D J, X = U_k Λ_k^{1/2}.
///
/// \param D     #N by #N distances (symmetrised here as (D + Dᵀ)/2; the heat method is not exactly symmetric)
/// \param dims  embedding dimension (3 in the paper)
/// \return points #N by dims; a negative eigenvalue (non-Euclidean residue) gives a zero axis
/// \throw InvalidInputError for a non-square or non-finite D, or dims out of [1, #N]
template <class Derived>
MdsEmbedding classical_mds(const Eigen::MatrixBase<Derived>& D, int dims = 3) {
  const Eigen::Index n = D.rows();
  if (D.cols() != n) throw InvalidInputError("classical_mds: distance matrix is not square");
  if (dims < 1 || dims > n)
    throw InvalidInputError("classical_mds: dims=" + std::to_string(dims) + " out of [1, " +
                            std::to_string(n) + "]");
  Eigen::MatrixXd S = (0.5 * (D + D.transpose())).template cast<double>();
  if (!S.allFinite()) throw InvalidInputError("classical_mds: distance matrix has non-finite entries");
  Eigen::MatrixXd B = S.cwiseProduct(S);
  // double centring without forming J: B_ij - mean_i - mean_j + mean
  const Eigen::VectorXd row_mean = B.rowwise().mean();
  const double total_mean = row_mean.mean();
  B.colwise() -= row_mean;
  B.rowwise() -= row_mean.transpose();
  B.array() += total_mean;
  B *= -0.5;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(B);
  if (eig.info() != Eigen::Success) throw SolverError("classical_mds: eigen-decomposition failed");
  MdsEmbedding out;
  out.points.resize(n, dims);
  out.eigenvalues.resize(dims);
  for (int k = 0; k < dims; ++k) {
    const Eigen::Index col = n - 1 - k;  // eigenvalues come in increasing order
    const double lambda = eig.eigenvalues()(col);
    out.eigenvalues(k) = lambda;
    out.points.col(k) = eig.eigenvectors().col(col) * std::sqrt(std::max(0.0, lambda));
  }
  return out;
}

}  // namespace spectral_corr
