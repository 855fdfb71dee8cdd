#include <spectral_corr/consistent_candidates.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"
#include <numeric>

using namespace spectral_corr;
using sc_test::pairwise;

namespace {
// A point set and a permuted copy of it: target point perm[i] is source point i.
struct PermutedCopy {
  Eigen::MatrixXd Ds, Dt;
  std::vector<int> perm;
  AffinityParameters params;
  explicit PermutedCopy(int n) {
    srand(11);
    const Eigen::MatrixXd X = Eigen::MatrixXd::Random(n, 3);
    perm.resize(static_cast<size_t>(n));
    std::iota(perm.begin(), perm.end(), 0);
    for (int i = n - 1; i > 0; --i) std::swap(perm[static_cast<size_t>(i)], perm[static_cast<size_t>(rand() % (i + 1))]);
    Eigen::MatrixXd Y(n, 3);
    for (int i = 0; i < n; ++i) Y.row(perm[static_cast<size_t>(i)]) = X.row(i);
    Ds = pairwise(X);
    Dt = pairwise(Y);
    AffinityOptions o;
    o.neighbourhood_factor = 0;
    params = resolve_affinity(o, 0.1);
  }
};
}  // namespace

TEST_CASE("candidates from an assignment recover the wrongly matched and the unmatched sources",
          "[consistent_candidates]") {
  PermutedCopy f(60);
  // the true map on 50 sources, 5 of them swapped pairwise into wrong targets, 10 left unmatched
  BaseAssignment a;
  for (int i = 0; i < 50; ++i) {
    a.src.push_back(i);
    a.dst.push_back(f.perm[static_cast<size_t>(i)]);
  }
  for (int i = 0; i < 10; i += 2) std::swap(a.dst[static_cast<size_t>(i)], a.dst[static_cast<size_t>(i + 1)]);
  const CandidateSet P = candidates_from_assignment(a, f.Ds, f.Dt, f.params, CandidateOptions{3});
  REQUIRE(P.size() == 60 * 3);
  for (int i = 0; i < 60; ++i) {
    CHECK(P.src(i * 3) == i);
    CHECK(P.dst(i * 3) == f.perm[static_cast<size_t>(i)]);  // best candidate = the true image, for all 60
  }
}

TEST_CASE("candidates from an assignment honour the keep filter", "[consistent_candidates]") {
  PermutedCopy f(30);
  BaseAssignment a;
  for (int i = 0; i < 30; ++i) {
    a.src.push_back(i);
    a.dst.push_back(f.perm[static_cast<size_t>(i)]);
  }
  // forbid the true image of every even source
  auto keep = [&](int i, int j) { return i % 2 == 1 || j != f.perm[static_cast<size_t>(i)]; };
  const CandidateSet P = candidates_from_assignment(a, f.Ds, f.Dt, f.params, CandidateOptions{2}, keep);
  for (Eigen::Index p = 0; p < P.size(); ++p) CHECK(keep(P.src(p), P.dst(p)));
  CHECK_THROWS_AS(candidates_from_assignment(a, f.Ds, f.Dt, f.params, CandidateOptions{0}), InvalidInputError);
}
