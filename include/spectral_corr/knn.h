#pragma once
/// \file knn.h
/// \brief Exact k-nearest-neighbour queries in R^d (FLANN behind a plain interface).

#include <spectral_corr/types.h>

#include <memory>

namespace spectral_corr {

/// Result of a k-nearest-neighbour query: row q lists the k nearest points of query q, nearest first.
struct KnnResult {
  Eigen::MatrixXi indices;       ///< #Q by k, 0-based rows of the indexed point set
  Eigen::MatrixXd squared_dist;  ///< #Q by k squared Euclidean distances
};

/// Options of KnnIndex.
struct KnnIndexOptions {
  /// Exact kd-tree search up to this dimension, a linear scan above. The scan is faster for
  /// scattered points in high dimension; a kd-tree stays fast for any d when the points lie
  /// near a low-dimensional manifold (a spectral embedding of a surface: zoomout.h).
  int max_tree_dimension = 8;
};

/// \brief A search structure over a fixed point set (#P by d), built once, queried many times.
///
/// Exact search: a single kd-tree for d <= options.max_tree_dimension, a linear scan
/// (vectorized) above that.
/// Ties are broken by the smaller point index, so results are deterministic.
class KnnIndex {
 public:
  /// \param points #P by d, copied
  /// \throw InvalidInputError for an empty point set or non-finite coordinates
  explicit KnnIndex(const Eigen::MatrixXd& points, const KnnIndexOptions& options = {});
  ~KnnIndex();
  KnnIndex(KnnIndex&&) noexcept;
  KnnIndex& operator=(KnnIndex&&) noexcept;

  /// \param queries #Q by d (same d as the points)
  /// \param k       neighbours per query, clamped to #P
  /// \param threads worker threads (0 = hardware concurrency)
  KnnResult query(const Eigen::MatrixXd& queries, int k, int threads = 1) const;

  Eigen::Index size() const;
  Eigen::Index dimension() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spectral_corr
