#pragma once
/// \file laplace_basis.h
/// \brief The first eigenfunctions of the Laplace–Beltrami operator of a triangle mesh: the
/// cotangent stiffness matrix W and the lumped mass matrix M, and the k smallest solutions of
/// W phi = lambda M phi (Spectra's SymGEigsShiftSolver in shift-and-invert mode).
///
/// The basis spans the smooth functions on the shape; zoomout.h refines maps in it. Only the
/// vertices of a mask (the component being matched) take part: the generalized problem needs a
/// positive mass at every vertex it includes, and other components would add their own constant
/// eigenfunctions.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/types.h>

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <Spectra/SymGEigsShiftSolver.h>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace spectral_corr {

/// The cotangent Laplacian of a mesh restricted to a vertex subset.
/// Lengths are measured in `length_unit` (the kept vertices' RMS distance from their centroid), so that
/// neither tiny nor huge coordinates underflow or overflow (the stiffness is scale-invariant;
/// mass times length_unit^2 is the area in mesh units).
struct CotanLaplacian {
  Eigen::SparseMatrix<double> stiffness;  ///< #n by #n, positive semi-definite (W, rows sum to 0)
  Eigen::VectorXd mass;                   ///< #n lumped (barycentric) vertex areas, in length_unit^2
  std::vector<int> vertices;              ///< #n mesh vertex of each row
  double length_unit = 1.0;               ///< mesh units per unit of the mass's lengths
};

/// \brief Cotangent stiffness and lumped mass on the faces whose three corners are in \p mask.
/// \param mask  #V, nonzero for the vertices to keep (a union of connected components)
/// \throw InvalidInputError when a kept vertex has zero mass (in no kept face) or a kept face
///        has zero area
inline CotanLaplacian cotan_laplacian(const Mesh& mesh, const Eigen::VectorXi& mask) {
  CotanLaplacian out;
  std::vector<int> row(mesh.num_vertices(), -1);
  for (Eigen::Index v = 0; v < mesh.num_vertices(); ++v)
    if (mask(v)) {
      row[v] = static_cast<int>(out.vertices.size());
      out.vertices.push_back(static_cast<int>(v));
    }
  const int n = static_cast<int>(out.vertices.size());
  if (n == 0) throw InvalidInputError("cotan_laplacian: the mask keeps no vertex");
  // The unit: the RMS distance of the kept vertices from their centroid (invariant under rigid
  // motions), computed after a provisional scaling by the largest coordinate so that nothing
  // underflows or overflows.
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double extent = 0;
  for (int v : out.vertices) extent = std::max(extent, mesh.V.row(v).cwiseAbs().maxCoeff());
  if (!(extent > 0)) throw InvalidInputError("cotan_laplacian: the kept vertices are all at the origin");
  for (int v : out.vertices) centre += mesh.V.row(v).transpose() / extent;
  centre /= double(n);
  double spread = 0;
  for (int v : out.vertices) spread += (mesh.V.row(v).transpose() / extent - centre).squaredNorm();
  spread = std::sqrt(spread / n);
  if (!(spread > 0)) throw InvalidInputError("cotan_laplacian: the kept vertices all coincide");
  out.length_unit = extent * spread;
  centre *= extent;
  auto position = [&](int v) -> Eigen::Vector3d { return (mesh.V.row(v).transpose() / extent - centre / extent) / spread; };
  out.mass = Eigen::VectorXd::Zero(n);
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<size_t>(mesh.num_faces()) * 12);
  for (Eigen::Index f = 0; f < mesh.num_faces(); ++f) {
    const int i[3] = {row[mesh.F(f, 0)], row[mesh.F(f, 1)], row[mesh.F(f, 2)]};
    if (i[0] < 0 || i[1] < 0 || i[2] < 0) continue;
    const Eigen::Vector3d p[3] = {position(mesh.F(f, 0)), position(mesh.F(f, 1)), position(mesh.F(f, 2))};
    const double double_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    if (!(double_area > 0))
      throw InvalidInputError("cotan_laplacian: face " + std::to_string(f) + " has zero area");
    for (int c = 0; c < 3; ++c) {
      // the angle at corner c faces the edge (a, b); its cotangent weights that edge
      const int a = (c + 1) % 3, b = (c + 2) % 3;
      const double cot = (p[a] - p[c]).dot(p[b] - p[c]) / double_area;
      const double w = 0.5 * cot;
      entries.emplace_back(i[a], i[b], -w);
      entries.emplace_back(i[b], i[a], -w);
      entries.emplace_back(i[a], i[a], w);
      entries.emplace_back(i[b], i[b], w);
      out.mass(i[c]) += double_area / 6.0;
    }
  }
  for (int r = 0; r < n; ++r)
    if (!(out.mass(r) > 0))
      throw InvalidInputError("cotan_laplacian: vertex " + std::to_string(out.vertices[r]) + " is in no face");
  out.stiffness.resize(n, n);
  out.stiffness.setFromTriplets(entries.begin(), entries.end());
  return out;
}

