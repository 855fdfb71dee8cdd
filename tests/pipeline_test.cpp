#include <spectral_corr/evaluation.h>
#include <spectral_corr/map_io.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/pipeline.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>
#include <limits>
#include <random>

#include "spectral_test_shapes.h"
#include "test_helpers.h"

using namespace spectral_corr;

namespace {
PipelineOptions small_options(int samples = 150) {
  PipelineOptions o;
  o.num_samples = samples;
  o.threads = 2;
  return o;
}
// Two poses of the same small articulated shape (identity ground truth): the pair of the
// determinism, prepared-shape and composition tests.
struct TwoPoses {
  Mesh a = procedural::articulated_blob(3, 0.3, -0.2);
  Mesh b = procedural::articulated_blob(3, -0.5, 0.4);
};
double mean_identity_error(const Mesh& dst, const VertexMap& map) {
  const GeodesicSolver solver(dst);
  return evaluate_map(map, identity_ground_truth(map.size()), solver, surface_area(dst), 2).mean;
}
}  // namespace

TEST_CASE("a mesh matched to a rigidly moved, vertex-permuted copy recovers the permutation", "[pipeline]") {
  const Mesh a = procedural::articulated_blob(4, 0.4, -0.3);
  Eigen::VectorXi perm(a.num_vertices());
  std::iota(perm.data(), perm.data() + perm.size(), 0);
  std::mt19937 rng(9);
  std::shuffle(perm.data(), perm.data() + perm.size(), rng);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -1, 0.5).normalized()).toRotationMatrix();
  const Mesh b = procedural::permuted(procedural::rigidly_moved(a, R, Eigen::Vector3d(3, 1, -2)), perm);
  PipelineOptions o = small_options(300);
  const MatchResult r = match(a, b, o);
  REQUIRE(r.map.size() == a.num_vertices());
  // b's vertex i is a's vertex perm(i): the right image of a's vertex v is inverse(v)
  Eigen::VectorXi inverse(perm.size());
  for (Eigen::Index i = 0; i < perm.size(); ++i) inverse(perm(i)) = static_cast<int>(i);
  VertexMap back(r.map.size());  // compose with the permutation: the identity if perfect
  for (Eigen::Index v = 0; v < r.map.size(); ++v) back(v) = perm(r.map(v));
  const GeodesicSolver solver(a);
  const Evaluation ev = evaluate_map(back, identity_ground_truth(a.num_vertices()), solver, surface_area(a), 2);
  INFO("mean error " << ev.mean << ", within 0.05: " << ev.within_005);
  // the two samplings differ (vertex order changes the start vertex), so recovery is to within
  // a fraction of the sampling radius (~0.04 sqrt(area) at 300 samples), not always exact
  CHECK(ev.mean < 0.03);
  CHECK(ev.within_005 > 0.9);
  CHECK(ev.within_025 == 1.0);
}

TEST_CASE("orientation: a symmetric creature matched to its mirror image and to a rotated copy", "[pipeline][orientation]") {
  // The mirror image (x -> -x, winding reversed so it stays outward) has two isometric maps from
  // the creature: the index identity, which reverses orientation, and the creature's own mirror
  // symmetry, which preserves it (and puts every vertex where it was in space). Distances cannot
  // tell them apart; the pipeline must choose the orientation-preserving one.
  const Mesh a = sc_test::symmetric_creature(3);
  Mesh mirrored = a;
  mirrored.V.col(0) = -a.V.col(0);
  mirrored.F.col(1).swap(mirrored.F.col(2));
  const VertexMap preserving = sc_test::mirror_vertices(a);
  const VertexMap reversing = sc_test::identity(a.num_vertices());
  PipelineOptions o = small_options();
  const MatchResult to_mirror = match(a, mirrored, o);
  REQUIRE(to_mirror.map.size() == a.num_vertices());
  const double error_preserving = sc_test::mean_error(mirrored, to_mirror.map, preserving);
  const double error_reversing = sc_test::mean_error(mirrored, to_mirror.map, reversing);
  INFO("mirror image: mean error " << error_preserving << " against the orientation-preserving map, "
                                   << error_reversing << " against the reversing one");
  CHECK(error_preserving < 0.03);
  CHECK(error_reversing > 0.15);
  // a rotated copy keeps the index identity (orientation-preserving, and not the mirror)
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.3, Eigen::Vector3d(0.2, 1, -0.4).normalized()).toRotationMatrix();
  const Mesh rotated = procedural::rigidly_moved(a, R, Eigen::Vector3d(-1, 2, 0.5));
  const MatchResult to_rotated = match(a, rotated, o);
  const double error_identity = sc_test::mean_error(rotated, to_rotated.map, reversing);
  const double error_mirror = sc_test::mean_error(rotated, to_rotated.map, preserving);
  INFO("rotated copy: mean error " << error_identity << " against the identity, " << error_mirror << " against the mirror");
  CHECK(error_identity < 0.03);
  CHECK(error_mirror > 0.15);
}

