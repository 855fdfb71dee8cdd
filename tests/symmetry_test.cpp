#include <spectral_corr/mds.h>
#include <spectral_corr/symmetry.h>

#include <catch2/catch.hpp>

#include "stage_shapes.h"

using namespace spectral_corr;
using sc_test::OwnedShape;

namespace {
// A mirror-symmetric shape (x -> -x, 642 vertices) with 50 farthest-point base vertices (not a
// symmetric set), exact geodesics, its MDS embedding and, per base index, the vertex at the
// mirror position of its base vertex.
struct Fixture {
  double radius = 0;
  OwnedShape s;
  Eigen::MatrixXd embedding;
  std::vector<int> mirror_of_base;
  AffinityParameters params;
  Fixture() : s(sc_test::sampled_shape(sc_test::symmetric_blob(3), 50, &radius)) {
    embedding = classical_mds(s.D, 3).points;
    const std::vector<int> mv = sc_test::mirror_vertices(s.mesh);
    for (int v : s.base) mirror_of_base.push_back(mv[static_cast<size_t>(v)]);
    params = resolve_affinity(AffinityOptions{}, radius);
  }
  std::vector<SelfMap> self_maps(const SymmetryOptions& o) const {
    return source_self_maps(embedding, s.view(), s.unit(), radius, params, AlignmentOptions{}, CandidateOptions{},
                            SolveOptions{}, o);
  }
  /// Mean geodesic distance moved by the map, in radii.
  double displacement(const BaseAssignment& m) const {
    double sum = 0;
    for (int q = 0; q < m.size(); ++q) sum += s.D(m.src[q], m.dst[q]);
    return sum / double(m.size()) / radius;
  }
  /// Mean geodesic distance from each image to the mirror point of its source, in radii.
  double mirror_error(const BaseAssignment& m) const {
    double sum = 0;
    for (int q = 0; q < m.size(); ++q) sum += s.rows(m.dst[q], mirror_of_base[static_cast<size_t>(m.src[q])]);
    return sum / double(m.size()) / radius;
  }
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}
SymmetryOptions options_for_50_samples() {
  SymmetryOptions o;
  // the mirror map moves the base vertices ~2.9 radii on average at 50 samples (the default 4 is
  // tuned for 400 samples, where the radius is ~3 times smaller)
  o.min_mean_displacement = 1.5;
  return o;
}
}  // namespace

TEST_CASE("source_self_maps finds the mirror map of a symmetric shape", "[symmetry]") {
  const Fixture& f = fixture();
  REQUIRE(std::count(f.mirror_of_base.begin(), f.mirror_of_base.end(), -1) == 0);
  const SymmetryOptions o = options_for_50_samples();
  const std::vector<SelfMap> maps = f.self_maps(o);
  REQUIRE(!maps.empty());
  CHECK(maps.size() <= static_cast<size_t>(o.max_self_maps));
  INFO("most consistent: " << maps[0].map.size() << " pairs, consistency " << maps[0].consistency << ", moves "
                           << f.displacement(maps[0].map) << " radii, " << f.mirror_error(maps[0].map)
                           << " radii from the mirror images");
  // the most consistent self-map is the mirror: each image within a radius of the mirror point
  CHECK(f.mirror_error(maps[0].map) < 1.0);
  CHECK(maps[0].map.size() >= 40);
  for (size_t k = 0; k < maps.size(); ++k) {
    const BaseAssignment& m = maps[k].map;
    CHECK(m.size() > 0);
    CHECK(f.displacement(m) >= o.min_mean_displacement);
    int fixed = 0;
    for (int q = 0; q < m.size(); ++q) fixed += m.src[q] == m.dst[q];
    CHECK(fixed < static_cast<int>(m.size()) / 2);  // not the identity
    // the stored consistency is the map's score against the source itself
    CHECK(maps[k].consistency == Approx(consistency_score(m, f.s.D, f.s.D, f.params, f.s.view().num_base())));
    if (k > 0) CHECK(maps[k - 1].consistency >= maps[k].consistency);
  }
}

TEST_CASE("source_self_maps: the cap, the displacement filter and the hypothesis budget", "[symmetry]") {
  const Fixture& f = fixture();
  SymmetryOptions o = options_for_50_samples();
  o.max_self_maps = 100;  // every self-map that passes the filter
  const std::vector<SelfMap> all = f.self_maps(o);
  REQUIRE(all.size() >= 2);
  CHECK(all.size() <= static_cast<size_t>(o.self_alignments));
  for (size_t k = 1; k < all.size(); ++k) CHECK(all[k - 1].consistency >= all[k].consistency);

  o.max_self_maps = 1;
  const std::vector<SelfMap> one = f.self_maps(o);
  REQUIRE(one.size() == 1);
  CHECK(one[0].map.dst == all[0].map.dst);
  CHECK(one[0].consistency == all[0].consistency);

  o.max_self_maps = 0;
  CHECK(f.self_maps(o).empty());

  o = options_for_50_samples();
  o.min_mean_displacement = 100;  // no self-map moves points that far
  CHECK(f.self_maps(o).empty());

  o = SymmetryOptions{};  // default threshold: whatever is returned moves at least 4 radii
  for (const SelfMap& m : f.self_maps(o)) CHECK(f.displacement(m.map) >= o.min_mean_displacement);

  o = options_for_50_samples();
  o.max_self_maps = 100;
  o.self_alignments = 2;  // only the 2 best non-identity hypotheses are solved
  CHECK(f.self_maps(o).size() <= 2);
}

