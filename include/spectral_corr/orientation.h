#pragma once
/// \file orientation.h
/// \brief Does a base correspondence preserve orientation? (our answer to the paper's symmetric-flip limitation)
///
/// Geodesic distances cannot tell a shape from its mirror image, so on a bilaterally symmetric
/// shape the spectral assignment finds the direct and the left/right-flipped map equally good.
/// Orientation can: for a matched anchor a and two nearby matched anchors b, c, the triple
/// product n(a) · ((b - a) × (c - a)) with the outward normal n has the same sign on both
/// shapes under an orientation-preserving map and opposite signs under a mirror map. Local
/// triangles are small against the bending of a near-isometric pose change, so the sign is
/// robust; we vote over many of them.

#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/exceptions.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

namespace spectral_corr {

/// Options of orientation_agreement.
struct OrientationOptions {
  int neighbours = 6;  ///< matched anchors (geodesically nearest after `skip`) forming triangles with each anchor
  /// Skip this many nearest anchors: triangles a few sampling radii wide are less sensitive to
  /// the anchors' offsets (up to one radius before refinement) than the smallest ones.
  int skip = 0;
};

/// \brief Per-anchor weighted votes in [-1, 1]: +1 all local triangles at that anchor keep their
/// orientation, -1 all are mirrored (a mirrored region of a mixed map shows up as negative votes).
/// \param src_points  #m by 3 positions of the matched source anchors
/// \param src_normals #m by 3 outward unit normals at them
/// \param dst_points  #m by 3 positions of their matched target anchors (row k matches row k)
/// \param dst_normals #m by 3
/// \param src_dist    #m by #m source geodesic distances between the anchors (neighbour choice)
/// \param[out] weight optional #m total triangle weight per anchor (how much each vote counts)
/// \return #m votes (0 where an anchor has no usable triangle)
inline Eigen::VectorXd orientation_votes(const Eigen::MatrixXd& src_points, const Eigen::MatrixXd& src_normals,
                                         const Eigen::MatrixXd& dst_points, const Eigen::MatrixXd& dst_normals,
                                         const Eigen::MatrixXd& src_dist, const OrientationOptions& options = {},
                                         Eigen::VectorXd* weight = nullptr) {
  const Eigen::Index m = src_points.rows();
  Eigen::VectorXd votes = Eigen::VectorXd::Zero(m), totals = Eigen::VectorXd::Zero(m);
  if (m >= 3) {
    const int skip = static_cast<int>(std::max<Eigen::Index>(0, std::min<Eigen::Index>(options.skip, m - 3)));
    const int nn = static_cast<int>(std::min<Eigen::Index>(options.neighbours + skip, m - 1));
    std::vector<int> order;
    auto triple = [](const Eigen::MatrixXd& P, const Eigen::MatrixXd& N, Eigen::Index a, Eigen::Index b,
                     Eigen::Index c) {
      const Eigen::Vector3d u = (P.row(b) - P.row(a)).transpose(), v = (P.row(c) - P.row(a)).transpose();
      const double scale = u.norm() * v.norm();
      return scale > 0 ? N.row(a).dot(u.cross(v)) / scale : 0.0;  // sine of the angle, signed by the normal
    };
    for (Eigen::Index a = 0; a < m; ++a) {
      k_smallest(static_cast<int>(m), nn + 1, [&](int x) { return src_dist(a, x); }, order);
      for (int i = 1 + skip; i <= nn; ++i)
        for (int j = i + 1; j <= nn; ++j) {
          const int b = order[i], c = order[j];
          if (b == a || c == a) continue;
          const double ts = triple(src_points, src_normals, a, b, c);
          const double tt = triple(dst_points, dst_normals, a, b, c);
          const double w = std::min(std::abs(ts), std::abs(tt));
          votes(a) += (ts * tt > 0 ? w : -w);
          totals(a) += w;
        }
    }
  }
  if (weight) *weight = totals;
  return (totals.array() > 0).select(votes.array() / totals.array().max(1e-300), 0.0).matrix();
}

/// \brief Weighted vote in [-1, 1] over all anchors: +1 all local triangles keep their
/// orientation, -1 all are mirrored. Arguments as orientation_votes.
inline double orientation_agreement(const Eigen::MatrixXd& src_points, const Eigen::MatrixXd& src_normals,
                                    const Eigen::MatrixXd& dst_points, const Eigen::MatrixXd& dst_normals,
                                    const Eigen::MatrixXd& src_dist, const OrientationOptions& options = {}) {
  Eigen::VectorXd weight;
  const Eigen::VectorXd votes =
      orientation_votes(src_points, src_normals, dst_points, dst_normals, src_dist, options, &weight);
  const double total = weight.sum();
  return total > 0 ? votes.dot(weight) / total : 0.0;
}

/// \brief Orientation vote of matching one point to another, given matched neighbours: the
/// weighted sign agreement of the triangles (point, b, c) over pairs of neighbours, as in
/// orientation_votes, but for a single tentative pair (used to keep candidates that agree with
/// the orientation of an existing assignment).
/// \param src_point, src_normal  the source point and its outward unit normal
/// \param dst_point, dst_normal  the tentative target point and its normal
/// \param src_nb, dst_nb         #k by 3 matched neighbours (row l of src_nb matches row l of dst_nb)
/// \return vote in [-1, 1]; 0 without a usable triangle
inline double pair_orientation_vote(const Eigen::Vector3d& src_point, const Eigen::Vector3d& src_normal,
                                    const Eigen::Vector3d& dst_point, const Eigen::Vector3d& dst_normal,
                                    const Eigen::MatrixXd& src_nb, const Eigen::MatrixXd& dst_nb) {
  auto triple = [](const Eigen::Vector3d& a, const Eigen::Vector3d& n, const Eigen::Vector3d& b,
                   const Eigen::Vector3d& c) {
    const Eigen::Vector3d u = b - a, v = c - a;
    const double scale = u.norm() * v.norm();
    return scale > 0 ? n.dot(u.cross(v)) / scale : 0.0;
  };
  double vote = 0, total = 0;
  for (Eigen::Index i = 0; i < src_nb.rows(); ++i)
    for (Eigen::Index j = i + 1; j < src_nb.rows(); ++j) {
      const double ts = triple(src_point, src_normal, src_nb.row(i).transpose(), src_nb.row(j).transpose());
      const double tt = triple(dst_point, dst_normal, dst_nb.row(i).transpose(), dst_nb.row(j).transpose());
      const double w = std::min(std::abs(ts), std::abs(tt));
      vote += ts * tt > 0 ? w : -w;
      total += w;
    }
  return total > 0 ? vote / total : 0.0;
}

}  // namespace spectral_corr
