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

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/knn.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/types.h>

#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of zoomout.
struct ZoomOutOptions {
  int initial_size = 20;  ///< basis size of the first functional map
  int final_size = 120;   ///< basis size of the last one (clamped to both bases' sizes); 0 = no refinement
  int step = 5;           ///< basis growth per iteration
  /// Source vertices (a fixed pseudo-random subset) that fit C and move in the intermediate
  /// iterations; every vertex moves in the last one. 0 = all. The
  /// fit is a least-squares problem with a few hundred unknowns per column, so a few thousand rows
  /// determine it.
  int fit_vertices = 2000;
  /// Basis sizes up to this search every target vertex for each source vertex's image (a
  /// kd-tree): the coarse functions fix the global layout. In larger bases the map only
  /// sharpens, and each image moves locally instead: from the best of its own and its source
  /// neighbours' current images, downhill on the target's edge graph (about 5x cheaper than the
  /// kd-tree in 30-120 dimensions at 5k vertices, and as accurate on TOSCA and FAUST). 0 = search
  /// globally in every iteration (the last one exactly), as do bases without an edge graph
  /// (LaplaceBasis::neighbour_start empty).
  int global_search_size = 30;
  /// Nearest neighbours of the global intermediate iterations may be (1 + this) times farther
  /// than the nearest; a global last iteration is exact.
  double approximation = 1.0;
};

/// Result of zoomout.
struct ZoomOutResult {
  VertexMap map;                   ///< #Vs refined map, or the seed if rejected (vertices outside the source basis keep their seed)
  Eigen::MatrixXd functional_map;  ///< final k by k C: target coefficients to source coefficients
  int iterations = 0;
  /// The criterion both maps are judged by: spectral_residual() in the final basis size.
  double seed_residual = 0, residual = 0;
  bool rejected = false;  ///< the refined map fitted its own functional map worse than the seed: seed kept
};

/// \brief How far maps are from being functional maps in the first \p k eigenfunctions: for each
/// image, min over C of sum_v mass(v) |Φs[v] C - Φt[T(v)]|^2, over the source rows with an image,
/// divided by their mass and by k (0 for a map that pulls the k target functions back into the
/// span of the k source ones; ~2 for unrelated functions). Images with the same rows share one
/// factorization of the normal equations.
/// \param images  each #ns target basis row of each source basis row (-1: none)
inline std::vector<double> spectral_residuals(const LaplaceBasis& src, const LaplaceBasis& dst,
                                              const std::vector<const Eigen::VectorXi*>& images, int k) {
  std::vector<double> out;
  std::vector<int> rows, previous_rows;
  Eigen::MatrixXd A, AtW;
  Eigen::VectorXd weight;
  Eigen::LDLT<Eigen::MatrixXd> gram;
  for (const Eigen::VectorXi* image_ptr : images) {
    const Eigen::VectorXi& image = *image_ptr;
    rows.clear();
    for (Eigen::Index r = 0; r < image.size(); ++r)
      if (image(r) >= 0) rows.push_back(static_cast<int>(r));
    if (out.empty() || rows != previous_rows) {
      A.resize(rows.size(), k);
      weight.resize(rows.size());
      for (size_t i = 0; i < rows.size(); ++i) {
        A.row(i) = src.functions.row(rows[i]).head(k);
        weight(i) = src.mass(rows[i]);
      }
      AtW = A.transpose() * weight.asDiagonal();
      gram.compute(AtW * A);
      previous_rows = rows;
    }
    Eigen::MatrixXd B(rows.size(), k);
    for (size_t i = 0; i < rows.size(); ++i) B.row(i) = dst.functions.row(image(rows[i])).head(k);
    const Eigen::MatrixXd C = gram.solve(AtW * B);
    out.push_back((weight.asDiagonal() * (A * C - B).rowwise().squaredNorm()).sum() / weight.sum() / k);
  }
  return out;
}

/// \brief spectral_residuals() of one map.
/// \param image  #ns target basis row of each source basis row (-1: none)
inline double spectral_residual(const LaplaceBasis& src, const LaplaceBasis& dst, const Eigen::VectorXi& image, int k) {
  return spectral_residuals(src, dst, {&image}, k).front();
}