// An exactly symmetric base set: the mirror's self-alignment has a chamfer of ~1e-13, which a
// chamfer threshold would take for the identity; the identity is told by its rotation instead.
TEST_CASE("source_self_maps finds the mirror of an exactly symmetric base set", "[symmetry]") {
  const OwnedShape s = sc_test::make_shape(sc_test::symmetric_blob(3), sc_test::first_vertices(42));
  const std::vector<int> sigma = sc_test::mirror_on_base(s);  // exact: the base set is symmetric
  REQUIRE(std::count(sigma.begin(), sigma.end(), -1) == 0);
  const double radius = sc_test::mean_spacing(s.D);
  const Eigen::MatrixXd embedding = classical_mds(s.D, 3).points;
  const Alignment self = align_embeddings(embedding, embedding, s.unit(), s.unit());
  REQUIRE(self.hypotheses[1].chamfer < 1e-9);  // the mirror aligns (almost) exactly
  const AffinityParameters params = resolve_affinity(AffinityOptions{}, radius);
  SymmetryOptions o;
  o.min_mean_displacement = 1.0;  // the mirror moves these 42 points ~2 radii on average
  const std::vector<SelfMap> maps =
      source_self_maps(embedding, s.view(), s.unit(), radius, params, AlignmentOptions{}, {}, {}, o);
  REQUIRE_FALSE(maps.empty());
  int right = 0;
  for (int q = 0; q < maps[0].map.size(); ++q) right += sigma[maps[0].map.src[q]] == maps[0].map.dst[q];
  CHECK(maps[0].map.size() == static_cast<int>(sigma.size()));
  CHECK(right == static_cast<int>(sigma.size()));
}

TEST_CASE("composed_candidates: known answer on a path of 5 target base vertices", "[symmetry]") {
  // target base vertices on a line at 0, 1, 2, 3, 4: Dt(a, b) = |a - b|
  Eigen::MatrixXd Dt(5, 5);
  for (int a = 0; a < 5; ++a)
    for (int b = 0; b < 5; ++b) Dt(a, b) = std::abs(a - b);
  BaseAssignment phi;  // source 0 -> 0, 1 -> 1, 2 -> 3; source 3 unmatched
  phi.src = {0, 1, 2};
  phi.dst = {0, 1, 3};
  SelfMap sigma;  // 0 <-> 2, 1 and 3 fixed
  sigma.map.src = {0, 1, 2, 3};
  sigma.map.dst = {2, 1, 0, 3};
  SelfMap sparse;  // only 1 -> 2 lands on a matched source
  sparse.map.src = {0, 1};
  sparse.map.dst = {3, 2};
  SymmetryOptions o;
  o.min_seeds = 3;
  const std::vector<ComposedCandidates> out = composed_candidates(phi, {sigma, sparse}, Dt, 4, 2, o);
  REQUIRE(out.size() == 1);  // `sparse` has 1 seed < 3: left out
  CHECK(out[0].seeds == 3);
  // source 0: phi(sigma(0)) = phi(2) = 3 -> {3, 2} (2 and 4 tie: the smaller index)
  // source 1: phi(1) = 1 -> {1, 0}; source 2: phi(0) = 0 -> {0, 1}; source 3: phi(3) unmatched
  const std::vector<int> src(out[0].candidates.src.data(), out[0].candidates.src.data() + out[0].candidates.size());
  const std::vector<int> dst(out[0].candidates.dst.data(), out[0].candidates.dst.data() + out[0].candidates.size());
  CHECK(src == std::vector<int>{0, 0, 1, 1, 2, 2});
  CHECK(dst == std::vector<int>{3, 2, 1, 0, 0, 1});

  SECTION("min_seeds: a set with exactly min_seeds seeds is kept, one fewer is not") {
    o.min_seeds = 4;
    CHECK(composed_candidates(phi, {sigma, sparse}, Dt, 4, 2, o).empty());
    o.min_seeds = 1;
    const std::vector<ComposedCandidates> both = composed_candidates(phi, {sigma, sparse}, Dt, 4, 2, o);
    REQUIRE(both.size() == 2);
    CHECK(both[1].seeds == 1);
    CHECK(both[1].candidates.size() == 2);
    CHECK(both[1].candidates.src(0) == 1);
    CHECK(both[1].candidates.dst(0) == 3);  // phi(sigma(1)) = phi(2) = 3, then 2
    CHECK(both[1].candidates.dst(1) == 2);
  }
  SECTION("k is clamped to [1, #Nt]") {
    const std::vector<ComposedCandidates> one = composed_candidates(phi, {sigma}, Dt, 4, 0, o);
    REQUIRE(one.size() == 1);
    CHECK(one[0].candidates.size() == 3);  // one per seed: the image itself
    CHECK(one[0].candidates.dst(0) == 3);
    CHECK(one[0].candidates.dst(1) == 1);
    CHECK(one[0].candidates.dst(2) == 0);
    const std::vector<ComposedCandidates> all = composed_candidates(phi, {sigma}, Dt, 4, 99, o);
    REQUIRE(all.size() == 1);
    CHECK(all[0].candidates.size() == 15);  // every target for each of the 3 seeds
  }
  SECTION("no self-maps, no sets") { CHECK(composed_candidates(phi, {}, Dt, 4, 2, o).empty()); }
}
