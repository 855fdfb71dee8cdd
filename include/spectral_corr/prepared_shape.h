#pragma once
/// \file prepared_shape.h
/// \brief One shape's own work, done once however many pairs it appears in: its geodesic solver
/// (the factorization), its even sampling with the geodesic rows of the base vertices, its
/// base-vertex embedding (MDS), vertex normals, length unit, largest-component mask and the
/// Laplace–Beltrami eigenbasis of the spectral refinement.
///
/// Built by prepare_shape() (pipeline.h), consumed by match_prepared() (pipeline.h), kept on disk
/// by shape_cache.h. Plain data: a prepared shape may be shared by several pairs matched at the
/// same time (read-only; the solver is thread-safe).
///
/// Extending it: a new per-shape stage adds its result as a field here, fills it in
/// prepare_shape_with() and bumps shape_cache_format (shape_cache.h) with its serialization.

#include <spectral_corr/embedding.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/proxy.h>
#include <spectral_corr/sampling.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <memory>

namespace spectral_corr {

/// \brief One shape's own work, over a geodesic solver type (GeodesicSolver in the library API,
/// a test double in match_with()).
template <class Solver>
struct BasicPreparedShape {
  /// The validated mesh every stage works on: V #V by 3, F #F by 3; the proxy of the mesh that
  /// was given when that one was larger than ProxyOptions::max_vertices (then `proxy` is not empty).
  Mesh mesh;
  /// How the vertices of the given mesh lie on `mesh` when `mesh` is its proxy (proxy.h): the map
  /// of a pair is lifted through it. Empty when the given mesh is `mesh` itself.
  ProxyLift proxy;
  /// The geodesic solver of `mesh`: the target of a pair needs it (anchor refinement solves new
  /// rows). May be null when the shape is only ever a source (e.g. loaded from a cache without
  /// rebuilding it); match_prepared() then throws if it needs it.
  std::shared_ptr<const Solver> solver;
  double unit = 0;              ///< sqrt(surface area): the length unit of the normalized errors
  ComponentMask components;     ///< the largest component, where sampling takes its base vertices
  Sampling sampling;            ///< #N base vertices and their #N by #V geodesic rows
  ShapeEmbedding embedding;     ///< base-to-base distances and their MDS (empty when #N < 4)
  Eigen::MatrixXd normals;      ///< #V by 3 unit vertex normals (vertex_normals)
  /// The first min(zoomout.final_size, #n - 1) Laplace–Beltrami eigenfunctions of the largest
  /// component's #n vertices (laplace_basis.h), which the spectral refinement of every pair uses;
  /// empty when the refinement is off (zoomout.final_size 0) or the shape has < 4 base vertices.
  LaplaceBasis basis;
  double proxy_seconds = 0;     ///< wall time of decimating the given mesh to its proxy
  double setup_seconds = 0;     ///< wall time of building the solver (0 when it was given)
  double sampling_seconds = 0;  ///< wall time of sampling, embedding and normals
  double basis_seconds = 0;     ///< wall time of the Laplace–Beltrami basis
};

/// A prepared shape with the library's CGAL geodesic solver.
using PreparedShape = BasicPreparedShape<GeodesicSolver>;

}  // namespace spectral_corr
