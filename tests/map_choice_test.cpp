// The orientation-aware choice between dense candidate maps (map_choice.h) on procedural shapes:
// a bilaterally symmetric shape against a rotated copy, where the identity and the mirror fit a
// functional map equally well and only the orientation term tells them apart, and an asymmetric
// shape in two poses, where the residual tells the truth from a scrambled map.
#include <spectral_corr/map_choice.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/sampling.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <utility>

#include "spectral_test_shapes.h"

using namespace spectral_corr;

using namespace sc_test;  // the shared shapes and errors (spectral_test_shapes.h)

namespace {
/// The energy the choice is judged with on the blob in two poses: 15 functions.
FunctionalMapEnergy blob_energy(const TwoPoses& p) {
  DescriptorMapOptions options;
  options.size = 15;
  return functional_map_energy(p.a, p.ba, p.b, p.bb, options);
}

/// The blob in two poses (40 functions), its energy, and two candidates: the true map id and a
/// scrambled one, in `maps` with the scrambled one as the incumbent.
struct BlobCandidates {
  const TwoPoses p = blob_in_two_poses(40);
  const LaplaceBasis &ba = p.ba, &bb = p.bb;
  const FunctionalMapEnergy energy = blob_energy(p);
  const VertexMap id = identity(p.a.num_vertices()), scrambled = scrambled_identity(p.a.num_vertices());
  const std::vector<VertexMap> maps = {scrambled, id};
};
}  // namespace

