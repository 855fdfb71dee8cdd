#include <spectral_corr/spectral_solve.h>

#include <catch2/catch.hpp>
#include <limits>

#include "stage_shapes.h"

using namespace spectral_corr;
using sc_test::Copy;

namespace {
/// Three base vertices on each side: pair distances 1, 2, 1.5 against 1.2, 2, 1; id = identity.
struct ThreePoints {
  Eigen::MatrixXd Ds = (Eigen::MatrixXd(3, 3) << 0, 1, 2, 1, 0, 1.5, 2, 1.5, 0).finished();
  Eigen::MatrixXd Dt = (Eigen::MatrixXd(3, 3) << 0, 1.2, 2, 1.2, 0, 1, 2, 1, 0).finished();
  BaseAssignment id{{0, 1, 2}, {0, 1, 2}, {}, {}};
};
AffinityParameters global_params(double radius) {
  AffinityOptions o;
  o.neighbourhood_factor = 0;  // every pair interacts: the identity's consistency is (N-1)/N
  return resolve_affinity(o, radius);
}
}  // namespace

TEST_CASE("isometric_error: known answers on 3 by 3 matrices", "[spectral_solve]") {
  const ThreePoints ex;
  const Eigen::MatrixXd &Ds = ex.Ds, &Dt = ex.Dt;
  const BaseAssignment& id = ex.id;
  // |1 - 1.2| + |2 - 2| + |1.5 - 1| over 3 pairs
  CHECK(isometric_error(id, Ds, Dt) == Approx(0.7 / 3));
  BaseAssignment swapped;  // 0 -> 2, 1 -> 1, 2 -> 0: |1 - 1| + |2 - 2| + |1.5 - 1.2|
  swapped.src = {1, 2, 0};
  swapped.dst = {1, 0, 2};
  CHECK(isometric_error(swapped, Ds, Dt) == Approx(0.1));
  CHECK(isometric_error(id, Ds, Ds) == 0.0);
  BaseAssignment one;
  one.src = {2};
  one.dst = {0};
  CHECK(isometric_error(one, Ds, Dt) == std::numeric_limits<double>::infinity());
  CHECK(isometric_error(BaseAssignment{}, Ds, Dt) == std::numeric_limits<double>::infinity());
}

TEST_CASE("consistency_score: known answers on 3 by 3 matrices", "[spectral_solve]") {
  const ThreePoints ex;
  const Eigen::MatrixXd &Ds = ex.Ds, &Dt = ex.Dt;
  const BaseAssignment& id = ex.id;
  AffinityParameters p;
  p.c = 1.0;
  // ordered pairs: 2 * ((1 - 0.2) + (1 - 0) + (1 - 0.5)) / (3^2 * 1)
  CHECK(consistency_score(id, Ds, Dt, p, 3) == Approx(4.6 / 9));
  CHECK(consistency_score(id, Ds, Dt, p, 4) == Approx(4.6 / 16));  // normalized by the source count
  // a perfect assignment of every source: (N - 1) / N
  CHECK(consistency_score(id, Ds, Ds, p, 3) == Approx(2.0 / 3));
  p.c = 0.4;  // 2 * (0.2 + 0.4 + 0) / (9 * 0.4)
  CHECK(consistency_score(id, Ds, Dt, p, 3) == Approx(1.2 / 3.6));
  p.c = 1.0;
  p.max_src_distance = 1.2;  // only pair (0, 1) is local: 2 * 0.8 / 9
  CHECK(consistency_score(id, Ds, Dt, p, 3) == Approx(1.6 / 9));
  BaseAssignment one;
  one.src = {0};
  one.dst = {1};
  CHECK(consistency_score(one, Ds, Dt, p, 3) == 0.0);
}

