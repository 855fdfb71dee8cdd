#include <spectral_corr/candidates.h>
#include <spectral_corr/knn.h>

#include <catch2/catch.hpp>

using namespace spectral_corr;

static void check_against_brute_force(int dims) {
  srand(11 + dims);
  const Eigen::MatrixXd P = Eigen::MatrixXd::Random(300, dims);
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Random(50, dims);
  const KnnIndex index(P);
  const KnnResult r = index.query(Q, 4, 2);
  for (Eigen::Index q = 0; q < Q.rows(); ++q) {
    const Eigen::VectorXd d2 = (P.rowwise() - Q.row(q)).rowwise().squaredNorm();
    std::vector<int> order(300);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return d2(a) < d2(b); });
    for (int j = 0; j < 4; ++j) {
      CHECK(r.indices(q, j) == order[j]);
      CHECK(r.squared_dist(q, j) == Approx(d2(order[j])).epsilon(1e-9));
    }
  }
}

TEST_CASE("KnnIndex is exact in low (kd-tree) and high (linear scan) dimension", "[knn]") {
  check_against_brute_force(3);
  check_against_brute_force(20);
}

TEST_CASE("KnnIndex clamps k and rejects bad input", "[knn]") {
  const KnnIndex index(Eigen::MatrixXd::Random(3, 3));
  CHECK(index.query(Eigen::MatrixXd::Random(2, 3), 10).indices.cols() == 3);
  CHECK_THROWS_AS(index.query(Eigen::MatrixXd::Random(2, 2), 1), InvalidInputError);
  CHECK_THROWS_AS(index.query(Eigen::MatrixXd::Random(2, 3), 0), InvalidInputError);
  CHECK_THROWS_AS(KnnIndex(Eigen::MatrixXd(0, 3)), InvalidInputError);
}

TEST_CASE("nearest_candidates lists K targets per source, nearest first", "[candidates]") {
  const Eigen::MatrixXd dst = Eigen::MatrixXd::Random(40, 3);
  const CandidateSet P = nearest_candidates(dst, dst, CandidateOptions{5});
  REQUIRE(P.size() == 200);
  for (int i = 0; i < 40; ++i) {
    CHECK(P.src(5 * i) == i);
    CHECK(P.dst(5 * i) == i);  // each point is its own nearest neighbour
  }
}
