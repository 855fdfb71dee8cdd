// paper_options() and describe_options() (pipeline.h): the --paper preset and the options line
// written into every map's header.
#include <spectral_corr/pipeline.h>

#include <catch2/catch.hpp>
#include <functional>
#include <set>
#include <string>
#include <utility>
#include <vector>

using namespace spectral_corr;

namespace {
/// Every result-affecting field of PipelineOptions, with a change of it. A field added to the
/// options belongs here too (threads and progress do not affect the result and are left out).
std::vector<std::pair<std::string, std::function<void(PipelineOptions&)>>> result_affecting_changes() {
  return {
      {"geodesics", [](PipelineOptions& o) { o.geodesics = GeodesicMethod::Exact; }},
      {"geodesics direct", [](PipelineOptions& o) { o.geodesics = GeodesicMethod::HeatDirect; }},
      {"num_samples", [](PipelineOptions& o) { o.num_samples = 300; }},
      {"radius_factor", [](PipelineOptions& o) { o.radius_factor = 0.02; }},
      {"radius_factor, 5th digit", [](PipelineOptions& o) { o.radius_factor = 0.02001; }},
      {"seed", [](PipelineOptions& o) { o.seed = 1; }},
      {"alignment.normalize_scale", [](PipelineOptions& o) { o.alignment.normalize_scale = false; }},
      {"alignment.test_axis_orders", [](PipelineOptions& o) { o.alignment.test_axis_orders = false; }},
      {"geodesic_scale", [](PipelineOptions& o) { o.geodesic_scale = false; }},
      {"hypotheses", [](PipelineOptions& o) { o.hypotheses = 3; }},
      {"candidates.k", [](PipelineOptions& o) { o.candidates.k = 6; }},
      {"affinity.c_factor", [](PipelineOptions& o) { o.affinity.c_factor = 2.6; }},
      {"affinity.c_factor, 5th digit", [](PipelineOptions& o) { o.affinity.c_factor = 2.5004; }},
      {"affinity.neighbourhood_factor", [](PipelineOptions& o) { o.affinity.neighbourhood_factor = 4.0; }},
      {"affinity.relative_tolerance", [](PipelineOptions& o) { o.affinity.relative_tolerance = 0.05; }},
      {"affinity.diagonal", [](PipelineOptions& o) { o.affinity.diagonal = 0.1; }},
      {"solve.eigen.max_iterations", [](PipelineOptions& o) { o.solve.eigen.max_iterations = 50; }},
      {"solve.eigen.tolerance", [](PipelineOptions& o) { o.solve.eigen.tolerance = 1e-6; }},
      {"solve.eigen.subspace_size", [](PipelineOptions& o) { o.solve.eigen.subspace_size = 30; }},
      {"solve.eigen.dense_below", [](PipelineOptions& o) { o.solve.eigen.dense_below = 16; }},
      {"solve.assignment.min_relative_score", [](PipelineOptions& o) { o.solve.assignment.min_relative_score = 0.1; }},
      {"solve.orientation.neighbours", [](PipelineOptions& o) { o.solve.orientation.neighbours = 8; }},
      {"solve.orientation.skip", [](PipelineOptions& o) { o.solve.orientation.skip = 1; }},
      {"reassignment.rounds", [](PipelineOptions& o) { o.reassignment.rounds = 1; }},
      {"reassignment.orientation_rounds", [](PipelineOptions& o) { o.reassignment.orientation_rounds = 1; }},
      {"reassignment.orientation_consistency_factor",
       [](PipelineOptions& o) { o.reassignment.orientation_consistency_factor = 1.5; }},
      {"symmetry.max_self_maps", [](PipelineOptions& o) { o.symmetry.max_self_maps = 1; }},
      {"symmetry.self_alignments", [](PipelineOptions& o) { o.symmetry.self_alignments = 4; }},
      {"symmetry.min_mean_displacement", [](PipelineOptions& o) { o.symmetry.min_mean_displacement = 3.0; }},
      {"symmetry.min_seeds", [](PipelineOptions& o) { o.symmetry.min_seeds = 8; }},
      {"symmetry.opposite_rounds", [](PipelineOptions& o) { o.symmetry.opposite_rounds = 1; }},
      {"symmetry.improve_best", [](PipelineOptions& o) { o.symmetry.improve_best = 0; }},
      {"selection.prefer_orientation_preserving",
       [](PipelineOptions& o) { o.selection.prefer_orientation_preserving = false; }},
      {"selection.consistency_factor", [](PipelineOptions& o) { o.selection.consistency_factor = 1.5; }},
      {"refinement.iterations", [](PipelineOptions& o) { o.refinement.iterations = 3; }},
      {"refinement.neighbours", [](PipelineOptions& o) { o.refinement.neighbours = 100; }},
      {"refinement.inverse_distance_weights", [](PipelineOptions& o) { o.refinement.inverse_distance_weights = false; }},
      {"refinement.search_factor", [](PipelineOptions& o) { o.refinement.search_factor = 2.0; }},
      {"dense.num_anchors", [](PipelineOptions& o) { o.dense.num_anchors = 8; }},
      {"dense.slack_factor", [](PipelineOptions& o) { o.dense.slack_factor = 3.0; }},
      {"reassignment.hypotheses", [](PipelineOptions& o) { o.reassignment.hypotheses = 0; }},
      {"zoomout.initial_size", [](PipelineOptions& o) { o.zoomout.initial_size = 10; }},
      {"zoomout.final_size", [](PipelineOptions& o) { o.zoomout.final_size = 60; }},
      {"zoomout.step", [](PipelineOptions& o) { o.zoomout.step = 10; }},
      {"zoomout.fit_vertices", [](PipelineOptions& o) { o.zoomout.fit_vertices = 0; }},
      {"zoomout.approximation", [](PipelineOptions& o) { o.zoomout.approximation = 0.5; }},
      {"zoomout.global_search_size", [](PipelineOptions& o) { o.zoomout.global_search_size = 0; }},
      {"polish.initial_size", [](PipelineOptions& o) { o.polish.initial_size = 60; }},
      {"polish.final_size", [](PipelineOptions& o) { o.polish.final_size = 0; }},
      {"polish.step", [](PipelineOptions& o) { o.polish.step = 10; }},
      {"polish.fit_vertices", [](PipelineOptions& o) { o.polish.fit_vertices = 2000; }},
      {"polish.approximation", [](PipelineOptions& o) { o.polish.approximation = 0.5; }},
      {"polish.global_search_size", [](PipelineOptions& o) { o.polish.global_search_size = 0; }},
      {"flip_free.enabled", [](PipelineOptions& o) { o.flip_free.enabled = false; }},
      {"flip_free.descriptors.size", [](PipelineOptions& o) { o.flip_free.descriptors.size = 40; }},
      {"flip_free.descriptors.descriptors.basis_size",
       [](PipelineOptions& o) { o.flip_free.descriptors.descriptors.basis_size = 50; }},
      {"flip_free.margin", [](PipelineOptions& o) { o.flip_free.margin = 0.2; }},
      {"flip_free.refinement_step", [](PipelineOptions& o) { o.flip_free.refinement_step = 5; }},
      {"flip_free.screening_global_size", [](PipelineOptions& o) { o.flip_free.screening_global_size = 0; }},
      {"flip_free.screening_max_vertices", [](PipelineOptions& o) { o.flip_free.screening_max_vertices = 100; }},
      {"flip_free.curvature_margin", [](PipelineOptions& o) { o.flip_free.curvature_margin = 0.0; }},
      {"flip_free.curvature_residual_ratio", [](PipelineOptions& o) { o.flip_free.curvature_residual_ratio = 3.0; }},
      {"flip_free.curvature.smoothing", [](PipelineOptions& o) { o.flip_free.curvature.smoothing = 1e-3; }},
      {"flip_free.curvature_veto", [](PipelineOptions& o) { o.flip_free.curvature_veto = false; }},
      {"verification.max_candidates", [](PipelineOptions& o) { o.verification.max_candidates = 2; }},
      {"verification.consistency_band", [](PipelineOptions& o) { o.verification.consistency_band = 0.8; }},
      {"verification.margin", [](PipelineOptions& o) { o.verification.margin = 0.2; }},
      {"verification.screening.initial_size", [](PipelineOptions& o) { o.verification.screening.initial_size = 10; }},
      {"verification.screening.step", [](PipelineOptions& o) { o.verification.screening.step = 5; }},
      {"verification.screening.final_size", [](PipelineOptions& o) { o.verification.screening.final_size = 60; }},
      {"verification.residual_size", [](PipelineOptions& o) { o.verification.residual_size = 90; }},
      {"verification.twin_separation", [](PipelineOptions& o) { o.verification.twin_separation = 0.3; }},
      {"verification.twin_margin", [](PipelineOptions& o) { o.verification.twin_margin = 0.2; }},
      {"verification.twin_curvature", [](PipelineOptions& o) { o.verification.twin_curvature = false; }},
      {"verification.joint", [](PipelineOptions& o) { o.verification.joint = false; }},
      {"verification.joint_margin", [](PipelineOptions& o) { o.verification.joint_margin = 0.2; }},
      {"verification.curvature_keep", [](PipelineOptions& o) { o.verification.curvature_keep = 0.5; }},
      {"verification.screening.global_search_size",
       [](PipelineOptions& o) { o.verification.screening.global_search_size = 0; }},
      {"proxy.max_vertices", [](PipelineOptions& o) { o.proxy.max_vertices = 0; }},
      {"proxy.vertices", [](PipelineOptions& o) { o.proxy.vertices = 3000; }},
  };
}

/// Names of the result-affecting fields in which a and b differ.
std::set<std::string> differing_fields(const PipelineOptions& a, const PipelineOptions& b) {
  std::set<std::string> out;
  // each field written once: its path is its name in the change list above
#define SC_COMPARE(field) \
  if (!(a.field == b.field)) out.insert(#field)
  SC_COMPARE(geodesics);
  SC_COMPARE(num_samples);
  SC_COMPARE(radius_factor);
  SC_COMPARE(seed);
  SC_COMPARE(alignment.normalize_scale);
  SC_COMPARE(alignment.test_axis_orders);
  SC_COMPARE(geodesic_scale);
  SC_COMPARE(hypotheses);
  SC_COMPARE(candidates.k);
  SC_COMPARE(affinity.c_factor);
  SC_COMPARE(affinity.neighbourhood_factor);
  SC_COMPARE(affinity.relative_tolerance);
  SC_COMPARE(affinity.diagonal);
  SC_COMPARE(solve.eigen.max_iterations);
  SC_COMPARE(solve.eigen.tolerance);
  SC_COMPARE(solve.eigen.subspace_size);
  SC_COMPARE(solve.eigen.dense_below);
  SC_COMPARE(solve.assignment.min_relative_score);
  SC_COMPARE(solve.orientation.neighbours);
  SC_COMPARE(solve.orientation.skip);
  SC_COMPARE(reassignment.rounds);
  SC_COMPARE(reassignment.orientation_rounds);
  SC_COMPARE(reassignment.orientation_consistency_factor);
  SC_COMPARE(symmetry.max_self_maps);
  SC_COMPARE(symmetry.self_alignments);
  SC_COMPARE(symmetry.min_mean_displacement);
  SC_COMPARE(symmetry.min_seeds);
  SC_COMPARE(symmetry.opposite_rounds);
  SC_COMPARE(symmetry.improve_best);
  SC_COMPARE(selection.prefer_orientation_preserving);
  SC_COMPARE(selection.consistency_factor);
  SC_COMPARE(refinement.iterations);
  SC_COMPARE(refinement.neighbours);
  SC_COMPARE(refinement.inverse_distance_weights);
  SC_COMPARE(refinement.search_factor);
  SC_COMPARE(dense.num_anchors);
  SC_COMPARE(dense.slack_factor);
  SC_COMPARE(reassignment.hypotheses);
  SC_COMPARE(zoomout.initial_size);
  SC_COMPARE(zoomout.final_size);
  SC_COMPARE(zoomout.step);
  SC_COMPARE(zoomout.fit_vertices);
  SC_COMPARE(zoomout.approximation);
  SC_COMPARE(zoomout.global_search_size);
  SC_COMPARE(polish.initial_size);
  SC_COMPARE(polish.final_size);
  SC_COMPARE(polish.step);
  SC_COMPARE(polish.fit_vertices);
  SC_COMPARE(polish.approximation);
  SC_COMPARE(polish.global_search_size);
  SC_COMPARE(flip_free.enabled);
  SC_COMPARE(flip_free.descriptors.size);
  SC_COMPARE(flip_free.descriptors.descriptors.basis_size);
  SC_COMPARE(flip_free.margin);
  SC_COMPARE(flip_free.refinement_step);
  SC_COMPARE(flip_free.screening_global_size);
  SC_COMPARE(flip_free.screening_max_vertices);
  SC_COMPARE(flip_free.curvature_margin);
  SC_COMPARE(flip_free.curvature_residual_ratio);
  SC_COMPARE(flip_free.curvature.smoothing);
  SC_COMPARE(flip_free.curvature_veto);
  SC_COMPARE(verification.max_candidates);
  SC_COMPARE(verification.consistency_band);
  SC_COMPARE(verification.margin);
  SC_COMPARE(verification.screening.initial_size);
  SC_COMPARE(verification.screening.step);
  SC_COMPARE(verification.screening.final_size);
  SC_COMPARE(verification.screening.global_search_size);
  SC_COMPARE(verification.residual_size);
  SC_COMPARE(verification.twin_separation);
  SC_COMPARE(verification.twin_margin);
  SC_COMPARE(verification.twin_curvature);
  SC_COMPARE(verification.joint);
  SC_COMPARE(verification.joint_margin);
  SC_COMPARE(verification.curvature_keep);
  SC_COMPARE(proxy.max_vertices);
  SC_COMPARE(proxy.vertices);
#undef SC_COMPARE
  return out;
}
}  // namespace

TEST_CASE("the field comparison of this test sees every listed change", "[pipeline_options]") {
  // guards the two lists above against each other
  for (const auto& change : result_affecting_changes()) {
    PipelineOptions o;
    change.second(o);
    INFO(change.first);
    CHECK(differing_fields(o, PipelineOptions{}).size() == 1);
  }
}

TEST_CASE("paper_options sets exactly the paper's switches", "[pipeline_options]") {
  const PipelineOptions d, p = paper_options();
  const std::set<std::string> expected = {"affinity.neighbourhood_factor", "geodesic_scale",
                                          "hypotheses",                   "reassignment.rounds",
                                          "reassignment.orientation_rounds", "symmetry.max_self_maps", "symmetry.opposite_rounds",
                                          "selection.prefer_orientation_preserving", "refinement.iterations",
                                          "zoomout.final_size", "flip_free.enabled",
                                          "verification.max_candidates"};
  CHECK(differing_fields(p, d) == expected);
  CHECK(p.affinity.neighbourhood_factor == 0.0);  // global affinity: every pair interacts
  CHECK_FALSE(p.geodesic_scale);                  // sqrt(area) scale
  CHECK(p.hypotheses == 1);
  CHECK(p.reassignment.rounds == 0);
  CHECK(p.reassignment.orientation_rounds == 0);
  CHECK(p.symmetry.max_self_maps == 0);
  CHECK(p.symmetry.opposite_rounds == 0);
  CHECK_FALSE(p.selection.prefer_orientation_preserving);
  CHECK(p.refinement.iterations == 0);
  CHECK_FALSE(p.flip_free.enabled);
  // switches the defaults already have at the paper's values stay there
  CHECK(p.affinity.relative_tolerance == 0.0);
  CHECK(p.affinity.diagonal == 0.0);
  CHECK(p.solve.assignment.min_relative_score == 0.0);
  CHECK(p.alignment.normalize_scale);

  SECTION("on top of a base: the base's other fields are kept") {
    PipelineOptions base;
    base.num_samples = 123;
    base.seed = 7;
    base.threads = 1;
    base.candidates.k = 9;
    base.affinity.c_factor = 3.0;
    base.geodesics = GeodesicMethod::Exact;
    base.hypotheses = 5;  // a paper switch: overridden
    const PipelineOptions q = paper_options(base);
    CHECK(differing_fields(q, base) == expected);
    CHECK(q.num_samples == 123);
    CHECK(q.seed == 7u);
    CHECK(q.threads == 1);
    CHECK(q.candidates.k == 9);
    CHECK(q.affinity.c_factor == 3.0);
    CHECK(q.geodesics == GeodesicMethod::Exact);
    CHECK(q.hypotheses == 1);
  }
  SECTION("idempotent") { CHECK(differing_fields(paper_options(p), p).empty()); }
}

TEST_CASE("describe_options: the same options give the same line", "[pipeline_options]") {
  const PipelineOptions a, b;
  CHECK(describe_options(a) == describe_options(b));
  CHECK(!describe_options(a).empty());
  CHECK(describe_options(a).find('\n') == std::string::npos);  // one header line
  CHECK(describe_options(paper_options()) != describe_options(a));
}

TEST_CASE("describe_options changes with every result-affecting option", "[pipeline_options]") {
  const std::string base = describe_options(PipelineOptions{});
  std::set<std::string> lines = {base};
  for (const auto& change : result_affecting_changes()) {
    PipelineOptions o;
    change.second(o);
    const std::string line = describe_options(o);
    INFO(change.first << ": " << line);
    CHECK(line != base);
    CHECK(lines.insert(line).second);  // and differently from every other single change
  }
}

TEST_CASE("describe_options does not depend on threads or progress", "[pipeline_options]") {
  PipelineOptions o;
  const std::string base = describe_options(o);
  for (int t : {0, 1, 2, 64}) {
    o.threads = t;
    CHECK(describe_options(o) == base);
  }
  o.progress = [](const std::string&) {};
  CHECK(describe_options(o) == base);
  // also on top of non-default options
  PipelineOptions p = paper_options();
  p.num_samples = 77;
  const std::string paper_line = describe_options(p);
  p.threads = 3;
  CHECK(describe_options(p) == paper_line);
}
