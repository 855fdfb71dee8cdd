#include <spectral_corr/selection.h>

#include <catch2/catch.hpp>

using namespace spectral_corr;

namespace {
SolutionScore score(double consistency, double orientation) {
  SolutionScore s;
  s.consistency = consistency;
  s.orientation = orientation;
  s.isometric_error = 1.0 / (1.0 + consistency);  // reported, never used by the choice
  return s;
}
}  // namespace

TEST_CASE("most_consistent: highest consistency, the first on ties, 0 when empty", "[selection]") {
  CHECK(most_consistent({}) == 0);
  CHECK(most_consistent({score(0.3, 1)}) == 0);
  CHECK(most_consistent({score(0.3, 1), score(0.7, -1), score(0.5, 1)}) == 1);
  CHECK(most_consistent({score(0.2, 1), score(0.6, 1), score(0.6, -1), score(0.6, 1)}) == 1);
  CHECK(most_consistent({score(0.9, 1), score(0.1, 1)}) == 0);
  // orientation plays no part
  CHECK(most_consistent({score(0.5, 1), score(0.5001, -1)}) == 1);
}

TEST_CASE("choose_solution: the most consistent wins when it preserves orientation", "[selection]") {
  const Selection s = choose_solution({score(0.4, -0.9), score(0.8, 0.6), score(0.79, 0.99)});
  CHECK(s.chosen == 1);
  CHECK_FALSE(s.possibly_flipped);
  // orientation exactly 0 is not "reversed"
  const Selection z = choose_solution({score(0.5, 0.8), score(0.6, 0.0)});
  CHECK(z.chosen == 1);
  CHECK_FALSE(z.possibly_flipped);
  const Selection empty = choose_solution({});
  CHECK(empty.chosen == 0);
  CHECK_FALSE(empty.possibly_flipped);
}

TEST_CASE("choose_solution: a reversed best is replaced by the most consistent positive one within the factor",
          "[selection]") {
  SelectionOptions o;  // consistency_factor 1.25: bound = 0.8 / 1.25 = 0.64
  REQUIRE(o.consistency_factor == 1.25);
  const std::vector<SolutionScore> scores = {score(0.62, 0.9), score(0.8, -0.7), score(0.65, 0.2), score(0.7, 0.5),
                                             score(0.75, -0.1)};
  const Selection s = choose_solution(scores, o);
  CHECK(s.chosen == 3);  // 0.7 > 0.65 among the positive ones above 0.64; 0.62 is below the bound
  CHECK_FALSE(s.possibly_flipped);

  SECTION("exactly at the bound counts as close") {
    const Selection b = choose_solution({score(1.0, -1), score(0.8, 0.1)}, o);
    CHECK(b.chosen == 1);
    CHECK_FALSE(b.possibly_flipped);
  }
  SECTION("a wider factor lets a less consistent positive solution in") {
    o.consistency_factor = 1.5;  // bound 0.5333
    const Selection w = choose_solution({score(0.8, -1), score(0.55, 0.3)}, o);
    CHECK(w.chosen == 1);
    o.consistency_factor = 1.25;
    const Selection n = choose_solution({score(0.8, -1), score(0.55, 0.3)}, o);
    CHECK(n.chosen == 0);
    CHECK(n.possibly_flipped);
  }
  SECTION("ties among the alternatives go to the first") {
    const Selection t = choose_solution({score(0.9, -0.5), score(0.8, 0.4), score(0.8, 0.9), score(0.8, 0.6)}, o);
    CHECK(t.chosen == 1);
  }
}

TEST_CASE("choose_solution: possibly_flipped when no orientation-preserving solution is close", "[selection]") {
  // the positive one is too inconsistent, the close one is reversed too (or exactly 0)
  const Selection s = choose_solution({score(0.3, 0.9), score(0.8, -0.7), score(0.78, -0.2), score(0.79, 0.0)});
  CHECK(s.chosen == 1);
  CHECK(s.possibly_flipped);
  const Selection only = choose_solution({score(0.5, -1)});
  CHECK(only.chosen == 0);
  CHECK(only.possibly_flipped);
}

TEST_CASE("choose_solution with prefer_orientation_preserving off: the most consistent, never flagged",
          "[selection]") {
  SelectionOptions o;
  o.prefer_orientation_preserving = false;
  const std::vector<SolutionScore> scores = {score(0.78, 0.9), score(0.8, -0.7)};
  const Selection s = choose_solution(scores, o);
  CHECK(s.chosen == 1);
  CHECK_FALSE(s.possibly_flipped);
  CHECK(choose_solution(scores).chosen == 0);  // the default prefers the positive one
  // ties: the first
  CHECK(choose_solution({score(0.5, -1), score(0.5, 1)}, o).chosen == 0);
  CHECK(choose_solution({score(0.5, 1), score(0.5, -1)}, o).chosen == 0);
}
