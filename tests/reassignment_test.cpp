#include <spectral_corr/reassignment.h>

#include <catch2/catch.hpp>

#include "stage_shapes.h"

using namespace spectral_corr;
using sc_test::Copy;
using sc_test::OwnedShape;

namespace {
// The shared small blob (sc_test::small_blob) and a rigidly moved, permuted copy of it.
struct Fixture {
  double radius = 0;
  OwnedShape a;
  Copy b;
  AffinityParameters params;
  Fixture()
      : radius(sc_test::small_blob().radius), a(sc_test::small_blob().shape), b(sc_test::isometric_copy(a, 4)) {
    params = resolve_affinity(AffinityOptions{}, radius);
  }
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

/// A solution holding \p a, scored as solve_candidates would score it.
SpectralSolution as_solution(const BaseAssignment& a, const SampledShape& A, const SampledShape& B,
                             const AffinityParameters& params, double unit) {
  SpectralSolution s;
  s.assignment = a;
  s.score = score_assignment(a, A, B, params, OrientationOptions{}, unit);
  s.stats.matched = static_cast<int>(a.size());
  return s;
}

/// The true map with the targets of every 5th source rotated among themselves (6 wrong pairs).
BaseAssignment corrupted(const std::vector<int>& truth) {
  BaseAssignment a = sc_test::truth_assignment(truth);
  std::vector<size_t> hit;
  for (int q = 0; q < a.size(); q += 5) hit.push_back(q);
  const int first = a.dst[hit[0]];
  for (size_t h = 0; h + 1 < hit.size(); ++h) a.dst[hit[h]] = a.dst[hit[h + 1]];
  a.dst[hit.back()] = first;
  return a;
}

bool same_assignment(const BaseAssignment& x, const BaseAssignment& y) {
  return x.src == y.src && x.dst == y.dst && x.score == y.score && x.candidate == y.candidate;
}
}  // namespace

TEST_CASE("improve_by_reassignment repairs a corrupted assignment", "[reassignment]") {
  const Fixture& f = fixture();
  const SampledShape A = f.a.view(), B = f.b.shape.view();
  const SpectralSolution seed = as_solution(corrupted(f.b.truth), A, B, f.params, f.a.unit());
  const int n = A.num_base();
  REQUIRE(sc_test::correct_pairs(seed.assignment, f.b.truth) == n - 6);

  ReassignmentOptions o;  // 2 rounds
  const ImprovedSolution out =
      improve_by_reassignment(seed, A, B, f.params, CandidateOptions{}, SolveOptions{}, o, f.a.unit());
  const SpectralSolution& s = out.solution;
  CHECK(s.score.consistency > seed.score.consistency);
  CHECK(sc_test::correct_pairs(s.assignment, f.b.truth) == n);  // every wrong pair put right
  CHECK(s.score.isometric_error < 1e-9);
  CHECK(out.rounds_kept >= 1);
  CHECK(out.rounds_kept <= o.rounds);
  // a kept round is a fresh solve: its stats are filled
  CHECK(s.stats.candidates > 0);
  CHECK(s.stats.matched == static_cast<int>(s.assignment.size()));

  SECTION("one round at most keeps at most one") {
    o.rounds = 1;
    const ImprovedSolution one =
        improve_by_reassignment(seed, A, B, f.params, CandidateOptions{}, SolveOptions{}, o, f.a.unit());
    CHECK(one.rounds_kept == 1);
    CHECK(one.solution.score.consistency > seed.score.consistency);
  }
}

TEST_CASE("improve_by_reassignment keeps no round when the seed is already the best", "[reassignment]") {
  const Fixture& f = fixture();
  const SampledShape A = f.a.view(), B = f.b.shape.view();
  const SpectralSolution seed = as_solution(sc_test::truth_assignment(f.b.truth), A, B, f.params, f.a.unit());
  const ImprovedSolution out = improve_by_reassignment(seed, A, B, f.params, CandidateOptions{}, SolveOptions{},
                                                       ReassignmentOptions{}, f.a.unit());
  // nothing can be strictly more consistent than the true map of an exact isometry
  CHECK(out.rounds_kept == 0);
  CHECK(same_assignment(out.solution.assignment, seed.assignment));
  CHECK(out.solution.score.consistency == seed.score.consistency);
}

TEST_CASE("rounds = 0 and orientation_rounds = 0 return the seed unchanged", "[reassignment]") {
  const Fixture& f = fixture();
  const SampledShape A = f.a.view(), B = f.b.shape.view();
  SpectralSolution seed = as_solution(corrupted(f.b.truth), A, B, f.params, f.a.unit());
  seed.stats.candidates = 123;  // marks: a solve would overwrite them
  seed.stats.eigenvalue = 4.5;
  ReassignmentOptions o;
  o.rounds = 0;
  o.orientation_rounds = 0;
  for (int oriented = 0; oriented < 2; ++oriented) {
    const ImprovedSolution out =
        oriented ? improve_by_orientation(seed, A, B, f.params, CandidateOptions{}, SolveOptions{}, o, f.a.unit())
                 : improve_by_reassignment(seed, A, B, f.params, CandidateOptions{}, SolveOptions{}, o, f.a.unit());
    CHECK(out.rounds_kept == 0);
    CHECK(same_assignment(out.solution.assignment, seed.assignment));
    CHECK(out.solution.score.consistency == seed.score.consistency);
    CHECK(out.solution.score.orientation == seed.score.orientation);
    CHECK(out.solution.stats.candidates == 123);
    CHECK(out.solution.stats.eigenvalue == 4.5);
  }
}

TEST_CASE("OrientationAgreement accepts the pairs of a direct map and rejects those of a mirrored one",
          "[reassignment]") {
  const Fixture& f = fixture();
  const Copy mirror = sc_test::isometric_copy(f.a, 4, /*mirror=*/true);
  const SampledShape A = f.a.view(), B = f.b.shape.view(), C = mirror.shape.view();
  const int n = A.num_base();
  const BaseAssignment direct = sc_test::truth_assignment(f.b.truth);
  const BaseAssignment mirrored = sc_test::truth_assignment(mirror.truth);
  const OrientationAgreement direct_plus(direct, A, B, +1.0, 6);
  const OrientationAgreement direct_minus(direct, A, B, -1.0, 6);
  const OrientationAgreement mirror_plus(mirrored, A, C, +1.0, 6);
  const OrientationAgreement mirror_minus(mirrored, A, C, -1.0, 6);
  int accepted_direct = 0, rejected_direct = 0, accepted_mirror = 0, rejected_mirror = 0;
  for (int i = 0; i < n; ++i) {
    accepted_direct += direct_plus(i, f.b.truth[static_cast<size_t>(i)]);
    rejected_direct += !direct_minus(i, f.b.truth[static_cast<size_t>(i)]);
    rejected_mirror += !mirror_plus(i, mirror.truth[static_cast<size_t>(i)]);
    accepted_mirror += mirror_minus(i, mirror.truth[static_cast<size_t>(i)]);
  }
  // an exact rigid motion or reflection: every local triangle votes the same way
  CHECK(accepted_direct == n);
  CHECK(rejected_direct == n);
  CHECK(rejected_mirror == n);
  CHECK(accepted_mirror == n);

  SECTION("built from temporary views (the views are copied, not referenced)") {
    // With references to the views, both objects below would read whatever later occupies
    // the temporaries' stack slots (here: the second one's mirror view); ASan reports it as
    // stack-use-after-scope.
    const OrientationAgreement direct_tmp(direct, f.a.view(), f.b.shape.view(), +1.0, 6);
    const OrientationAgreement mirror_tmp(mirrored, f.a.view(), mirror.shape.view(), +1.0, 6);
    int accepted = 0, rejected = 0;
    for (int i = 0; i < n; ++i) {
      accepted += direct_tmp(i, f.b.truth[static_cast<size_t>(i)]);
      rejected += !mirror_tmp(i, mirror.truth[static_cast<size_t>(i)]);
    }
    CHECK(accepted == n);
    CHECK(rejected == n);
  }
  SECTION("the vote leaves the pair's own anchor out, so it judges an unmatched target too") {
    // the assignment without source 0: its true pair is still accepted
    BaseAssignment partial = direct;
    partial.src.erase(partial.src.begin());
    partial.dst.erase(partial.dst.begin());
    const OrientationAgreement agrees(partial, A, B, +1.0, 6);
    CHECK(agrees(0, f.b.truth[0]));
  }
}

TEST_CASE("improve_by_orientation on a mixed map raises |orientation| and never lowers it", "[reassignment]") {
  // A mirror-symmetric shape matched to itself: the identity on one part, the mirror map on the
  // rest (a "mixed map": every region consistent, orientation votes of opposite signs).
  const OwnedShape s = sc_test::make_shape(sc_test::symmetric_blob(3), sc_test::first_vertices(42));
  const double radius = sc_test::mean_spacing(s.D);
  const std::vector<int> sigma = sc_test::mirror_on_base(s);
  REQUIRE(std::count(sigma.begin(), sigma.end(), -1) == 0);
  const AffinityParameters params = resolve_affinity(AffinityOptions{}, radius);
  const SampledShape A = s.view();
  BaseAssignment mixed;
  for (int i = 0; i < A.num_base(); ++i) {
    const bool mirrored = s.mesh.V(s.base[static_cast<size_t>(i)], 1) < -0.2;  // the lower part
    mixed.src.push_back(i);
    mixed.dst.push_back(mirrored ? sigma[static_cast<size_t>(i)] : i);
  }
  const SpectralSolution seed = as_solution(mixed, A, A, params, s.unit());
  INFO("seed: orientation " << seed.score.orientation << ", consistency " << seed.score.consistency);
  REQUIRE(std::abs(seed.score.orientation) < 0.9);

  ReassignmentOptions o;
  const ImprovedSolution out =
      improve_by_orientation(seed, A, A, params, CandidateOptions{}, SolveOptions{}, o, s.unit());
  INFO("after " << out.rounds_kept << " rounds: orientation " << out.solution.score.orientation << ", consistency "
                << out.solution.score.consistency);
  // the acceptance rule: never lower, strictly higher when a round was kept, at nearly the same consistency
  CHECK(std::abs(out.solution.score.orientation) >= std::abs(seed.score.orientation));
  CHECK(out.rounds_kept <= o.orientation_rounds);
  if (out.rounds_kept > 0) {
    CHECK(std::abs(out.solution.score.orientation) > std::abs(seed.score.orientation));
    CHECK(out.solution.score.consistency >= seed.score.consistency / o.orientation_consistency_factor);
  } else {
    CHECK(same_assignment(out.solution.assignment, seed.assignment));
  }
  // and on this shape it does raise it
  CHECK(out.rounds_kept >= 1);
  CHECK(std::abs(out.solution.score.orientation) > 0.9);
}

TEST_CASE("clean_towards_orientation turns a mixed map into the clean map of either orientation", "[reassignment]") {
  // The mixed map of the test above (the identity on the upper part of a mirror-symmetric shape,
  // the mirror map on the lower part): cleaned towards +1 it must become the identity, towards
  // -1 the mirror map, whichever part is the majority. This is the pipeline's twin of the other
  // orientation (symmetry.opposite_rounds) on a shape where both twins are known.
  const OwnedShape s = sc_test::make_shape(sc_test::symmetric_blob(3), sc_test::first_vertices(42));
  const double radius = sc_test::mean_spacing(s.D);
  const std::vector<int> sigma = sc_test::mirror_on_base(s);
  const AffinityParameters params = resolve_affinity(AffinityOptions{}, radius);
  const SampledShape A = s.view();
  BaseAssignment mixed;
  for (int i = 0; i < A.num_base(); ++i) {
    mixed.src.push_back(i);
    mixed.dst.push_back(s.mesh.V(s.base[static_cast<size_t>(i)], 1) < -0.2 ? sigma[static_cast<size_t>(i)] : i);
  }
  const SpectralSolution seed = as_solution(mixed, A, A, params, s.unit());
  REQUIRE(std::abs(seed.score.orientation) < 0.9);
  for (const double sign : {1.0, -1.0}) {
    const ImprovedSolution out = clean_towards_orientation(seed, A, A, params, CandidateOptions{}, SolveOptions{},
                                                           ReassignmentOptions{}, sign, 3, s.unit());
    const BaseAssignment& a = out.solution.assignment;
    int as_expected = 0;
    for (int q = 0; q < a.size(); ++q)
      as_expected += a.dst[q] == (sign > 0 ? a.src[q] : sigma[static_cast<size_t>(a.src[q])]);
    INFO("sign " << sign << ": seed orientation " << seed.score.orientation << ", result " << out.solution.score.orientation
                 << ", " << as_expected << " of " << a.size() << " pairs as expected, of " << A.num_base());
    CHECK(sign * out.solution.score.orientation > 0.9);
    CHECK(as_expected >= 0.9 * A.num_base());
  }
  SECTION("no round: plain reassignment of the seed") {
    const ImprovedSolution out = clean_towards_orientation(seed, A, A, params, CandidateOptions{}, SolveOptions{},
                                                           ReassignmentOptions{}, 1.0, 0, s.unit());
    const ImprovedSolution plain =
        improve_by_reassignment(seed, A, A, params, CandidateOptions{}, SolveOptions{}, ReassignmentOptions{}, s.unit());
    CHECK(same_assignment(out.solution.assignment, plain.solution.assignment));
  }
}
