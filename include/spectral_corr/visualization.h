#pragma once
/// \file visualization.h
/// \brief Color transfer through a map: the picture users look at to judge a correspondence.

#include <spectral_corr/knn.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <cmath>
#include <vector>

namespace spectral_corr {

/// \brief A smooth, position-based coloring: RGB = 0.15 + 0.7 · (vertex position normalized to
/// the bounding box). Smooth, so a correct map looks like the source at a glance and a flipped
/// one shows its swapped side (an earlier banded version looked like noise at page size).
/// \return #V by 3 RGB in [0.15, 0.85]
inline Eigen::MatrixXd position_colors(const Mesh& mesh) {
  const Eigen::RowVector3d lo = mesh.V.colwise().minCoeff(), hi = mesh.V.colwise().maxCoeff();
  const Eigen::RowVector3d ext = (hi - lo).cwiseMax(1e-12);
  Eigen::MatrixXd C(mesh.V.rows(), 3);
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double u = (mesh.V(i, c) - lo(c)) / ext(c);
      C(i, c) = 0.15 + 0.7 * u;
    }
  return C.cwiseMax(0.0).cwiseMin(1.0);
}

/// \brief Colors of the target seen through a source-to-target map: each target vertex takes the
/// mean color of the source vertices mapped onto it; target vertices no source vertex reaches
/// take the color of the nearest (Euclidean) reached target vertex.
/// \param src_colors #Vs by 3
/// \param map        #Vs target index per source vertex (-1 ignored)
/// \return #Vt by 3
inline Eigen::MatrixXd transfer_colors(const Eigen::MatrixXd& src_colors, const VertexMap& map, const Mesh& dst) {
  const Eigen::Index nt = dst.V.rows();
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(nt, 3);
  Eigen::VectorXd count = Eigen::VectorXd::Zero(nt);
  for (Eigen::Index v = 0; v < map.size(); ++v)
    if (map(v) >= 0 && map(v) < nt) {
      sum.row(map(v)) += src_colors.row(v);
      count(map(v)) += 1;
    }
  std::vector<int> hit;
  for (Eigen::Index w = 0; w < nt; ++w)
    if (count(w) > 0) hit.push_back(static_cast<int>(w));
  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(nt, 3, 0.5);
  if (hit.empty()) return out;
  Eigen::MatrixXd hit_points(static_cast<Eigen::Index>(hit.size()), 3);
  for (size_t i = 0; i < hit.size(); ++i) {
    hit_points.row(static_cast<Eigen::Index>(i)) = dst.V.row(hit[i]);
    out.row(hit[i]) = sum.row(hit[i]) / count(hit[i]);
  }
  const KnnIndex index(hit_points);
  const KnnResult nn = index.query(dst.V, 1);
  for (Eigen::Index w = 0; w < nt; ++w)
    if (count(w) == 0) out.row(w) = out.row(hit[static_cast<size_t>(nn.indices(w, 0))]);
  return out;
}

}  // namespace spectral_corr
