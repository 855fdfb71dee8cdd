#include <spectral_corr/dense_map.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/sampling.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"

using namespace spectral_corr;

TEST_CASE("dense map from exact anchors on a vertex-permuted copy recovers the permutation", "[dense_map]") {
  const Mesh g = procedural::grid(25, 25);
  Eigen::VectorXi perm(g.V.rows());
  for (Eigen::Index i = 0; i < perm.size(); ++i) perm(i) = static_cast<int>((i * 37) % perm.size());  // 625 coprime to 37
  const Mesh h = procedural::permuted(g, perm);  // h vertex i = g vertex perm(i)
  const sc_test::EuclideanSolver sg(g.V), sh(h.V);
  SamplingOptions o;
  o.num_samples = 30;
  const Sampling s = even_sampling(sg, o);
  // target base vertices: the images of the source base vertices (perfect anchors)
  Eigen::VectorXi inverse(perm.size());
  for (Eigen::Index i = 0; i < perm.size(); ++i) inverse(perm(i)) = static_cast<int>(i);
  Eigen::MatrixXd dst_rows(30, h.V.rows());
  std::vector<int> anchors(30);
  for (int k = 0; k < 30; ++k) {
    anchors[k] = k;
    dst_rows.row(k) = sh.distances_from(inverse(s.base_vertices[k])).transpose();
  }
  const VertexMap map = dense_map(s.distances, dst_rows, anchors, anchors, s.radius, DenseMapOptions{}, 2);
  // the same from the anchor rows directly (here every base vertex is an anchor, in order)
  CHECK(dense_map(s.distances, dst_rows, s.radius, DenseMapOptions{}, 1) == map);
  int correct = 0;
  for (Eigen::Index v = 0; v < map.size(); ++v) correct += (map(v) == inverse(v));
  CHECK(correct == map.size());
}

TEST_CASE("dense map needs anchors", "[dense_map]") {
  const std::vector<int> none;
  CHECK_THROWS_AS(dense_map(Eigen::MatrixXd::Zero(2, 4), Eigen::MatrixXd::Zero(2, 4), none, none, 1.0), InvalidInputError);
  // anchor rows given directly: none, or a different number on the two sides
  CHECK_THROWS_AS(dense_map(Eigen::MatrixXd(0, 4), Eigen::MatrixXd(0, 4), 1.0), InvalidInputError);
  CHECK_THROWS_AS(dense_map(Eigen::MatrixXd::Zero(3, 4), Eigen::MatrixXd::Zero(2, 4), 1.0), InvalidInputError);
}
