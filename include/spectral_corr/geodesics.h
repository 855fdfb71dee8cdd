#pragma once
/// \file geodesics.h
/// \brief Geodesic distances on a triangle mesh: CGAL heat method (two modes) and exact.
///
/// One solver per mesh, built once (the heat method factors its matrices in the constructor),
/// then queried for the distances from a single source vertex to all vertices, many times.

#include <spectral_corr/types.h>

#include <memory>
#include <vector>

namespace spectral_corr {

/// Which geodesic algorithm a GeodesicSolver runs.
enum class GeodesicMethod {
  HeatIntrinsicDelaunay,  ///< CGAL Heat_method_3 on an intrinsic Delaunay triangulation (robust default)
  HeatDirect,             ///< CGAL Heat_method_3 on the mesh as given (a bit faster, less robust)
  Exact                   ///< CGAL Surface_mesh_shortest_path (exact polyhedral geodesics; slower)
};

/// Parse "heat", "heat-direct", "exact"; throws InvalidInputError otherwise.
GeodesicMethod parse_geodesic_method(const std::string& name);
/// Inverse of parse_geodesic_method.
std::string to_string(GeodesicMethod method);

/// \brief Distances from one source vertex to every vertex of a fixed mesh.
///
/// Vertices in another connected component than the source get +infinity; unreferenced vertices
/// are their own component. Results are never NaN: a failed solve throws SolverError.
/// Thread-safety: distances_from is const and may be called concurrently.
class GeodesicSolver {
 public:
  /// \pre mesh passes validate_mesh
  /// \throw InvalidInputError when the mesh cannot be handled, SolverError when factorization fails
  GeodesicSolver(const Mesh& mesh, GeodesicMethod method = GeodesicMethod::HeatIntrinsicDelaunay);
  ~GeodesicSolver();
  GeodesicSolver(GeodesicSolver&&) noexcept;
  GeodesicSolver& operator=(GeodesicSolver&&) noexcept;

  /// \param source 0-based vertex index in [0, #V)
  /// \return #V distances from \p source (0 at the source itself)
  /// \throw InvalidInputError for an index out of range
  Eigen::VectorXd distances_from(int source) const;

  /// \brief Batch query: row i holds the distances from sources[i]. Empty \p sources is an error
  /// (CGAL would silently use vertex 0). Uses up to \p threads threads (0 = hardware).
  /// \return #S by #V
  Eigen::MatrixXd distances_from(const std::vector<int>& sources, int threads = 1) const;

  Eigen::Index num_vertices() const;
  GeodesicMethod method() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace spectral_corr
