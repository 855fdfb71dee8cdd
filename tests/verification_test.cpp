// Dense verification of the assignment's best solutions (verification.h): which solutions are
// verified (known answers), and that a verified candidate replaces the selection's choice only when
// it preserves orientation where the choice does not, or fits a functional map clearly better.
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/verification.h>

#include <catch2/catch.hpp>

#include <cmath>

#include "spectral_test_shapes.h"

using namespace spectral_corr;
using namespace sc_test;  // the shared shapes and errors (spectral_test_shapes.h)

namespace {
SolutionScore scored(double consistency) {
  SolutionScore s;
  s.consistency = consistency;
  return s;
}
BaseAssignment assignment(std::vector<int> src, std::vector<int> dst) {
  BaseAssignment a;
  a.src = std::move(src);
  a.dst = std::move(dst);
  return a;
}
/// Six solutions: consistencies 0.050, 0.056, 0.030, 0.054, 0.055, 0.052; solution 4's
/// assignment equals solution 1's.
std::vector<SolutionScore> band_scores() {
  return {scored(0.050), scored(0.056), scored(0.030), scored(0.054), scored(0.055), scored(0.052)};
}
std::vector<BaseAssignment> band_assignments() {
  return {assignment({0, 1}, {0, 1}), assignment({0, 1}, {1, 0}), assignment({0, 1}, {1, 1}),
          assignment({0, 1}, {0, 0}), assignment({0, 1}, {1, 0}), assignment({0, 1}, {2, 3})};
}
VerificationOptions band_options(int max_candidates) {
  VerificationOptions o;
  o.consistency_band = 0.9;  // of the chosen one's 0.054 (solution 3): at least 0.0486
  o.max_candidates = max_candidates;
  return o;
}
}  // namespace

TEST_CASE("verification_candidates: the chosen solution first, then those within the band, distinct, at most the count") {
  const std::vector<SolutionScore> scores = band_scores();
  const std::vector<BaseAssignment> a = band_assignments();
  VerificationOptions o = band_options(6);
  // chosen 3; then by consistency 1 (0.056), 4 (0.055, same as 1: skipped), 5 (0.052), 0 (0.050); 2 is out
  CHECK(verification_candidates(scores, a, 3, o) == std::vector<size_t>{3, 1, 5, 0});
  o.max_candidates = 2;
  CHECK(verification_candidates(scores, a, 3, o) == std::vector<size_t>{3, 1});
  o.max_candidates = 1;
  CHECK(verification_candidates(scores, a, 3, o) == std::vector<size_t>{3});
  o.max_candidates = 6;
  o.consistency_band = 1.02;  // nothing but solutions above the chosen one's consistency
  CHECK(verification_candidates(scores, a, 3, o) == std::vector<size_t>{3, 1});
  CHECK_THROWS_AS(verification_candidates(scores, a, 6, o), InvalidInputError);
}

TEST_CASE("verification_candidates: the twins come right after the chosen solution, if within the band") {
  const std::vector<SolutionScore> scores = band_scores();
  const std::vector<BaseAssignment> a = band_assignments();
  VerificationOptions o = band_options(3);
  // without twins the two most consistent others; twin 0 (0.050, the least consistent in the
  // band) takes the first place after the chosen one
  CHECK(verification_candidates(scores, a, 3, o) == std::vector<size_t>{3, 1, 5});
  CHECK(verification_candidates(scores, a, 3, o, {0}) == std::vector<size_t>{3, 0, 1});
  // a twin below the band is not verified; a twin equal to a taken solution only once
  CHECK(verification_candidates(scores, a, 3, o, {2}) == std::vector<size_t>{3, 1, 5});
  CHECK(verification_candidates(scores, a, 3, o, {4, 1}) == std::vector<size_t>{3, 4, 5});
  // the chosen solution as a twin changes nothing
  CHECK(verification_candidates(scores, a, 3, o, {3}) == std::vector<size_t>{3, 1, 5});
  CHECK_THROWS_AS(verification_candidates(scores, a, 3, o, {6}), InvalidInputError);
}