TEST_CASE("choose_map: the mirror of a symmetric shape fits as well as the truth but reverses orientation") {
  const Mesh m = symmetric_creature(3);
  const Mesh r = procedural::rigidly_moved(m, Eigen::AngleAxisd(0.7, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix(),
                                           Eigen::Vector3d(2, 0, 0));
  const LaplaceBasis bm = basis_of(m, 60), br = basis_of(r, 60);
  DescriptorMapOptions options;
  options.size = 20;
  const FunctionalMapEnergy energy = functional_map_energy(m, bm, r, br, options);
  const VertexMap id = identity(m.num_vertices()), mirror = mirror_vertices(m);
  // the mirror is the incumbent: the challenger must win although its residual is no lower
  const MapChoice choice = choose_map(energy, bm, br, {mirror, id}, 0.1);
  INFO("residuals " << choice.scores[0].residual << ", " << choice.scores[1].residual << "; orientation ratios "
                    << choice.scores[0].orientation_ratio << ", " << choice.scores[1].orientation_ratio);
  CHECK(choice.chosen == 1);
  CHECK(choice.scores[0].orientation_ratio > 1.0);
  CHECK(choice.scores[1].orientation_ratio < 1.0);
  CHECK(choice.scores[0].residual < 3 * choice.scores[1].residual + 1e-6);  // the residual alone cannot tell
  // and the identity as incumbent stays
  CHECK(choose_map(energy, bm, br, {id, mirror}, 0.1).chosen == 0);
}

TEST_CASE_METHOD(BlobCandidates, "choose_map: the incumbent stays unless a challenger's residual is lower by the margin") {
  const MapChoice c = choose_map(energy, ba, bb, {scrambled, id}, 0.1);
  CHECK(c.chosen == 1);
  CHECK(c.scores[1].residual < 0.5 * c.scores[0].residual);
  CHECK(choose_map(energy, ba, bb, {id, scrambled}, 0.1).chosen == 0);
  CHECK(choose_map(energy, ba, bb, {id, id}, 0.1).chosen == 0);  // a tie keeps the incumbent
}

TEST_CASE_METHOD(BlobCandidates, "choose_map: the residual in residual_size functions is spectral_residual's, the orientation ratio stays") {
  const MapChoice at_k = choose_map(energy, ba, bb, maps, 0.1);
  const MapChoice at_15 = choose_map(energy, ba, bb, maps, 0.1, 15);
  const MapChoice at_40 = choose_map(energy, ba, bb, maps, 0.1, 40);
  const MapChoice clamped = choose_map(energy, ba, bb, maps, 0.1, 1000);  // clamped to the bases' 40
  std::vector<int> dst_row(p.b.num_vertices(), -1);
  for (size_t r = 0; r < bb.vertices.size(); ++r) dst_row[bb.vertices[r]] = static_cast<int>(r);
  for (size_t c = 0; c < maps.size(); ++c) {
    Eigen::VectorXi image(ba.vertices.size());  // the map in basis rows, as spectral_residual takes it
    for (size_t r = 0; r < ba.vertices.size(); ++r) image(r) = dst_row[maps[c](ba.vertices[r])];
    CHECK(at_15.scores[c].residual == Approx(at_k.scores[c].residual).epsilon(1e-12));
    CHECK(at_40.scores[c].residual == Approx(spectral_residual(ba, bb, image, 40)).epsilon(1e-9));
    CHECK(at_k.scores[c].residual == Approx(spectral_residual(ba, bb, image, 15)).epsilon(1e-9));
    CHECK(clamped.scores[c].residual == Approx(at_40.scores[c].residual).epsilon(1e-12));
    CHECK(at_40.scores[c].orientation_ratio == Approx(at_k.scores[c].orientation_ratio).epsilon(1e-12));
  }
  CHECK(at_40.scores[0].residual != Approx(at_k.scores[0].residual));  // more functions, another residual
  CHECK(at_40.chosen == 1);  // and the truth still wins
}

TEST_CASE("map_separation: the mean image distance over the unit, 0 for a map and itself") {
  const Eigen::MatrixXd P = (Eigen::MatrixXd(4, 3) << 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3).finished();
  const VertexMap a = (VertexMap(4) << 0, 1, 2, 3).finished();
  const VertexMap b = (VertexMap(4) << 0, 1, 3, -1).finished();  // one image moved by sqrt(13), one unmatched
  CHECK(map_separation(P, 1.0, a, a) == 0.0);
  CHECK(map_separation(P, 2.0, a, b) == Approx(std::sqrt(13.0) / 3.0 / 2.0));
  CHECK_THROWS_AS(map_separation(P, 1.0, a, VertexMap::Constant(4, -1)), InvalidInputError);
}

TEST_CASE_METHOD(BlobCandidates, "choose_map: with a twin separation the residual in residual_size functions judges only far challengers") {
  const double unit = std::sqrt(surface_area(p.b));
  const double apart = map_separation(p.b.V, unit, scrambled, id);
  REQUIRE(apart > 0.01);
  MapChoiceRule rule;
  rule.margin = 1.0;  // a near challenger can never win
  rule.residual_size = 40;
  rule.twin_margin = 0.1;
  rule.twin_separation = 0.5 * apart;  // the truth is a twin of the scrambled map: judged in 40 functions
  const MapChoice far = choose_map(energy, ba, bb, maps, rule, p.b.V, unit);
  CHECK(far.chosen == 1);
  rule.twin_separation = 2.0 * apart;  // now it is near: judged by margin 1.0, so the incumbent stays
  const MapChoice near = choose_map(energy, ba, bb, maps, rule, p.b.V, unit);
  CHECK(near.chosen == 0);
  // the scores do not depend on the rule: the residual in 40 functions and in energy.k
  const MapChoice at_k = choose_map(energy, ba, bb, maps, 0.1), at_40 = choose_map(energy, ba, bb, maps, 0.1, 40);
  for (size_t c = 0; c < maps.size(); ++c) {
    CHECK(near.scores[c].residual == at_40.scores[c].residual);
    CHECK(near.scores[c].refined_residual == at_k.scores[c].residual);
    CHECK(at_k.scores[c].refined_residual == at_k.scores[c].residual);
  }
  CHECK_THROWS_AS(choose_map(energy, ba, bb, maps, rule), InvalidInputError);  // no positions
  CHECK_THROWS_AS(choose_map(energy, ba, bb, maps, rule, p.b.V), InvalidInputError);  // no unit
}

TEST_CASE_METHOD(BlobCandidates, "choose_map: with twin_curvature a twin wins only if it bends less, then by either residual") {
  const double unit = std::sqrt(surface_area(p.b));
  const double apart = map_separation(p.b.V, unit, scrambled, id);
  MapChoiceRule rule;
  rule.margin = 0.1;
  rule.residual_size = 40;
  rule.twin_separation = 0.5 * apart;  // the truth is a twin of the scrambled incumbent
  rule.twin_margin = 1.0;              // and cannot win in 40 functions
  rule.twin_curvature = true;
  // real fields: the truth bends like the source, the scrambled map does not
  const CurvatureFields real = curvature_fields(p.a, ba, p.b, bb);
  // fields made for the scrambled map: the source's value at v is the target's at scrambled(v)
  CurvatureFields made;
  made.dst = bb.mass.cwiseSqrt() + p.b.V(bb.vertices, 0);  // any non-constant field
  std::vector<int> dst_row(p.b.num_vertices(), -1);
  for (size_t r = 0; r < bb.vertices.size(); ++r) dst_row[bb.vertices[r]] = static_cast<int>(r);
  made.src.resize(static_cast<Eigen::Index>(ba.vertices.size()));
  for (size_t r = 0; r < ba.vertices.size(); ++r) made.src(r) = made.dst(dst_row[scrambled(ba.vertices[r])]);

  const MapChoice with_real = choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &real);
  INFO("curvature errors " << with_real.scores[0].curvature_error << ", " << with_real.scores[1].curvature_error
                           << "; residuals in 15 " << with_real.scores[0].refined_residual << ", "
                           << with_real.scores[1].refined_residual);
  REQUIRE(with_real.scores[1].curvature_error < with_real.scores[0].curvature_error);
  CHECK(with_real.chosen == 1);  // lower curvature, and the residual in energy.k's 15 functions wins
  rule.twin_curvature = false;   // the residual in 40 functions alone, with its margin of 1: it stays
  CHECK(choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &real).chosen == 0);
  rule.twin_curvature = true;
  rule.twin_margin = 0.0;  // both residuals prefer the truth, but the made fields say it bends more
  const MapChoice with_made = choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &made);
  CHECK(with_made.scores[0].curvature_error == 0.0);
  CHECK(with_made.scores[1].curvature_error > 0.0);
  CHECK(with_made.chosen == 0);
  rule.twin_curvature = false;  // without the curvature judge the truth wins in 40 functions
  CHECK(choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &made).chosen == 1);
  // the fields only score a rule that does not use them; a rule that does needs them
  CHECK(std::isnan(choose_map(energy, ba, bb, maps, rule, p.b.V, unit).scores[0].curvature_error));
  rule.twin_curvature = true;
  CHECK_THROWS_AS(choose_map(energy, ba, bb, maps, rule, p.b.V, unit), InvalidInputError);
}