TEST_CASE("a mesh too small for double precision is an error naming the mesh", "[pipeline]") {
  // Found by a robustness sweep (2026-12-21): coordinates of 1e-300 pass validate_mesh (its zero
  // area test is relative), but the area underflows; the message did not say which mesh.
  const Mesh normal = procedural::icosphere(2);
  Mesh tiny = normal;
  tiny.V *= 1e-300;
  REQUIRE_NOTHROW(validate_mesh(tiny, "tiny"));
  CHECK_THROWS_WITH(match(tiny, normal), Catch::Contains("source mesh: its surface area is 0 in double precision") &&
                                             Catch::Contains("scale the mesh up"));
  CHECK_THROWS_WITH(match(normal, tiny), Catch::Contains("target mesh: its surface area is 0"));
  CHECK_THROWS_AS(match(normal, tiny), InvalidInputError);
}

TEST_CASE("two poses of an articulated shape are matched accurately", "[pipeline]") {
  const Mesh a = procedural::articulated_blob(4, 0.2, -0.1);
  const Mesh b = procedural::articulated_blob(4, -0.9, 0.8);
  const MatchResult r = match(a, b, small_options());
  REQUIRE(r.map.size() == a.num_vertices());
  CHECK(r.map.minCoeff() >= 0);
  CHECK(r.map.maxCoeff() < b.num_vertices());
  const double err = mean_identity_error(b, r.map);
  INFO("mean geodesic error " << err);
  CHECK(err < 0.05);
  CHECK(r.num_src_samples == 150);
  CHECK(r.base_src.size() == r.base_dst.size());
  CHECK(r.base_src.size() > 100);
}

TEST_CASE("the pipeline is deterministic and does not depend on the thread count", "[pipeline]") {
  const TwoPoses poses;
  const Mesh &a = poses.a, &b = poses.b;
  PipelineOptions o = small_options(50);
  const MatchResult r1 = match(a, b, o);
  o.threads = 1;
  const MatchResult r2 = match(a, b, o);
  CHECK((r1.map.array() == r2.map.array()).all());
  CHECK(r1.base_dst == r2.base_dst);
}

TEST_CASE("prepare_shape + match_prepared gives match()'s result, and a prepared shape serves many pairs",
          "[pipeline][prepared]") {
  const TwoPoses poses;
  const Mesh &a = poses.a, &b = poses.b;
  PipelineOptions o = small_options(60);
  const MatchResult whole = match(a, b, o);
  const PreparedShape A = prepare_shape(a, o, "a"), B = prepare_shape(b, o, "b");
  const Eigen::MatrixXd rows_before = A.sampling.distances;
  for (int run = 0; run < 2; ++run) {  // the shapes are only read: the second run gives the same
    const MatchResult r = match_prepared(A, B, o);
    CHECK((r.map.array() == whole.map.array()).all());
    CHECK(r.base_src == whole.base_src);
    CHECK(r.base_dst == whole.base_dst);
    CHECK(r.base_score == whole.base_score);
    CHECK(r.warnings == whole.warnings);
    CHECK(r.chosen_hypothesis == whole.chosen_hypothesis);
  }
  CHECK((A.sampling.distances.array() == rows_before.array()).all());
  // the reverse pair from the same prepared shapes equals match(b, a)
  CHECK((match_prepared(B, A, o).map.array() == match(b, a, o).map.array()).all());
  // consuming the shapes (rows freed mid-run) gives the same map too
  PreparedShape A2 = A, B2 = B;
  CHECK((match_prepared(std::move(A2), std::move(B2), o).map.array() == whole.map.array()).all());
}

TEST_CASE("symmetry.improve_best: only the most consistent compositions go through the reassignment rounds",
          "[pipeline][symmetry]") {
  const TwoPoses poses;
  const Mesh &a = poses.a, &b = poses.b;
  PipelineOptions o = small_options(80);
  const PreparedShape A = prepare_shape(a, o, "a"), B = prepare_shape(b, o, "b");
  // composed hypotheses that kept at least one round
  auto improved_compositions = [](const MatchResult& r, int& composed) {
    int improved = 0;
    composed = 0;
    for (const HypothesisReport& h : r.hypotheses)
      if (h.symmetry_composed) {
        ++composed;
        improved += h.reassignments + h.orientation_rounds > 0;
      }
    return improved;
  };
  o.symmetry.improve_best = 0;  // all
  const MatchResult all = match_prepared(A, B, o);
  int composed = 0;
  const int improved_all = improved_compositions(all, composed);
  INFO(composed << " compositions, " << improved_all << " improved with all going through the rounds");
  REQUIRE(improved_all >= 2);  // the fixture must exercise the limit
  o.symmetry.improve_best = 1;
  const MatchResult one = match_prepared(A, B, o);
  int composed_one = 0;
  CHECK(improved_compositions(one, composed_one) == 1);
  CHECK(composed_one == composed);  // every composition is still solved and reported
  // a limit of at least the number of compositions is "all"
  o.symmetry.improve_best = composed;
  CHECK((match_prepared(A, B, o).map.array() == all.map.array()).all());
}

