#pragma once
/// \file reassignment.h
/// \brief Improve a solution by re-deriving its candidates from itself (consistent_candidates.h)
/// and solving again: first plain rounds, kept while the consistency grows; then rounds with only
/// the candidates that agree with the solution's majority orientation, kept while the orientation
/// vote grows in magnitude at nearly the same consistency.
///
/// The plain rounds correct regions the first solution matched inconsistently with the rest (a
/// limb or a part turned front to back). The oriented rounds turn mixed maps — a limb or the torso
/// mirrored, orientation votes near 0 — into clean ones (TOSCA victoria0 → victoria17: flipped at
/// 0.066 before, correct at 0.024 after).

#include <spectral_corr/consistent_candidates.h>
#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/spectral_solve.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

namespace spectral_corr {

/// Options of improve_by_reassignment() and improve_by_orientation().
struct ReassignmentOptions {
  /// Rounds of candidates_from_assignment + solve, kept while the consistency grows (0 = the paper).
  int rounds = 2;
  /// Then rounds with only orientation-consistent candidates (0 = off).
  int orientation_rounds = 2;
  /// An oriented round is kept only if its consistency is at least the current one's divided by
  /// this factor (>= 1): a cleaner orientation may cost a little consistency, not much.
  double orientation_consistency_factor = 1.25;
  /// Alignment hypotheses that go through the rounds: the most consistent after their first
  /// solve (0 = all). The rounds cost about four solves per hypothesis, and a hypothesis far
  /// behind after its first solve has not been seen to catch up.
  int hypotheses = 3;
};

/// A solution after improvement, with the number of rounds that were kept.
struct ImprovedSolution {
  SpectralSolution solution;
  int rounds_kept = 0;
};

/// \brief Plain reassignment rounds: candidates re-derived from the current assignment, solved;
/// a round is kept only if it is strictly more consistent, and the first one that is not ends
/// the loop.
/// \param seed  the solution to start from (A → B)
inline ImprovedSolution improve_by_reassignment(SpectralSolution seed, const SampledShape& A, const SampledShape& B,
                                                const AffinityParameters& params,
                                                const CandidateOptions& candidates, const SolveOptions& solve,
                                                const ReassignmentOptions& options, double length_unit) {
  ImprovedSolution out{std::move(seed), 0};
  for (int round = 0; round < options.rounds; ++round) {
    const CandidateSet Q =
        candidates_from_assignment(out.solution.assignment, A.base_distances, B.base_distances, params, candidates);
    if (Q.size() == 0) break;
    SpectralSolution next = solve_candidates(Q, A, B, params, solve, length_unit);
    if (!(next.score.consistency > out.solution.score.consistency)) break;
    out.solution = std::move(next);
    ++out.rounds_kept;
  }
  return out;
}

/// \brief The "does pair (i, j) agree with this assignment's orientation?" test of the oriented
/// rounds: the pair's orientation vote (pair_orientation_vote) against the nearest matched
/// anchors of source base vertex i (by A's geodesics, i's own anchor left out) has the sign of
/// the assignment's majority orientation.
class OrientationAgreement {
 public:
  /// The meshes, base lists, distances and normals that \p A and \p B refer to must outlive the
  /// object (the SampledShape views themselves are copied).
  /// \param a           the assignment (A → B), at least 3 pairs
  /// \param sign        +1 or -1: the majority orientation to agree with
  /// \param neighbours  nearest anchors per source base vertex (clamped to #a - 1)
  OrientationAgreement(const BaseAssignment& a, const SampledShape& A, const SampledShape& B, double sign,
                       int neighbours)
      : A_(A), B_(B), sign_(sign) {
    const int ns = A.num_base();
    const int m = a.size();
    const int nb = std::min(neighbours, m - 1);
    src_nb_.resize(ns);
    dst_nb_.resize(ns);
    std::vector<int> order;
    for (int i = 0; i < ns; ++i) {
      k_smallest(m, nb + 1, [&](int x) { return A.base_distances(i, a.src[x]); }, order);
      Eigen::MatrixXd& src_nb = src_nb_[i];
      Eigen::MatrixXd& dst_nb = dst_nb_[i];
      src_nb.resize(nb, 3);
      dst_nb.resize(nb, 3);
      int row = 0;
      for (int q = 0; q <= nb && row < nb; ++q) {
        const int l = order[q];
        if (a.src[l] == i) continue;
        src_nb.row(row) = A.mesh.V.row(A.base_vertices[a.src[l]]);
        dst_nb.row(row) = B.mesh.V.row(B.base_vertices[a.dst[l]]);
        ++row;
      }
      src_nb.conservativeResize(row, 3);
      dst_nb.conservativeResize(row, 3);
    }
  }

  /// Source base vertex i matched to target base vertex j keeps the majority orientation.
  bool operator()(int i, int j) const {
    const int vi = A_.base_vertices[i], vj = B_.base_vertices[j];
    const double vote = pair_orientation_vote(A_.mesh.V.row(vi).transpose(), A_.normals.row(vi).transpose(),
                                              B_.mesh.V.row(vj).transpose(), B_.normals.row(vj).transpose(),
                                              src_nb_[i], dst_nb_[i]);
    return sign_ * vote > 0;
  }