TEST_CASE("trimmed_curvature_error: the mean squared difference over the best-fitting share of the mass") {
  // four source rows mapped to four target rows; squared differences 0, 1, 4 and 100, masses 0.1, 0.2, 0.3, 0.4
  LaplaceBasis src, dst;
  src.vertices = dst.vertices = {0, 1, 2, 3};
  src.mass = dst.mass = (Eigen::VectorXd(4) << 0.1, 0.2, 0.3, 0.4).finished();
  CurvatureFields fields;
  fields.src = (Eigen::VectorXd(4) << 0, 1, 2, 10).finished();
  fields.dst = Eigen::VectorXd::Zero(4);
  const VertexMap id = identity(4);
  CHECK(trimmed_curvature_error(src, dst, fields, id, 1.0) == Approx(curvature_error(src, dst, fields, id)));
  CHECK(curvature_error(src, dst, fields, id) == Approx(0.2 * 1 + 0.3 * 4 + 0.4 * 100));
  // 65 % of the mass: the rows with differences 0, 1 and 4 (0.6 of 1.0), not the outlier
  CHECK(trimmed_curvature_error(src, dst, fields, id, 0.65) == Approx((0.2 * 1 + 0.3 * 4) / 0.6));
  // 0.5: the first two rows (0.3); the third would overshoot
  CHECK(trimmed_curvature_error(src, dst, fields, id, 0.5) == Approx(0.2 / 0.3));
  // a tiny share keeps at least the best row
  CHECK(trimmed_curvature_error(src, dst, fields, id, 1e-6) == 0.0);
  // unmatched rows do not count: without row 0 the smallest difference is 1
  VertexMap partial = id;
  partial(0) = -1;
  CHECK(trimmed_curvature_error(src, dst, fields, partial, 0.2) == Approx(1.0));
  CHECK_THROWS_AS(trimmed_curvature_error(src, dst, fields, id, 0.0), InvalidInputError);
  CHECK_THROWS_AS(trimmed_curvature_error(src, dst, fields, id, 1.5), InvalidInputError);
  CHECK_THROWS_AS(trimmed_curvature_error(src, dst, fields, VertexMap::Constant(4, -1), 0.8), InvalidInputError);
}

