// The cotangent Laplacian and its eigenbasis (laplace_basis.h) against known answers: the unit
// sphere's spectrum l(l+1) with multiplicity 2l+1 (times its area: the basis is scaled to unit
// area), a flat grid's mass = its area, and the generalized eigen-equation's residual.
#include <spectral_corr/exceptions.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

using namespace spectral_corr;

namespace {
Eigen::VectorXi all_vertices(const Mesh& m) { return Eigen::VectorXi::Ones(m.num_vertices()); }
}  // namespace

TEST_CASE("cotan_laplacian: rows sum to zero, mass sums to the area, a mask keeps its rows") {
  const Mesh g = procedural::grid(11, 6, 2.0, 1.0);
  const CotanLaplacian L = cotan_laplacian(g, all_vertices(g));
  REQUIRE(L.stiffness.rows() == g.num_vertices());
  CHECK(L.mass.sum() * L.length_unit * L.length_unit == Approx(2.0).epsilon(1e-12));
  const Eigen::VectorXd row_sums = L.stiffness * Eigen::VectorXd::Ones(g.num_vertices());
  CHECK(row_sums.cwiseAbs().maxCoeff() < 1e-12);
  // a linear function is harmonic: W x vanishes at interior vertices of a flat grid
  const Eigen::VectorXd Wx = L.stiffness * g.V.col(0);  // W is scale-invariant
  for (Eigen::Index v = 0; v < g.num_vertices(); ++v) {
    const double x = g.V(v, 0), y = g.V(v, 1);
    if (x > 1e-9 && x < 2 - 1e-9 && y > 1e-9 && y < 1 - 1e-9) CHECK(std::abs(Wx(v)) < 1e-12);
  }
  // two disjoint copies: the mask keeps one, rows renumbered in vertex order
  Mesh two = g;
  two.V.conservativeResize(2 * g.num_vertices(), 3);
  two.V.bottomRows(g.num_vertices()) = g.V.rowwise() + Eigen::RowVector3d(5, 0, 0);
  two.F.conservativeResize(2 * g.num_faces(), 3);
  two.F.bottomRows(g.num_faces()) = g.F.array() + static_cast<int>(g.num_vertices());
  Eigen::VectorXi second = Eigen::VectorXi::Zero(two.num_vertices());
  second.tail(g.num_vertices()).setOnes();
  const CotanLaplacian L2 = cotan_laplacian(two, second);
  REQUIRE(L2.vertices.size() == static_cast<size_t>(g.num_vertices()));
  CHECK(L2.vertices.front() == g.num_vertices());
  CHECK((L2.stiffness - L.stiffness).norm() < 1e-12);
}

TEST_CASE("cotan_laplacian: a kept vertex in no kept face is an error") {
  Mesh g = procedural::grid(3, 3);
  g.V.conservativeResize(g.num_vertices() + 1, 3);
  g.V.bottomRows(1) << 5, 5, 5;  // unreferenced
  CHECK_THROWS_AS(cotan_laplacian(g, all_vertices(g)), InvalidInputError);
}

TEST_CASE("laplace_basis: the unit sphere's spectrum, M-orthonormal eigenfunctions, small residuals") {
  // 2562 vertices on the unit sphere, scaled to 1e-120: lengths are normalized inside
  Mesh sphere = procedural::icosphere(4);
  sphere.V *= 1e-120;
  const CotanLaplacian L = cotan_laplacian(sphere, all_vertices(sphere));
  LaplaceBasisOptions options;
  options.size = 25;  // l = 0..4: 1 + 3 + 5 + 7 + 9
  const LaplaceBasis B = laplace_basis(L, options);
  REQUIRE(B.functions.cols() == 25);
  int j = 0;
  for (int l = 0; l <= 4; ++l)
    for (int m = 0; m < 2 * l + 1; ++m, ++j) {
      INFO("eigenvalue " << j << " (l = " << l << ")");
      // the basis is of the sphere scaled to unit area: eigenvalues times the area, 4 pi
      const double value = B.values(j) / (4 * M_PI);
      CHECK(value == Approx(l * (l + 1)).margin(0.02 * l * (l + 1) + 1e-9));
    }
  for (Eigen::Index i = 1; i < B.values.size(); ++i) CHECK(B.values(i) >= B.values(i - 1));
  const Eigen::MatrixXd gram = B.functions.transpose() * B.mass.asDiagonal() * B.functions;
  CHECK((gram - Eigen::MatrixXd::Identity(25, 25)).cwiseAbs().maxCoeff() < 1e-8);
  const Eigen::MatrixXd residual =
      L.stiffness * B.functions - B.mass.asDiagonal() * B.functions * B.values.asDiagonal();
  CHECK(residual.cwiseAbs().maxCoeff() < 1e-6 * B.values.maxCoeff() * B.functions.cwiseAbs().maxCoeff());
  // scaled to unit area: the mass sums to 1 (and the unscaled residual holds, W phi = lambda M phi
  // being invariant under phi -> sqrt(a) phi, lambda -> a lambda, M -> M / a)
  CHECK(B.mass.sum() == Approx(1.0).epsilon(1e-12));
  CHECK((B.mass * L.mass.sum() - L.mass).cwiseAbs().maxCoeff() < 1e-12 * L.mass.maxCoeff());
}

TEST_CASE("laplace_basis: deterministic, size clamped to the vertex count") {
  const Mesh g = procedural::grid(4, 4);
  const CotanLaplacian L = cotan_laplacian(g, all_vertices(g));
  LaplaceBasisOptions options;
  options.size = 100;
  const LaplaceBasis a = laplace_basis(L, options), b = laplace_basis(L, options);
  CHECK(a.functions.cols() == 15);
  CHECK(a.functions == b.functions);
}