 private:
  // copies of the views (cheap: references inside), so that a temporary view such as
  // `OrientationAgreement(a, shape.view(), ...)` does not leave dangling references
  const SampledShape A_;
  const SampledShape B_;
  double sign_;
  std::vector<Eigen::MatrixXd> src_nb_, dst_nb_;  ///< per source base vertex: #nb by 3 matched neighbours
};

/// \brief Oriented reassignment rounds: as improve_by_reassignment, but only with candidates that
/// agree with the current majority orientation (OrientationAgreement). A round is kept if it
/// makes |orientation| strictly larger while the consistency stays at least the current one's
/// divided by options.orientation_consistency_factor; the first that does not ends the loop.
/// \param neighbours  anchors in each pair's orientation vote (OrientationOptions::neighbours)
inline ImprovedSolution improve_by_orientation(SpectralSolution seed, const SampledShape& A, const SampledShape& B,
                                               const AffinityParameters& params,
                                               const CandidateOptions& candidates, const SolveOptions& solve,
                                               const ReassignmentOptions& options, double length_unit) {
  ImprovedSolution out{std::move(seed), 0};
  for (int round = 0; round < options.orientation_rounds && out.solution.assignment.size() >= 3; ++round) {
    const SpectralSolution& current = out.solution;
    const double sign = current.score.orientation >= 0 ? 1.0 : -1.0;
    const OrientationAgreement agrees(current.assignment, A, B, sign, solve.orientation.neighbours);
    const CandidateSet Q = candidates_from_assignment(current.assignment, A.base_distances, B.base_distances,
                                                      params, candidates, agrees);
    if (Q.size() == 0) break;
    SpectralSolution next = solve_candidates(Q, A, B, params, solve, length_unit);
    if (!(std::abs(next.score.orientation) > std::abs(current.score.orientation) &&
          next.score.consistency >= current.score.consistency / options.orientation_consistency_factor))
      break;
    out.solution = std::move(next);
    ++out.rounds_kept;
  }
  return out;
}

/// \brief The solution's twin of the other orientation: \p rounds orientation-filtered rounds
/// that keep only candidates agreeing with orientation \p sign (+1 preserving, -1 reversing),
/// each round taken whatever its score, then plain reassignment (improve_by_reassignment).
///
/// A human map is often right on some parts and flipped on others (FAUST: the limbs swapped
/// left/right, the trunk turned front to back), and its orientation vote is the balance of the
/// two. improve_by_orientation() cleans towards the majority; cleaned towards the minority, the
/// map is re-solved on the other parts' terms, and that is often the true map (measured on the 17
/// wrong FAUST 5k maps: bench/results/flip_anatomy_2026-12-18.md). The selection and the
/// verification then judge it like any other solution.
/// \param seed  the solution to start from (A → B), at least 3 pairs for a round to run
inline ImprovedSolution clean_towards_orientation(SpectralSolution seed, const SampledShape& A,
                                                  const SampledShape& B, const AffinityParameters& params,
                                                  const CandidateOptions& candidates, const SolveOptions& solve,
                                                  const ReassignmentOptions& options, double sign, int rounds,
                                                  double length_unit) {
  SpectralSolution current = std::move(seed);
  for (int round = 0; round < rounds && current.assignment.size() >= 3; ++round) {
    const OrientationAgreement agrees(current.assignment, A, B, sign, solve.orientation.neighbours);
    const CandidateSet Q = candidates_from_assignment(current.assignment, A.base_distances, B.base_distances,
                                                      params, candidates, agrees);
    if (Q.size() == 0) break;
    current = solve_candidates(Q, A, B, params, solve, length_unit);
  }
  return improve_by_reassignment(std::move(current), A, B, params, candidates, solve, options, length_unit);
}

/// A hypothesis solved and improved: the solution and the rounds each improvement kept.
struct ImprovedHypothesis {
  SpectralSolution solution;
  int reassignments = 0;       ///< kept plain rounds
  int orientation_rounds = 0;  ///< kept oriented rounds
};

/// \brief A first solution through improve_by_reassignment(), then improve_by_orientation().
inline ImprovedHypothesis improve_solution(SpectralSolution first, const SampledShape& A, const SampledShape& B,
                                           const AffinityParameters& params, const CandidateOptions& candidates,
                                           const SolveOptions& solve, const ReassignmentOptions& options,
                                           double length_unit) {
  ImprovedSolution plain =
      improve_by_reassignment(std::move(first), A, B, params, candidates, solve, options, length_unit);
  ImprovedSolution oriented =
      improve_by_orientation(std::move(plain.solution), A, B, params, candidates, solve, options, length_unit);
  return {std::move(oriented.solution), plain.rounds_kept, oriented.rounds_kept};
}

/// \brief One hypothesis from its candidate set to its final solution: solve_candidates(), then
/// improve_solution().
inline ImprovedHypothesis solve_and_improve(const CandidateSet& P, const SampledShape& A, const SampledShape& B,
                                            const AffinityParameters& params, const CandidateOptions& candidates,
                                            const SolveOptions& solve, const ReassignmentOptions& options,
                                            double length_unit) {
  return improve_solution(solve_candidates(P, A, B, params, solve, length_unit), A, B, params, candidates, solve,
                          options, length_unit);
}

}  // namespace spectral_corr
