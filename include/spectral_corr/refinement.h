#pragma once
/// \file refinement.h
/// \brief Anchor refinement: move each matched target anchor off the coarse base-vertex grid
/// to the vertex that best agrees with its neighbours' distances (geodesic multilateration).
///
/// After the spectral assignment, a source base vertex s_k is matched to a target *base
/// vertex* t_k, which lies anywhere within the target's sampling radius r of the true image
/// (the two samplings are independent). That offset, about r/2 on average, would bound the
/// accuracy of every later stage. The true image w of s_k satisfies
/// g_T(t_l, w) ≈ g_S(s_l, s_k) for the neighbouring anchors l; the offsets of the neighbours
/// are independent, so the least-squares solution over many of them is far more accurate than
/// any single anchor. Each round needs one new geodesic row per anchor (from its new image);
/// the source side needs none.

#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of refine_anchor_images.
struct RefinementOptions {
  /// Refinement rounds (each computes one target row per anchor); 0 = off. One round since
  /// 2026-12-18: with the spectral refinement after it, rounds 2 and 3 changed nothing measurable
  /// (161 FAUST pairs: the same 17 wrong, mean direct 0.0679 either way; TOSCA 5k 0.0188 either
  /// way; TOSCA full resolution 0.0286 -> 0.0285) and cost ~0.2 s per 5k pair.
  int iterations = 1;
  int neighbours = 1000;       ///< nearest anchors (source geodesic distance) voting for each anchor; clamped to all
  /// Weight each voter by 1 / (d^2 + r^2), d its source distance: isometric distortion grows with
  /// distance, so this is the inverse variance, and far voters still pin down a global slide
  /// that near voters cannot see.
  bool inverse_distance_weights = true;
  double search_factor = 1.5;  ///< the new image lies within search_factor * r of the current one
};

/// \brief One refinement round.
/// \param anchor_src_rows  #m by #Vs source geodesic rows of the anchors (row k from source anchor k)
/// \param anchor_src_vertex #m source vertex of each anchor (to read anchor-to-anchor distances)
/// \param anchor_dst_rows  #m by #Vt target geodesic rows from the current anchor images
/// \param anchor_dst_vertex #m current target vertex of each anchor
/// \param dst_radius       target sampling radius (same units as the rows)
/// \return #m new target vertex per anchor
inline std::vector<int> refine_anchor_images(const Eigen::MatrixXd& anchor_src_rows,
                                             const std::vector<int>& anchor_src_vertex,
                                             const Eigen::MatrixXd& anchor_dst_rows,
                                             const std::vector<int>& anchor_dst_vertex, double dst_radius,
                                             const RefinementOptions& options = {}) {
  const Eigen::Index m = anchor_src_rows.rows(), nvt = anchor_dst_rows.cols();
  if (m != static_cast<Eigen::Index>(anchor_src_vertex.size()) || m != anchor_dst_rows.rows() ||
      m != static_cast<Eigen::Index>(anchor_dst_vertex.size()))
    throw InvalidInputError("refine_anchor_images: anchor lists differ in length");
  std::vector<int> out(anchor_dst_vertex);
  if (m < 4) return out;
  const int nn = static_cast<int>(std::min<Eigen::Index>(options.neighbours, m - 1));
  const double search = options.search_factor * dst_radius;
  // anchor-to-anchor source distances (symmetrised: heat distances are not exactly symmetric)
  Eigen::MatrixXd A(m, m);
  for (Eigen::Index k = 0; k < m; ++k)
    for (Eigen::Index l = 0; l < m; ++l) A(k, l) = anchor_src_rows(k, anchor_src_vertex[l]);
  A = 0.5 * (A + A.transpose()).eval();
  std::vector<int> order;
  for (Eigen::Index k = 0; k < m; ++k) {
    k_smallest(static_cast<int>(m), nn + 1, [&](int x) { return A(k, x); }, order);
    std::vector<int> voters;
    std::vector<double> weight;
    for (int i = 0; i <= nn && static_cast<int>(voters.size()) < nn; ++i)
      if (order[i] != k) {
        const int l = order[i];
        voters.push_back(l);
        weight.push_back(options.inverse_distance_weights ? 1.0 / (A(k, l) * A(k, l) + dst_radius * dst_radius) : 1.0);
      }
    double best = std::numeric_limits<double>::infinity();
    int best_w = anchor_dst_vertex[k];
    for (Eigen::Index w = 0; w < nvt; ++w) {
      if (!(anchor_dst_rows(k, w) <= search)) continue;
      double cost = 0;
      for (size_t i = 0; i < voters.size(); ++i) {
        const double d = A(k, voters[i]) - anchor_dst_rows(voters[i], w);
        cost += weight[i] * d * d;
        if (cost >= best) break;
      }
      if (cost < best) {
        best = cost;
        best_w = static_cast<int>(w);
      }
    }
    out[k] = best_w;
  }
  return out;
}

