#pragma once
/// \file dense_map.h
/// \brief Extension of the base-vertex map to every source vertex by geodesic signatures.
///
/// Each source vertex v is described by its geodesic distances to its nearest matched anchors
/// (the "signature"); its image is the target vertex whose distances to the images of those
/// anchors match best in the least-squares sense (geodesic multilateration). Only near anchors
/// are used because isometric distortion grows with distance, and the search is restricted to
/// a geodesic disk around the image of the nearest anchor. It reads only rows computed before:
/// the source rows of the sampling stage and the target rows from the refined anchor images
/// (refinement.h); it solves no geodesics of its own.

#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

namespace spectral_corr {

/// Options of dense_map.
struct DenseMapOptions {
  int num_anchors = 16;        ///< nearest matched anchors in each signature
  /// The image of v is searched within d(v, nearest anchor) + slack_factor * r of the image of
  /// its nearest anchor (r: the target's sampling radius). Larger is safer and slower.
  double slack_factor = 2.0;
};

/// \brief Dense map of every source vertex from matched anchors.
/// \param S  #m by #Vs geodesic distances from the source anchors: S(k, v) = d_S(anchor k, v)
/// \param T  #m by #Vt geodesic distances from their target images (row k matches row k), in
///           the source's length units
/// \param dst_radius sampling radius of the target (same units)
/// \param threads    worker threads (0 = hardware concurrency); the result does not depend on it
/// \return #Vs target vertex per source vertex; -1 for a source vertex that no anchor reaches
///         (another connected component)
/// \throw InvalidInputError when there is no anchor or the row counts differ
inline VertexMap dense_map(const Eigen::MatrixXd& S, const Eigen::MatrixXd& T, double dst_radius,
                           const DenseMapOptions& options = {}, int threads = 1) {
  if (S.rows() == 0 || T.rows() != S.rows()) throw InvalidInputError("dense_map: no matched anchors");
  const size_t m = S.rows();
  const Eigen::Index nvs = S.cols(), nvt = T.cols();
  const int na = std::max(1, std::min<int>(options.num_anchors, static_cast<int>(m)));
  const double slack = options.slack_factor * dst_radius;

  // 1. Each source vertex's signature anchors (nearest first) and its search limit.
  const int num_anchors = static_cast<int>(m);
  std::vector<int> signature(static_cast<size_t>(nvs) * na);  // na anchors per source vertex
  std::vector<double> limit(nvs);                             // +inf: unreachable, mapped to -1
  parallel_for(nvs, threads, [&](Eigen::Index begin, Eigen::Index end) {
    std::vector<int> anchors;
    for (Eigen::Index v = begin; v < end; ++v) {
      k_smallest(num_anchors, na, [&](int k) { return S(k, v); }, anchors);
      std::copy(anchors.begin(), anchors.begin() + na, signature.begin() + v * na);
      const double d1 = S(anchors[0], v);
      limit[v] = std::isfinite(d1) ? d1 + slack : std::numeric_limits<double>::infinity();
    }
  });
  // 2. For each anchor image, the target vertices within the largest limit any vertex searches
  //    around it, ordered by distance (each search is a prefix). The nearest vertex is always
  //    kept, so every search has a fallback, as with the full order.
  std::vector<double> reach(m, -std::numeric_limits<double>::infinity());
  for (Eigen::Index v = 0; v < nvs; ++v)
    if (std::isfinite(limit[v])) {
      const int k1 = signature[v * na];
      reach[k1] = std::max(reach[k1], limit[v]);
    }
  std::vector<std::vector<int>> by_distance(m);
  parallel_for(num_anchors, threads, [&](int begin, int end) {
    for (int k = begin; k < end; ++k) {
      if (!(reach[k] > -std::numeric_limits<double>::infinity())) continue;  // no vertex searches here
      std::vector<int>& order = by_distance[k];
      Eigen::Index nearest = 0;
      for (Eigen::Index w = 0; w < nvt; ++w) {
        if (T(k, w) <= reach[k]) order.push_back(static_cast<int>(w));
        if (T(k, w) < T(k, nearest)) nearest = w;
      }
      if (std::find(order.begin(), order.end(), nearest) == order.end()) order.push_back(static_cast<int>(nearest));
      std::sort(order.begin(), order.end(), [&](int a, int b) { return T(k, a) < T(k, b) || (T(k, a) == T(k, b) && a < b); });
    }
  });

  // 3. The image of v: the vertex in its disk whose distances to the signature anchors' images
  //    match v's best (least squares), the search pruned by the best cost so far.
  VertexMap map(nvs);
  parallel_for(nvs, threads, [&](Eigen::Index begin, Eigen::Index end) {
    for (Eigen::Index v = begin; v < end; ++v) {
      if (!std::isfinite(limit[v])) {
        map(v) = -1;
        continue;
      }
      const int* anchors = signature.data() + v * na;
      const int k1 = anchors[0];
      const auto& order = by_distance[k1];
      double best = std::numeric_limits<double>::infinity();
      int best_w = order[0];
      const double d1 = S(k1, v);
      for (int w : order) {
        if (T(k1, w) > limit[v]) break;
        // the first term of the cost, (d1 - T(k1, w))^2, only grows from here on (T ascending):
        // once it alone reaches the best cost, no later vertex can beat it
        if (T(k1, w) > d1 && (d1 - T(k1, w)) * (d1 - T(k1, w)) >= best) break;
        double cost = 0.0;
        for (int j = 0; j < na && cost < best; ++j) {
          const double diff = S(anchors[j], v) - T(anchors[j], w);
          cost += diff * diff;
        }
        if (cost < best) {
          best = cost;
          best_w = w;
        }
      }
      map(v) = best_w;
    }
  });
  return map;
}

/// \brief dense_map() from base-vertex rows and the matched pairs among them.
/// \param src_rows   #Ns by #Vs geodesic distances from the source base vertices
/// \param dst_rows   #Nt by #Vt geodesic distances from the target base vertices
/// \param anchor_src #m source base indices (rows of src_rows) of the matched pairs
/// \param anchor_dst #m target base indices (rows of dst_rows), anchor_src[k] <-> anchor_dst[k]
inline VertexMap dense_map(const Eigen::MatrixXd& src_rows, const Eigen::MatrixXd& dst_rows,
                           const std::vector<int>& anchor_src, const std::vector<int>& anchor_dst,
                           double dst_radius, const DenseMapOptions& options = {}, int threads = 1) {
  const size_t m = anchor_src.size();
  if (m == 0 || anchor_dst.size() != m) throw InvalidInputError("dense_map: no matched anchors");
  Eigen::MatrixXd S(m, src_rows.cols()), T(m, dst_rows.cols());
  for (size_t k = 0; k < m; ++k) {
    S.row(k) = src_rows.row(anchor_src[k]);
    T.row(k) = dst_rows.row(anchor_dst[k]);
  }
  return dense_map(S, T, dst_radius, options, threads);
}

}  // namespace spectral_corr
