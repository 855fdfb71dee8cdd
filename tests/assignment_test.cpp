#include <spectral_corr/assignment.h>

#include <catch2/catch.hpp>
#include <random>
#include <set>

using namespace spectral_corr;

TEST_CASE("greedy assignment never outputs a conflict and is maximal", "[assignment]") {
  std::mt19937 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    const int ns = 20, nt = 15, k = 4;
    CandidateSet P;
    P.src.resize(ns * k);
    P.dst.resize(ns * k);
    for (int i = 0; i < ns; ++i)
      for (int j = 0; j < k; ++j) {
        P.src(i * k + j) = i;
        P.dst(i * k + j) = std::uniform_int_distribution<int>(0, nt - 1)(rng);
      }
    Eigen::VectorXd scores(P.size());
    for (Eigen::Index p = 0; p < P.size(); ++p) scores(p) = std::uniform_real_distribution<double>(0, 1)(rng);
    const BaseAssignment a = greedy_assignment(P, scores, ns, nt);
    std::set<int> used_src(a.src.begin(), a.src.end()), used_dst(a.dst.begin(), a.dst.end());
    CHECK(static_cast<int>(used_src.size()) == a.size());  // one-to-one
    CHECK(static_cast<int>(used_dst.size()) == a.size());
    for (size_t i = 1; i < a.score.size(); ++i) CHECK(a.score[i] <= a.score[i - 1]);
    // maximal: every rejected candidate conflicts with an accepted one
    for (Eigen::Index p = 0; p < P.size(); ++p)
      CHECK((used_src.count(P.src(p)) || used_dst.count(P.dst(p))));
  }
}

TEST_CASE("greedy assignment: known answer, unmatched sources stay unmatched", "[assignment]") {
  CandidateSet P;
  P.src = (Eigen::VectorXi(5) << 0, 0, 1, 1, 2).finished();
  P.dst = (Eigen::VectorXi(5) << 0, 1, 0, 1, 1).finished();
  const Eigen::VectorXd s = (Eigen::VectorXd(5) << 0.9, 0.1, 0.8, 0.5, 0.3).finished();
  const BaseAssignment a = greedy_assignment(P, s, 3, 2);
  REQUIRE(a.size() == 2);
  CHECK(a.src[0] == 0);
  CHECK(a.dst[0] == 0);
  CHECK(a.src[1] == 1);
  CHECK(a.dst[1] == 1);  // source 2 wanted target 1 too: left unmatched
  AssignmentOptions strict;
  strict.min_relative_score = 0.7;
  CHECK(greedy_assignment(P, s, 3, 2, strict).size() == 1);
}