TEST_CASE("keep_hypothesis_maps: every solution's screened map, the verification's scores, the same map",
          "[pipeline]") {
  const Mesh a = procedural::articulated_blob(4, 0.2, -0.1);  // the two poses of the test above
  const Mesh b = procedural::articulated_blob(4, -0.9, 0.8);
  PipelineOptions o = small_options();
  const MatchResult plain = match(a, b, o);
  CHECK(plain.hypothesis_maps.empty());
  o.keep_hypothesis_maps = true;
  const MatchResult kept = match(a, b, o);
  CHECK((kept.map.array() == plain.map.array()).all());  // diagnostics only
  CHECK(kept.chosen_hypothesis == plain.chosen_hypothesis);
  REQUIRE(kept.hypothesis_maps.size() == kept.hypotheses.size());
  REQUIRE(kept.hypothesis_map_scores.size() == kept.hypotheses.size());
  for (const VertexMap& m : kept.hypothesis_maps) {
    REQUIRE(m.size() == a.num_vertices());
    CHECK(m.minCoeff() >= 0);
    CHECK(m.maxCoeff() < b.num_vertices());
  }
  // the solutions the verification judged have the scores it gave them
  REQUIRE(!kept.verified.empty());
  for (const auto& v : kept.verified) {
    CHECK(kept.hypothesis_map_scores[v.hypothesis].residual == Approx(v.score.residual).epsilon(1e-12));
    CHECK(kept.hypothesis_map_scores[v.hypothesis].orientation_ratio ==
          Approx(v.score.orientation_ratio).epsilon(1e-12));
  }
  // the chosen solution's screened map is close to the truth (the identity of the blob's vertices)
  CHECK(mean_identity_error(b, kept.hypothesis_maps[kept.chosen_hypothesis]) < 0.06);
  // and the option does not enter the map's header line
  PipelineOptions d;
  d.keep_hypothesis_maps = true;
  CHECK(describe_options(d) == describe_options(PipelineOptions{}));
}

