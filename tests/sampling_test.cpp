#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/sampling.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"

using namespace spectral_corr;

TEST_CASE("farthest-point sampling: base vertices at least r apart, every vertex within r", "[sampling]") {
  const Mesh g = procedural::grid(41, 41, 2.0, 2.0);
  const sc_test::EuclideanSolver solver(g.V);
  SamplingOptions o;
  o.radius = 0.3;
  const Sampling s = even_sampling(solver, o);
  REQUIRE(s.base_vertices.size() > 10);
  REQUIRE(s.distances.rows() == static_cast<Eigen::Index>(s.base_vertices.size()));
  REQUIRE(s.distances.cols() == g.V.rows());
  for (size_t i = 0; i < s.base_vertices.size(); ++i)
    for (size_t j = i + 1; j < s.base_vertices.size(); ++j)
      CHECK(s.distances(static_cast<Eigen::Index>(i), s.base_vertices[j]) >= 0.3 - 1e-12);
  const Eigen::VectorXd covering = s.distances.colwise().minCoeff();
  CHECK(covering.maxCoeff() < 0.3);
  CHECK(s.radius == Approx(covering.maxCoeff()));
  // rows are the distances from the base vertices. Within 1e-12, not exactly: one run in a
  // parallel ctest (2026-12-18) reported a norm that prints as 0.0 but is not (not reproduced in
  // 900 runs since); a stale or permuted row would be off by the grid spacing, 0.05.
  const Eigen::VectorXd from_base = solver.distances_from(s.base_vertices[2]);
  CHECK((s.distances.row(2).transpose() - from_base).norm() <= 1e-12 * from_base.norm());
}

TEST_CASE("sampling by count is deterministic, clamps to the vertex count, honours a mask", "[sampling]") {
  const Mesh g = procedural::grid(11, 11);
  const sc_test::EuclideanSolver solver(g.V);
  SamplingOptions o;
  o.num_samples = 20;
  o.seed = 3;
  const Sampling a = even_sampling(solver, o), b = even_sampling(solver, o);
  CHECK(a.base_vertices.size() == 20);
  CHECK(a.base_vertices == b.base_vertices);
  o.num_samples = 1000;
  CHECK(even_sampling(solver, o).base_vertices.size() == 121);
  Eigen::VectorXi mask = Eigen::VectorXi::Zero(121);
  mask.head(11).setOnes();  // the first row of the grid only
  o.num_samples = 5;
  for (int v : even_sampling(solver, o, mask).base_vertices) CHECK(v < 11);
  CHECK_THROWS_AS(even_sampling(solver, o, Eigen::VectorXi::Zero(121)), InvalidInputError);
}

TEST_CASE("radius for a sample count inverts the hexagonal packing density", "[sampling]") {
  const double r = radius_for_sample_count(100.0, 50);
  CHECK(50 * std::sqrt(3.0) / 2 * r * r == Approx(100.0));
}
