#pragma once
/// \file affinity.h
/// \brief The pairwise affinity matrix M over the candidate pairs (paper section 3, equation 2).
///
/// M(p, q) = max(0, c - |g_S(s_p, s_q) - g_T(t_p, t_q)|) for compatible pairs, 0 for conflicting
/// ones (same source and different target, or same target and different source), diagonal from
/// local features (0, as in the paper). M is symmetric and non-negative, so its leading
/// eigenvector can be taken non-negative (Perron-Frobenius).
///
/// Three interchangeable representations, all Spectra operators (rows(), cols(),
/// perform_op(const double* x, double* y) const):
///  - affinity_matrix(): Eigen sparse, built once (wrap in Spectra::SparseSymMatProd);
///  - AffinityOperator: matrix-free, recomputes entries in every product (no |P|^2 storage);
///  - dense, for tests: Eigen::MatrixXd(affinity_matrix(...)).

#include <spectral_corr/candidates.h>
#include <spectral_corr/exceptions.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of the affinity matrix.
struct AffinityOptions {
  /// The constant c of equation (2), as a multiple of the sampling radius r (c = c_factor * r).
  /// Pairs whose distance mismatch exceeds c get 0, which is what makes M sparse.
  double c_factor = 2.5;
  /// Only pairs whose two source points lie within this many radii of each other interact
  /// (0 = unlimited, the paper). A locality bound: far pairs carry the most non-isometric
  /// distortion and the least information per entry, and dropping them makes M sparse by design
  /// (~10 % non-zero at 5 radii instead of ~90 %). Locally the true map is far more consistent
  /// than its symmetric look-alikes (TOSCA michael0 -> michael19 over pairs within ~2 radii: 0.94
  /// vs 0.78 of the maximum), while over all pairs the two tie (0.77 vs 0.77).
  double neighbourhood_factor = 5.0;
  /// Distortion tolerated in proportion to distance: the cut-off for a pair at source distance
  /// d is c + relative_tolerance * d (0 = the paper's constant c). Near-isometric deformations
  /// stretch long geodesics by a few percent, which at long range exceeds any c that still
  /// separates nearby points; a proportional term keeps far pairs informative without letting
  /// them outvote the near ones.
  double relative_tolerance = 0.0;
  /// Diagonal value for every candidate (local-feature similarity; 0 in the paper).
  double diagonal = 0.0;
};

/// The numbers that define M, resolved from options and the sampling radius.
struct AffinityParameters {
  double c = 0.0;              ///< compatibility constant, mesh units
  double max_src_distance = std::numeric_limits<double>::infinity();  ///< locality bound, mesh units
  double relative_tolerance = 0.0;  ///< see AffinityOptions
  double diagonal = 0.0;
};

inline AffinityParameters resolve_affinity(const AffinityOptions& o, double radius) {
  if (!(radius > 0)) throw InvalidInputError("affinity: sampling radius must be positive, got " + std::to_string(radius));
  if (!(o.c_factor > 0)) throw InvalidInputError("affinity: c_factor must be positive, got " + std::to_string(o.c_factor));
  AffinityParameters p;
  p.c = o.c_factor * radius;
  if (o.neighbourhood_factor > 0) p.max_src_distance = o.neighbourhood_factor * radius;
  if (!(o.relative_tolerance >= 0))
    throw InvalidInputError("affinity: relative_tolerance must be >= 0, got " + std::to_string(o.relative_tolerance));
  p.relative_tolerance = o.relative_tolerance;
  p.diagonal = o.diagonal;
  return p;
}

/// \brief Compatibility of two assignments whose source points are gs apart and whose target
/// points are gt apart: max(0, c - |gs - gt|) for the paper's constant cut-off; with a
/// relative tolerance the cut-off grows to tol = c + relative_tolerance * gs and the value is
/// scaled by c / tol, so a perfect pair is worth c at any distance. 0 beyond the locality bound.
inline double pair_affinity(double gs, double gt, const AffinityParameters& a) {
  if (gs > a.max_src_distance) return 0.0;
  const double tol = a.c + a.relative_tolerance * gs;
  const double w = tol - std::abs(gs - gt);
  return w > 0 ? w * (a.c / tol) : 0.0;
}

/// Entry M(p, q) for p != q. Ds, Dt: base-to-base distances of source and target.
template <class DS, class DT>
inline double affinity_entry(const CandidateSet& P, Eigen::Index p, Eigen::Index q, const DS& Ds, const DT& Dt,
                             const AffinityParameters& a) {
  const int sp = P.src(p), sq = P.src(q), tp = P.dst(p), tq = P.dst(q);
  if (sp == sq || tp == tq) return 0.0;  // conflicting (or identical) assignments
  return pair_affinity(Ds(sp, sq), Dt(tp, tq), a);
}

