#pragma once
/// \file wave_kernel_signature.h
/// \brief Wave kernel signature (Aubry, Schlickewei, Cremers 2011): per-vertex local descriptors
/// from a Laplace–Beltrami eigenbasis, invariant under isometries (and under the mirror).
///
/// For log-energy e, WKS_e(v) = sum_j exp(-(e - log lambda_j)^2 / (2 sigma^2)) phi_j(v)^2,
/// divided by the sum of the weights; the energies are spread evenly over
/// [log lambda_1 + 2 sigma, log lambda_k - 2 sigma] with sigma = 7 (log lambda_k - log lambda_1) / #E
/// (the authors' choice, also pyFM's). descriptor_fmap.h uses them as the functions a map must
/// preserve.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/laplace_basis.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

namespace spectral_corr {

/// Options of wave_kernel_signature.
struct WaveKernelOptions {
  int energies = 100;  ///< log-energies evaluated before subsampling
  int subsample = 2;   ///< keep every this-th energy (pyFM's subsample_step)
  int basis_size = 0;  ///< eigenpairs of the basis used (0 = all; clamped to the basis)
  /// Scale each descriptor to unit M-norm (sum_v mass(v) f(v)^2 = 1), so every energy weighs alike.
  bool normalize = true;
};

/// \brief Wave kernel signatures of every row of \p basis.
/// \param basis  #n by k eigenfunctions with ascending eigenvalues (laplace_basis.h)
/// \return #n by #D descriptors, #D = ceil(energies / subsample), low energies (coarse) first
/// \throw InvalidInputError when the basis has fewer than 3 eigenpairs with a positive eigenvalue
inline Eigen::MatrixXd wave_kernel_signature(const LaplaceBasis& basis, const WaveKernelOptions& options = {}) {
  const Eigen::Index k_all = basis.functions.cols();
  const Eigen::Index k = options.basis_size > 0 ? std::min<Eigen::Index>(options.basis_size, k_all) : k_all;
  // eigenvalue 0 (the constant) carries no local information
  Eigen::Index first = 0;
  while (first < k && !(basis.values(first) > 1e-8 * std::abs(basis.values(k - 1)))) ++first;
  if (k - first < 3)
    throw InvalidInputError("wave_kernel_signature: need 3 eigenpairs with positive eigenvalue, got " +
                            std::to_string(k - first));
  const int energies = std::max(1, options.energies);
  const int step = std::max(1, options.subsample);
  const double e_lo = std::log(basis.values(first)), e_hi = std::log(basis.values(k - 1));
  const double sigma = 7.0 * (e_hi - e_lo) / energies;
  const double lo = e_lo + 2 * sigma, hi = e_hi - 2 * sigma;
  const int kept = (energies + step - 1) / step;
  Eigen::MatrixXd weights(k - first, kept);  // column t: the weight of each eigenpair at energy t
  for (int t = 0; t < kept; ++t) {
    const int e_index = t * step;
    const double e = energies > 1 ? lo + (hi - lo) * e_index / (energies - 1) : 0.5 * (lo + hi);
    for (Eigen::Index j = first; j < k; ++j) {
      const double d = e - std::log(basis.values(j));
      weights(j - first, t) = std::exp(-d * d / (2 * sigma * sigma));
    }
    weights.col(t) /= weights.col(t).sum();
  }
  Eigen::MatrixXd out = basis.functions.middleCols(first, k - first).array().square().matrix() * weights;
  if (options.normalize)
    for (Eigen::Index t = 0; t < out.cols(); ++t) {
      const double norm = std::sqrt(basis.mass.dot(out.col(t).array().square().matrix()));
      if (norm > 0) out.col(t) /= norm;
    }
  return out;
}

}  // namespace spectral_corr
