#pragma once
/// \file heat_geodesics.h
/// \brief Our own heat-method geodesic solver (Crane, Weischedel & Wardetzky 2013) on an
/// intrinsic Delaunay triangulation (Fisher, Springborn, Bobenko & Schröder 2006), Eigen only.
///
/// Built once per mesh, queried many times (the precompute/solve split of libigl's
/// heat_geodesics_precompute / heat_geodesics_solve). The constructor, per connected component:
///  1. normalizes the edge lengths to mean 1 (results do not depend on the mesh's units);
///  2. mollifies the lengths (Sharp & Crane 2020, §4.5: add the least uniform ε so that every
///     triangle satisfies l_i + l_j >= l_k + δ), which makes degenerate input faces usable;
///  3. flips edges on the intrinsic lengths until every interior edge is locally Delaunay
///     (cot α + cot β >= -tolerance; the tolerance gives a rigidly moved copy the same
///     triangulation, which CGAL's is not: docs/robustness.md bug 4). Only lengths and
///     connectivity are tracked: the heat method runs entirely on the intrinsic triangulation
///     (same vertex set, so distances at vertices are directly the mesh's), which needs no
///     signposts or common subdivision;
///  4. builds the intrinsic cotan Laplacian L, the lumped mass M (a third of the intrinsic
///     triangle areas), and per intrinsic triangle the gradient coefficients in a 2D layout made
///     from its three edge lengths;
///  5. factors M + t L (t = time_factor · h², h = mean intrinsic edge length) and L with one
///     vertex pinned (SimplicialLDLT).
/// A query is then: one heat solve, one pass over the faces (normalized gradient, divergence),
/// one Poisson solve; a block of sources shares each sweep over the factors.
///
/// Heat underflow: far from the source the heat u decays by about e^-1 per edge (at t = h²) and
/// reaches 0 after ~700 edges (CGAL's Heat_method_3 then returns NaN: docs/robustness.md bug 6,
/// a 210k-vertex mesh). Here the heat right-hand side is 2^800 instead of 1 (the LDLT sweeps of
/// an M-matrix do not cancel, so the values keep their relative precision, and the normalized
/// gradient is scale-free), which doubles the representable range; faces where u still falls
/// below 1e-290 (or is negative: only with negative cotan weights) take their gradient direction
/// from a heat solve at a larger time step (factored on first need), up to max_fallback_levels
/// times.

#include <spectral_corr/types.h>

#include <memory>
#include <vector>

namespace spectral_corr {

/// Options of HeatGeodesics; the defaults are what GeodesicMethod::FastHeat uses.
struct HeatGeodesicsOptions {
  /// Flip to an intrinsic Delaunay triangulation before building the operators. false: the
  /// plain cotan Laplacian of the mesh as given (less accurate on obtuse meshes; for comparison).
  bool intrinsic_delaunay = true;
  /// Heat time step t = time_factor · h², h = the component's mean intrinsic edge length after
  /// the flips (CGAL's intrinsic Delaunay mode: factor 1).
  double time_factor = 1.0;
  /// An interior edge is flipped when cot α + cot β < -delaunay_tolerance (dimensionless). A small
  /// positive value keeps the diagonal of a nearly cocircular quad whatever the rounding (a rigidly
  /// moved copy of a mesh then gets the same triangulation); both diagonals give the same L there.
  double delaunay_tolerance = 1e-10;
  /// Intrinsic mollification δ = mollify_factor · h (0 = off). Changes nothing on a mesh whose
  /// triangles all satisfy the triangle inequality with margin δ.
  double mollify_factor = 1e-6;
  /// Time-step multiplier of each underflow fallback level (level k uses t · multiplier^k).
  double fallback_time_multiplier = 64.0;
  /// Fallback levels before a query whose heat underflowed on some face throws SolverError.
  int max_fallback_levels = 3;
  /// Sources solved together per sweep over the factors in the batch query (1 = one at a time).
  int block_size = 8;
};

/// What the constructor did, summed over components.
struct HeatGeodesicsStats {
  long flips = 0;                 ///< intrinsic edge flips performed
  long refused_flips = 0;         ///< non-Delaunay edges left unflipped (would create a degree-1 vertex)
  long non_delaunay_edges = 0;    ///< interior edges with cot α + cot β < -tolerance at the end
  double max_mollify_epsilon = 0; ///< largest mollification ε, in units of the mean edge length
  /// smallest over components of the mean intrinsic edge length (the time step's h), in units of
  /// the component's mean input edge length
  double min_intrinsic_mean_edge = 1e300;
};

/// \brief Heat-method geodesic distances from a source vertex to every vertex of a fixed mesh.
///
/// Same contract as GeodesicSolver: vertices in another connected component than the source get
/// +infinity; a vertex used by no face is its own component (0 to itself, +infinity elsewhere);
/// results are finite and >= 0 within the source's component, 0 at the source, or a SolverError.
/// Thread-safety: the queries are const and may run concurrently (they only read the
/// factorizations; a fallback level is factored once, under a lock, on first need).
class HeatGeodesics {
 public:
  /// \param mesh  V #V by 3, F #F by 3 (0-based); faces consistently oriented per component
  /// \throw InvalidInputError for a bad index, a repeated corner, a non-finite coordinate, an
  ///        edge shared by more than two faces or by two faces of the same orientation, or a
  ///        component with zero total edge length; SolverError when a factorization fails
  explicit HeatGeodesics(const Mesh& mesh, const HeatGeodesicsOptions& options = {});
  ~HeatGeodesics();
  HeatGeodesics(HeatGeodesics&&) noexcept;
  HeatGeodesics& operator=(HeatGeodesics&&) noexcept;

  /// \param source  0-based vertex index in [0, #V)
  /// \return #V distances from \p source, in mesh units (0 at the source)
  /// \throw InvalidInputError for an index out of range; SolverError for a failed solve
  Eigen::VectorXd distances_from(int source) const;

  /// \brief Batch query, row i from sources[i] (repeats allowed; rows equal single queries up to
  /// rounding, whatever \p threads and block_size). Up to \p threads threads (0 = all cores).
  /// \param sources  #S 0-based vertex indices in [0, #V), #S >= 1
  /// \return #S by #V
  /// \throw InvalidInputError for empty \p sources, an index out of range or threads < 0;
  ///        SolverError for a failed solve
  Eigen::MatrixXd distances_from(const std::vector<int>& sources, int threads = 1) const;

  /// Number of vertices #V of the mesh.
  Eigen::Index num_vertices() const;
  /// Connected components of the face graph, counting each unreferenced vertex as one.
  int num_components() const;
  const HeatGeodesicsOptions& options() const;
  const HeatGeodesicsStats& stats() const;
  /// Source solves so far in which some face needed an underflow fallback level.
  long num_fallback_solves() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spectral_corr
