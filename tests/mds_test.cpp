#include <spectral_corr/mds.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"

using namespace spectral_corr;
using sc_test::pairwise;

TEST_CASE("classical MDS recovers a 3D point set's distances up to rigid motion", "[mds]") {
  srand(7);
  const Eigen::MatrixXd X = Eigen::MatrixXd::Random(60, 3) * 2.0;
  const Eigen::MatrixXd D = pairwise(X);
  const MdsEmbedding e = classical_mds(D, 3);
  REQUIRE(e.points.rows() == 60);
  REQUIRE(e.points.cols() == 3);
  CHECK((pairwise(e.points) - D).cwiseAbs().maxCoeff() < 1e-9);
  // centred, axes by decreasing variance
  CHECK(e.points.colwise().mean().norm() < 1e-10);
  CHECK(e.eigenvalues(0) >= e.eigenvalues(1));
  CHECK(e.eigenvalues(1) >= e.eigenvalues(2));
}

TEST_CASE("classical MDS of points on a line has one non-zero axis", "[mds]") {
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(10, 3);
  for (int i = 0; i < 10; ++i) X(i, 0) = i * i * 0.1;
  const MdsEmbedding e = classical_mds(pairwise(X), 3);
  CHECK(e.points.col(1).norm() < 1e-6);
  CHECK(e.points.col(2).norm() < 1e-6);
  CHECK((pairwise(e.points) - pairwise(X)).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("classical MDS rejects bad input", "[mds]") {
  CHECK_THROWS_AS(classical_mds(Eigen::MatrixXd::Zero(3, 4), 2), InvalidInputError);
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(4, 4);
  D(1, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(classical_mds(D, 2), InvalidInputError);
  CHECK_THROWS_AS(classical_mds(Eigen::MatrixXd::Zero(4, 4), 5), InvalidInputError);
}
