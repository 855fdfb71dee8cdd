#pragma once
/// \file consistent_candidates.h
/// \brief Candidates re-derived from a first assignment (coordinate ascent on the spectral objective).

#include <spectral_corr/affinity.h>
#include <spectral_corr/assignment.h>
#include <spectral_corr/candidates.h>
#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/exceptions.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace spectral_corr {

/// \brief Candidates consistent with an assignment: for each source base vertex i, the K target
/// base vertices j with the largest support sum_l pair_affinity(Ds(i, s_l), Dt(j, t_l)) over the
/// matched pairs (s_l, t_l) of `a` other than i's own.
///
/// The support is the row of the affinity x^T M x that pair (i, j) would add to the assignment,
/// so choosing the best j for every i is a coordinate-ascent step on the spectral objective.
/// It corrects regions the first solution matched inconsistently with the rest (a wrong limb, a
/// part rotated front to back): their images are re-derived from every other anchor. Unlike the
/// alignment's candidates it needs no common embedding, only the base-to-base distances.
/// \param a   a base assignment (indices into the two base-vertex lists)
/// \param Ds  #Ns by #Ns source base-to-base distances
/// \param Dt  #Nt by #Nt target base-to-base distances, in source units
/// \param params the affinity's parameters (resolve_affinity)
/// \return #Ns·min(K, #Nt) pairs grouped by source, best first; sources with no support at all
///         (every anchor farther than c in signature) are left out
/// \param keep  `bool(int i, int j)`: a pair is a candidate only if keep(i, j) (for example,
///               only pairs that agree with the assignment's orientation)
template <class Keep>
CandidateSet candidates_from_assignment(const BaseAssignment& a, const Eigen::MatrixXd& Ds, const Eigen::MatrixXd& Dt,
                                        const AffinityParameters& params, const CandidateOptions& options,
                                        Keep&& keep) {
  if (options.k < 1) throw InvalidInputError("candidates_from_assignment: k must be >= 1, got " + std::to_string(options.k));
  if (Ds.rows() != Ds.cols() || Dt.rows() != Dt.cols())
    throw InvalidInputError("candidates_from_assignment: distance matrices must be square");
  const int ns = static_cast<int>(Ds.rows()), nt = static_cast<int>(Dt.rows()), m = a.size();
  const int k = std::min(options.k, nt);
  // signatures: distances to the matched anchors, anchors along the columns
  Eigen::MatrixXd sig_s(ns, m), sig_t(nt, m);
  for (int l = 0; l < m; ++l) {
    sig_s.col(l) = Ds.col(a.src[l]);
    sig_t.col(l) = Dt.col(a.dst[l]);
  }
  std::vector<int> own(ns, -1);  // anchor index of source i, if matched
  for (int l = 0; l < m; ++l) own[a.src[l]] = l;
  // Each anchor's target distances, sorted: pair_affinity(gs, gt) is exactly 0 unless
  // |gs - gt| < c + relative_tolerance * gs, so for a source distance gs only the targets in
  // that window of the anchor's sorted column can add to the support (about a tenth of them on
  // TOSCA and FAUST). Non-finite distances never contribute and are left out.
  std::vector<std::vector<std::pair<double, int>>> by_distance(m);
  for (int l = 0; l < m; ++l) {
    by_distance[l].reserve(nt);
    for (int j = 0; j < nt; ++j)
      if (std::isfinite(sig_t(j, l))) by_distance[l].emplace_back(sig_t(j, l), j);
    std::sort(by_distance[l].begin(), by_distance[l].end());
  }
  std::vector<int> ps, pd;
  ps.reserve(static_cast<size_t>(ns) * k);
  pd.reserve(static_cast<size_t>(ns) * k);
  Eigen::VectorXd support(nt);
  std::vector<int> near, positive, order;
  for (int i = 0; i < ns; ++i) {
    // only anchors within the locality bound of i can contribute (pair_affinity is exactly 0
    // beyond it, and leaving out +0.0 terms leaves the sum bit-identical): ~10 % of them
    near.clear();
    for (int l = 0; l < m; ++l)
      if (!(sig_s(i, l) > params.max_src_distance)) near.push_back(l);
    // support(j) accumulated anchor by anchor (each j still sums its terms in ascending l), over
    // the window of targets that can be non-zero, widened by a relative 1e-9 so that rounding in
    // its bounds never drops a term (the terms just outside it are evaluated, and are 0)
    support.setZero();
    for (int l : near) {
      const double gs = sig_s(i, l);
      const double reach = (params.c + params.relative_tolerance * std::abs(gs)) * (1 + 1e-9) + 1e-12 * std::abs(gs);
      const auto& column = by_distance[l];
      auto first = std::lower_bound(column.begin(), column.end(), std::make_pair(gs - reach, -1));
      for (auto it = first; it != column.end() && !(it->first > gs + reach); ++it)
        support(it->second) += pair_affinity(gs, it->first, params);
    }
    positive.clear();
    for (int j = 0; j < nt; ++j) {
      if (own[i] >= 0)  // leave out i's own pair: it would favour its current image
        support(j) -= pair_affinity(sig_s(i, own[i]), sig_t(j, own[i]), params);
      if (support(j) > 0) positive.push_back(j);
    }
    // the K best pairs that `keep` accepts, best support first (ties by index): `keep` (costly)
    // is asked only in that order and only until K are found
    // (positive is ascending in j, so ties by position are ties by index)
    const int num_positive = static_cast<int>(positive.size());
    k_smallest(num_positive, num_positive, [&](int q) { return -support(positive[q]); }, order);
    int taken = 0;
    for (int q = 0; q < num_positive && taken < k; ++q) {
      const int j = positive[order[q]];
      if (!keep(i, j)) continue;
      ps.push_back(i);
      pd.push_back(j);
      ++taken;
    }
  }
  CandidateSet P;
  P.src = Eigen::Map<Eigen::VectorXi>(ps.data(), ps.size());
  P.dst = Eigen::Map<Eigen::VectorXi>(pd.data(), pd.size());
  return P;
}

/// candidates_from_assignment keeping every pair.
inline CandidateSet candidates_from_assignment(const BaseAssignment& a, const Eigen::MatrixXd& Ds,
                                               const Eigen::MatrixXd& Dt, const AffinityParameters& params,
                                               const CandidateOptions& options = {}) {
  return candidates_from_assignment(a, Ds, Dt, params, options, [](int, int) { return true; });
}

}  // namespace spectral_corr
