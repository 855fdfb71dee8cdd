#pragma once
/// \file zoomout.h
/// \brief Spectral refinement of a dense map (ZoomOut, Melzi et al. 2019): alternately fit a
/// functional map to the point map in a Laplace–Beltrami basis and recover the point map from
/// it, growing the basis step by step.
///
/// With Φs (#ns by k) and Φt (#nt by k) the first k eigenfunctions of both shapes (M-orthonormal,
/// laplace_basis.h), a point map T pulls target functions back to source functions; in the bases
/// that is the k by k matrix C = Φs^T Ms Φt[T], so that Φt[T(v)] ≈ Φs[v] C row by row. The
/// point map it induces sends v to the target vertex w whose coordinates Φt[w] C^T are nearest
/// to Φs[v] (for an orthogonal C the same as Φt[w] nearest to Φs[v] C). Starting small and growing k lets the coarse functions fix the global
/// layout before the fine ones sharpen it: the refinement removes the slow slide of a map seeded
/// from sparse anchors, which no anchor-wise step can.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/knn.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/types.h>

#include <Eigen/Dense>
#include <algorithm>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of zoomout.
struct ZoomOutOptions {
  int initial_size = 20;  ///< basis size of the first functional map
  int final_size = 100;   ///< basis size of the last one (clamped to both bases' sizes); 0 = no refinement
  int step = 5;           ///< basis growth per iteration
};

/// Result of zoomout.
struct ZoomOutResult {
  VertexMap map;                   ///< #Vs refined map (vertices outside the source basis keep their seed)
  Eigen::MatrixXd functional_map;  ///< final k by k C: target coefficients to source coefficients
  int iterations = 0;
};

/// \brief Refine \p seed by ZoomOut.
/// \param src, dst  Laplace–Beltrami bases of the two shapes (over the vertices being matched)
/// \param seed      #Vs target vertex of each source vertex (-1: unmatched, not used in the fit)
/// \param threads   worker threads of the nearest-neighbour queries (0 = all cores); the result
///                  does not depend on it
/// \throw InvalidInputError when no source vertex of the basis has a seed image in the target basis
inline ZoomOutResult zoomout(const LaplaceBasis& src, const LaplaceBasis& dst, const VertexMap& seed,
                             const ZoomOutOptions& options = {}, int threads = 1) {
  const int max_size = static_cast<int>(std::min(src.functions.cols(), dst.functions.cols()));
  const int final_size = std::min(options.final_size, max_size);
  const int step = std::max(1, options.step);
  int dst_vertices = 0;
  for (int w : dst.vertices) dst_vertices = std::max(dst_vertices, w + 1);
  std::vector<int> dst_row(dst_vertices, -1);
  for (size_t r = 0; r < dst.vertices.size(); ++r) dst_row[dst.vertices[r]] = static_cast<int>(r);

  // image row in the target basis of each source basis row (-1: no usable seed)
  const Eigen::Index ns = src.functions.rows();
  Eigen::VectorXi image(ns);
  int usable = 0;
  for (Eigen::Index r = 0; r < ns; ++r) {
    const int v = src.vertices[r];
    const int w = v < seed.size() ? seed(v) : -1;
    image(r) = (w >= 0 && w < dst_vertices) ? dst_row[w] : -1;
    usable += image(r) >= 0;
  }
  if (usable == 0) throw InvalidInputError("zoomout: no source vertex has a seed image in the target basis");

  ZoomOutResult out;
  KnnIndexOptions tree;
  tree.max_tree_dimension = final_size;  // spectral coordinates lie near a surface: a kd-tree pays
  for (int k = std::min(options.initial_size, final_size);; k = std::min(k + step, final_size)) {
    // C = Φs^T Ms Φt[T] over the rows with an image (the others weigh 0)
    Eigen::MatrixXd pulled(ns, k);  // Φt[T(v)], row by row
    Eigen::VectorXd weight(ns);
    for (Eigen::Index r = 0; r < ns; ++r) {
      weight(r) = image(r) >= 0 ? src.mass(r) : 0.0;
      if (image(r) >= 0)
        pulled.row(r) = dst.functions.row(image(r)).head(k);
      else
        pulled.row(r).setZero();
    }
    const Eigen::MatrixXd C = (src.functions.leftCols(k).transpose() * weight.asDiagonal()) * pulled;
    // v's image: the target vertex w with Φt[w] C^T nearest to Φs[v]. (Not Φs[v] C against Φt:
    // the two agree when C is orthogonal, but a C fitted to a map that folds has small singular
    // values, and Φs C then shrinks every query towards the origin.)
    const KnnIndex index(dst.functions.leftCols(k) * C.transpose(), tree);
    const KnnResult nearest = index.query(src.functions.leftCols(k), 1, threads);
    image = nearest.indices.col(0);
    ++out.iterations;
    out.functional_map = C;
    if (k >= final_size) break;
  }
  out.map = seed;
  for (Eigen::Index r = 0; r < ns; ++r) out.map(src.vertices[r]) = dst.vertices[image(r)];
  return out;
}

}  // namespace spectral_corr