TEST_CASE_METHOD(BlobCandidates, "choose_map: the joint rule ranks by residual times trimmed curvature error") {
  const double unit = std::sqrt(surface_area(p.b));
  const double apart = map_separation(p.b.V, unit, scrambled, id);
  MapChoiceRule rule;
  rule.joint = true;
  rule.joint_margin = 0.05;
  // the twin settings that keep the scrambled incumbent (test above) do not decide under the joint rule
  rule.margin = 1.0;
  rule.residual_size = 40;
  rule.twin_separation = 0.5 * apart;
  rule.twin_margin = 1.0;
  rule.twin_curvature = true;
  const CurvatureFields real = curvature_fields(p.a, ba, p.b, bb);
  const MapChoice with_real = choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &real);
  for (size_t c = 0; c < maps.size(); ++c)
    CHECK(with_real.scores[c].trimmed_curvature_error ==
          Approx(trimmed_curvature_error(ba, bb, real, maps[c], rule.curvature_keep)));
  INFO("joint scores " << with_real.scores[0].refined_residual * with_real.scores[0].trimmed_curvature_error << ", "
                       << with_real.scores[1].refined_residual * with_real.scores[1].trimmed_curvature_error);
  CHECK(with_real.chosen == 1);  // the truth: lower in both factors
  rule.joint = false;
  CHECK(choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &real).chosen == 0);  // the twin rule keeps the incumbent
  rule.joint = true;
  rule.joint_margin = 1.0;  // no challenger can beat the incumbent by 100 %
  CHECK(choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &real).chosen == 0);
  rule.joint_margin = 0.05;

  // the curvature factor decides: fields under which the scrambled map bends exactly alike
  CurvatureFields made;
  made.dst = bb.mass.cwiseSqrt() + p.b.V(bb.vertices, 0);
  std::vector<int> dst_row(p.b.num_vertices(), -1);
  for (size_t r = 0; r < bb.vertices.size(); ++r) dst_row[bb.vertices[r]] = static_cast<int>(r);
  made.src.resize(static_cast<Eigen::Index>(ba.vertices.size()));
  for (size_t r = 0; r < ba.vertices.size(); ++r) made.src(r) = made.dst(dst_row[scrambled(ba.vertices[r])]);
  const MapChoice with_made = choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &made);
  REQUIRE(with_made.scores[1].refined_residual < 0.5 * with_made.scores[0].refined_residual);
  CHECK(with_made.scores[0].trimmed_curvature_error == 0.0);
  CHECK(with_made.chosen == 0);
  // the residual factor decides: fields offset by a constant give both maps the same curvature error
  CurvatureFields offset;
  offset.dst = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(bb.vertices.size()));
  offset.src = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(ba.vertices.size()), 2.0);
  const MapChoice with_offset = choose_map(energy, ba, bb, maps, rule, p.b.V, unit, &offset);
  CHECK(with_offset.scores[0].trimmed_curvature_error == Approx(4.0));
  CHECK(with_offset.scores[1].trimmed_curvature_error == Approx(4.0));
  CHECK(with_offset.chosen == 1);
  // a joint rule needs the fields
  CHECK_THROWS_AS(choose_map(energy, ba, bb, maps, rule, p.b.V, unit), InvalidInputError);
}