namespace {
/// The symmetric creature against a rigidly moved copy (the truth: the identity), with both
/// shapes' bases, the flip-free energy and the identity and mirror maps.
struct MovedCreature {
  Mesh m, r;
  LaplaceBasis bm, br;
  FunctionalMapEnergy energy;
  VertexMap id, mirror;
  CurvatureFields curvature;  // the default rule judges twins by it too
  VerificationOptions options;
  MovedCreature(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& shift)
      : m(symmetric_creature(3)),
        r(procedural::rigidly_moved(m, Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(), shift)),
        bm(basis_of(m, 60)),
        br(basis_of(r, 60)),
        id(identity(m.num_vertices())),
        mirror(mirror_vertices(m)) {
    DescriptorMapOptions d;
    d.size = 20;
    energy = functional_map_energy(m, bm, r, br, d);
    curvature = curvature_fields(m, bm, r, br);
    options.screening.final_size = 40;
  }
  Verification verify(const std::vector<VertexMap>& seeds, int threads = 1) const {
    return verify_maps(energy, bm, br, seeds, options, threads, r.V, std::sqrt(surface_area(r)), &curvature);
  }
};
}  // namespace

TEST_CASE("verify_maps: a mirrored choice of a symmetric shape gives way to the orientation-preserving candidate") {
  const MovedCreature c(0.9, Eigen::Vector3d(0, 1, 1), Eigen::Vector3d(1, 0, 0));
  const Verification v = c.verify({c.mirror, c.id});
  INFO("orientation ratios " << v.choice.scores[0].orientation_ratio << ", " << v.choice.scores[1].orientation_ratio);
  CHECK(v.chosen == 1);
  CHECK(v.choice.scores[0].orientation_ratio > 1.0);
  CHECK(v.choice.scores[1].orientation_ratio < 1.0);
  CHECK(c.verify({c.id, c.mirror}).chosen == 0);
}

TEST_CASE("verify_maps: a folded choice gives way to the truth, and a tie keeps the choice") {
  // the choice folds the shape onto one half (the vertices with x > 0 go to their mirror
  // images), which no functional map in the short ZoomOut's bases can fit
  const MovedCreature c(0.4, Eigen::Vector3d(1, 0, 1), Eigen::Vector3d(0, 2, 0));
  VertexMap folded = c.id;
  for (Eigen::Index v = 0; v < folded.size(); ++v)
    if (c.m.V(v, 0) > 0) folded(v) = c.mirror(v);
  const Verification v = c.verify({folded, c.id});
  INFO("residuals " << v.choice.scores[0].residual << ", " << v.choice.scores[1].residual << "; orientation ratios "
                    << v.choice.scores[0].orientation_ratio << ", " << v.choice.scores[1].orientation_ratio);
  CHECK(v.chosen == 1);
  CHECK(c.verify({c.id, folded}).chosen == 0);
  CHECK(c.verify({c.id, c.id}).chosen == 0);
  CHECK_THROWS_AS(c.verify({}), InvalidInputError);
  // the default rule needs the curvature fields; without its curvature judges it needs none
  const double unit = std::sqrt(surface_area(c.r));
  CHECK_THROWS_AS(verify_maps(c.energy, c.bm, c.br, {folded, c.id}, c.options, 1, c.r.V, unit), InvalidInputError);
  VerificationOptions residual_only = c.options;
  residual_only.twin_curvature = false;
  residual_only.joint = false;
  CHECK(verify_maps(c.energy, c.bm, c.br, {folded, c.id}, residual_only, 1, c.r.V, unit).chosen == 1);
}

TEST_CASE("verify_maps: the seeds screened side by side give the same choice and scores as one after another") {
  const MovedCreature c(0.4, Eigen::Vector3d(1, 0, 1), Eigen::Vector3d(0, 2, 0));
  VertexMap folded = c.id;
  for (Eigen::Index v = 0; v < folded.size(); ++v)
    if (c.m.V(v, 0) > 0) folded(v) = c.mirror(v);
  const std::vector<VertexMap> seeds = {folded, c.mirror, c.id};  // three seeds on two threads: one waits
  const Verification one = c.verify(seeds, 1), two = c.verify(seeds, 2);
  CHECK(one.chosen == 2);
  CHECK(two.chosen == one.chosen);
  REQUIRE(two.choice.scores.size() == 3);
  for (size_t i = 0; i < 3; ++i) {
    CHECK(two.choice.scores[i].residual == one.choice.scores[i].residual);
    CHECK(two.choice.scores[i].orientation_ratio == one.choice.scores[i].orientation_ratio);
    CHECK(two.choice.scores[i].curvature_error == one.choice.scores[i].curvature_error);
  }
}
