#pragma once
/// \file alignment.h
/// \brief Rigid alignment of two MDS embeddings: PCA frames plus axis sign flips (paper 4.2).
///
/// PCA leaves each axis' sign (and, for axes of similar variance, their order) undetermined.
/// The paper tests the 8 sign flips; we also test the 6 axis orders, so 48 hypotheses, and
/// score each by the symmetric nearest-neighbour (chamfer) error. Because a bilaterally
/// symmetric shape scores its mirror image almost as well, the pipeline keeps several
/// hypotheses and lets the consistency and orientation tests decide (selection.h).

#include <spectral_corr/exceptions.h>
#include <spectral_corr/knn.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace spectral_corr {

/// Options of align_embeddings.
struct AlignmentOptions {
  /// Divide each embedding by its shape's length unit (src_scale, dst_scale) so shapes at
  /// different scales match. The pipeline passes sqrt(area) of the source for both, the target's
  /// divided by the target-to-source ratio (from mean geodesics by default; embedding.h).
  bool normalize_scale = true;
  /// Also test the 6 orders of the PCA axes (48 hypotheses instead of the paper's 8).
  bool test_axis_orders = true;
};

/// One candidate rigid alignment of the source embedding onto the target's.
struct AlignmentHypothesis {
  Eigen::Matrix3d rotation;    ///< maps centred, scaled source points to target coordinates (orthogonal; det ±1)
  std::array<int, 3> axis_order{{0, 1, 2}};  ///< target PCA axis k receives source PCA axis axis_order[k]
  Eigen::Vector3d signs;       ///< ±1 per axis
  double chamfer = 0.0;        ///< mean NN distance src->dst plus dst->src, in normalized units
  bool mirror = false;         ///< the alignment, in input coordinates, is a reflection
};

/// Result of align_embeddings: both point sets in a common frame, and every hypothesis.
struct Alignment {
  Eigen::MatrixXd src_points;  ///< #Ns by 3 source points, centred and scaled (apply rotation to align)
  Eigen::MatrixXd dst_points;  ///< #Nt by 3 target points, centred, scaled, in the target PCA frame
  std::vector<AlignmentHypothesis> hypotheses;  ///< sorted by increasing chamfer error
  /// Source points mapped by hypothesis h: src_points * rotation^T.
  Eigen::MatrixXd aligned_src(size_t h) const { return src_points * hypotheses.at(h).rotation.transpose(); }
};

namespace detail {
/// Centre a point set and express it in its PCA frame (axes by decreasing variance).
/// \param[out] axes  3 by 3, column k = k-th principal axis in input coordinates
inline Eigen::MatrixXd to_pca_frame(const Eigen::MatrixXd& P, Eigen::Matrix3d& axes) {
  Eigen::MatrixXd C = P.rowwise() - P.colwise().mean();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig((C.transpose() * C) / std::max<Eigen::Index>(1, C.rows()));
  for (int k = 0; k < 3; ++k) axes.col(k) = eig.eigenvectors().col(2 - k);
  return C * axes;
}
}  // namespace detail

/// \brief Align two 3D embeddings by PCA and choose among axis sign flips (and orders).
/// \param src        #Ns by 3 source embedding (e.g. MDS of base-vertex geodesics)
/// \param dst        #Nt by 3 target embedding
/// \param src_scale  length unit of the source embedding, used if normalize_scale
/// \param dst_scale  length unit of the target embedding (the same physical length as src_scale:
///                   embed_and_align passes src_scale / relative scale)
/// \throw InvalidInputError for fewer than 4 points or not 3 columns
inline Alignment align_embeddings(const Eigen::MatrixXd& src, const Eigen::MatrixXd& dst, double src_scale,
                                  double dst_scale, const AlignmentOptions& options = {}) {
  if (src.cols() != 3 || dst.cols() != 3) throw InvalidInputError("align_embeddings: embeddings must be #N by 3");
  if (src.rows() < 4 || dst.rows() < 4)
    throw InvalidInputError("align_embeddings: need at least 4 points per shape");
  Alignment out;
  Eigen::Matrix3d src_axes, dst_axes;
  out.src_points = detail::to_pca_frame(src, src_axes);
  out.dst_points = detail::to_pca_frame(dst, dst_axes);
  // handedness of the two PCA frames, so that `mirror` refers to the input coordinates
  const double frames_det = src_axes.determinant() * dst_axes.determinant();
  if (options.normalize_scale) {
    if (!(src_scale > 0) || !(dst_scale > 0)) throw InvalidInputError("align_embeddings: scales must be positive");
    out.src_points /= src_scale;
    out.dst_points /= dst_scale;
  }
  const KnnIndex src_index(out.src_points), dst_index(out.dst_points);
  std::vector<std::array<int, 3>> orders = {{{0, 1, 2}}};
  if (options.test_axis_orders) orders = {{{0, 1, 2}}, {{0, 2, 1}}, {{1, 0, 2}}, {{1, 2, 0}}, {{2, 0, 1}}, {{2, 1, 0}}};
  for (const auto& order : orders) {
    Eigen::Matrix3d perm = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) perm(k, order[k]) = 1.0;
    for (int s = 0; s < 8; ++s) {
      AlignmentHypothesis h;
      h.axis_order = order;
      h.signs << ((s & 1) ? -1.0 : 1.0), ((s & 2) ? -1.0 : 1.0), ((s & 4) ? -1.0 : 1.0);
      h.rotation = h.signs.asDiagonal() * perm;
      h.mirror = h.rotation.determinant() * frames_det < 0;
      const Eigen::MatrixXd moved_src = out.src_points * h.rotation.transpose();
      const Eigen::MatrixXd moved_dst = out.dst_points * h.rotation;  // inverse (orthogonal)
      const KnnResult a = dst_index.query(moved_src, 1);
      const KnnResult b = src_index.query(moved_dst, 1);
      h.chamfer = a.squared_dist.col(0).cwiseSqrt().mean() + b.squared_dist.col(0).cwiseSqrt().mean();
      out.hypotheses.push_back(h);
    }
  }
  std::stable_sort(out.hypotheses.begin(), out.hypotheses.end(),
                   [](const AlignmentHypothesis& x, const AlignmentHypothesis& y) { return x.chamfer < y.chamfer; });
  return out;
}

}  // namespace spectral_corr