namespace detail {
/// \brief lhs * rhs, evaluated in fixed blocks of \p block_rows rows of lhs (the last block also
/// takes the remainder: block_rows to 2 block_rows - 1 rows), side by side on up to \p threads
/// threads (Eigen's products run on one).
///
/// The blocks depend on the sizes only, so the result does not depend on the thread count. With
/// blocks of a multiple of 24 rows (the row panel of Eigen's double GEMM kernel with AVX-512: 24;
/// AVX: 12; SSE: 6) each block's product is those rows of the whole product bit for bit (checked
/// for ZoomOut's sizes: 20-150 columns, 2000-5300 rows), so ZoomOut's maps are the ones of the
/// unblocked products. (A block of one row would not be: Eigen multiplies it as a vector.)
/// \param transposed  if given, also receives the product's transpose (copied block by block)
template <class Lhs, class Rhs>
Eigen::MatrixXd product_in_row_blocks(const Eigen::MatrixBase<Lhs>& lhs, const Eigen::MatrixBase<Rhs>& rhs,
                                      Eigen::Index block_rows, int threads, Eigen::MatrixXd* transposed = nullptr) {
  Eigen::MatrixXd out(lhs.rows(), rhs.cols());
  if (transposed) transposed->resize(rhs.cols(), lhs.rows());
  const Eigen::Index blocks = std::max<Eigen::Index>(1, lhs.rows() / block_rows);
  parallel_for(blocks, threads, [&](Eigen::Index begin, Eigen::Index end) {
    for (Eigen::Index b = begin; b < end; ++b) {
      const Eigen::Index first = b * block_rows, rows = b + 1 == blocks ? lhs.rows() - first : block_rows;
      out.middleRows(first, rows).noalias() = lhs.middleRows(first, rows) * rhs;
      if (transposed) transposed->middleCols(first, rows) = out.middleRows(first, rows).transpose();
    }
  });
  return out;
}

/// \brief The point map induced by a functional map, found locally: each source row starts from
/// the best (nearest in the embedding) of its own and its neighbours' images in \p image, then
/// walks on the target's edge graph to a neighbour nearer to its query while there is one.
/// \param targets  k by #nt target embedding, one column per target row ((Φt C^T)^T); \p queries
///                 k by #ns (Φs^T): columns, so that each point's coordinates are contiguous (the
///                 rows of a column-major #V by k matrix are strided, and at 52k vertices reading
///                 them made this search take minutes)
/// \param image    #ns current target row of each source row (-1: none; such a row starts from a
///                 neighbour's image, and keeps -1 when no neighbour has one)
/// \param rows     the source rows to move (ascending; empty = all); the others keep their image
/// \return #ns new target rows (Jacobi-style: every start is read from \p image, so the result
///         does not depend on the thread count)
template <class Targets, class Queries>
Eigen::VectorXi local_nearest(const Eigen::MatrixBase<Targets>& targets, const Eigen::MatrixBase<Queries>& queries,
                              const LaplaceBasis& src, const LaplaceBasis& dst, const Eigen::VectorXi& image,
                              const std::vector<int>& rows, int threads) {
  Eigen::VectorXi next = image;
  const Eigen::Index num_rows = rows.empty() ? image.size() : static_cast<Eigen::Index>(rows.size());
  parallel_for(num_rows, threads, [&](Eigen::Index begin, Eigen::Index end) {
    for (Eigen::Index i = begin; i < end; ++i) {
      const Eigen::Index r = rows.empty() ? i : rows[i];
      auto distance = [&](int w) { return (targets.col(w) - queries.col(r)).squaredNorm(); };
      int at = image(r);
      double best = at >= 0 ? distance(at) : std::numeric_limits<double>::infinity();
      for (int i = src.neighbour_start[r]; i < src.neighbour_start[r + 1]; ++i) {
        const int w = image(src.neighbours[i]);
        if (w < 0 || w == at) continue;
        const double d = distance(w);
        if (d < best) best = d, at = w;
      }
      // Steepest descent: each step goes to the nearest of the current vertex's neighbours, if
      // it is nearer. (The range is read before the scan: moving inside it used to read the
      // neighbour lists of every vertex between the old and the new index, thousands of
      // distances per step on a 5k mesh, a quarter of a FAUST pair's cycles.)
      for (int from = at; from >= 0; from = at == from ? -1 : at) {  // strictly downhill, so it ends
        const int end = dst.neighbour_start[from + 1];
        for (int i = dst.neighbour_start[from]; i < end; ++i) {
          const double d = distance(dst.neighbours[i]);
          if (d < best) best = d, at = dst.neighbours[i];
        }
      }
      next(r) = at;
    }
  });
  return next;
}
}  // namespace detail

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
  const Eigen::VectorXi seed_image = image;

  // the rows that take part in the intermediate iterations
  std::vector<int> fit_rows;
  for (Eigen::Index r = 0; r < ns; ++r)
    if (image(r) >= 0) fit_rows.push_back(static_cast<int>(r));
  if (options.fit_vertices > 0 && static_cast<int>(fit_rows.size()) > options.fit_vertices) {
    std::mt19937 rng(1);  // Fisher–Yates with the raw generator: the same subset on every platform
    for (int i = 0; i < options.fit_vertices; ++i)
      std::swap(fit_rows[i], fit_rows[i + rng() % (fit_rows.size() - i)]);
    fit_rows.resize(options.fit_vertices);
    std::sort(fit_rows.begin(), fit_rows.end());
  }
  const int nf = static_cast<int>(fit_rows.size());

  ZoomOutResult out;
  KnnIndexOptions tree;
  tree.max_tree_dimension = final_size;  // spectral coordinates lie near a surface: a kd-tree pays
  bool local_started = false;
  // the local search walks on both bases' edge graphs; a basis made without one searches globally
  auto has_graph = [](const LaplaceBasis& b) { return b.neighbour_start.size() == b.vertices.size() + 1; };
  const bool local_search = options.global_search_size > 0 && has_graph(src) && has_graph(dst);
  // The fit rows and their source functions do not change between iterations, only their
  // images do: the weighted source side of the normal equations is gathered once, in the final
  // size, and each iteration takes its leading k columns.
  Eigen::MatrixXd A_all(nf, final_size);
  for (int i = 0; i < nf; ++i) A_all.row(i) = src.functions.row(fit_rows[i]).head(final_size);
  Eigen::VectorXd weight(nf);
  for (int i = 0; i < nf; ++i) weight(i) = src.mass(fit_rows[i]);
  const Eigen::MatrixXd AtW_all = A_all.transpose() * weight.asDiagonal();
  const Eigen::MatrixXd gram_all = AtW_all * A_all;  // its leading k by k block is the k-function Gram matrix
  Eigen::MatrixXd query_points_all;  // the local search's queries, one column per source row, gathered once
  std::vector<int> image_rows(static_cast<size_t>(nf));
  for (int k = std::min(options.initial_size, final_size);; k = std::min(k + step, final_size)) {
    // the fit rows' images, gathered column by column: a row of the column-major basis is
    // strided, a column is not
    for (int i = 0; i < nf; ++i) image_rows[i] = image(fit_rows[i]);
    Eigen::MatrixXd B(nf, k);
    for (int c = 0; c < k; ++c)
      for (int i = 0; i < nf; ++i) B(i, c) = dst.functions(image_rows[i], c);
    // C minimizes sum over the fit rows of mass * |Φs[v] C - Φt[T(v)]|^2 (on all rows with
    // M-orthonormal Φs that is C = Φs^T Ms Φt[T]; on a subset, the normal equations). Both
    // products of an iteration run in row blocks on both cores: two thirds of ZoomOut's time.
    const Eigen::Index half = std::max(24, k / 2 / 24 * 24);  // a multiple of 24: 2 blocks from 48 functions
    const Eigen::MatrixXd C =
        gram_all.topLeftCorner(k, k).ldlt().solve(detail::product_in_row_blocks(AtW_all.topRows(k), B, half, threads));
    // v's image: the target vertex w with Φt[w] C^T nearest to Φs[v]. (Not Φs[v] C against Φt:
    // the two agree when C is orthogonal, but a C fitted to a map that folds has small singular
    // values, and Φs C then shrinks every query towards the origin.)
    ++out.iterations;
    out.functional_map = C;
    const bool local = local_search && k > options.global_search_size;
    Eigen::MatrixXd target_points;  // the local search's layout: one column per target row
    const Eigen::MatrixXd targets = detail::product_in_row_blocks(dst.functions.leftCols(k), C.transpose(), 1200,
                                                                  threads, local ? &target_points : nullptr);
    if (local) {
      if (!local_started) {
        // rows the global iterations left without an image (no seed, not fitted) start from
        // their global nearest neighbour, and every row moves from here on
        std::vector<int> missing;
        for (Eigen::Index r = 0; r < ns; ++r)
          if (image(r) < 0) missing.push_back(static_cast<int>(r));
        if (!missing.empty()) {
          tree.approximation = 0.0;
          const KnnResult nearest = KnnIndex(targets, tree).query(src.functions(missing, Eigen::seqN(0, k)), 1, threads);
          for (size_t i = 0; i < missing.size(); ++i) image(missing[i]) = nearest.indices(i, 0);
        }
        local_started = true;
      }
      // as in the global iterations, only the fit rows move until the last one (moving every row
      // in every iteration would be #V / fit_vertices times the work: 26x at 52k vertices)
      const bool last = k >= final_size;
      if (query_points_all.size() == 0) query_points_all = src.functions.leftCols(final_size).transpose();
      image = detail::local_nearest(target_points, query_points_all.topRows(k), src, dst, image,
                                    last ? std::vector<int>() : fit_rows, threads);
      if (last) break;
      continue;
    }
    tree.approximation = k >= final_size ? 0.0 : options.approximation;
    const KnnIndex index(targets, tree);
    if (k >= final_size) {
      image = index.query(src.functions.leftCols(k), 1, threads).indices.col(0);
      break;
    }
    const KnnResult nearest = index.query(A_all.leftCols(k), 1, threads);
    for (int i = 0; i < nf; ++i) image(fit_rows[i]) = nearest.indices(i, 0);
  }
  // The refinement must not undo the seed: judged by the energy it minimizes, the refined map
  // must fit its own functional map at least as well as the seed does.
  const std::vector<double> residuals = spectral_residuals(src, dst, {&seed_image, &image}, final_size);
  out.seed_residual = residuals[0];
  out.residual = residuals[1];
  out.map = seed;
  out.rejected = !(out.residual <= out.seed_residual);
  if (!out.rejected)
    for (Eigen::Index r = 0; r < ns; ++r) out.map(src.vertices[r]) = dst.vertices[image(r)];
  return out;
}

}  // namespace spectral_corr
