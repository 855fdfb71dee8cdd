#include <spectral_corr/eigensolver.h>

#include <Spectra/MatOp/DenseSymMatProd.h>
#include <Spectra/MatOp/SparseSymMatProd.h>
#include <catch2/catch.hpp>

using namespace spectral_corr;

TEST_CASE("leading eigenvector of a block matrix concentrates on the dominant block", "[eigen]") {
  // Two non-negative blocks: a strong 10x10 block and a weak 30x30 block, coupled weakly.
  const int n = 40;
  Eigen::MatrixXd M = Eigen::MatrixXd::Constant(n, n, 0.01);
  M.topLeftCorner(10, 10).setConstant(1.0);
  M.bottomRightCorner(30, 30).setConstant(0.2);
  M.diagonal().setZero();
  const Eigen::SparseMatrix<double> S = M.sparseView();
  Spectra::SparseSymMatProd<double> op(S);
  const LeadingEigen e = leading_eigenvector(op);
  CHECK(e.vector.norm() == Approx(1.0));
  CHECK(e.vector.minCoeff() >= 0.0);
  CHECK(e.vector.head(10).minCoeff() > 5 * e.vector.tail(30).maxCoeff());
  CHECK(e.residual < 1e-8);
  // agrees with the dense solver
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> dense(M);
  CHECK(e.value == Approx(dense.eigenvalues()(n - 1)).epsilon(1e-10));
  CHECK(std::abs(e.vector.dot(dense.eigenvectors().col(n - 1))) == Approx(1.0).epsilon(1e-8));
}

TEST_CASE("dense fallback for tiny operators", "[eigen]") {
  Eigen::MatrixXd M(3, 3);
  M << 0, 2, 1, 2, 0, 1, 1, 1, 0;
  Spectra::DenseSymMatProd<double> op(M);
  const LeadingEigen e = leading_eigenvector(op);
  CHECK(e.iterations == 0);
  CHECK(e.residual < 1e-12);
  CHECK(e.vector.minCoeff() >= 0.0);
}

TEST_CASE("Lanczos that cannot converge reports a SolverError", "[eigen]") {
  srand(1);
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(200, 200);
  const Eigen::MatrixXd M = (A + A.transpose()).cwiseAbs();
  Spectra::DenseSymMatProd<double> op(M);
  EigenOptions o;
  o.max_iterations = 1;
  o.subspace_size = 3;
  o.tolerance = 1e-15;
  CHECK_THROWS_AS(leading_eigenvector(op, o), SolverError);
}