TEST_CASE("flip_free_choice: a mirrored map of a symmetric shape is replaced by the descriptor map") {
  const Mesh m = symmetric_creature(3);
  const Mesh r = procedural::rigidly_moved(m, Eigen::AngleAxisd(1.2, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix(),
                                           Eigen::Vector3d(0, 0, 3));
  const LaplaceBasis bm = basis_of(m, 60), br = basis_of(r, 60);
  const VertexMap id = identity(m.num_vertices()), mirror = mirror_vertices(m);
  FlipFreeOptions options;
  options.descriptors.size = 20;
  options.descriptors.descriptors.basis_size = 0;  // WKS from all 60 (the procedural shape has few features)
  ZoomOutOptions zoomout;
  zoomout.initial_size = 10;
  zoomout.final_size = 60;
  const FlipFreeResult out = flip_free_choice(m, bm, r, br, mirror, options, zoomout, 1);
  INFO("to identity " << mean_error(r, out.map, id) << ", to mirror " << mean_error(r, out.map, mirror));
  CHECK(out.descriptor_map_chosen);
  CHECK(out.descriptor_solve_residual < 1e-10);
  CHECK(mean_error(r, out.map, id) < 0.05);
  // a correct incumbent is kept
  const FlipFreeResult kept = flip_free_choice(m, bm, r, br, id, options, zoomout, 1);
  CHECK(kept.map == id);
}

TEST_CASE("descriptor_candidate: the pipeline's map is read only outside the source basis") {
  // The pipeline computes the candidate before its dense map exists and completes it outside the
  // source basis afterwards (complete_outside_basis); then compares it with the refined map:
  // right only because the dense and the refined map differ on basis vertices alone.
  // A creature plus a small sphere far away; the bases cover the creature (its largest component).
  const Mesh creature = symmetric_creature(3), sphere = procedural::icosphere(1);
  Mesh m;
  m.V.resize(creature.V.rows() + sphere.V.rows(), 3);
  m.V << creature.V, (sphere.V * 0.2).rowwise() + Eigen::RowVector3d(10, 0, 0);
  m.F.resize(creature.F.rows() + sphere.F.rows(), 3);
  m.F << creature.F, (sphere.F.array() + static_cast<int>(creature.V.rows())).matrix();
  const Mesh r = procedural::rigidly_moved(m, Eigen::AngleAxisd(0.7, Eigen::Vector3d(0, 0, 1)).toRotationMatrix(),
                                           Eigen::Vector3d(1, 2, 0));
  LaplaceBasisOptions basis_options;
  basis_options.size = 60;
  const LaplaceBasis bm = laplace_basis(cotan_laplacian(m, largest_component(m).mask), basis_options),
                     br = laplace_basis(cotan_laplacian(r, largest_component(r).mask), basis_options);
  REQUIRE(static_cast<Eigen::Index>(bm.vertices.size()) == creature.V.rows());
  FlipFreeOptions options;
  options.descriptors.size = 20;
  options.descriptors.descriptors.basis_size = 0;
  ZoomOutOptions zoomout;
  zoomout.initial_size = 10;
  zoomout.final_size = 60;
  const FunctionalMapEnergy energy = functional_map_energy(m, bm, r, br, options.descriptors);
  const VertexMap id = identity(m.num_vertices());
  VertexMap other = id;  // differs from id on every vertex
  for (Eigen::Index v = 0; v < other.size(); ++v) other(v) = static_cast<int>((v + 1) % other.size());
  const DescriptorCandidate a = descriptor_candidate(energy, m, bm, br, id, options, zoomout, 1);
  const DescriptorCandidate b = descriptor_candidate(energy, m, bm, br, other, options, zoomout, 2);
  for (Eigen::Index v = 0; v < m.num_vertices(); ++v) {
    const bool in_basis = v < creature.V.rows();
    INFO("vertex " << v);
    CHECK(a.screened(v) == (in_basis ? b.screened(v) : id(v)));
    if (!in_basis) CHECK(b.screened(v) == other(v));
  }
  // computed without the map, then completed with it: the same candidate (the pipeline's order)
  DescriptorCandidate c = descriptor_candidate(energy, m, bm, br, VertexMap(), options, zoomout, 1);
  for (Eigen::Index v = creature.V.rows(); v < m.num_vertices(); ++v) CHECK(c.screened(v) == -1);
  complete_outside_basis(c, id);
  CHECK(c.seed == a.seed);
  CHECK(c.screened == a.screened);
  // the creature's part is the truth (up to the mirror, which the orientation term rules out)
  CHECK(mean_error(r, a.screened, id) < 0.05);
  // and the split step chooses as the one-call step does
  const FlipFreeResult split = choose_flip_free(energy, bm, br, id, a, options, zoomout, 1);
  const FlipFreeResult whole = flip_free_choice(energy, m, bm, br, id, options, zoomout, 1);
  CHECK(split.descriptor_map_chosen == whole.descriptor_map_chosen);
  CHECK(split.map == whole.map);
}

namespace {
// The curvature rule on one shape matched to itself: its 40-function basis, the descriptor
// energy (WKS from all 40 eigenpairs: the procedural shapes have few features), both curvature
// fields, and options with no residual limit unless a test sets one.
struct CurvatureRuleCase {
  Mesh m;
  LaplaceBasis b;
  FlipFreeOptions options;
  FunctionalMapEnergy energy;
  CurvatureFields fields;
  ZoomOutOptions zoomout;
  VertexMap turned;  // the half-turn: orientation kept, head and tail swapped
  explicit CurvatureRuleCase(Mesh mesh) : m(std::move(mesh)), b(basis_of(m, 40)), turned(half_turned(m)) {
    options.descriptors.size = 20;
    options.descriptors.descriptors.basis_size = 0;
    options.curvature_residual_ratio = 1e9;
    energy = functional_map_energy(m, b, m, b, options.descriptors);
    fields = curvature_fields(m, b, m, b);
    zoomout.final_size = 40;
  }
  /// choose_flip_free with \p candidate as the descriptor candidate (seed and screened map)
  FlipFreeResult choose(const VertexMap& incumbent, const VertexMap& candidate, const FlipFreeOptions& o,
                        bool with_fields = true) const {
    DescriptorCandidate c;
    c.seed = c.screened = candidate;
    return choose_flip_free(energy, b, b, incumbent, c, o, zoomout, 1, with_fields ? &fields : nullptr);
  }
};
}  // namespace

TEST_CASE("choose_flip_free: an orientation-preserving candidate that bends like the source wins by its curvature") {
  // The incumbent is the creature's half-turn about the vertical axis; the candidate is the
  // truth. The residual rule is switched off (a margin of 1 asks for a negative residual), so
  // only the curvature can decide.
  const CurvatureRuleCase c(procedural::creature(3, 0.3, -0.2, 0.4));
  const VertexMap id = identity(c.m.num_vertices());
  FlipFreeOptions options = c.options;
  options.margin = 1.0;
  const FlipFreeResult with = c.choose(c.turned, id, options);
  REQUIRE(with.curvature_errors.size() == 2);
  INFO("curvature errors " << with.curvature_errors[0] << ", " << with.curvature_errors[1] << "; residuals "
                           << with.choice.scores[0].residual << ", " << with.choice.scores[1].residual);
  CHECK(with.curvature_errors[1] == 0.0);
  CHECK(with.curvature_errors[0] > 0.0);
  CHECK(with.descriptor_map_chosen);
  CHECK(with.chosen_by_curvature);
  CHECK(with.map == id);
  // without the fields, with the rule off, or with the candidate's residual above the allowed
  // ratio of the incumbent's, the incumbent stays
  CHECK(c.choose(c.turned, id, options, false).map == c.turned);
  FlipFreeOptions off = options;
  off.curvature_margin = 0;
  CHECK(c.choose(c.turned, id, off).map == c.turned);
  FlipFreeOptions strict = options;
  strict.curvature_residual_ratio = 0.5 * with.choice.scores[1].residual / with.choice.scores[0].residual;
  const FlipFreeResult s = c.choose(c.turned, id, strict);
  CHECK_FALSE(s.descriptor_map_chosen);
  CHECK(s.map == c.turned);
}

TEST_CASE("choose_flip_free: a candidate that wins by its residual but bends unlike the source is vetoed") {
  // The incumbent is nearly the truth (a few vertices sent to a neighbour, so that its residual is
  // not 0) and the candidate the creature's half-turn. A negative margin lets the candidate win by
  // its residual whatever it is, so only the curvature veto keeps the incumbent.
  const CurvatureRuleCase c(procedural::creature(3, 0.3, -0.2, 0.4));
  VertexMap id = identity(c.m.num_vertices());
  for (Eigen::Index f = 0; f < c.m.num_faces(); f += 25) id(c.m.F(f, 0)) = c.m.F(f, 1);
  FlipFreeOptions options = c.options;
  options.margin = -1e9;
  const FlipFreeResult r = c.choose(id, c.turned, options);
  REQUIRE(r.curvature_errors.size() == 2);
  INFO("curvature errors " << r.curvature_errors[0] << ", " << r.curvature_errors[1] << "; orientation ratio "
                           << r.choice.scores[0].orientation_ratio);
  CHECK(r.choice.chosen == 1);  // the residual rule alone takes the candidate
  CHECK(r.curvature_errors[1] > r.curvature_errors[0]);
  CHECK(r.vetoed_by_curvature);
  CHECK_FALSE(r.descriptor_map_chosen);
  CHECK(r.map == id);
  // without the veto, or without the fields, the residual decides
  FlipFreeOptions no_veto = options;
  no_veto.curvature_veto = false;
  CHECK(c.choose(id, c.turned, no_veto).map == c.turned);
  CHECK(c.choose(id, c.turned, options, false).map == c.turned);
}

TEST_CASE("choose_flip_free: a mirrored candidate never wins by its curvature") {
  // On a bilaterally symmetric shape the mirror bends exactly like the truth (curvature error
  // ~0), so only the orientation filter keeps it out.
  const CurvatureRuleCase c(symmetric_creature(3));
  const FlipFreeResult r = c.choose(c.turned, mirror_vertices(c.m), c.options);
  REQUIRE(r.curvature_errors.size() == 2);
  INFO("curvature errors " << r.curvature_errors[0] << ", " << r.curvature_errors[1] << "; orientation ratios "
                           << r.choice.scores[0].orientation_ratio << ", " << r.choice.scores[1].orientation_ratio);
  CHECK(r.curvature_errors[1] < 0.5 * r.curvature_errors[0]);
  CHECK(r.choice.scores[1].orientation_ratio > 1.0);
  CHECK_FALSE(r.chosen_by_curvature);
  CHECK(r.map == c.turned);
}

TEST_CASE_METHOD(BlobCandidates, "choose_map: candidates scored side by side give the same scores and choice") {
  const CurvatureFields fields = curvature_fields(p.a, ba, p.b, bb);
  const VertexMap unmatched = VertexMap::Constant(p.a.num_vertices(), -1);
  MapChoiceRule rule;
  rule.joint = true;
  VertexMap thirds = id;  // every third vertex sent elsewhere
  for (Eigen::Index v = 0; v < thirds.size(); v += 3) thirds(v) = static_cast<int>((v * 31) % thirds.size());
  const std::vector<VertexMap> five = {scrambled, id, thirds, id, scrambled};
  const MapChoice one = choose_map(energy, ba, bb, five, rule, p.b.V, 1.0, &fields, 1);
  const MapChoice three = choose_map(energy, ba, bb, five, rule, p.b.V, 1.0, &fields, 3);
  REQUIRE(three.scores.size() == five.size());
  CHECK(one.chosen == 1);
  CHECK(three.chosen == one.chosen);
  for (size_t c = 0; c < five.size(); ++c) {
    INFO("candidate " << c);
    CHECK(three.scores[c].residual == one.scores[c].residual);
    CHECK(three.scores[c].orientation_ratio == one.scores[c].orientation_ratio);
    CHECK(three.scores[c].energy == one.scores[c].energy);
    CHECK(three.scores[c].trimmed_curvature_error == one.scores[c].trimmed_curvature_error);
  }
  // a candidate without a matched basis vertex is an error on any thread count
  const std::vector<VertexMap> with_unmatched = {id, unmatched, scrambled};
  CHECK_THROWS_AS(choose_map(energy, ba, bb, with_unmatched, rule, p.b.V, 1.0, &fields, 3), InvalidInputError);
}
