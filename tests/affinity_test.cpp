#include <spectral_corr/affinity.h>

#include <Spectra/MatOp/SparseSymMatProd.h>
#include <catch2/catch.hpp>

using namespace spectral_corr;

namespace {
struct Fixture {
  Eigen::MatrixXd Ds, Dt;
  CandidateSet P;
  AffinityParameters a;
  Fixture() {
    srand(5);
    const Eigen::MatrixXd X = Eigen::MatrixXd::Random(12, 3), Y = X + 0.05 * Eigen::MatrixXd::Random(12, 3);
    Ds.resize(12, 12);
    Dt.resize(12, 12);
    for (int i = 0; i < 12; ++i) {
      Ds.row(i) = (X.rowwise() - X.row(i)).rowwise().norm().transpose();
      Dt.row(i) = (Y.rowwise() - Y.row(i)).rowwise().norm().transpose();
    }
    P = nearest_candidates(X, Y, CandidateOptions{3});
    AffinityOptions paper;
    paper.neighbourhood_factor = 0;  // every pair interacts: equation (2) as printed
    a = resolve_affinity(paper, 0.2);
  }
};
}  // namespace

TEST_CASE("affinity matrix: symmetric, non-negative, conflicts zero, entries by equation (2)", "[affinity]") {
  Fixture f;
  const Eigen::MatrixXd M = Eigen::MatrixXd(affinity_matrix(f.P, f.Ds, f.Dt, f.a));
  REQUIRE(M.rows() == f.P.size());
  CHECK((M - M.transpose()).cwiseAbs().maxCoeff() == 0.0);
  CHECK(M.minCoeff() >= 0.0);
  for (Eigen::Index p = 0; p < f.P.size(); ++p)
    for (Eigen::Index q = 0; q < f.P.size(); ++q) {
      const bool conflict = f.P.src(p) == f.P.src(q) || f.P.dst(p) == f.P.dst(q);
      if (conflict) {
        CHECK(M(p, q) == 0.0);
      } else {
        const double expected =
            std::max(0.0, f.a.c - std::abs(f.Ds(f.P.src(p), f.P.src(q)) - f.Dt(f.P.dst(p), f.P.dst(q))));
        CHECK(M(p, q) == Approx(expected));
      }
    }
}

TEST_CASE("affinity matrix: every entry is affinity_entry exactly, for symmetric distances (each pair evaluated "
          "once) and asymmetric ones (every entry evaluated)",
          "[affinity]") {
  Fixture f;
  Eigen::MatrixXd Dt_asymmetric = f.Dt;
  Dt_asymmetric(2, 7) += 0.03;  // an asymmetric target: M is then not symmetric either
  for (const bool symmetric : {true, false})
    for (const double neighbourhood : {0.0, 2.0})
      for (const double diagonal : {0.0, 0.3}) {
        AffinityOptions o;
        o.neighbourhood_factor = neighbourhood;
        o.diagonal = diagonal;
        const AffinityParameters a = resolve_affinity(o, 0.2);
        const Eigen::MatrixXd& Dt = symmetric ? f.Dt : Dt_asymmetric;
        const Eigen::SparseMatrix<double> M = affinity_matrix(f.P, f.Ds, Dt, a);
        const Eigen::MatrixXd dense(M);
        CAPTURE(symmetric, neighbourhood, diagonal);
        Eigen::Index expected_nonzeros = 0;
        for (Eigen::Index p = 0; p < f.P.size(); ++p)
          for (Eigen::Index q = 0; q < f.P.size(); ++q) {
            const double expected = p == q ? diagonal : affinity_entry(f.P, p, q, f.Ds, Dt, a);
            CHECK(dense(p, q) == expected);
            expected_nonzeros += expected > 0;
          }
        CHECK(M.nonZeros() == expected_nonzeros);  // no stored zeros
      }
}

TEST_CASE("a locality bound makes M sparser and keeps only near source pairs", "[affinity]") {
  Fixture f;
  AffinityOptions o;
  o.neighbourhood_factor = 2.0;  // 0.4 units
  const auto a = resolve_affinity(o, 0.2);
  const Eigen::SparseMatrix<double> full = affinity_matrix(f.P, f.Ds, f.Dt, f.a);
  const Eigen::SparseMatrix<double> local = affinity_matrix(f.P, f.Ds, f.Dt, a);
  CHECK(local.nonZeros() < full.nonZeros());
  const Eigen::MatrixXd L(local);
  for (Eigen::Index p = 0; p < f.P.size(); ++p)
    for (Eigen::Index q = 0; q < f.P.size(); ++q)
      if (f.Ds(f.P.src(p), f.P.src(q)) > 0.4) CHECK(L(p, q) == 0.0);
}

TEST_CASE("matrix-free affinity operator equals the sparse product", "[affinity]") {
  Fixture f;
  const Eigen::SparseMatrix<double> M = affinity_matrix(f.P, f.Ds, f.Dt, f.a);
  Spectra::SparseSymMatProd<double> sparse_op(M);
  AffinityOperator<> free_op(f.P, f.Ds, f.Dt, f.a);
  const Eigen::VectorXd x = Eigen::VectorXd::Random(f.P.size());
  Eigen::VectorXd y1(f.P.size()), y2(f.P.size());
  sparse_op.perform_op(x.data(), y1.data());
  free_op.perform_op(x.data(), y2.data());
  CHECK((y1 - y2).norm() < 1e-12 * (1 + y1.norm()));
}

TEST_CASE("pair affinity: the paper's kernel at zero relative tolerance, a wider one that still peaks at c",
          "[affinity]") {
  AffinityOptions o;
  o.neighbourhood_factor = 0;
  const AffinityParameters paper = resolve_affinity(o, 0.2);  // c = 0.5
  CHECK(pair_affinity(1.0, 1.0, paper) == Approx(0.5));
  CHECK(pair_affinity(1.0, 1.3, paper) == Approx(0.2));
  CHECK(pair_affinity(1.0, 1.6, paper) == 0.0);
  o.relative_tolerance = 0.5;  // cut-off 0.5 + 0.5 * 1.0 = 1.0 at distance 1
  const AffinityParameters wide = resolve_affinity(o, 0.2);
  CHECK(pair_affinity(1.0, 1.0, wide) == Approx(0.5));
  CHECK(pair_affinity(1.0, 1.6, wide) == Approx(0.4 * 0.5));  // (1.0 - 0.6) * c / 1.0
  CHECK(pair_affinity(0.0, 0.3, wide) == Approx(0.2));        // no widening at distance 0
  o.neighbourhood_factor = 2;  // 0.4
  const AffinityParameters local = resolve_affinity(o, 0.2);
  CHECK(pair_affinity(0.39, 0.39, local) > 0.0);
  CHECK(pair_affinity(0.41, 0.41, local) == 0.0);
}

TEST_CASE("affinity options are validated", "[affinity]") {
  CHECK_THROWS_AS(resolve_affinity(AffinityOptions{}, 0.0), InvalidInputError);
  AffinityOptions bad;
  bad.c_factor = -1;
  CHECK_THROWS_AS(resolve_affinity(bad, 1.0), InvalidInputError);
  AffinityOptions negative;
  negative.relative_tolerance = -0.1;
  CHECK_THROWS_AS(resolve_affinity(negative, 1.0), InvalidInputError);
}
