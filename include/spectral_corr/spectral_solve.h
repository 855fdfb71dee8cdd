#pragma once
/// \file spectral_solve.h
/// \brief Solve one candidate set: affinity matrix M → leading eigenvector → greedy assignment
/// (paper sections 3 and 4.3), and score the result (consistency, isometric error, orientation).
///
/// Every hypothesis of the pipeline — an alignment, a reassignment round, a symmetry
/// composition, a source self-map — goes through solve_candidates(), so they are all scored the
/// same way and the selection compares like with like.

#include <spectral_corr/affinity.h>
#include <spectral_corr/assignment.h>
#include <spectral_corr/candidates.h>
#include <spectral_corr/eigensolver.h>
#include <spectral_corr/orientation.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <cmath>
#include <limits>
#include <vector>

namespace spectral_corr {

/// One shape as the assignment sees it. References only: the caller keeps the data alive.
struct SampledShape {
  const Mesh& mesh;
  const std::vector<int>& base_vertices;  ///< #N vertex ids of the base vertices
  /// #N by #N symmetric base-to-base geodesic distances, in the units shared by both shapes
  /// (the target's are scaled to source units)
  const Eigen::MatrixXd& base_distances;
  const Eigen::MatrixXd& normals;  ///< #V by 3 outward unit vertex normals
  int num_base() const { return static_cast<int>(base_vertices.size()); }
};

/// How good a base assignment is; higher consistency is better.
struct SolutionScore {
  /// x^T M x / (N_src^2 c) for the binary assignment x: the objective the spectral method
  /// maximizes, normalized by the best possible (every source base vertex matched, all pairs
  /// perfectly isometric). Unlike the mean error it rewards matching many vertices consistently.
  double consistency = 0;
  double isometric_error = 0;  ///< mean |g_S - g_T| over pairs of matched base vertices, / length unit
  double orientation = 0;      ///< weighted orientation vote in [-1, 1] (orientation.h): +1 direct, -1 mirrored
};

/// What one solve cost and found (reported per hypothesis).
struct SolveStats {
  Eigen::Index candidates = 0;  ///< |P|
  Eigen::Index nonzeros = 0;    ///< nnz(M)
  int eigen_iterations = 0;     ///< Lanczos restarts
  double eigenvalue = 0;        ///< leading eigenvalue of M
  int matched = 0;              ///< base pairs accepted by the greedy stage
};

/// Result of solve_candidates().
struct SpectralSolution {
  BaseAssignment assignment;
  SolutionScore score;
  SolveStats stats;
};

/// Options of solve_candidates().
struct SolveOptions {
  EigenOptions eigen;
  AssignmentOptions assignment;
  OrientationOptions orientation;
};

/// Mean |Ds(s_k, s_l) - Dt(t_k, t_l)| over pairs k < l of matched base vertices (+inf for fewer than 2).
inline double isometric_error(const BaseAssignment& a, const Eigen::MatrixXd& Ds, const Eigen::MatrixXd& Dt) {
  double sum = 0;
  size_t count = 0;
  for (int k = 0; k < a.size(); ++k)
    for (int l = k + 1; l < a.size(); ++l) {
      sum += std::abs(Ds(a.src[k], a.src[l]) - Dt(a.dst[k], a.dst[l]));
      ++count;
    }
  return count ? sum / double(count) : std::numeric_limits<double>::infinity();
}

/// Sum over ordered pairs of matched base vertices of their affinity (pair_affinity), divided by
/// (num_src^2 c): SolutionScore::consistency.
inline double consistency_score(const BaseAssignment& a, const Eigen::MatrixXd& Ds, const Eigen::MatrixXd& Dt,
                                const AffinityParameters& params, int num_src) {
  double sum = 0;
  for (int k = 0; k < a.size(); ++k)
    for (int l = 0; l < a.size(); ++l)
      if (k != l) sum += pair_affinity(Ds(a.src[k], a.src[l]), Dt(a.dst[k], a.dst[l]), params);
  return sum / (double(num_src) * num_src * params.c);
}

/// \brief Per-anchor orientation votes of an assignment between shapes A and B (orientation_votes
/// on the matched base vertices' positions and normals, neighbours by A's geodesics).
/// \param[out] weight optional #m triangle weight per anchor
/// \return #m votes in [-1, 1], in the order of the assignment's pairs
inline Eigen::VectorXd assignment_orientation_votes(const BaseAssignment& a, const SampledShape& A,
                                                    const SampledShape& B, const OrientationOptions& options,
                                                    Eigen::VectorXd* weight) {
  const int m = a.size();
  Eigen::MatrixXd ap(m, 3), an(m, 3), bp(m, 3), bn(m, 3), dist(m, m);
  for (int k = 0; k < m; ++k) {
    const int va = A.base_vertices[a.src[k]], vb = B.base_vertices[a.dst[k]];
    ap.row(k) = A.mesh.V.row(va);
    an.row(k) = A.normals.row(va);
    bp.row(k) = B.mesh.V.row(vb);
    bn.row(k) = B.normals.row(vb);
    for (int l = 0; l < m; ++l) dist(k, l) = A.base_distances(a.src[k], a.src[l]);
  }
  return orientation_votes(ap, an, bp, bn, dist, options, weight);
}

/// \brief Score a base assignment between A and B.
/// \param length_unit  divides the isometric error (sqrt of the source's surface area)
inline SolutionScore score_assignment(const BaseAssignment& a, const SampledShape& A, const SampledShape& B,
                                      const AffinityParameters& params, const OrientationOptions& orientation,
                                      double length_unit) {
  SolutionScore score;
  score.isometric_error = isometric_error(a, A.base_distances, B.base_distances) / length_unit;
  score.consistency = consistency_score(a, A.base_distances, B.base_distances, params, A.num_base());
  Eigen::VectorXd weight;
  const Eigen::VectorXd votes = assignment_orientation_votes(a, A, B, orientation, &weight);
  score.orientation = weight.sum() > 0 ? votes.dot(weight) / weight.sum() : 0.0;
  return score;
}

/// \brief The spectral assignment of one candidate set (paper Table 1): build the sparse M over
/// P, take its leading eigenvector (Spectra Lanczos), extract a conflict-free assignment greedily,
/// and score it.
/// \param P  candidate pairs (indices into A's and B's base-vertex lists)
/// \param length_unit  see score_assignment
/// \throw SolverError when the eigensolver fails
inline SpectralSolution solve_candidates(const CandidateSet& P, const SampledShape& A, const SampledShape& B,
                                         const AffinityParameters& params, const SolveOptions& options,
                                         double length_unit) {
  SpectralSolution out;
  const Eigen::SparseMatrix<double> M = affinity_matrix(P, A.base_distances, B.base_distances, params);
  out.stats.candidates = P.size();
  out.stats.nonzeros = M.nonZeros();
  Spectra::SparseSymMatProd<double> op(M);
  const LeadingEigen lead = leading_eigenvector(op, options.eigen);
  out.stats.eigen_iterations = lead.iterations;
  out.stats.eigenvalue = lead.value;
  out.assignment = greedy_assignment(P, lead.vector, A.num_base(), B.num_base(), options.assignment);
  out.stats.matched = out.assignment.size();
  out.score = score_assignment(out.assignment, A, B, params, options.orientation, length_unit);
  return out;
}

}  // namespace spectral_corr