/// Options of laplace_basis.
struct LaplaceBasisOptions {
  int size = 100;              ///< eigenfunctions computed (clamped to #n - 1)
  int max_iterations = 1000;   ///< Lanczos restarts
  double tolerance = 1e-8;     ///< relative tolerance on the Ritz values
};

/// The smallest eigenpairs of W phi = lambda M phi on the rows of a CotanLaplacian.
struct LaplaceBasis {
  Eigen::MatrixXd functions;  ///< #n by k, M-orthonormal (functions' M functions = I), ascending eigenvalues
  Eigen::VectorXd values;     ///< k eigenvalues, ascending (the first is ~0: the constant)
  Eigen::VectorXd mass;       ///< #n lumped vertex areas, scaled so that they sum to 1 (the eigenvalues likewise: an area-normalized shape)
  std::vector<int> vertices;  ///< #n mesh vertex of each row
  /// The rows' edge graph (mesh edges between kept vertices, the stiffness matrix's pattern),
  /// compressed: row r's neighbours are neighbours[neighbour_start[r] .. neighbour_start[r + 1]).
  std::vector<int> neighbour_start, neighbours;  ///< #n + 1 offsets; 2 #E row indices, ascending per row
};

namespace detail {
/// Spectra operator for the shift-and-invert mode: y = (W - sigma M)^-1 x, through a sparse
/// LDL^T factorization (W - sigma M is positive definite for sigma < 0).
class ShiftInvertOperator {
 public:
  using Scalar = double;
  ShiftInvertOperator(const Eigen::SparseMatrix<double>& W, const Eigen::VectorXd& M) : W_(W), M_(M) {}
  Eigen::Index rows() const { return W_.rows(); }
  Eigen::Index cols() const { return W_.cols(); }
  void set_shift(double sigma) {
    Eigen::SparseMatrix<double> A = W_;
    for (Eigen::Index i = 0; i < A.rows(); ++i) A.coeffRef(i, i) -= sigma * M_(i);
    ldlt_.compute(A);
    if (ldlt_.info() != Eigen::Success)
      throw SolverError("laplace_basis: factorization of W - sigma M failed (sigma " + std::to_string(sigma) + ")");
  }
  void perform_op(const double* x, double* y) const {
    Eigen::Map<const Eigen::VectorXd> in(x, rows());
    Eigen::Map<Eigen::VectorXd>(y, rows()) = ldlt_.solve(in);
  }

 private:
  const Eigen::SparseMatrix<double>& W_;
  const Eigen::VectorXd& M_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
};
}  // namespace detail

