#pragma once
/// \file geodesics.h
/// \brief Geodesic distances on a triangle mesh: CGAL heat method (two modes) and exact.
///
/// One solver per mesh, built once (the heat method factors its matrices in the constructor),
/// then queried for the distances from a single source vertex to all vertices, many times.

#include <spectral_corr/types.h>

#include <memory>
#include <string>
#include <vector>

namespace spectral_corr {

/// Which geodesic algorithm a GeodesicSolver runs.
enum class GeodesicMethod {
  HeatIntrinsicDelaunay,  ///< CGAL Heat_method_3 on an intrinsic Delaunay triangulation (robust default)
  HeatDirect,             ///< CGAL Heat_method_3 on the mesh as given (a bit faster, less robust)
  Exact,                  ///< CGAL Surface_mesh_shortest_path (exact polyhedral geodesics; slower)
  FastHeat                ///< our own heat method on an intrinsic Delaunay triangulation (HeatGeodesics,
                          ///< heat_geodesics.h, default options): Eigen factors, no CGAL, no underflow failure
};

/// Parse "heat", "heat-direct", "exact", "fast-heat"; throws InvalidInputError otherwise.
GeodesicMethod parse_geodesic_method(const std::string& name);
/// Inverse of parse_geodesic_method.
std::string to_string(GeodesicMethod method);

/// \brief Distances from one source vertex to every vertex of a fixed mesh.
///
/// Vertices in another connected component than the source get +infinity; unreferenced vertices
/// are their own component (0 to themselves, +infinity to everything else). Results are never
/// NaN: a failed solve throws SolverError.
///
/// Implementation notes (src/geodesics_cgal.cpp):
///  - The mesh is split into connected components and each component gets its own CGAL solver
///    (the heat method's Poisson step is singular per component, so this is also more correct).
///  - Each component is normalized internally (centred, scaled to mean edge length 1) and the
///    distances are scaled back, so results do not depend on the mesh's units (tested at 1e-4
///    and 1e4).
///  - Every query solves for exactly one source (CGAL's multi-source heat distances are wrong).
///  - Every result is checked (finite, >= 0, at most the total edge length). A failed heat solve
///    is recomputed with the exact method for that source (see num_exact_fallbacks); a failed
///    exact solve throws SolverError.
///
/// FastHeat forwards every call to a HeatGeodesics (heat_geodesics.h: its own components, checks
/// and messages; no exact fallback, since it does not underflow: num_exact_fallbacks stays 0).
///
/// Thread-safety: distances_from is const and may be called concurrently. CGAL's solver objects
/// keep per-query state, so each component keeps a pool of solver instances: a query borrows an
/// idle one, or builds (and factors) a new one when all are busy. Running T threads therefore
/// costs up to T factorizations per component and T times the memory, paid on first use.
class GeodesicSolver {
 public:
  /// \param mesh  V #V by 3, F #F by 3 (0-based); faces consistently oriented per component
  /// \pre mesh passes validate_mesh (the constructor re-checks index ranges, finiteness and
  ///      repeated corners itself)
  /// \throw InvalidInputError when the mesh cannot be handled (naming the face: non-manifold
  ///        vertex or edge, inconsistent orientation, degenerate face in HeatDirect mode),
  ///        SolverError when factorization fails
  GeodesicSolver(const Mesh& mesh, GeodesicMethod method = GeodesicMethod::HeatIntrinsicDelaunay);
  ~GeodesicSolver();
  GeodesicSolver(GeodesicSolver&&) noexcept;
  GeodesicSolver& operator=(GeodesicSolver&&) noexcept;

  /// \param source 0-based vertex index in [0, #V)
  /// \return #V distances from \p source (0 at the source itself)
  /// \throw InvalidInputError for an index out of range
  Eigen::VectorXd distances_from(int source) const;

  /// \brief Batch query: row i holds the distances from sources[i]. Empty \p sources is an error
  /// (CGAL would silently use vertex 0). Uses up to \p threads threads (0 = hardware), each
  /// running single-source queries; the rows equal what distances_from(sources[i]) returns.
  /// \param sources  #S 0-based vertex indices in [0, #V), repeats allowed
  /// \return #S by #V
  /// \throw InvalidInputError for empty \p sources, an index out of range or threads < 0
  /// \throw SolverError when a solve returns non-finite values
  Eigen::MatrixXd distances_from(const std::vector<int>& sources, int threads = 1) const;

  /// Number of vertices #V of the mesh the solver was built for.
  Eigen::Index num_vertices() const;
  GeodesicMethod method() const;
  /// Connected components of the face graph, counting each unreferenced vertex as one.
  int num_components() const;
  /// \brief How many heat solves so far failed (non-finite or impossible values) and were
  /// answered by the exact method instead. The heat kernel underflows to 0 about 700+ edges
  /// from the source (long thin shapes, very fine meshes): CGAL then returns NaN/DBL_MAX.
  long num_exact_fallbacks() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spectral_corr