/// \brief Geodesic rows from several sources on up to \p threads threads: row i is
/// solver.distances_from(sources[i]) (Solver::distances_from(int) must be const and thread-safe).
/// \return #sources by #V
template <class Solver>
Eigen::MatrixXd distance_rows(const Solver& solver, const std::vector<int>& sources, int threads) {
  Eigen::MatrixXd rows(sources.size(), solver.num_vertices());
  parallel_for(static_cast<int>(sources.size()), threads, [&](int begin, int end) {
    for (int i = begin; i < end; ++i) rows.row(i) = solver.distances_from(sources[i]).transpose();
  });
  return rows;
}

/// The matched anchors of a base assignment with their geodesic rows.
struct MatchedAnchors {
  std::vector<int> src_vertex;  ///< #m source vertex of each anchor
  std::vector<int> dst_vertex;  ///< #m target vertex of each anchor
  Eigen::MatrixXd src_rows;     ///< #m by #Vs source geodesic rows from them
  Eigen::MatrixXd dst_rows;     ///< #m by #Vt target geodesic rows from them, multiplied by the scale
  int refinement_rounds = 0;    ///< refine_anchors() rounds that moved at least one anchor
};

/// \brief Anchors of base pairs (src_base[k], dst_base[k]) (indices into the two base-vertex
/// lists), with their rows taken from the samplings' distance rows (no new solve).
/// \param src_base_vertices, dst_base_vertices  vertex ids of the base vertices
/// \param src_base_rows  #Ns by #Vs rows of the source base vertices; dst_base_rows likewise
/// \param scale  target-to-source length ratio applied to the target rows
inline MatchedAnchors matched_anchors(const std::vector<int>& src_base, const std::vector<int>& dst_base,
                                      const std::vector<int>& src_base_vertices, const Eigen::MatrixXd& src_base_rows,
                                      const std::vector<int>& dst_base_vertices, const Eigen::MatrixXd& dst_base_rows,
                                      double scale) {
  if (src_base.size() != dst_base.size()) throw InvalidInputError("matched_anchors: pair lists differ in length");
  const int m = static_cast<int>(src_base.size());
  MatchedAnchors a;
  a.src_vertex.resize(m);
  a.dst_vertex.resize(m);
  a.src_rows.resize(m, src_base_rows.cols());
  a.dst_rows.resize(m, dst_base_rows.cols());
  for (int k = 0; k < m; ++k) {
    a.src_vertex[k] = src_base_vertices[src_base[k]];
    a.dst_vertex[k] = dst_base_vertices[dst_base[k]];
  }
  // column by column: the rows of these column-major matrices are strided, and gathering them row
  // by row touched a new cache line per entry (a tenth of a second per call at 400 by 5k)
  for (Eigen::Index c = 0; c < src_base_rows.cols(); ++c)
    for (int k = 0; k < m; ++k) a.src_rows(k, c) = src_base_rows(src_base[k], c);
  for (Eigen::Index c = 0; c < dst_base_rows.cols(); ++c)
    for (int k = 0; k < m; ++k) a.dst_rows(k, c) = dst_base_rows(dst_base[k], c) * scale;
  return a;
}

/// \brief The refinement driver: up to options.iterations rounds of refine_anchor_images(), each
/// followed by one new target row per anchor that moved; stops early once no anchor moves.
/// \param anchors     matched anchors with their rows (target rows already multiplied by \p scale)
/// \param dst_solver  target geodesic solver (fresh rows), Solver as in distance_rows
/// \param scale       target-to-source length ratio applied to every fresh row
/// \param dst_radius  target sampling radius, in source units
/// \param progress    called with one line per round (may be empty)
template <class Solver>
MatchedAnchors refine_anchors(MatchedAnchors anchors, const Solver& dst_solver, double scale, double dst_radius,
                              const RefinementOptions& options, int threads, const ProgressFn& progress) {
  MatchedAnchors out = std::move(anchors);
  const size_t m = out.dst_vertex.size();
  for (int it = 0; it < options.iterations; ++it) {
    if (progress)
      progress("refining anchors, round " + std::to_string(it + 1) + "/" + std::to_string(options.iterations));
    const std::vector<int> moved =
        refine_anchor_images(out.src_rows, out.src_vertex, out.dst_rows, out.dst_vertex, dst_radius, options);
    std::vector<int> changed, sources;
    for (size_t k = 0; k < m; ++k)
      if (moved[k] != out.dst_vertex[k]) {
        changed.push_back(static_cast<int>(k));
        sources.push_back(moved[k]);
      }
    if (changed.empty()) break;
    const Eigen::MatrixXd fresh = distance_rows(dst_solver, sources, threads);
    for (size_t i = 0; i < changed.size(); ++i) {
      out.dst_rows.row(changed[i]) = fresh.row(i) * scale;
      out.dst_vertex[changed[i]] = moved[changed[i]];
    }
    ++out.refinement_rounds;
  }
  return out;
}

}  // namespace spectral_corr
