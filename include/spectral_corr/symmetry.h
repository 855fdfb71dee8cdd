#pragma once
/// \file symmetry.h
/// \brief Symmetry composition: candidate sets seeded by a solution composed with the source's
/// own intrinsic self-maps.
///
/// A near-symmetric shape has near-isometric self-maps sigma besides the identity: the left/right
/// mirror (orientation-reversing) and, for a human, the front/back half-turn (orientation-
/// preserving). A solution phi that is the true map g composed with one of them (phi = g o sigma,
/// everywhere or on most of the shape) is as consistent as g at long range; phi o sigma = g then.
/// The self-maps come from the same spectral assignment, from the source to itself (no new
/// geodesic solve); each composition seeds a fresh candidate set that the pipeline solves and
/// improves like any other hypothesis, and the selection (selection.h) decides.

#include <spectral_corr/alignment.h>
#include <spectral_corr/candidates.h>
#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/spectral_solve.h>

#include <Eigen/Core>
#include <algorithm>
#include <vector>

namespace spectral_corr {

/// Options of source_self_maps() and composed_candidates().
struct SymmetryOptions {
  /// The most consistent non-identity self-maps of the source kept for composition (0 = no
  /// symmetry composition).
  int max_self_maps = 3;
  /// Non-identity self-alignment hypotheses (best chamfer first) solved to find the self-maps.
  int self_alignments = 8;
  /// A self-map that moves the base vertices less than this many source sampling radii on
  /// average is the identity again (a small shift of it), not a symmetry.
  double min_mean_displacement = 4.0;
  /// A composed candidate set is tried only if at least this many source base vertices could be
  /// seeded (sigma(i) matched by phi); fewer cannot support a spectral solve.
  int min_seeds = 4;
  /// The most consistent solution is also cleaned towards the orientation opposite to its vote
  /// in this many orientation-filtered rounds (clean_towards_orientation, reassignment.h); the
  /// result is a hypothesis of its own and is composed with the self-maps too (0 = off).
  int opposite_rounds = 3;
  /// Composed candidate sets that go through the reassignment rounds: the most consistent after
  /// their first solve (0 = all). Of the six compositions (two solutions, three self-maps) only
  /// those with the most consistent self-map were ever judged best on TOSCA and FAUST 5k (208 of
  /// 209 pairs; bench/results/speed_2026-12-21.md), and their first solves rank above the others.
  int improve_best = 3;
};

/// A self-map of the source's base vertices with its consistency score.
struct SelfMap {
  BaseAssignment map;  ///< source base index → source base index
  double consistency = 0;
};

/// \brief The source's intrinsic self-maps: the spectral assignment from the source to itself
/// over its own self-alignment hypotheses (the identity rotation skipped), self-maps that are the identity
/// again dropped, the most consistent kept (at most options.max_self_maps), most consistent first.
/// \param embedding  #N by 3 MDS embedding of the source base vertices
/// \param unit       source length unit (sqrt of its surface area)
/// \param radius     source sampling radius (mesh units)
/// \param threads    the self-alignments are solved side by side on this many threads
inline std::vector<SelfMap> source_self_maps(const Eigen::MatrixXd& embedding, const SampledShape& src, double unit,
                                             double radius, const AffinityParameters& params,
                                             const AlignmentOptions& alignment, const CandidateOptions& candidates,
                                             const SolveOptions& solve, const SymmetryOptions& options,
                                             int threads = 1) {
  const Alignment self = align_embeddings(embedding, embedding, unit, unit, alignment);
  std::vector<size_t> tried;  // the first self_alignments hypotheses other than the identity
  for (size_t h = 0; h < self.hypotheses.size() && static_cast<int>(tried.size()) < options.self_alignments; ++h)
    // the identity rotation maps the embedding onto itself: skip it (by its rotation, not by a
    // near-zero chamfer, which an exactly symmetric shape's mirror also has)
    if (!(self.hypotheses[h].rotation == Eigen::Matrix3d::Identity())) tried.push_back(h);
  std::vector<SpectralSolution> solved(tried.size());
  parallel_for_each(static_cast<int>(tried.size()), threads, [&](int t) {
    const CandidateSet P = nearest_candidates(self.aligned_src(tried[t]), self.dst_points, candidates);
    solved[t] = solve_candidates(P, src, src, params, solve, unit);
  });
  std::vector<SelfMap> maps;
  for (SpectralSolution& sigma : solved) {
    const BaseAssignment& s = sigma.assignment;
    double moved = 0;
    for (int q = 0; q < s.size(); ++q) moved += src.base_distances(s.src[q], s.dst[q]);
    if (s.size() == 0 || moved / double(s.size()) < options.min_mean_displacement * radius) continue;
    maps.push_back({std::move(sigma.assignment), sigma.score.consistency});
  }
  std::stable_sort(maps.begin(), maps.end(),
                   [](const SelfMap& x, const SelfMap& y) { return x.consistency > y.consistency; });
  const size_t keep = std::max(0, options.max_self_maps);
  if (maps.size() > keep) maps.resize(keep);
  return maps;
}

/// A candidate set seeded by phi o sigma.
struct ComposedCandidates {
  CandidateSet candidates;
  int seeds = 0;  ///< source base vertices i whose sigma(i) phi matches
};

/// \brief For each self-map sigma, the candidate set of phi o sigma: source base vertex i gets the
/// k target base vertices geodesically nearest to phi(sigma(i)) (ties by index). Sets with fewer
/// than options.min_seeds seeded vertices are left out.
/// \param phi          a solution, source → target base indices
/// \param dst_distances #Nt by #Nt target base-to-base distances (in source units)
/// \param num_src      #Ns source base vertices
/// \param k            candidates per source base vertex (clamped to [1, #Nt])
inline std::vector<ComposedCandidates> composed_candidates(const BaseAssignment& phi,
                                                           const std::vector<SelfMap>& self_maps,
                                                           const Eigen::MatrixXd& dst_distances, int num_src, int k,
                                                           const SymmetryOptions& options) {
  const int num_dst = static_cast<int>(dst_distances.rows());
  k = std::max(1, std::min(k, num_dst));
  std::vector<int> image(num_src, -1);  // phi on source base indices
  for (int q = 0; q < phi.size(); ++q) image[phi.src[q]] = phi.dst[q];
  std::vector<ComposedCandidates> out;
  std::vector<int> nearest;
  for (const SelfMap& sigma : self_maps) {
    std::vector<int> ps, pd;
    int seeds = 0;
    for (int q = 0; q < sigma.map.size(); ++q) {
      const int i = sigma.map.src[q], j = image[sigma.map.dst[q]];
      if (j < 0) continue;
      ++seeds;
      k_smallest(num_dst, k, [&](int x) { return dst_distances(j, x); }, nearest);
      for (int c = 0; c < k; ++c) {
        ps.push_back(i);
        pd.push_back(nearest[c]);
      }
    }
    if (seeds < options.min_seeds) continue;
    ComposedCandidates composed;
    composed.candidates.src = Eigen::Map<Eigen::VectorXi>(ps.data(), ps.size());
    composed.candidates.dst = Eigen::Map<Eigen::VectorXi>(pd.data(), pd.size());
    composed.seeds = seeds;
    out.push_back(std::move(composed));
  }
  return out;
}

}  // namespace spectral_corr
