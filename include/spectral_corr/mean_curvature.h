#pragma once
/// \file mean_curvature.h
/// \brief Signed mean curvature per vertex, lightly smoothed and scale-free: an extrinsic local
/// feature for judging dense maps (map_choice.h).
///
/// Why an extrinsic feature: on humans the wrong maps that survive every intrinsic test are the
/// front/back half-turn of the truth and its left/right mirror. They are nearly isometries, so
/// the spectral residual and the wave-kernel signatures score them within a few percent of the
/// true map, sometimes better. The mean curvature sees the difference: the nose, the toes, the
/// belly and the shoulder blades do not bend the same way. Measured on FAUST 5k (2026-12-17, 23
/// pairs our maps got wrong): the curvature error of the true map was lower than our wrong map's
/// on all 23, by a factor of 1.55 or more (median 1.9), at the smoothing below. Heavier smoothing
/// washes this out (at 0.005 the truth won 21 of 23, at 0.02 only 15), and none makes the
/// curvature error noisier than the map it judges.
///
/// H = <W X / m, n> / 2, with W the cotangent stiffness (laplace_basis.h), m the lumped vertex
/// areas and n the area-weighted outward normal (positive on a sphere). It is multiplied by
/// sqrt(total area) so that it does not depend on the size of the shape, and smoothed by one
/// implicit heat step, (M + t W)^-1 M H with t = smoothing times the total area.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/types.h>

#include <Eigen/SparseCholesky>
#include <cmath>
#include <string>

namespace spectral_corr {

/// Options of mean_curvature.
struct MeanCurvatureOptions {
  /// Heat-step time as a fraction of the total area (0 = raw). 5e-4 smooths over about 2 % of a
  /// human's height; 2e-4 to 1e-3 gave the same separation on FAUST (see the file comment).
  double smoothing = 5e-4;
};

/// \brief Smoothed, scale-free signed mean curvature at the rows of \p laplacian (the vertices
/// cotan_laplacian kept, in its order).
/// \param mesh       the mesh \p laplacian was built on, with outward-consistent winding (read_mesh
///                   re-orients the faces)
/// \throw SolverError if the smoothing system cannot be factorized
inline Eigen::VectorXd mean_curvature(const Mesh& mesh, const CotanLaplacian& laplacian,
                                      const MeanCurvatureOptions& options = {}) {
  const Eigen::Index n = static_cast<Eigen::Index>(laplacian.vertices.size());
  const Eigen::MatrixXd normals = vertex_normals(mesh);
  Eigen::MatrixXd X(n, 3), N(n, 3);  // positions in the laplacian's length unit
  for (Eigen::Index r = 0; r < n; ++r) {
    X.row(r) = mesh.V.row(laplacian.vertices[r]) / laplacian.length_unit;
    N.row(r) = normals.row(laplacian.vertices[r]);
  }
  const Eigen::MatrixXd curvature_normal = laplacian.stiffness * X;  // 2 H n times the vertex area
  const double area = laplacian.mass.sum();
  Eigen::VectorXd H(n);
  for (Eigen::Index r = 0; r < n; ++r)
    H(r) = curvature_normal.row(r).dot(N.row(r)) / (2.0 * laplacian.mass(r)) * std::sqrt(area);
  if (!(options.smoothing > 0)) return H;
  Eigen::SparseMatrix<double> system = laplacian.stiffness * (options.smoothing * area);
  for (Eigen::Index r = 0; r < n; ++r) system.coeffRef(r, r) += laplacian.mass(r);
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(system);
  if (solver.info() != Eigen::Success)
    throw SolverError("mean_curvature: the smoothing system (M + t W) could not be factorized");
  return solver.solve(laplacian.mass.cwiseProduct(H));
}

}  // namespace spectral_corr