TEST_CASE("solve_candidates on a rigidly moved, vertex-permuted copy recovers the identity", "[spectral_solve]") {
  const sc_test::SmallBlob& f = sc_test::small_blob();
  const Copy b = sc_test::isometric_copy(f.shape, 5);
  const int n = f.shape.view().num_base();
  const CandidateSet P = sc_test::candidates_around(b.truth, b.shape.D, 5);
  const AffinityParameters params = global_params(f.radius);
  const SpectralSolution s = solve_candidates(P, f.shape.view(), b.shape.view(), params, SolveOptions{}, f.shape.unit());

  REQUIRE(s.assignment.size() == n);
  CHECK(sc_test::correct_pairs(s.assignment, b.truth) == n);
  // the copy's own exact geodesics equal the source's up to round-off
  CHECK(s.score.isometric_error < 1e-9);
  CHECK(s.score.isometric_error >= 0);
  CHECK(s.score.consistency == Approx(double(n - 1) / n).epsilon(1e-9));
  CHECK(s.score.orientation == Approx(1.0).epsilon(1e-9));

  SECTION("SolveStats") {
    CHECK(s.stats.candidates == P.size());
    CHECK(s.stats.matched == static_cast<int>(s.assignment.size()));
    const Eigen::SparseMatrix<double> M = affinity_matrix(P, f.shape.D, b.shape.D, params);
    CHECK(s.stats.nonzeros == M.nonZeros());
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig{Eigen::MatrixXd(M)};
    CHECK(s.stats.eigenvalue == Approx(eig.eigenvalues().maxCoeff()).epsilon(1e-8));
    CHECK(s.stats.eigen_iterations >= 1);  // #P = 150: the Lanczos path
  }
  SECTION("the score is score_assignment's, and the error is in length units") {
    const SolutionScore again = score_assignment(s.assignment, f.shape.view(), b.shape.view(), params, {}, f.shape.unit());
    CHECK(again.consistency == s.score.consistency);
    CHECK(again.orientation == s.score.orientation);
    // a deliberately wrong assignment: every target shifted by one
    BaseAssignment wrong = s.assignment;
    std::rotate(wrong.dst.begin(), wrong.dst.begin() + 1, wrong.dst.end());
    const SolutionScore w1 = score_assignment(wrong, f.shape.view(), b.shape.view(), params, {}, 1.0);
    const SolutionScore w2 = score_assignment(wrong, f.shape.view(), b.shape.view(), params, {}, 2.0);
    CHECK(w1.isometric_error > 0.1);
    CHECK(w2.isometric_error == Approx(w1.isometric_error / 2));
    CHECK(w1.consistency < 0.5 * s.score.consistency);
  }
}

TEST_CASE("solve_candidates with the locality bound: consistency equals the identity's", "[spectral_solve]") {
  const sc_test::SmallBlob& f = sc_test::small_blob();
  const Copy b = sc_test::isometric_copy(f.shape, 8);
  const AffinityParameters params = resolve_affinity(AffinityOptions{}, f.radius);  // 5 radii
  REQUIRE(std::isfinite(params.max_src_distance));
  const CandidateSet P = sc_test::candidates_around(b.truth, b.shape.D, 4);
  const SpectralSolution s = solve_candidates(P, f.shape.view(), b.shape.view(), params, SolveOptions{}, f.shape.unit());
  const int n = f.shape.view().num_base();
  CHECK(sc_test::correct_pairs(s.assignment, b.truth) == n);
  // the maximum under a locality bound is the identity's own score, below (N-1)/N
  const double best = consistency_score(sc_test::truth_assignment(b.truth), f.shape.D, b.shape.D, params, n);
  CHECK(best < double(n - 1) / n);
  CHECK(s.score.consistency == Approx(best).epsilon(1e-9));
  CHECK(s.score.orientation == Approx(1.0).epsilon(1e-9));
}

TEST_CASE("solve_candidates against a mirror copy: isometric, but the orientation vote is negative",
          "[spectral_solve]") {
  const sc_test::SmallBlob& f = sc_test::small_blob();
  const Copy c = sc_test::isometric_copy(f.shape, 6, /*mirror=*/true);
  // the mirror copy's normals point outward too (faces were reversed with the reflection)
  const Eigen::Index v = c.shape.base[0];
  CHECK(c.shape.normals.row(v).dot(c.shape.mesh.V.row(v) - c.shape.mesh.V.colwise().mean()) > 0);
  const CandidateSet P = sc_test::candidates_around(c.truth, c.shape.D, 5);
  const SpectralSolution s =
      solve_candidates(P, f.shape.view(), c.shape.view(), global_params(f.radius), SolveOptions{}, f.shape.unit());
  const int n = f.shape.view().num_base();
  CHECK(sc_test::correct_pairs(s.assignment, c.truth) == n);  // geodesics cannot tell a mirror image
  CHECK(s.score.isometric_error < 1e-9);
  CHECK(s.score.consistency == Approx(double(n - 1) / n).epsilon(1e-9));
  CHECK(s.score.orientation < -0.9);
  CHECK(s.score.orientation >= -1.0);
}
