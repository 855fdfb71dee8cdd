#pragma once
/// \file embedding.h
/// \brief From the two samplings to a common frame: base-to-base distances, classical MDS of
/// each shape (paper 4.2; per shape: embed_base_vertices), the target-to-source length ratio,
/// and the rigid alignment hypotheses of the two embeddings (alignment.h; per pair:
/// align_base_embeddings).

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

/// One shape's own part of the embedding (paper 4.2): nothing in it depends on the other shape,
/// so a shape matched to many others computes it once (prepare_shape, pipeline.h).
struct ShapeEmbedding {
  Eigen::MatrixXd distances;  ///< #N by #N symmetrised base-to-base distances (base_to_base)
  MdsEmbedding mds;           ///< 3D classical MDS of `distances`
};

/// \brief Base-to-base distances of a sampling and their 3D MDS.
/// \throw InvalidInputError for fewer than 3 base vertices
inline ShapeEmbedding embed_base_vertices(const Sampling& s) {
  ShapeEmbedding out;
  out.distances = base_to_base(s);
  out.mds = classical_mds(out.distances, 3);
  return out;
}

/// \brief Align two shapes' embeddings (embed_base_vertices): the length ratio and every rigid
/// alignment hypothesis.
/// \param src_unit, dst_unit  sqrt(surface area) of each mesh
/// \param geodesic_scale      the length ratio from the mean base-to-base geodesic distances (an
///   isometry invariant) instead of sqrt(area): on near-isometric shapes the area drifts more than
///   the metric (TOSCA victoria21, curled up, has about victoria0's area but 9 % shorter
///   geodesics), and a wrong scale makes the true map look inconsistent at long range. Only used
///   with alignment.normalize_scale.
inline BaseEmbedding align_base_embeddings(const ShapeEmbedding& src, const ShapeEmbedding& dst, double src_unit,
                                           double dst_unit, const AlignmentOptions& alignment, bool geodesic_scale) {
  BaseEmbedding out;
  out.src_distances = src.distances;
  out.src = src.mds;
  out.dst = dst.mds;
  out.scale = !alignment.normalize_scale ? 1.0
              : geodesic_scale           ? src.distances.mean() / dst.distances.mean()
                                         : src_unit / dst_unit;
  // both embeddings in source length units
  out.alignment = align_embeddings(out.src.points, out.dst.points, src_unit, src_unit / out.scale, alignment);
  out.dst_distances = dst.distances * out.scale;
  return out;
}

/// \brief Embed both samplings and align the embeddings: embed_base_vertices() of each, then
/// align_base_embeddings().
/// \throw InvalidInputError for fewer than 4 base vertices on a shape
inline BaseEmbedding embed_and_align(const Sampling& src, const Sampling& dst, double src_unit, double dst_unit,
                                     const AlignmentOptions& alignment, bool geodesic_scale) {
  return align_base_embeddings(embed_base_vertices(src), embed_base_vertices(dst), src_unit, dst_unit, alignment,
                               geodesic_scale);
}

}  // namespace spectral_corr
