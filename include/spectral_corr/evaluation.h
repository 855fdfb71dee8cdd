#pragma once
/// \file evaluation.h
/// \brief The Princeton protocol (Kim, Lipman, Funkhouser 2011): geodesic error of a map on the
/// target, normalized by sqrt(area), with the left/right symmetric flip optionally accepted.

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace spectral_corr {

/// Ground-truth pairs to evaluate: source vertex src[k] should map to target vertex dst[k];
/// dst_sym[k] (optional, same length or empty) is its left/right mirror point on the target.
struct GroundTruth {
  std::vector<int> src, dst, dst_sym;
  size_t size() const { return src.size(); }
};

/// Summary of one evaluated map.
struct Evaluation {
  size_t points = 0;             ///< evaluated points
  double mean = 0, median = 0;   ///< of the reported errors (direct, or mirrored when that is better)
  double within_005 = 0, within_010 = 0, within_025 = 0;  ///< fraction of points with error <= threshold
  bool flipped = false;          ///< the mirrored ground truth fits better (and was reported)
  bool symmetry_used = false;    ///< a mirrored ground truth was given
  double mean_direct = 0;        ///< mean error against the direct ground truth (flips not accepted)
  double mean_mirrored = std::numeric_limits<double>::quiet_NaN();  ///< against the mirrored one
  std::vector<double> errors;    ///< per point, of the reported variant, same order as the ground truth
  /// Cumulative curve: fraction of points with error <= t for t = 0, step, 2 step, ... max.
  std::vector<std::pair<double, double>> curve(double step = 0.005, double max = 0.25) const {
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    std::vector<std::pair<double, double>> out;
    const int n = static_cast<int>(std::lround(max / step));
    for (int i = 0; i <= n; ++i) {
      const double t = i * step;
      const double frac = e.empty() ? 0.0
                                    : double(std::upper_bound(e.begin(), e.end(), t + 1e-12) - e.begin()) / e.size();
      out.emplace_back(t, frac);
    }
    return out;
  }
};

namespace detail {
inline void summarize(Evaluation& ev, const std::vector<double>& e) {
  ev.errors = e;
  ev.points = e.size();
  if (e.empty()) return;
  double sum = 0;
  size_t a = 0, b = 0, c = 0;
  for (double x : e) {
    sum += x;
    a += x <= 0.05;
    b += x <= 0.10;
    c += x <= 0.25;
  }
  ev.mean = sum / e.size();
  std::vector<double> s = e;
  std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
  ev.median = s[s.size() / 2];
  if (s.size() % 2 == 0) ev.median = 0.5 * (ev.median + *std::max_element(s.begin(), s.begin() + s.size() / 2));
  ev.within_005 = double(a) / e.size();
  ev.within_010 = double(b) / e.size();
  ev.within_025 = double(c) / e.size();
}
}  // namespace detail

/// \brief Evaluate a dense map against ground truth with the Princeton measure.
///
/// One geodesic solve per distinct predicted target vertex (its row gives the error against
/// both the direct and the mirrored true image). A source vertex the map leaves unmatched
/// (-1) or sends out of range counts as error 1 (normalized units), and so does a target in
/// another connected component (infinite distance); other errors are not clipped.
/// \tparam Solver  `Eigen::VectorXd distances_from(int) const` on the target mesh
/// \param map           #Vs target vertex per source vertex
/// \param gt            pairs to evaluate (indices checked against the map and the target)
/// \param dst_solver    geodesic solver of the target
/// \param dst_area      surface area of the target
/// \param threads       worker threads for the solves, below 1 means 1 (Solver::distances_from must be
///                      thread-safe)
/// \throw InvalidInputError for indices out of range or inconsistent sizes
template <class Solver>
Evaluation evaluate_map(const VertexMap& map, const GroundTruth& gt, const Solver& dst_solver, double dst_area,
                        int threads = 1) {
  const Eigen::Index nt = dst_solver.num_vertices();
  if (!(dst_area > 0)) throw InvalidInputError("evaluate_map: target area must be positive");
  if (gt.dst.size() != gt.src.size() || (!gt.dst_sym.empty() && gt.dst_sym.size() != gt.src.size()))
    throw InvalidInputError("evaluate_map: ground-truth lists differ in length");
  for (size_t k = 0; k < gt.size(); ++k) {
    if (gt.src[k] < 0 || gt.src[k] >= map.size())
      throw InvalidInputError("evaluate_map: ground-truth source vertex " + std::to_string(gt.src[k]) +
                              " out of range [0, " + std::to_string(map.size()) + ")");
    if (gt.dst[k] < 0 || gt.dst[k] >= nt || (!gt.dst_sym.empty() && (gt.dst_sym[k] < 0 || gt.dst_sym[k] >= nt)))
      throw InvalidInputError("evaluate_map: ground-truth target vertex out of range at pair " + std::to_string(k));
  }
  const double unit = std::sqrt(dst_area);
  // distinct predicted vertices -> one row each
  std::vector<int> sources;
  std::map<int, size_t> row_of;
  for (size_t k = 0; k < gt.size(); ++k) {
    const int p = map(gt.src[k]);
    if (p >= 0 && p < nt && row_of.emplace(p, sources.size()).second) sources.push_back(p);
  }
  std::vector<double> direct(gt.size(), 1.0), mirrored(gt.size(), 1.0);
  // Only the entries at the true images are needed: gather them per row instead of storing rows.
  std::vector<std::vector<size_t>> pairs_of(sources.size());
  for (size_t k = 0; k < gt.size(); ++k) {
    const int p = map(gt.src[k]);
    if (p >= 0 && p < nt) pairs_of[row_of[p]].push_back(k);
  }
  // threads <= 0 means one thread here (not all cores, as resolve_threads would make it)
  parallel_for(sources.size(), std::max(1, threads), [&](size_t begin, size_t end) {
    for (size_t r = begin; r < end; ++r) {
      const Eigen::VectorXd d = dst_solver.distances_from(sources[r]);
      for (size_t k : pairs_of[r]) {
        const double e = d(gt.dst[k]);
        direct[k] = std::isfinite(e) ? e / unit : 1.0;
        if (!gt.dst_sym.empty()) {
          const double es = d(gt.dst_sym[k]);
          mirrored[k] = std::isfinite(es) ? es / unit : 1.0;
        }
      }
    }
  });

  // Report the direct scores, or the mirrored ones when they fit better (the flip is accepted).
  Evaluation direct_ev, mirrored_ev;
  detail::summarize(direct_ev, direct);
  const bool symmetry = !gt.dst_sym.empty();
  if (symmetry) detail::summarize(mirrored_ev, mirrored);
  Evaluation& ev = (symmetry && mirrored_ev.mean < direct_ev.mean) ? mirrored_ev : direct_ev;
  ev.flipped = &ev == &mirrored_ev;
  ev.symmetry_used = symmetry;
  ev.mean_direct = direct_ev.mean;
  if (symmetry) ev.mean_mirrored = mirrored_ev.mean;
  return ev;
}

/// Identity ground truth on the first n vertices (meshes with the same connectivity), with an
/// optional per-vertex symmetry map of the target (sym[i] = mirror vertex of i, 0-based; empty = none).
inline GroundTruth identity_ground_truth(Eigen::Index n, const std::vector<int>& sym = {}) {
  GroundTruth gt;
  for (Eigen::Index i = 0; i < n; ++i) {
    gt.src.push_back(static_cast<int>(i));
    gt.dst.push_back(static_cast<int>(i));
    if (!sym.empty()) gt.dst_sym.push_back(sym.at(static_cast<size_t>(i)));
  }
  return gt;
}

}  // namespace spectral_corr
