#pragma once
/// \file candidates.h
/// \brief Candidate pairs P: the K target base vertices nearest to each aligned source base vertex (paper 4.2).

#include <spectral_corr/exceptions.h>
#include <spectral_corr/knn.h>

#include <Eigen/Core>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of nearest_candidates.
struct CandidateOptions {
  int k = 5;  ///< candidates per source base vertex (the paper's K)
};

/// The candidate set P: pair p is (src(p), dst(p)), indices into the two base-vertex lists.
/// Pairs are grouped by source, K consecutive per source, nearest first. Base-vertex indices
/// are `int` (as in BaseAssignment), and so is the pair count.
struct CandidateSet {
  Eigen::VectorXi src;  ///< #P source base-vertex indices
  Eigen::VectorXi dst;  ///< #P target base-vertex indices
  int size() const { return static_cast<int>(src.size()); }
};

/// \brief K nearest target points of each source point (FLANN kd-tree, exact).
/// \param aligned_src #Ns by d source points already aligned to the target frame
/// \param dst         #Nt by d target points
/// \return #Ns·min(K, #Nt) pairs
inline CandidateSet nearest_candidates(const Eigen::MatrixXd& aligned_src, const Eigen::MatrixXd& dst,
                                       const CandidateOptions& options = {}) {
  if (options.k < 1) throw InvalidInputError("nearest_candidates: k must be >= 1, got " + std::to_string(options.k));
  const KnnIndex index(dst);
  const KnnResult nn = index.query(aligned_src, options.k);
  const Eigen::Index k = nn.indices.cols();
  CandidateSet P;
  P.src.resize(aligned_src.rows() * k);
  P.dst.resize(aligned_src.rows() * k);
  for (Eigen::Index i = 0; i < aligned_src.rows(); ++i)
    for (Eigen::Index j = 0; j < k; ++j) {
      P.src(i * k + j) = static_cast<int>(i);
      P.dst(i * k + j) = nn.indices(i, j);
    }
  return P;
}

}  // namespace spectral_corr