/// \brief The \p options.size eigenfunctions of the Laplace–Beltrami operator with the
/// smallest eigenvalues.
///
/// Shift-and-invert Lanczos around a small negative shift, so the factorization is positive
/// definite and the smallest eigenvalues converge first. Each eigenfunction's sign is fixed (its largest-magnitude entry is positive) so the
/// basis is deterministic.
/// \throw SolverError when Lanczos does not converge or the result is not finite
inline LaplaceBasis laplace_basis(const CotanLaplacian& laplacian, const LaplaceBasisOptions& options = {}) {
  const Eigen::Index n = laplacian.stiffness.rows();
  const int k = static_cast<int>(std::min<Eigen::Index>(options.size, n - 1));
  if (k < 1) throw InvalidInputError("laplace_basis: need at least 2 vertices, got " + std::to_string(n));
  const Eigen::Index ncv = std::min<Eigen::Index>(n, std::max(2 * k + 1, k + 20));
  // The shift: minus Weyl's estimate of the first nonzero eigenvalue, 4 pi / area. Relative to
  // the low spectrum it does not depend on the resolution (a shift from the matrix entries, ~1/h^2,
  // grew 10x from 5k to 52k vertices and slowed convergence 20x), and it keeps the constant mode
  // (eigenvalue 0) from dominating the Krylov space (which broke the tridiagonal solve on
  // TOSCA cat1 with a tiny shift).
  const double sigma = -4.0 * M_PI / laplacian.mass.sum();

  detail::ShiftInvertOperator op(laplacian.stiffness, laplacian.mass);
  Eigen::SparseMatrix<double> M(n, n);
  std::vector<Eigen::Triplet<double>> diag;
  for (Eigen::Index i = 0; i < n; ++i) diag.emplace_back(i, i, laplacian.mass(i));
  M.setFromTriplets(diag.begin(), diag.end());
  Spectra::SparseSymMatProd<double> mass_op(M);
  Spectra::SymGEigsShiftSolver<detail::ShiftInvertOperator, Spectra::SparseSymMatProd<double>,
                               Spectra::GEigsMode::ShiftInvert>
      eigs(op, mass_op, k, static_cast<int>(ncv), sigma);
  // A deterministic start vector with every eigenfunction present (the constant one alone would
  // be orthogonal to all but the first)
  Eigen::VectorXd start(n);
  for (Eigen::Index i = 0; i < n; ++i) start(i) = 1.0 + 0.5 * std::sin(0.7 * double(i));
  eigs.init(start.data());
  eigs.compute(Spectra::SortRule::LargestMagn, options.max_iterations, options.tolerance,
               Spectra::SortRule::SmallestAlge);
  if (eigs.info() != Spectra::CompInfo::Successful)
    throw SolverError("laplace_basis: Lanczos did not converge for " + std::to_string(k) + " eigenpairs on " +
                      std::to_string(n) + " vertices");
  LaplaceBasis out;
  out.values = eigs.eigenvalues();
  out.functions = eigs.eigenvectors();
  if (!out.functions.allFinite() || !out.values.allFinite())
    throw SolverError("laplace_basis: non-finite eigenpairs");
  for (Eigen::Index j = 0; j < out.functions.cols(); ++j) {
    Eigen::Index arg;
    out.functions.col(j).cwiseAbs().maxCoeff(&arg);
    if (out.functions(arg, j) < 0) out.functions.col(j) = -out.functions.col(j);
  }
  // Scaled to unit area: cotan_laplacian's length unit is the kept vertices' RMS spread, which
  // depends on the pose (TOSCA 5k michael0 has area 5.0 in it, michael11 17.3), and functions of
  // bases of different areas differ in amplitude (a sqrt(area) factor) and eigenvalues (an area
  // factor). At unit area a functional map between isometric shapes is orthogonal, the nearest
  // neighbours of ZoomOut compare like with like and the Laplacian term of the descriptor energy
  // favours the diagonal.
  const double area = laplacian.mass.sum();
  out.functions *= std::sqrt(area);
  out.values *= area;
  out.mass = laplacian.mass / area;
  out.vertices = laplacian.vertices;
  const Eigen::SparseMatrix<double>& W = laplacian.stiffness;  // column-major, symmetric pattern
  out.neighbour_start.assign(1, 0);
  out.neighbours.reserve(static_cast<size_t>(W.nonZeros()));
  for (Eigen::Index r = 0; r < n; ++r) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, r); it; ++it)
      if (it.row() != r) out.neighbours.push_back(static_cast<int>(it.row()));
    out.neighbour_start.push_back(static_cast<int>(out.neighbours.size()));
  }
  return out;
}

}  // namespace spectral_corr