TEST_CASE("prepare_shape: the per-shape results, and clear errors", "[pipeline][prepared]") {
  const Mesh a = procedural::articulated_blob(3, 0.3, -0.2);
  PipelineOptions o = small_options(40);
  const PreparedShape A = prepare_shape(a, o);
  CHECK(A.sampling.base_vertices.size() == 40);
  CHECK(A.sampling.distances.rows() == 40);
  CHECK(A.sampling.distances.cols() == a.num_vertices());
  CHECK(A.embedding.distances.rows() == 40);
  CHECK(A.embedding.mds.points.cols() == 3);
  CHECK(A.normals.rows() == a.num_vertices());
  CHECK(A.unit == Approx(std::sqrt(surface_area(a))));
  CHECK(A.components.pieces == 1);
  REQUIRE(A.solver);
  CHECK(A.solver->num_vertices() == a.num_vertices());
  // the Laplace-Beltrami basis of the spectral refinement: laplace_basis() of the component, once
  const LaplaceBasis basis = laplace_basis(cotan_laplacian(a, A.components.mask), detail::basis_options(o));
  REQUIRE(A.basis.functions.cols() == detail::basis_options(o).size);
  CHECK((A.basis.functions.array() == basis.functions.array()).all());
  CHECK((A.basis.values.array() == basis.values.array()).all());
  CHECK(A.basis.vertices == basis.vertices);
  PipelineOptions off = o;
  off.zoomout.final_size = 0;
  const PreparedShape A_off = prepare_shape(a, off);
  CHECK(A_off.basis.functions.size() == 0);
  CHECK(A_off.basis_seconds == 0);
  CHECK_NOTHROW(match_prepared(A_off, A_off, off));
  // a shape prepared for another basis size than the pair's options: a clear error
  CHECK_THROWS_WITH(match_prepared(A, A_off, o), Catch::Contains("target shape has a Laplace-Beltrami basis of 0"));
  off.zoomout.final_size = 200;  // above the verification's residual size (150): a larger basis
  CHECK_THROWS_WITH(match_prepared(A, A, off), Catch::Contains("source shape has a Laplace-Beltrami basis of 150"));
  // every stage that reads the basis sizes it: a polish (or a verification screening) above the
  // other sizes gets a basis that large rather than being clamped silently to a smaller one
  PipelineOptions wide = o;
  wide.polish.final_size = 180;
  CHECK(detail::basis_options(wide).size == 180);
  const PreparedShape A_wide = prepare_shape(a, wide);
  CHECK(A_wide.basis.functions.cols() == 180);
  CHECK_THROWS_WITH(match_prepared(A, A, wide), Catch::Contains("the options ask for 180"));
  wide = o;
  wide.verification.screening.final_size = 170;
  CHECK(detail::basis_options(wide).size == 170);
  wide.verification.max_candidates = 1;  // no verification: its sizes do not count
  CHECK(detail::basis_options(wide).size == detail::basis_options(PipelineOptions{}).size);
  wide = o;
  wide.zoomout.final_size = 0;  // no spectral refinement: no basis, whatever the polish asks
  wide.polish.final_size = 180;
  CHECK(detail::basis_options(wide).size == 0);
  // a target without its solver cannot be refined: a clear error, not a crash
  PreparedShape no_solver = A;
  no_solver.solver.reset();
  CHECK_THROWS_WITH(match_prepared(A, no_solver, o), Catch::Contains("no geodesic solver"));
  o.refinement.iterations = 0;
  CHECK_NOTHROW(match_prepared(A, no_solver, o));
  Mesh bad = a;
  bad.V(0, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(prepare_shape(bad, o, "bad.off"), InvalidInputError);
  CHECK_THROWS_WITH(prepare_shape(bad, o, "bad.off"), Catch::Contains("bad.off"));
}

TEST_CASE("TOSCA 5k regression pairs: correct, not flipped, accurate", "[pipeline][data]") {
  const std::string root = sc_test::shared_data("tosca_r5k");
  if (root.empty()) SC_SKIP("../shared/data/tosca_r5k not found");
  // victoria0 -> victoria17: a human whose first solutions are mixed (parts mirrored, orientation
  // vote near 0); it comes out right only through the orientation-filtered reassignment
  for (const auto& pair : std::vector<std::pair<std::string, std::string>>{
           {"cat0", "cat1"}, {"centaur0", "centaur1"}, {"victoria0", "victoria17"}}) {
    const Mesh a = read_mesh(root + "/meshes/" + pair.first + ".off.gz");
    const Mesh b = read_mesh(root + "/meshes/" + pair.second + ".off.gz");
    PipelineOptions o;
    o.threads = 2;
    const MatchResult r = match(a, b, o);
    GroundTruth gt;
    gt.src = read_index_list(root + "/corres/" + pair.first + ".vts", true);
    gt.dst = read_index_list(root + "/corres/" + pair.second + ".vts", true);
    gt.dst_sym = read_index_list(root + "/corres/" + pair.second + ".sym.vts", true);
    const GeodesicSolver solver(b);
    // a fixed subset keeps the test fast
    GroundTruth sub;
    for (size_t k = 0; k < gt.size(); k += 10) {
      sub.src.push_back(gt.src[k]);
      sub.dst.push_back(gt.dst[k]);
      sub.dst_sym.push_back(gt.dst_sym[k]);
    }
    const Evaluation ev = evaluate_map(r.map, sub, solver, surface_area(b), 2);
    INFO(pair.first << " -> " << pair.second << ": mean " << ev.mean << ", direct " << ev.mean_direct
                    << ", mirrored " << ev.mean_mirrored);
    CHECK_FALSE(ev.flipped);
    CHECK(ev.mean < 0.06);
  }
}

TEST_CASE("the bundled default pair is the generated creature, and its map is accurate", "[pipeline][demo]") {
  const Mesh a = read_mesh(std::string(SC_SOURCE_DIR) + "/data/creature_a.off");
  const Mesh b = read_mesh(std::string(SC_SOURCE_DIR) + "/data/creature_b.off");
  // data/ holds exactly what make_default_pair generates (apps/make_default_pair.cpp)
  const Mesh ga = procedural::creature(4, 0.3, -0.2, 0.2), gb = procedural::creature(4, -0.7, 0.6, -0.5);
  REQUIRE(a.F == ga.F);
  CHECK((a.V - ga.V).cwiseAbs().maxCoeff() < 1e-12);
  CHECK((b.V - gb.V).cwiseAbs().maxCoeff() < 1e-12);
  PipelineOptions o;  // the demo's defaults
  o.threads = 2;
  const MatchResult r = match(a, b, o);
  const double err = mean_identity_error(b, r.map);
  INFO("mean geodesic error " << err);
  CHECK(err < 0.03);  // the demo promises an accurate map (0.008 at the time of writing)
  CHECK(r.warnings.empty());
}
