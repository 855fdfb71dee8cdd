#include <spectral_corr/pipeline.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <memory>

namespace spectral_corr {

namespace {
/// Shortest decimal that reads back as exactly \p x: two options print alike only if equal.
std::string num(double x) {
  char buf[64];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(buf, sizeof buf, "%.*g", digits, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}
std::string flag(bool b) { return b ? "1" : "0"; }
}  // namespace

std::string describe_options(const PipelineOptions& o) {
  // every field of PipelineOptions except threads and progress (tests/pipeline_options_test.cpp)
  return "samples=" + std::to_string(o.num_samples) + " radius=" + num(o.radius_factor) +
         " k=" + std::to_string(o.candidates.k) + " c=" + num(o.affinity.c_factor) +
         " neighbourhood=" + num(o.affinity.neighbourhood_factor) +
         " relative_tolerance=" + num(o.affinity.relative_tolerance) + " diagonal=" + num(o.affinity.diagonal) +
         (o.geodesic_scale ? " geodesic_scale" : " area_scale") + " geodesics=" + to_string(o.geodesics) +
         " normalize_scale=" + flag(o.alignment.normalize_scale) + " axis_orders=" + flag(o.alignment.test_axis_orders) +
         " hypotheses=" + std::to_string(o.hypotheses) +
         " eigen=" + std::to_string(o.solve.eigen.max_iterations) + "/" + num(o.solve.eigen.tolerance) + "/" +
         std::to_string(o.solve.eigen.subspace_size) + "/" + std::to_string(o.solve.eigen.dense_below) +
         " min_score=" + num(o.solve.assignment.min_relative_score) +
         " reassign=" + std::to_string(o.reassignment.rounds) +
         " orient_rounds=" + std::to_string(o.reassignment.orientation_rounds) +
         " orient_factor=" + num(o.reassignment.orientation_consistency_factor) +
         " improved_hypotheses=" + std::to_string(o.reassignment.hypotheses) +
         " symmetry_maps=" + std::to_string(o.symmetry.max_self_maps) +
         " self_alignments=" + std::to_string(o.symmetry.self_alignments) +
         " min_displacement=" + num(o.symmetry.min_mean_displacement) +
         " min_seeds=" + std::to_string(o.symmetry.min_seeds) +
         " opposite_rounds=" + std::to_string(o.symmetry.opposite_rounds) +
         " improved_compositions=" + std::to_string(o.symmetry.improve_best) +
         " prefer_orientation=" + flag(o.selection.prefer_orientation_preserving) +
         " select_factor=" + num(o.selection.consistency_factor) +
         " verify=" + std::to_string(o.verification.max_candidates) + ":" + num(o.verification.consistency_band) +
         ":" + num(o.verification.margin) + ":" + std::to_string(o.verification.screening.initial_size) + ":" +
         std::to_string(o.verification.screening.step) + ":" + std::to_string(o.verification.screening.final_size) +
         "/" + std::to_string(o.verification.screening.global_search_size) + ":" +
         std::to_string(o.verification.residual_size) + ":" + num(o.verification.twin_separation) + ":" +
         num(o.verification.twin_margin) + ":" + flag(o.verification.twin_curvature) +
         (o.verification.joint ? ":joint" + num(o.verification.joint_margin) + "/" + num(o.verification.curvature_keep)
                               : "") +
         " refine=" + std::to_string(o.refinement.iterations) +
         " refine_neighbours=" + std::to_string(o.refinement.neighbours) +
         (o.refinement.inverse_distance_weights ? "" : " refine_unweighted") +
         " refine_search=" + num(o.refinement.search_factor) +
         " dense_anchors=" + std::to_string(o.dense.num_anchors) + " dense_slack=" + num(o.dense.slack_factor) +
         " zoomout=" + std::to_string(o.zoomout.initial_size) + ":" + std::to_string(o.zoomout.step) + ":" +
         std::to_string(o.zoomout.final_size) + "/" + std::to_string(o.zoomout.fit_vertices) + "/" +
         num(o.zoomout.approximation) + "/" + std::to_string(o.zoomout.global_search_size) +
         " polish=" + std::to_string(o.polish.initial_size) + ":" + std::to_string(o.polish.step) + ":" +
         std::to_string(o.polish.final_size) + "/" + std::to_string(o.polish.fit_vertices) + "/" +
         num(o.polish.approximation) + "/" + std::to_string(o.polish.global_search_size) +
         (o.extrinsic.iterations > 0
              ? " extrinsic=" + std::to_string(o.extrinsic.iterations) + ":" + std::to_string(o.extrinsic.rigidity_steps) +
                    ":" + num(o.extrinsic.initial_data_weight) + ":" + num(o.extrinsic.final_data_weight) + ":" +
                    num(o.extrinsic.normal_weight) + ":" + num(o.extrinsic.min_edge_weight)
              : " extrinsic=0") +
         " flip_free=" + flag(o.flip_free.enabled) + ":" + std::to_string(o.flip_free.descriptors.size) + ":" +
         std::to_string(o.flip_free.descriptors.descriptors.basis_size) + ":" + num(o.flip_free.margin) + ":" +
         std::to_string(o.flip_free.refinement_step) + "/" + std::to_string(o.flip_free.screening_global_size) + "/" +
         std::to_string(o.flip_free.screening_max_vertices) + "/" + num(o.flip_free.curvature_margin) + ":" +
         num(o.flip_free.curvature_residual_ratio) + ":" + num(o.flip_free.curvature.smoothing) + ":" +
         flag(o.flip_free.curvature_veto) +
         " orient=" + std::to_string(o.solve.orientation.neighbours) + "/" + std::to_string(o.solve.orientation.skip) +
         " seed=" + std::to_string(o.seed) + " proxy=" + std::to_string(o.proxy.max_vertices) + ":" +
         std::to_string(o.proxy.vertices);
}

namespace {

/// prepare_shape() of a mesh that passed validate_mesh(mesh, where).
PreparedShape prepare_validated_shape(const Mesh& mesh, const PipelineOptions& options, const std::string& where,
                                      std::chrono::steady_clock::time_point t0) {
  // validate_mesh() judges zero area relative to the mesh's own scale; the pipeline measures in
  // sqrt(area), which underflows to 0 for coordinates around 1e-160 and below
  if (!(surface_area(mesh) > 0)) {
    char largest[32];
    std::snprintf(largest, sizeof largest, "%.3g", mesh.V.cwiseAbs().maxCoeff());
    throw InvalidInputError(where + ": its surface area is 0 in double precision (coordinates too small: the " +
                            "largest is " + largest + "); scale the mesh up");
  }
  ProxyMesh proxy;
  // Only vertices of faces count: unreferenced ones are never matched (and no decimation can
  // remove them), so 12000 stray points beside a 2.5k-vertex surface used to send it through a
  // proxy that collapsed the surface to 4 vertices.
  const Eigen::Index surface_vertices = referenced_vertex_count(mesh);
  const bool decimate = options.proxy.max_vertices > 0 && surface_vertices > options.proxy.max_vertices;
  const auto t_proxy = std::chrono::steady_clock::now();
  if (decimate) {
    if (options.progress)
      options.progress(where + ": decimating " + std::to_string(surface_vertices) + " vertices to a proxy of " +
                       std::to_string(options.proxy.vertices));
    proxy = decimate_to_proxy(mesh, options.proxy.vertices);
    validate_mesh(proxy.mesh, where + " (its decimated proxy)");
  }
  const double proxy_seconds = decimate ? detail::seconds_since(t_proxy) : 0.0;
  const Mesh& matched = decimate ? proxy.mesh : mesh;
  auto solver = std::make_shared<const GeodesicSolver>(matched, options.geodesics);
  const double setup = detail::seconds_since(t0) - proxy_seconds;
  PreparedShape out = prepare_shape_with<GeodesicSolver>(matched, std::move(solver), options);
  out.proxy = std::move(proxy.lift);
  out.proxy_seconds = proxy_seconds;
  out.setup_seconds = setup;
  return out;
}

}  // namespace

PreparedShape prepare_shape(const Mesh& mesh, const PipelineOptions& options, const std::string& where) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_mesh(mesh, where);
  return prepare_validated_shape(mesh, options, where, t0);
}

MatchResult match_prepared(const PreparedShape& src, const PreparedShape& dst, const PipelineOptions& options) {
  return match_prepared_with(src, dst, options);
}

MatchResult match_prepared(PreparedShape&& src, PreparedShape&& dst, const PipelineOptions& options) {
  return match_prepared_with(std::move(src), std::move(dst), options);
}

MatchResult match(const Mesh& src, const Mesh& dst, const PipelineOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  // Both checked before any work (an invalid target must not wait for the source's
  // preparation); side by side, the source's error first.
  parallel_invoke(
      resolve_threads(options.threads) >= 2, [&] { validate_mesh(src, "source mesh"); },
      [&] { validate_mesh(dst, "target mesh"); });
  if (options.progress)
    options.progress("building geodesic solvers (" + to_string(options.geodesics) + "), sampling base vertices" +
                     (options.zoomout.final_size > 0 ? ", Laplace-Beltrami bases" : ""));
  // The two shapes are independent: prepare them side by side when threads allow.
  PreparedShape S, T;
  parallel_invoke(
      resolve_threads(options.threads) >= 2, [&] { S = prepare_validated_shape(src, options, "source mesh", std::chrono::steady_clock::now()); },
      [&] { T = prepare_validated_shape(dst, options, "target mesh", std::chrono::steady_clock::now()); });
  const double proxy = std::max(S.proxy_seconds, T.proxy_seconds);
  const double setup = std::max(S.setup_seconds, T.setup_seconds);
  const double sampling = std::max(S.sampling_seconds, T.sampling_seconds);
  const double basis = std::max(S.basis_seconds, T.basis_seconds);
  const double prepared = detail::seconds_since(t0);
  MatchResult result = match_prepared(std::move(S), std::move(T), options);
  result.timings.proxy += proxy;
  result.timings.geodesic_setup = setup;
  result.timings.sampling = sampling;
  result.timings.spectral_refinement += basis;  // the bases are computed per shape
  result.timings.total += prepared;
  return result;
}

}  // namespace spectral_corr
