#pragma once
/// \file embedding.h
/// \brief From the two samplings to a common frame: base-to-base distances, classical MDS of
/// each shape (paper 4.2), the target-to-source length ratio, and the rigid alignment hypotheses
/// of the two embeddings (alignment.h).

#include <spectral_corr/alignment.h>
#include <spectral_corr/mds.h>
#include <spectral_corr/sampling.h>

#include <Eigen/Core>
#include <vector>

namespace spectral_corr {

/// Result of embed_and_align().
struct BaseEmbedding {
  Eigen::MatrixXd src_distances;  ///< #Ns by #Ns symmetrised source base-to-base distances
  /// #Nt by #Nt symmetrised target base-to-base distances, multiplied by `scale` (source units):
  /// every later comparison of the two shapes' distances uses these
  Eigen::MatrixXd dst_distances;
  MdsEmbedding src, dst;  ///< 3D MDS embeddings of the (unscaled) base-to-base distances
  /// Target-to-source length ratio: 1 without scale normalization, else the ratio of the mean
  /// base-to-base distances (geodesic_scale) or of sqrt(surface area)
  double scale = 1.0;
  Alignment alignment;  ///< source embedding onto the target's, every hypothesis, best first
};

/// The #N by #N block of base-to-base distances of a sampling, symmetrised (heat-method
/// distances are not exactly symmetric).
inline Eigen::MatrixXd base_to_base(const Sampling& s) {
  const Eigen::Index n = s.base_vertices.size();
  Eigen::MatrixXd D(n, n);
  for (Eigen::Index j = 0; j < n; ++j) D.col(j) = s.distances.col(s.base_vertices[j]);
  return 0.5 * (D + D.transpose());
}

/// \brief Embed both samplings and align the embeddings.
/// \param src_unit, dst_unit  sqrt(surface area) of each mesh
/// \param geodesic_scale      the length ratio from the mean base-to-base geodesic distances (an
///   isometry invariant) instead of sqrt(area): on near-isometric shapes the area drifts more than
///   the metric (TOSCA victoria21, curled up, has about victoria0's area but 9 % shorter
///   geodesics), and a wrong scale makes the true map look inconsistent at long range. Only used
///   with alignment.normalize_scale.
/// \throw InvalidInputError for fewer than 4 base vertices on a shape
inline BaseEmbedding embed_and_align(const Sampling& src, const Sampling& dst, double src_unit, double dst_unit,
                                     const AlignmentOptions& alignment, bool geodesic_scale) {
  BaseEmbedding out;
  out.src_distances = base_to_base(src);
  const Eigen::MatrixXd dst_unscaled = base_to_base(dst);
  out.src = classical_mds(out.src_distances, 3);
  out.dst = classical_mds(dst_unscaled, 3);
  out.scale = !alignment.normalize_scale ? 1.0
              : geodesic_scale           ? out.src_distances.mean() / dst_unscaled.mean()
                                         : src_unit / dst_unit;
  // both embeddings in source length units
  out.alignment = align_embeddings(out.src.points, out.dst.points, src_unit, src_unit / out.scale, alignment);
  out.dst_distances = dst_unscaled * out.scale;
  return out;
}

}  // namespace spectral_corr