/// \brief Build M as an Eigen sparse matrix (column by column, no triplet list).
/// \param P   candidate pairs (#P)
/// \param Ds  #Ns by #Ns source base-to-base geodesic distances
/// \param Dt  #Nt by #Nt target base-to-base geodesic distances
/// \return #P by #P non-negative, symmetric when Ds and Dt are (the pipeline's are symmetrised)
template <class DerivedS, class DerivedT>
Eigen::SparseMatrix<double> affinity_matrix(const CandidateSet& P, const Eigen::MatrixBase<DerivedS>& Ds,
                                            const Eigen::MatrixBase<DerivedT>& Dt, const AffinityParameters& a) {
  const int n = P.size();
  std::vector<double> values;
  std::vector<int> rows;
  std::vector<int> outer(static_cast<size_t>(n) + 1, 0);
  // Exactly symmetric distances give an exactly symmetric M (entry (p, q) and entry (q, p) are
  // pair_affinity of the same two numbers): then only the entries below the diagonal are
  // evaluated, half the work, and the matrix is that triangle plus its transpose, bit for bit the
  // full evaluation. Otherwise every entry is evaluated.
  const bool symmetric = Ds.derived() == Ds.derived().transpose() && Dt.derived() == Dt.derived().transpose();
  // Only candidates whose sources lie within the locality bound of q's source can be non-zero
  // in column q (pair_affinity is exactly 0 beyond it): for each source, the rows of its
  // columns, ascending (the same entries, in the same order, as a scan over every row).
  const int num_src = n > 0 ? P.src.maxCoeff() + 1 : 0;
  std::vector<std::vector<int>> of_source(num_src), rows_of_source(num_src);
  std::vector<char> rows_ready(num_src, 0);
  for (int p = 0; p < n; ++p) of_source[P.src(p)].push_back(p);
  for (int q = 0; q < n; ++q) {
    const int sq = P.src(q);
    std::vector<int>& candidates = rows_of_source[sq];
    if (!rows_ready[sq]) {
      for (int i = 0; i < num_src; ++i)
        if (!of_source[i].empty() && (i == sq || !(Ds.derived()(i, sq) > a.max_src_distance)))
          candidates.insert(candidates.end(), of_source[i].begin(), of_source[i].end());
      if (!std::is_sorted(candidates.begin(), candidates.end())) std::sort(candidates.begin(), candidates.end());
      rows_ready[sq] = 1;
    }
    auto p_begin = candidates.begin();
    if (symmetric) p_begin = std::upper_bound(candidates.begin(), candidates.end(), q);  // rows p > q
    for (auto it = p_begin; it != candidates.end(); ++it) {
      const int p = *it;
      const double w = (p == q) ? a.diagonal : affinity_entry(P, p, q, Ds.derived(), Dt.derived(), a);
      if (w > 0) {
        rows.push_back(p);
        values.push_back(w);
      }
    }
    outer[static_cast<size_t>(q) + 1] = static_cast<int>(rows.size());
  }
  Eigen::SparseMatrix<double> out(n, n);
  if (!symmetric) {
    out = Eigen::Map<const Eigen::SparseMatrix<double>>(n, n, static_cast<Eigen::Index>(values.size()), outer.data(),
                                                        rows.data(), values.data());
    return out;
  }
  // The full matrix from the strict lower triangle L, column by column: column q holds the
  // upper entries (row p < q: L's entry (q, p), scattered from column p of L in ascending p, so
  // ascending rows), then the diagonal, then L's own column q. Each entry is one evaluated value.
  const bool with_diagonal = a.diagonal > 0;
  std::vector<int> upper_count(static_cast<size_t>(n), 0);
  for (const int r : rows) ++upper_count[static_cast<size_t>(r)];
  out.resizeNonZeros(static_cast<Eigen::Index>(2 * rows.size() + (with_diagonal ? n : 0)));
  int* out_outer = out.outerIndexPtr();
  int* out_rows = out.innerIndexPtr();
  double* out_values = out.valuePtr();
  out_outer[0] = 0;
  for (int q = 0; q < n; ++q)
    out_outer[q + 1] = out_outer[q] + upper_count[static_cast<size_t>(q)] + (with_diagonal ? 1 : 0) +
                       (outer[static_cast<size_t>(q) + 1] - outer[static_cast<size_t>(q)]);
  std::vector<int> next(out_outer, out_outer + n);  // the next free upper slot of each column
  for (int p = 0; p < n; ++p)
    for (int e = outer[static_cast<size_t>(p)]; e < outer[static_cast<size_t>(p) + 1]; ++e) {
      const int q = rows[static_cast<size_t>(e)];  // entry (q, p) of L is entry (p, q) above the diagonal
      out_rows[next[static_cast<size_t>(q)]] = p;
      out_values[next[static_cast<size_t>(q)]++] = values[static_cast<size_t>(e)];
    }
  for (int q = 0; q < n; ++q) {
    int at = next[static_cast<size_t>(q)];
    if (with_diagonal) out_rows[at] = q, out_values[at++] = a.diagonal;
    for (int e = outer[static_cast<size_t>(q)]; e < outer[static_cast<size_t>(q) + 1]; ++e)
      out_rows[at] = rows[static_cast<size_t>(e)], out_values[at++] = values[static_cast<size_t>(e)];
  }
  return out;
}

/// \brief Matrix-free M: each product recomputes the entries from the two distance matrices.
/// Memory O(#P) instead of O(nnz); a product costs O(#P^2). Satisfies Spectra's operator concept.
template <class MatS = Eigen::MatrixXd, class MatT = Eigen::MatrixXd>
class AffinityOperator {
 public:
  using Scalar = double;
  AffinityOperator(const CandidateSet& P, const MatS& Ds, const MatT& Dt, const AffinityParameters& a)
      : P_(P), Ds_(Ds), Dt_(Dt), a_(a) {}
  Eigen::Index rows() const { return P_.size(); }
  Eigen::Index cols() const { return P_.size(); }
  /// y = M x
  void perform_op(const double* x, double* y) const {
    const Eigen::Index n = P_.size();
    for (Eigen::Index p = 0; p < n; ++p) {
      double acc = a_.diagonal * x[p];
      for (Eigen::Index q = 0; q < n; ++q)
        if (q != p) acc += affinity_entry(P_, p, q, Ds_, Dt_, a_) * x[q];
      y[p] = acc;
    }
  }

 private:
  const CandidateSet& P_;
  const MatS& Ds_;
  const MatT& Dt_;
  AffinityParameters a_;
};

}  // namespace spectral_corr
