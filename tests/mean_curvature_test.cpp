// Signed mean curvature (mean_curvature.h) against known answers: a sphere's is 1/r, so its
// scale-free value sqrt(area) / r is sqrt(4 pi) at any size; reversing the winding flips its
// sign; a rigid motion changes nothing. And the curvature error of a map (map_choice.h): zero
// for the identity, positive for a map that puts bumps where there are none.
#include <spectral_corr/map_choice.h>
#include <spectral_corr/mean_curvature.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include <cmath>

#include "spectral_test_shapes.h"

using namespace spectral_corr;
using namespace sc_test;

namespace {
Eigen::VectorXd curvature_of(const Mesh& m, double smoothing) {
  MeanCurvatureOptions o;
  o.smoothing = smoothing;
  return mean_curvature(m, cotan_laplacian(m, Eigen::VectorXi::Ones(m.num_vertices())), o);
}
}  // namespace

TEST_CASE("mean_curvature: a sphere of any size has sqrt(area) / r = sqrt(4 pi) at every vertex, within 3 % smoothed") {
  const double expected = std::sqrt(4.0 * M_PI);
  for (double radius : {0.01, 1.0, 300.0}) {
    Mesh sphere = procedural::icosphere(4);
    sphere.V *= radius;
    for (double smoothing : {0.0, 5e-4, 0.05}) {
      const Eigen::VectorXd H = curvature_of(sphere, smoothing);
      INFO("radius " << radius << ", smoothing " << smoothing << ": min " << H.minCoeff() << ", max " << H.maxCoeff());
      // unsmoothed, the icosphere's 12 vertices of valence 5 read 14 % high (the cotangent formula
      // with lumped areas at an irregular vertex); one heat step evens that out
      const double tolerance = smoothing > 0 ? 0.03 : 0.15;
      CHECK(H.minCoeff() > (1 - tolerance) * expected);
      CHECK(H.maxCoeff() < (1 + tolerance) * expected);
      CHECK(std::abs(H.mean() - expected) < 0.01 * expected);
    }
  }
}

TEST_CASE("mean_curvature: reversed winding flips the sign, a rigid motion changes nothing") {
  const Mesh m = procedural::creature(3, 0.3, -0.2, 0.4);
  const Eigen::VectorXd H = curvature_of(m, 5e-4);
  Mesh reversed = m;
  reversed.F.col(1).swap(reversed.F.col(2));
  CHECK((curvature_of(reversed, 5e-4) + H).cwiseAbs().maxCoeff() < 1e-9 * H.cwiseAbs().maxCoeff());
  const Mesh moved = procedural::rigidly_moved(m, Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                                               Eigen::Vector3d(5, -3, 1));
  CHECK((curvature_of(moved, 5e-4) - H).cwiseAbs().maxCoeff() < 1e-8 * H.cwiseAbs().maxCoeff());
  // the creature's lobes bulge and its necks are saddles: both signs occur
  CHECK(H.maxCoeff() > 0);
  CHECK(H.minCoeff() < 0);
}

TEST_CASE("curvature_error: zero for the identity, positive when bumps land where there are none") {
  const Mesh m = procedural::creature(3, 0.3, -0.2, 0.4);
  const LaplaceBasis b = basis_of(m, 10);
  const CurvatureFields fields = curvature_fields(m, b, m, b);
  const VertexMap id = identity(m.num_vertices());
  CHECK(curvature_error(b, b, fields, id) == 0.0);
  // the half-turn swaps head and tail: the lobes no longer match
  const VertexMap turned = half_turned(m);
  CHECK(curvature_error(b, b, fields, turned) > 0.1 * (fields.src.array() - fields.src.mean()).square().mean());
  CHECK_THROWS_AS(curvature_error(b, b, fields, VertexMap::Constant(m.num_vertices(), -1)), InvalidInputError);
}
