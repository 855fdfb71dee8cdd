#include <spectral_corr/alignment.h>

#include <catch2/catch.hpp>

using namespace spectral_corr;

// An anisotropic point cloud (distinct PCA variances) and a copy rotated, reflected and shifted.
static Eigen::MatrixXd cloud() {
  srand(3);
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(200, 3);
  X.col(0) *= 3.0;
  X.col(1) *= 1.5;
  X.col(2) *= 0.5;
  X.col(0) += X.col(1).cwiseAbs2() * 0.3;  // skew so that sign flips are distinguishable
  X.col(1) += X.col(2).cwiseAbs2() * 0.4;
  X.col(2) += X.col(0).cwiseAbs() * 0.1;
  return X;
}

TEST_CASE("alignment finds the rigid motion of a point cloud among the sign flips", "[alignment]") {
  const Eigen::MatrixXd X = cloud();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::MatrixXd Y = (X * R.transpose()).rowwise() + Eigen::RowVector3d(5, -2, 1);
  const Alignment a = align_embeddings(X, Y, 1.0, 1.0);
  REQUIRE(a.hypotheses.size() == 48);
  // the best hypothesis puts each point on its copy
  const Eigen::MatrixXd moved = a.aligned_src(0);
  CHECK((moved - a.dst_points).rowwise().norm().maxCoeff() < 1e-8);
  CHECK(a.hypotheses[0].chamfer < 1e-8);
  CHECK(a.hypotheses[1].chamfer > 1e-3);
  CHECK_FALSE(a.hypotheses[0].mirror);
}

TEST_CASE("alignment of a mirrored cloud picks a reflection, scale normalization", "[alignment]") {
  const Eigen::MatrixXd X = cloud();
  Eigen::MatrixXd Y = X * 4.0;
  Y.col(1) = -Y.col(1);  // mirror image, 4 times larger
  const Alignment a = align_embeddings(X, Y, 1.0, 4.0);
  CHECK(a.hypotheses[0].chamfer < 1e-8);
  CHECK(a.hypotheses[0].mirror);
  AlignmentOptions paper;
  paper.test_axis_orders = false;
  CHECK(align_embeddings(X, Y, 1.0, 4.0, paper).hypotheses.size() == 8);
}

TEST_CASE("alignment rejects bad input", "[alignment]") {
  CHECK_THROWS_AS(align_embeddings(Eigen::MatrixXd::Zero(3, 3), Eigen::MatrixXd::Zero(10, 3), 1, 1), InvalidInputError);
  CHECK_THROWS_AS(align_embeddings(Eigen::MatrixXd::Zero(10, 2), Eigen::MatrixXd::Zero(10, 3), 1, 1), InvalidInputError);
}
