#include <spectral_corr/pipeline.h>

#include <chrono>
#include <cstdio>
#include <memory>

namespace spectral_corr {

namespace {
std::string fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}
}  // namespace

std::string describe_options(const PipelineOptions& o) {
  return "samples=" + std::to_string(o.num_samples) + " radius=" + fixed(o.radius_factor, 4) +
         " k=" + std::to_string(o.candidates.k) + " c=" + fixed(o.affinity.c_factor, 3) +
         " neighbourhood=" + fixed(o.affinity.neighbourhood_factor, 2) +
         " relative_tolerance=" + fixed(o.affinity.relative_tolerance, 3) +
         (o.geodesic_scale ? " geodesic_scale" : " area_scale") + " geodesics=" + to_string(o.geodesics) +
         " hypotheses=" + std::to_string(o.hypotheses) + " reassign=" + std::to_string(o.reassignment.rounds) +
         " orient_rounds=" + std::to_string(o.reassignment.orientation_rounds) +
         " symmetry_maps=" + std::to_string(o.symmetry.max_self_maps) +
         " self_alignments=" + std::to_string(o.symmetry.self_alignments) +
         " prefer_orientation=" + (o.selection.prefer_orientation_preserving ? "1" : "0") +
         " refine=" + std::to_string(o.refinement.iterations) +
         " refine_neighbours=" + std::to_string(o.refinement.neighbours) +
         (o.refinement.inverse_distance_weights ? "" : " refine_unweighted") +
         " dense_anchors=" + std::to_string(o.dense.num_anchors) +
         " orient=" + std::to_string(o.solve.orientation.neighbours) + "/" + std::to_string(o.solve.orientation.skip) +
         " seed=" + std::to_string(o.seed);
}

MatchResult match(const Mesh& src, const Mesh& dst, const PipelineOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_mesh(src, "source mesh");
  validate_mesh(dst, "target mesh");
  if (options.progress) options.progress("building geodesic solvers (" + to_string(options.geodesics) + ")");
  // The two factorizations are independent: build them side by side when threads allow.
  std::unique_ptr<GeodesicSolver> src_solver, dst_solver;
  parallel_invoke(
      resolve_threads(options.threads) >= 2,
      [&] { src_solver = std::make_unique<GeodesicSolver>(src, options.geodesics); },
      [&] { dst_solver = std::make_unique<GeodesicSolver>(dst, options.geodesics); });
  const double setup = detail::seconds_since(t0);
  MatchResult result = match_with(src, *src_solver, dst, *dst_solver, options);
  result.timings.geodesic_setup = setup;
  result.timings.total += setup;
  return result;
}

}  // namespace spectral_corr
