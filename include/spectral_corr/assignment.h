#pragma once
/// \file assignment.h
/// \brief Greedy extraction of a conflict-free assignment from the leading eigenvector (paper Table 1).

#include <spectral_corr/candidates.h>
#include <spectral_corr/exceptions.h>

#include <Eigen/Core>
#include <algorithm>
#include <numeric>
#include <vector>

namespace spectral_corr {

/// Options of greedy_assignment.
struct AssignmentOptions {
  /// Accept a candidate only if its eigenvector entry is at least this fraction of the largest
  /// entry (0 = the paper: accept until no candidate is left).
  double min_relative_score = 0.0;
};

/// The sparse base correspondence: pair i matches source base vertex src[i] to target base vertex dst[i].
/// Base-vertex indices (positions in a shape's Sampling::base_vertices) are `int` here as in
/// CandidateSet, and so are pair counts: size() is an int like every index it bounds.
struct BaseAssignment {
  std::vector<int> src;        ///< indices into the source base-vertex list
  std::vector<int> dst;        ///< indices into the target base-vertex list
  std::vector<double> score;   ///< the eigenvector entry that accepted the pair, decreasing
  std::vector<int> candidate;  ///< index of the accepted pair in the candidate set
  int size() const { return static_cast<int>(src.size()); }
};

/// \brief Take the largest entry, drop every candidate sharing its source or its target, repeat.
///
/// The map is one-to-one but neither forced onto nor total: a source whose candidates were all
/// taken by others stays unmatched. Ties are broken by the candidate index (deterministic).
/// \param P       candidate set (#P)
/// \param scores  #P non-negative scores (the leading eigenvector)
/// \param num_src, num_dst  sizes of the two base-vertex lists
template <class Derived>
BaseAssignment greedy_assignment(const CandidateSet& P, const Eigen::MatrixBase<Derived>& scores, int num_src,
                                 int num_dst, const AssignmentOptions& options = {}) {
  if (scores.size() != P.size()) throw InvalidInputError("greedy_assignment: scores and candidates differ in size");
  std::vector<int> order(P.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores(a) > scores(b); });
  std::vector<char> src_used(num_src, 0), dst_used(num_dst, 0);
  BaseAssignment out;
  const double top = order.empty() ? 0.0 : double(scores(order[0]));
  for (int p : order) {
    const double s = scores(p);
    if (s < options.min_relative_score * top) break;
    const int i = P.src(p), j = P.dst(p);
    if (src_used[i] || dst_used[j]) continue;  // conflicts with an accepted pair
    src_used[i] = dst_used[j] = 1;
    out.src.push_back(i);
    out.dst.push_back(j);
    out.score.push_back(s);
    out.candidate.push_back(p);
  }
  return out;
}

}  // namespace spectral_corr
