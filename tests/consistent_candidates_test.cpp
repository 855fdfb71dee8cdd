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

// The support of a pair, summed over every anchor as the definition says (no window, no
// locality shortcut): the reference the windowed accumulation must reproduce bit for bit.
static std::vector<std::pair<int, int>> brute_force_candidates(const BaseAssignment& a, const Eigen::MatrixXd& Ds,
                                                               const Eigen::MatrixXd& Dt, const AffinityParameters& params,
                                                               int k) {
  const int ns = static_cast<int>(Ds.rows()), nt = static_cast<int>(Dt.rows());
  std::vector<std::pair<int, int>> out;
  for (int i = 0; i < ns; ++i) {
    std::vector<double> support(static_cast<size_t>(nt), 0.0);
    for (int j = 0; j < nt; ++j)
      for (int l = 0; l < a.size(); ++l)
        if (a.src[static_cast<size_t>(l)] != i)
          support[static_cast<size_t>(j)] += pair_affinity(Ds(i, a.src[static_cast<size_t>(l)]), Dt(j, a.dst[static_cast<size_t>(l)]), params);
    std::vector<int> order(static_cast<size_t>(nt));
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return support[static_cast<size_t>(x)] > support[static_cast<size_t>(y)]; });
    for (int q = 0, taken = 0; q < nt && taken < k; ++q)
      if (support[static_cast<size_t>(order[static_cast<size_t>(q)])] > 0) {
        out.emplace_back(i, order[static_cast<size_t>(q)]);
        ++taken;
      }
  }
  return out;
}

TEST_CASE("candidates from an assignment equal the brute-force support ranking, with and without locality and "
          "relative tolerance", "[consistent_candidates]") {
  PermutedCopy f(80);
  // a noisy target (not an isometry: the supports differ from pair to pair) and a partial,
  // partly wrong assignment
  srand(5);
  Eigen::MatrixXd noise = 0.05 * Eigen::MatrixXd::Random(80, 80);
  const Eigen::MatrixXd Dt = (f.Dt + 0.5 * (noise + noise.transpose())).cwiseAbs();
  BaseAssignment a;
  for (int i = 0; i < 70; ++i) {  // sources 70..79 unmatched, every 9th one matched wrongly
    a.src.push_back(i);
    a.dst.push_back(f.perm[static_cast<size_t>(i % 9 == 0 ? (i + 3) % 80 : i)]);
  }
  for (const double neighbourhood : {0.0, 6.0})
    for (const double relative : {0.0, 0.3}) {
      AffinityOptions o;
      o.neighbourhood_factor = neighbourhood;
      o.relative_tolerance = relative;
      const AffinityParameters params = resolve_affinity(o, 0.1);
      const CandidateSet P = candidates_from_assignment(a, f.Ds, Dt, params, CandidateOptions{4});
      const auto expected = brute_force_candidates(a, f.Ds, Dt, params, 4);
      CAPTURE(neighbourhood, relative);
      REQUIRE(static_cast<size_t>(P.size()) == expected.size());
      for (Eigen::Index p = 0; p < P.size(); ++p) {
        CHECK(P.src(p) == expected[static_cast<size_t>(p)].first);
        CHECK(P.dst(p) == expected[static_cast<size_t>(p)].second);
      }
    }
}
