#include <spectral_corr/evaluation.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"

using namespace spectral_corr;

TEST_CASE("a perfect map scores 0", "[evaluation]") {
  const Mesh g = procedural::grid(11, 11);
  const sc_test::EuclideanSolver solver(g.V);
  VertexMap id(g.num_vertices());
  std::iota(id.data(), id.data() + id.size(), 0);
  const Evaluation ev = evaluate_map(id, identity_ground_truth(id.size()), solver, surface_area(g));
  CHECK(ev.mean == 0.0);
  CHECK(ev.within_005 == 1.0);
  CHECK(ev.points == 121);
  CHECK_FALSE(ev.flipped);
}

TEST_CASE("a map sending everything to one vertex scores what a hand computation says", "[evaluation]") {
  // 3x3 grid on the unit square, area 1: every vertex sent to the corner (0,0).
  const Mesh g = procedural::grid(3, 3);
  const sc_test::EuclideanSolver solver(g.V);
  const VertexMap all_to_corner = VertexMap::Zero(9);
  const Evaluation ev = evaluate_map(all_to_corner, identity_ground_truth(9), solver, 1.0);
  // distances from (0,0) to the 9 grid points: 0, .5, 1, .5, sqrt(.5), sqrt(1.25), 1, sqrt(1.25), sqrt(2)
  const double expected = (0 + 0.5 + 1 + 0.5 + std::sqrt(0.5) + 2 * std::sqrt(1.25) + 1 + std::sqrt(2.0)) / 9;
  CHECK(ev.mean == Approx(expected));
  CHECK(ev.median == Approx(1.0));  // sorted: 0 .5 .5 .71 1 1 1.12 1.12 1.41
  CHECK(ev.within_010 == Approx(1.0 / 9));
  const auto curve = ev.curve(0.5, 1.5);
  REQUIRE(curve.size() == 4);
  CHECK(curve[1].second == Approx(3.0 / 9));  // 0, .5, .5
}

TEST_CASE("a mirrored map on a symmetric mesh is recognized as a flip", "[evaluation]") {
  const Mesh g = procedural::grid(21, 11, 2.0, 1.0);  // symmetric under x -> 2 - x
  const sc_test::EuclideanSolver solver(g.V);
  std::vector<int> sym(static_cast<size_t>(g.num_vertices()));
  for (int j = 0; j < 11; ++j)
    for (int i = 0; i < 21; ++i) sym[static_cast<size_t>(j * 21 + i)] = j * 21 + (20 - i);
  VertexMap mirrored(g.num_vertices());
  for (Eigen::Index v = 0; v < mirrored.size(); ++v) mirrored(v) = sym[static_cast<size_t>(v)];
  const Evaluation ev = evaluate_map(mirrored, identity_ground_truth(mirrored.size(), sym), solver, surface_area(g));
  CHECK(ev.flipped);
  CHECK(ev.mean == 0.0);
  CHECK(ev.mean_direct > 0.3);
}

TEST_CASE("unmatched vertices count as the largest error, bad ground truth is rejected", "[evaluation]") {
  const Mesh g = procedural::grid(5, 5);
  const sc_test::EuclideanSolver solver(g.V);
  VertexMap m(25);
  std::iota(m.data(), m.data() + 25, 0);
  m(3) = -1;
  CHECK(evaluate_map(m, identity_ground_truth(25), solver, 1.0).mean == Approx(1.0 / 25));
  GroundTruth bad = identity_ground_truth(25);
  bad.dst[0] = 99;
  CHECK_THROWS_AS(evaluate_map(m, bad, solver, 1.0), InvalidInputError);
}

TEST_CASE("evaluation with heat geodesics on a sphere: antipodal map has error pi / sqrt(4 pi)", "[evaluation]") {
  const Mesh s = procedural::icosphere(3);
  const GeodesicSolver solver(s, GeodesicMethod::Exact);
  VertexMap antipodal(s.num_vertices());
  for (Eigen::Index v = 0; v < s.num_vertices(); ++v) {
    Eigen::Index j;
    (s.V.rowwise() + s.V.row(v)).rowwise().squaredNorm().minCoeff(&j);
    antipodal(v) = static_cast<int>(j);
  }
  GroundTruth gt = identity_ground_truth(s.num_vertices());
  gt.src.resize(40);
  gt.dst.resize(40);
  const Evaluation ev = evaluate_map(antipodal, gt, solver, surface_area(s));
  CHECK(ev.mean == Approx(M_PI / std::sqrt(4 * M_PI)).epsilon(0.02));
}
