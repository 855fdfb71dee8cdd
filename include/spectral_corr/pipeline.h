#pragma once
/// \file pipeline.h
/// \brief The whole method wired together, one stage header per step:
/// sample (sampling.h) → embed and align (embedding.h) → solve each hypothesis (candidates.h,
/// spectral_solve.h) → improve by reassignment, then by orientation (reassignment.h) → compose
/// with the source's symmetries (symmetry.h) → choose (selection.h) → refine the anchors
/// (refinement.h) → dense map (dense_map.h) → spectral refinement (zoomout.h) → flip-free choice
/// (map_choice.h) → polish (a second ZoomOut) → extrinsic refinement (extrinsic_refinement.h) →
/// lift to the given meshes when they were matched through proxies (proxy.h; prepare_shape()
/// decimates meshes above PipelineOptions::proxy.max_vertices). The dense verification
/// (verification.h) judges the best solutions before the anchors are refined.
///
/// Each shape's own work (solver, sampling, MDS, normals: prepared_shape.h) is split from the work
/// on the pair: `prepare_shape()` once per shape, then `match_prepared()` for every pair it is in
/// (the batch CLI, match_many.h). `match()` is exactly prepare_shape() of both plus
/// match_prepared(), with the CGAL geodesic solver chosen in the options. `match_with()` is the
/// same pipeline over any geodesic solver type (compile-time swap: a test double, another library).
/// This file only wires: every computation lives in a stage header with its own options.

#include <spectral_corr/affinity.h>
#include <spectral_corr/candidates.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/dense_map.h>
#include <spectral_corr/embedding.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/map_choice.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/prepared_shape.h>
#include <spectral_corr/proxy.h>
#include <spectral_corr/extrinsic_refinement.h>
#include <spectral_corr/reassignment.h>
#include <spectral_corr/refinement.h>
#include <spectral_corr/sampling.h>
#include <spectral_corr/selection.h>
#include <spectral_corr/spectral_solve.h>
#include <spectral_corr/symmetry.h>
#include <spectral_corr/types.h>
#include <spectral_corr/verification.h>
#include <spectral_corr/zoomout.h>
#include <optional>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

namespace spectral_corr {

/// The polishing ZoomOut's defaults (PipelineOptions::polish): 20 to 150 functions in steps of
/// 5, every vertex fitted. Measured (2026-12-20, 8 TOSCA 5k pairs, one per class but two cats,
/// seeded by the polished maps of the earlier default, Euclidean error): a pass from 60 with 2000
/// fit vertices 0.0182 -> 0.0179; from 20 with 2000 0.0173; from 20 with all vertices 0.0167
/// (0.0164 in steps of 5, twice the iterations); on 9 FAUST pairs 0.0165 -> 0.0163. The coarse
/// functional maps of a refined seed fix the layout better than the dense map's did, and the
/// 2000-row fit of the intermediate iterations left part of that gain unused. Steps of 5 instead
/// of 10 (2026-12-21, every shared pair, geodesic error, flips not accepted): TOSCA 5k 0.0148 ->
/// 0.0144 (34 pairs better, 13 worse), TOSCA full resolution 0.0121 -> 0.0117 (28 better, 20
/// worse), FAUST 5k 0.0161 either way (81 better, 80 worse), for ~0.1 s more per pair.
inline ZoomOutOptions polish_defaults() {
  ZoomOutOptions o;
  o.initial_size = 20;
  o.final_size = 150;
  o.step = 5;
  o.fit_vertices = 0;
  return o;
}

/// Every option of the pipeline, one struct per stage. One default per option: the CLI binds
/// its flags to these fields.
struct PipelineOptions {
  /// used by match(): our heat method (heat_geodesics.h), 2-4x faster per source than CGAL's with the
  /// same maps on TOSCA and FAUST 5k (bench/README.md); CGAL's heat and exact methods stay the reference
  GeodesicMethod geodesics = GeodesicMethod::FastHeat;
  int num_samples = default_sample_count;  ///< base vertices per shape; ignored when radius_factor > 0
  /// Sampling radius as a fraction of sqrt(surface area) of each shape (0 = use num_samples).
  double radius_factor = 0.0;
  unsigned seed = 0;  ///< seeds the sampling start vertex
  AlignmentOptions alignment;
  /// Relative scale of the shapes from their mean base-to-base geodesic distance instead of
  /// sqrt(surface area) (see embed_and_align). Used only if alignment.normalize_scale.
  bool geodesic_scale = true;
  /// Alignment hypotheses (best chamfer first) carried through the spectral assignment; 1 = the paper.
  int hypotheses = 8;
  CandidateOptions candidates;
  AffinityOptions affinity;
  SolveOptions solve;                ///< eigensolver, greedy extraction, orientation vote
  ReassignmentOptions reassignment;  ///< plain and oriented reassignment rounds
  SymmetryOptions symmetry;          ///< composition with the source's self-maps (max_self_maps 0 = off)
  SelectionOptions selection;        ///< the choice among the solutions
  /// The solutions nearly as consistent as the chosen one, each extended densely and judged by
  /// the flip-free step's criterion and descriptors (verification.h; needs zoomout on)
  VerificationOptions verification;
  RefinementOptions refinement;
  DenseMapOptions dense;
  ZoomOutOptions zoomout;  ///< spectral refinement of the dense map (final_size 0 = off)
  /// after the spectral refinement: a descriptor functional-map candidate and the choice between
  /// it and the refined map (map_choice.h; needs zoomout on)
  FlipFreeOptions flip_free;
  /// Last, a second ZoomOut seeded by the chosen map (final_size 0 = off; needs zoomout on). A
  /// refined seed fits a better coarse functional map than the dense map did, so ZoomOut moves
  /// further from it: mean direct error TOSCA 5k 0.0189 -> 0.0181 (48 pairs), FAUST 5k
  /// 0.0278 -> 0.0274 (161), and a third pass changes nothing more (bench/results/
  /// polish_2026-12-20.md). Kept unless it fits its functional map worse than its seed (1 of 48
  /// TOSCA and 7 of 161 FAUST pairs keep the seed). It searches globally up to 30 functions, as the
  /// first one does, then moves every image locally, and fits every vertex. A final size above the
  /// other stages' makes the bases that large (detail::basis_options): 200 or 250 functions give
  /// TOSCA 5k 0.0136 / 0.0132 instead of 0.0144 and FAUST nothing, for 1.13x / 1.45x the time
  /// of a pair (bench/results/polish_size_2026-12-21.md).
  ZoomOutOptions polish = polish_defaults();
  /// Last of all, the map refined in space: the source deformed as rigidly as possible towards
  /// its images, each vertex then matched to the nearest target vertex (extrinsic_refinement.h;
  /// iterations 0 = off): each image moved to where the source's neighbours agree it should be,
  /// on the side its normal faces (bench/results/extrinsic_2026-12-21.md). Kept unless its own
  /// criterion is worse than the seed's.
  ExtrinsicRefinementOptions extrinsic;
  /// Meshes above proxy.max_vertices are matched through a decimated proxy, the map lifted back
  /// (proxy.h; prepare_shape() and match(), not the *_with() functions over a caller's solver).
  ProxyOptions proxy;
  int threads = 0;  ///< worker threads for every stage (0 = hardware concurrency); results do not depend on it
  /// Diagnostics: keep every solution's dense map after the verification's screening ZoomOut,
  /// with its verification score (MatchResult::hypothesis_maps); costs one screening per solution
  /// and does not change the map. Needs the spectral refinement on (zoomout.final_size > 0).
  bool keep_hypothesis_maps = false;
  ProgressFn progress;  ///< called with a short line at the start of each stage; may be empty
};

/// The paper's method (Pan & Shapiro) on top of \p base: one alignment hypothesis, the paper's
/// global affinity and area scale, no reassignment, symmetry composition, orientation preference
/// anchor refinement or spectral refinement. The CLI's --paper.
inline PipelineOptions paper_options(PipelineOptions base = {}) {
  base.affinity.neighbourhood_factor = 0.0;
  base.geodesic_scale = false;
  base.hypotheses = 1;
  base.reassignment.rounds = 0;
  base.reassignment.orientation_rounds = 0;
  base.symmetry.max_self_maps = 0;
  base.symmetry.opposite_rounds = 0;
  base.selection.prefer_orientation_preserving = false;
  base.refinement.iterations = 0;
  base.zoomout.final_size = 0;
  base.flip_free.enabled = false;
  base.verification.max_candidates = 0;
  base.extrinsic.iterations = 0;
  return base;
}

/// \brief One line describing every option that changes the result (written into the map's
/// header): same options, same line; no thread count, no timings.
std::string describe_options(const PipelineOptions& options);

/// Per-stage wall time in seconds (assignment: solving, improving, composing and choosing;
/// verification: the dense verification of the best solutions (verification.h); flip_free: the
/// descriptor candidate and curvature fields, computed in the background from the start of the
/// pair's work on two or more threads (so they overlap the assignment, the verification and the
/// refinements), plus the choice; extrinsic: the extrinsic refinement (extrinsic_refinement.h); proxy: decimating the larger of the two meshes, plus the lift).
/// With background work the stages do not add up to the total.
struct StageTimings {
  double geodesic_setup = 0, sampling = 0, embedding = 0, assignment = 0, verification = 0, refinement = 0,
         dense = 0, spectral_refinement = 0, flip_free = 0, extrinsic = 0, proxy = 0, total = 0;
};

/// What was tried for one hypothesis, and the final solution it led to.
struct HypothesisReport {
  double chamfer = 0;              ///< alignment error in normalized units (NaN for a composed one)
  bool mirror = false;             ///< PCA-frame reflection
  bool symmetry_composed = false;  ///< seeded by the best solution (or its twin) composed with a source self-map
  /// the most consistent solution cleaned towards the other orientation (clean_towards_orientation)
  bool opposite_orientation = false;
  int symmetry_seeds = 0;          ///< source base vertices seeded through the self-map (composed ones)
  int reassignments = 0;           ///< kept rounds of plain reassignment
  int orientation_rounds = 0;      ///< kept rounds of orientation-filtered reassignment
  SolveStats solve;                ///< of the final solve
  SolutionScore score;             ///< of the final solution
};

/// The result of match().
struct MatchResult {
  VertexMap map;                   ///< #V(src): target vertex of each source vertex (-1: unmatched)
  std::vector<int> base_src;       ///< matched source base vertices (vertex ids of the given meshes)
  std::vector<int> base_dst;       ///< their target vertices (vertex ids), after refinement
  /// vertices of the proxy each shape was matched through (proxy.h); 0 = matched itself
  int src_proxy_vertices = 0, dst_proxy_vertices = 0;
  std::vector<double> base_score;  ///< eigenvector entry of each matched pair
  int num_src_samples = 0, num_dst_samples = 0;
  double src_radius = 0, dst_radius = 0;  ///< sampling radii (mesh units)
  std::vector<HypothesisReport> hypotheses;
  int chosen_hypothesis = 0;       ///< index into hypotheses
  /// the flip-free step (map_choice.h) replaced the refined map by the descriptor functional map's
  bool descriptor_map_chosen = false;
  bool descriptor_map_chosen_by_curvature = false;  ///< ... by its curvature error, not its residual
  bool descriptor_map_vetoed_by_curvature = false;  ///< its lower residual lost to its curvature error
  /// curvature_error of the refined map and of the descriptor candidate (empty when not computed)
  std::vector<double> flip_free_curvature_errors;
  /// The extrinsic refinement (extrinsic_refinement.h; not run: all zero and false): its
  /// criterion for the map it was given and for its refined map, whether it kept the map it was
  /// given (rejected), and how many source vertices changed their image.
  double extrinsic_seed_energy = 0, extrinsic_energy = 0;
  bool extrinsic_rejected = false;
  int extrinsic_changed = 0;
  /// The solutions the dense verification judged (verification.h), the selection's choice first;
  /// empty when it did not run (off, or no other solution was nearly as consistent).
  struct VerifiedSolution {
    int hypothesis = 0;    ///< index into hypotheses
    CandidateScore score;  ///< of its dense map after the screening ZoomOut
  };
  std::vector<VerifiedSolution> verified;
  /// With PipelineOptions::keep_hypothesis_maps: one dense map per hypothesis (same order), made
  /// as the verification makes its candidates' (anchors → dense map → screening ZoomOut), over
  /// the given meshes, and its verification score; empty otherwise.
  std::vector<VertexMap> hypothesis_maps;
  std::vector<CandidateScore> hypothesis_map_scores;
  StageTimings timings;
  std::vector<std::string> warnings;
};

namespace detail {
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Sampling options of one shape: the radius from radius_factor in units of \p unit, else the count.
inline SamplingOptions sampling_options(const PipelineOptions& o, double unit) {
  SamplingOptions s;
  s.seed = o.seed;
  s.num_samples = o.num_samples;
  if (o.radius_factor > 0) s.radius = o.radius_factor * unit;
  return s;
}

/// \brief Solve each candidate set, then improve (reassignment.h) the \p improve_best most
/// consistent first solutions (0 = all), side by side on `threads` threads (dynamic scheduling);
/// append reports and solutions in set order: the result does not depend on the thread count.
inline void solve_hypotheses(const std::vector<CandidateSet>& sets, std::vector<HypothesisReport> reports,
                             const SampledShape& src, const SampledShape& dst, const AffinityParameters& params,
                             const PipelineOptions& o, double src_unit, int threads, int improve_best,
                             MatchResult& out, std::vector<SpectralSolution>& solutions) {
  const int n = static_cast<int>(sets.size());
  std::vector<ImprovedHypothesis> solved(sets.size());
  if (improve_best <= 0 || improve_best >= n) {
    parallel_for_each(n, threads, [&](int h) {
      solved[h] = solve_and_improve(sets[h], src, dst, params, o.candidates, o.solve, o.reassignment, src_unit);
    });
  } else {
    parallel_for_each(n, threads, [&](int h) {
      solved[h].solution = solve_candidates(sets[h], src, dst, params, o.solve, src_unit);
    });
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return solved[a].solution.score.consistency > solved[b].solution.score.consistency;
    });
    parallel_for_each(improve_best, threads, [&](int i) {
      const int h = order[i];
      solved[h] = improve_solution(std::move(solved[h].solution), src, dst, params, o.candidates, o.solve,
                                   o.reassignment, src_unit);
    });
  }
  for (size_t h = 0; h < sets.size(); ++h) {
    reports[h].reassignments = solved[h].reassignments;
    reports[h].orientation_rounds = solved[h].orientation_rounds;
    reports[h].solve = solved[h].solution.stats;
    reports[h].score = solved[h].solution.score;
    out.hypotheses.push_back(reports[h]);
    solutions.push_back(std::move(solved[h].solution));
  }
}

/// sqrt(surface area) of a mesh, the length unit of the normalized errors.
inline double length_unit(const Mesh& mesh) {
  const double area = surface_area(mesh);
  if (!(area > 0)) throw InvalidInputError("match: a mesh has zero surface area");
  return std::sqrt(area);
}

/// \brief The per-pair side of the two samplings: the warnings (components of each shape, a
/// sample count above a shape's usable vertices), the sample counts and radii of \p out.
/// \throw InvalidInputError when a shape has fewer than 4 base vertices
template <class Solver>
void report_samplings(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                      const PipelineOptions& o, MatchResult& out) {
  warn_components(src.components, "source mesh", out.warnings);
  warn_components(dst.components, "target mesh", out.warnings);
  const Eigen::Index usable = std::min(src.components.mask.sum(), dst.components.mask.sum());
  if (o.radius_factor <= 0 && o.num_samples > usable)
    out.warnings.push_back("requested " + std::to_string(o.num_samples) + " samples but a mesh has only " +
                           std::to_string(usable) + " usable vertices: using " + std::to_string(usable));
  out.num_src_samples = static_cast<int>(src.sampling.base_vertices.size());
  out.num_dst_samples = static_cast<int>(dst.sampling.base_vertices.size());
  out.src_radius = src.sampling.radius;
  out.dst_radius = dst.sampling.radius;
  if (out.num_src_samples < 4 || out.num_dst_samples < 4)
    throw InvalidInputError("match: fewer than 4 base vertices (source " + std::to_string(out.num_src_samples) +
                            ", target " + std::to_string(out.num_dst_samples) + "): mesh too small");
}

/// The options of a shape's Laplace–Beltrami basis: as many functions as the largest of the
/// stages that use it ask for (ZoomOut's final size, the polish's, and, when the verification is
/// on, its screening size and residual size). Each of those stages clamps its size to the basis,
/// so a basis sized by ZoomOut alone would have run `--polish 250` silently at 150.
inline LaplaceBasisOptions basis_options(const PipelineOptions& o) {
  LaplaceBasisOptions b;
  b.size = o.zoomout.final_size;
  if (o.zoomout.final_size == 0) return b;  // no spectral stage runs: no basis
  b.size = std::max(b.size, o.polish.final_size);
  if (o.verification.max_candidates > 1)
    b.size = std::max({b.size, o.verification.residual_size, o.verification.screening.final_size});
  return b;
}

/// \brief The dense map refined by ZoomOut in the Laplace–Beltrami bases the two shapes were
/// prepared with (prepare_shape_with).
/// \throw InvalidInputError when a shape's basis is not the one \p o asks for (a shape prepared
///        with other zoomout options)
template <class Solver>
ZoomOutResult spectral_refinement(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                                  const VertexMap& map, const PipelineOptions& o, int threads) {
  auto check = [&](const BasicPreparedShape<Solver>& s, const char* which) {
    const Eigen::Index n = s.components.mask.sum();
    const Eigen::Index want = std::min<Eigen::Index>(basis_options(o).size, n - 1);
    if (s.basis.functions.cols() != want || static_cast<Eigen::Index>(s.basis.vertices.size()) != n)
      throw InvalidInputError(std::string("match_prepared: the ") + which + " shape has a Laplace-Beltrami basis of " +
                              std::to_string(s.basis.functions.cols()) + " functions on " +
                              std::to_string(s.basis.vertices.size()) + " vertices, the options ask for " +
                              std::to_string(want) + " on " + std::to_string(n) +
                              " (prepare it with the zoomout size of the pair)");
  };
  check(src, "source");
  check(dst, "target");
  return zoomout(src.basis, dst.basis, map, o.zoomout, threads);
}

/// \brief Steps 6 and 7 of the pipeline: refine the anchors of the chosen solution, then extend
/// them to the dense map; \p release_rows is called once the anchors hold every sampling row
/// still needed. Fills map, base pairs and their timings in \p out.
template <class Solver, class ReleaseRows>
void refine_and_extend(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                       const BaseAssignment& chosen, const BaseEmbedding& E, const PipelineOptions& o, int threads,
                       ReleaseRows&& release_rows, MatchResult& out) {
  using clock = std::chrono::steady_clock;
  // 6. Anchor refinement: move the target anchors off the base-vertex grid (refinement.h).
  auto t0 = clock::now();
  const Sampling &S = src.sampling, &T = dst.sampling;
  const double dst_radius = T.radius * E.scale;  // in source units
  MatchedAnchors anchors = matched_anchors(chosen.src, chosen.dst, S.base_vertices, S.distances, T.base_vertices,
                                           T.distances, E.scale);
  release_rows();  // every row still needed is in `anchors` now
  if (o.refinement.iterations > 0) {
    if (!dst.solver)
      throw InvalidInputError("match_prepared: the target shape has no geodesic solver (anchor refinement needs one)");
    anchors = refine_anchors(std::move(anchors), *dst.solver, E.scale, dst_radius, o.refinement, threads, o.progress);
  }
  out.base_src = anchors.src_vertex;
  out.base_dst = anchors.dst_vertex;
  out.base_score = chosen.score;
  out.timings.refinement = seconds_since(t0);

  // 7. Dense extension from the refined anchors.
  t0 = clock::now();
  if (o.progress) o.progress("dense map");
  out.map = dense_map(anchors.src_rows, anchors.dst_rows, dst_radius, o.dense, threads);
  out.timings.dense = seconds_since(t0);
}

/// The flip-free step's inputs that need only the two bases: the descriptor candidate (computed
/// without the dense map: complete_outside_basis() gives it the images outside the source basis)
/// and the curvature fields, or why each is missing.
struct FlipFreeInputs {
  std::optional<DescriptorCandidate> candidate;
  std::string candidate_error;
  std::optional<CurvatureFields> curvature;
  std::string curvature_error;
  double seconds = 0;  ///< wall time of their computation
};

/// \brief The flip-free step's descriptor candidate and curvature fields over the bases of two
/// prepared shapes; failures are reported in the result, not thrown (each is an optional second
/// opinion: without it the refined map stands, or the residual rule alone decides).
/// \param curvature  the two shapes' curvature fields (not valid: the curvature rule is off)
inline FlipFreeInputs flip_free_inputs_of(const std::shared_future<FunctionalMapEnergy>& energy,
                                          const std::shared_future<CurvatureFields>& curvature, const Mesh& src_mesh,
                                          const LaplaceBasis& src_basis, const LaplaceBasis& dst_basis,
                                          const PipelineOptions& o, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  FlipFreeInputs in;
  try {
    in.candidate = descriptor_candidate(energy.get(), src_mesh, src_basis, dst_basis, VertexMap(), o.flip_free,
                                        o.zoomout, threads);
  } catch (const std::exception& e) {
    in.candidate_error = e.what();
  }
  try {
    if (o.flip_free.curvature_margin > 0 && curvature.valid()) in.curvature = curvature.get();
  } catch (const std::exception& e) {
    in.curvature_error = e.what();
  }
  in.seconds = seconds_since(t0);
  return in;
}

/// Tells the caller's progress callback, if any, which step starts.
inline void report_progress(const PipelineOptions& o, const std::string& step) {
  if (o.progress) o.progress(step);
}

/// \brief The pair's work that needs only the two bases (the functional-map energy, the curvature
/// fields, the flip-free step's descriptor candidate), started before the assignment.
///
/// None of it needs the assignment or the dense map, so on two or more threads it runs in the
/// background (std::launch::async): it fills the cores the assignment leaves idle (it improves 3
/// solutions at a time on 2 threads) and overlaps the verification's and the anchor refinement's
/// work. On one thread each runs where it is first needed (std::launch::deferred). The results
/// do not depend on the policy. Each future holds references to \p src, \p dst and \p o, which
/// must outlive it.
struct BackgroundInputs {
  bool spectral = false;         ///< both shapes have bases and the spectral stages are on
  bool verify = false;           ///< the dense verification runs (verification.h)
  bool curvature_judge = false;  ///< the verification judges by the curvature fields too
  std::shared_future<FunctionalMapEnergy> energy;  ///< verification and flip-free step
  std::shared_future<CurvatureFields> curvature;   ///< flip-free curvature rule, verification judge
  std::future<FlipFreeInputs> flip_free;           ///< the descriptor candidate, with the curvature
};

template <class Solver>
BackgroundInputs start_background_inputs(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                                         const PipelineOptions& o, int threads) {
  BackgroundInputs bg;
  bg.spectral = o.zoomout.final_size > 0 && !src.basis.vertices.empty() && !dst.basis.vertices.empty();
  if (!bg.spectral) return bg;
  const std::launch policy = threads > 1 ? std::launch::async : std::launch::deferred;
  if (o.flip_free.enabled || o.verification.max_candidates > 1)
    bg.energy = std::async(policy, [&src, &dst, &o] {
                  return functional_map_energy(src.mesh, src.basis, dst.mesh, dst.basis, o.flip_free.descriptors);
                }).share();
  bg.verify = o.verification.max_candidates > 1;
  bg.curvature_judge = bg.verify && (o.verification.joint ||
                                     (o.verification.twin_curvature && o.verification.residual_size > 0 &&
                                      o.verification.twin_separation > 0));
  if ((o.flip_free.enabled && o.flip_free.curvature_margin > 0) || bg.curvature_judge)
    bg.curvature = std::async(policy, [&src, &dst, &o] {
                     return curvature_fields(src.mesh, src.basis, dst.mesh, dst.basis, o.flip_free.curvature);
                   }).share();
  if (o.flip_free.enabled) {
    const int flip_free_threads = threads > 1 ? std::max(1, threads / 2) : threads;
    bg.flip_free = std::async(policy, [&src, &dst, &o, energy = bg.energy, curvature = bg.curvature,
                                       flip_free_threads] {
      return flip_free_inputs_of(energy, curvature, src.mesh, src.basis, dst.basis, o, flip_free_threads);
    });
  }
  return bg;
}

/// The assignment's outcome (steps 2-5): every solution, in the order of MatchResult::hypotheses.
struct AssignmentStage {
  BaseEmbedding embedding;                  ///< the MDS embeddings and their alignment (embedding.h)
  std::vector<SpectralSolution> solutions;  ///< one per hypothesis
  std::vector<size_t> twins;  ///< each composed-from solution composed with the most consistent self-map
  size_t chosen = 0;          ///< the selection's choice (selection.h)
};

/// The solution scores of the hypotheses so far.
inline std::vector<SolutionScore> hypothesis_scores(const MatchResult& out) {
  std::vector<SolutionScore> s;
  for (const HypothesisReport& h : out.hypotheses) s.push_back(h.score);
  return s;
}

/// \brief Steps 2-5: align the MDS embeddings, solve each alignment hypothesis and improve it,
/// clean the most consistent solution towards the other orientation, compose both with the
/// source's self-maps, and choose. Appends a report per solution to out.hypotheses; fills the
/// embedding and assignment timings.
template <class Solver>
AssignmentStage assign_base_vertices(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                                     const PipelineOptions& o, int threads, MatchResult& out) {
  using clock = std::chrono::steady_clock;
  const double src_unit = src.unit;
  const Sampling &S = src.sampling, &T = dst.sampling;
  AssignmentStage a;

  // 2. MDS embeddings of the base-to-base distances (per shape) and their alignment hypotheses.
  auto t0 = clock::now();
  report_progress(o, "alignment of the MDS embeddings");
  a.embedding = align_base_embeddings(src.embedding, dst.embedding, src_unit, dst.unit, o.alignment, o.geodesic_scale);
  const BaseEmbedding& E = a.embedding;
  out.timings.embedding = seconds_since(t0);

  // 3. Solve each alignment hypothesis, improve it by reassignment, then by orientation.
  t0 = clock::now();
  // c and the locality bound are relative to the mean of the two radii, in source units
  const AffinityParameters params = resolve_affinity(o.affinity, 0.5 * (S.radius + T.radius * E.scale));
  const SampledShape src_shape{src.mesh, S.base_vertices, E.src_distances, src.normals};
  const SampledShape dst_shape{dst.mesh, T.base_vertices, E.dst_distances, dst.normals};
  auto solve_batch = [&](const std::vector<CandidateSet>& sets, std::vector<HypothesisReport> reports,
                         int improve_best) {
    solve_hypotheses(sets, std::move(reports), src_shape, dst_shape, params, o, src_unit, threads, improve_best,
                     out, a.solutions);
  };
  const size_t num_h = std::min<size_t>(std::max(1, o.hypotheses), E.alignment.hypotheses.size());
  report_progress(o, "spectral assignment of " + std::to_string(num_h) + " alignment hypotheses");
  std::vector<CandidateSet> sets(num_h);
  std::vector<HypothesisReport> reports(num_h);
  for (size_t h = 0; h < num_h; ++h) {
    reports[h].chamfer = E.alignment.hypotheses[h].chamfer;
    reports[h].mirror = E.alignment.hypotheses[h].mirror;
    sets[h] = nearest_candidates(E.alignment.aligned_src(h), E.alignment.dst_points, o.candidates);
  }
  // The source's self-maps (step 4) do not depend on the solutions: on two or more threads they
  // are found while the hypotheses are solved and improved (whose last round keeps one core busy).
  std::future<std::vector<SelfMap>> self_maps_found;
  if (o.symmetry.max_self_maps > 0)
    self_maps_found = std::async(threads > 1 ? std::launch::async : std::launch::deferred, [&] {
      return source_self_maps(E.src.points, src_shape, src_unit, S.radius, params, o.alignment, o.candidates,
                              o.solve, o.symmetry, threads);
    });
  solve_batch(sets, reports, o.reassignment.hypotheses);

  // 4. The most consistent solution's twin of the other orientation (reassignment.h), then the
  // compositions of both with the source's self-maps (symmetry.h).
  std::vector<BaseAssignment> composed_from{a.solutions[most_consistent(hypothesis_scores(out))].assignment};
  if (o.symmetry.opposite_rounds > 0) {
    report_progress(o, "cleaning the most consistent solution towards the other orientation");
    const size_t best = most_consistent(hypothesis_scores(out));
    const double opposite = out.hypotheses[best].score.orientation >= 0 ? -1.0 : 1.0;
    ImprovedSolution twin = clean_towards_orientation(a.solutions[best], src_shape, dst_shape, params, o.candidates,
                                                      o.solve, o.reassignment, opposite, o.symmetry.opposite_rounds,
                                                      src_unit);
    HypothesisReport report;
    report.chamfer = std::numeric_limits<double>::quiet_NaN();  // not from an alignment
    report.opposite_orientation = true;
    report.reassignments = twin.rounds_kept;
    report.solve = twin.solution.stats;
    report.score = twin.solution.score;
    out.hypotheses.push_back(report);
    composed_from.push_back(twin.solution.assignment);
    a.solutions.push_back(std::move(twin.solution));
  }
  if (o.symmetry.max_self_maps > 0) {
    report_progress(o, "symmetry test: composing with the source's intrinsic self-maps");
    const std::vector<SelfMap> self_maps = self_maps_found.get();
    sets.clear();
    reports.clear();
    for (const BaseAssignment& phi : composed_from) {
      std::vector<ComposedCandidates> compositions =
          composed_candidates(phi, self_maps, E.dst_distances, out.num_src_samples, o.candidates.k, o.symmetry);
      if (!compositions.empty()) a.twins.push_back(a.solutions.size() + sets.size());  // with the best self-map
      for (ComposedCandidates& c : compositions) {
        HypothesisReport report;
        report.chamfer = std::numeric_limits<double>::quiet_NaN();  // not from an alignment
        report.symmetry_composed = true;
        report.symmetry_seeds = c.seeds;
        reports.push_back(report);
        sets.push_back(std::move(c.candidates));
      }
    }
    solve_batch(sets, reports, o.symmetry.improve_best);
  }

  // 5. Choose among all solutions (selection.h).
  const Selection choice = choose_solution(hypothesis_scores(out), o.selection);
  if (choice.possibly_flipped)
    out.warnings.push_back("the most consistent solution reverses orientation and no orientation-preserving one "
                           "is close: the map may be left/right flipped");
  a.chosen = choice.chosen;
  out.timings.assignment = seconds_since(t0);
  return a;
}

/// \brief Step 5b: the dense verification of the solutions nearly as consistent as the chosen
/// one (verification.h), by the criterion of the flip-free step, whose energy it shares; with
/// PipelineOptions::keep_hypothesis_maps also every solution's dense map (diagnostics). Returns
/// the solution chosen; fills out.verified, the hypothesis maps, warnings and the timing.
template <class Solver>
size_t verify_solutions(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                        const AssignmentStage& a, const BackgroundInputs& bg, const PipelineOptions& o, int threads,
                        MatchResult& out) {
  const auto t0 = std::chrono::steady_clock::now();
  const Sampling &S = src.sampling, &T = dst.sampling;
  const BaseEmbedding& E = a.embedding;
  size_t chosen = a.chosen;
  auto dense_seeds = [&](const std::vector<size_t>& which) {
    std::vector<VertexMap> seeds;
    for (size_t h : which) {
      const BaseAssignment& s = a.solutions[h].assignment;
      const MatchedAnchors anchors =
          matched_anchors(s.src, s.dst, S.base_vertices, S.distances, T.base_vertices, T.distances, E.scale);
      seeds.push_back(dense_map(anchors.src_rows, anchors.dst_rows, T.radius * E.scale, o.dense, threads));
    }
    return seeds;
  };
  // The curvature fields score every verified map; without them (their computation failed) twins
  // are judged by the residual alone, and a warning says so.
  VerificationOptions verification = o.verification;
  const CurvatureFields* curvature_of_maps = nullptr;
  if (bg.curvature.valid() && (bg.verify || o.keep_hypothesis_maps)) {
    try {
      curvature_of_maps = &bg.curvature.get();
    } catch (const std::exception& e) {
      if (bg.curvature_judge)
        out.warnings.push_back(std::string("verification without its curvature judge: ") + e.what());
    }
  }
  if (!curvature_of_maps) verification.twin_curvature = verification.joint = false;
  if (bg.verify) {
    std::vector<BaseAssignment> assignments;
    for (const SpectralSolution& s : a.solutions) assignments.push_back(s.assignment);
    const std::vector<size_t> verified =
        verification_candidates(hypothesis_scores(out), assignments, chosen, o.verification, a.twins);
    if (verified.size() > 1) {
      report_progress(o, "verifying " + std::to_string(verified.size()) + " solutions densely");
      try {
        const Verification v = verify_maps(bg.energy.get(), src.basis, dst.basis, dense_seeds(verified), verification,
                                           threads, dst.mesh.V, dst.unit, curvature_of_maps);
        for (size_t c = 0; c < verified.size(); ++c)
          out.verified.push_back({static_cast<int>(verified[c]), v.choice.scores[c]});
        chosen = verified[v.chosen];
      } catch (const std::exception& e) {  // a second opinion: the selection's choice stands
        out.warnings.push_back(std::string("dense verification skipped: ") + e.what());
      }
    }
  }
  if (bg.energy.valid() && o.keep_hypothesis_maps) {  // diagnostics; the choice above stands
    report_progress(o, "screening every solution's dense map (diagnostics)");
    std::vector<size_t> all(a.solutions.size());
    std::iota(all.begin(), all.end(), size_t(0));
    try {
      Verification v = verify_maps(bg.energy.get(), src.basis, dst.basis, dense_seeds(all), verification, threads,
                                   dst.mesh.V, dst.unit, curvature_of_maps);
      out.hypothesis_maps = std::move(v.screened);
      out.hypothesis_map_scores = std::move(v.choice.scores);
    } catch (const std::exception& e) {
      out.warnings.push_back(std::string("hypothesis maps not kept: ") + e.what());
    }
  }
  out.chosen_hypothesis = static_cast<int>(chosen);
  out.timings.verification = seconds_since(t0);
  return chosen;
}

/// \brief Steps 8-9b: the dense map out.map refined by ZoomOut, the flip-free choice between it
/// and the descriptor candidate (map_choice.h), then the chosen map polished by a second ZoomOut.
/// Consumes bg.flip_free. Fills out.map, the flip-free fields, warnings and the timings.
template <class Solver>
void refine_spectrally(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                       BackgroundInputs& bg, const PipelineOptions& o, int threads, MatchResult& out) {
  using clock = std::chrono::steady_clock;
  // 8. Spectral refinement of the dense map (zoomout.h).
  auto t0 = clock::now();
  report_progress(o, "spectral refinement (ZoomOut)");
  ZoomOutResult refined = spectral_refinement(src, dst, out.map, o, threads);
  out.timings.spectral_refinement = seconds_since(t0);
  if (refined.rejected)
    out.warnings.push_back("spectral refinement rejected: its map fits a functional map worse (residual " +
                           std::to_string(refined.residual) + ") than the dense map (" +
                           std::to_string(refined.seed_residual) + "); the dense map is kept");
  // 9. The flip-free choice between the refined map and the descriptor candidate (map_choice.h).
  if (bg.flip_free.valid()) {
    t0 = clock::now();
    report_progress(o, "flip-free choice (descriptor functional map)");
    FlipFreeInputs in = bg.flip_free.get();
    if (!in.curvature_error.empty()) out.warnings.push_back("flip-free curvature rule skipped: " + in.curvature_error);
    try {
      if (!in.candidate) throw SolverError(in.candidate_error);
      // the candidate was computed before the dense map existed: its vertices outside the
      // source basis take their images from it now
      complete_outside_basis(*in.candidate, out.map);
      FlipFreeResult c = choose_flip_free(bg.energy.get(), src.basis, dst.basis, refined.map, std::move(*in.candidate),
                                          o.flip_free, o.zoomout, threads, in.curvature ? &*in.curvature : nullptr);
      out.descriptor_map_chosen = c.descriptor_map_chosen;
      out.flip_free_curvature_errors = c.curvature_errors;
      out.descriptor_map_chosen_by_curvature = c.chosen_by_curvature;
      out.descriptor_map_vetoed_by_curvature = c.vetoed_by_curvature;
      refined.map = std::move(c.map);
    } catch (const std::exception& e) {  // an optional second opinion: the refined map stands
      out.warnings.push_back(std::string("flip-free choice skipped: ") + e.what());
    }
    out.timings.flip_free = in.seconds + seconds_since(t0);
  }
  out.map = std::move(refined.map);
  // 9b. The chosen map polished by a second ZoomOut (its time counts as spectral refinement).
  if (o.polish.final_size > 0) {
    t0 = clock::now();
    report_progress(o, "polishing the map (a second ZoomOut)");
    ZoomOutResult polished = zoomout(src.basis, dst.basis, out.map, o.polish, threads);
    if (!polished.rejected) out.map = std::move(polished.map);
    out.timings.spectral_refinement += seconds_since(t0);
  }
}

/// \brief Step 9c: out.map refined in space (extrinsic_refinement.h), on the meshes that were
/// matched. Fills out.map, the extrinsic fields and the timing.
template <class Solver>
void refine_extrinsically(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                          const PipelineOptions& o, int threads, MatchResult& out) {
  const auto t0 = std::chrono::steady_clock::now();
  report_progress(o, "extrinsic refinement (as-rigid-as-possible deformation)");
  ExtrinsicRefinementResult refined =
      extrinsic_refinement(src.mesh, src.components.mask, dst.mesh, dst.components.mask, out.map, o.extrinsic, threads);
  out.extrinsic_seed_energy = refined.seed_energy;
  out.extrinsic_energy = refined.energy;
  out.extrinsic_rejected = refined.rejected;
  out.extrinsic_changed = refined.changed;
  out.map = std::move(refined.map);
  out.timings.extrinsic = seconds_since(t0);
}

/// \brief Step 10: a map of proxies lifted to the given meshes (proxy.h): the map, the hypothesis
/// maps and the base vertices. Fills the proxy sizes and the timing.
template <class Solver>
void lift_from_proxies(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                       const PipelineOptions& o, int threads, MatchResult& out) {
  const auto t0 = std::chrono::steady_clock::now();
  report_progress(o, "lifting the map to full resolution");
  out.map = lift_map(out.map, src.mesh, src.proxy, dst.mesh, dst.proxy, threads);
  for (VertexMap& m : out.hypothesis_maps) m = lift_map(m, src.mesh, src.proxy, dst.mesh, dst.proxy, threads);
  auto original = [](const ProxyLift& lift, std::vector<int>& ids) {
    if (!lift.empty())
      for (int& v : ids) v = lift.original(v);
  };
  original(src.proxy, out.base_src);
  original(dst.proxy, out.base_dst);
  out.src_proxy_vertices = src.proxy.empty() ? 0 : static_cast<int>(src.mesh.V.rows());
  out.dst_proxy_vertices = dst.proxy.empty() ? 0 : static_cast<int>(dst.mesh.V.rows());
  out.timings.proxy = seconds_since(t0);
}

/// match_prepared_with(), calling \p release_rows once the samplings' rows are no longer read.
template <class Solver, class ReleaseRows>
MatchResult match_prepared_impl(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                                const PipelineOptions& o, ReleaseRows&& release_rows) {
  const auto t_start = std::chrono::steady_clock::now();
  MatchResult out;
  const int threads = resolve_threads(o.threads);

  // 1. Even sampling on both shapes: done per shape (prepare_shape); here its counts and warnings.
  report_samplings(src, dst, o, out);
  // The work that needs only the bases starts now, in the background on two or more threads.
  BackgroundInputs background = start_background_inputs(src, dst, o, threads);
  // 2-5. Embed, align, solve, improve, compose, choose.
  const AssignmentStage assignment = assign_base_vertices(src, dst, o, threads, out);
  // 5b. Dense verification of the solutions nearly as consistent as the chosen one.
  const size_t chosen = verify_solutions(src, dst, assignment, background, o, threads, out);
  // 6-7. Anchor refinement, then the dense map.
  refine_and_extend(src, dst, assignment.solutions[chosen].assignment, assignment.embedding, o, threads, release_rows,
                    out);
  // 8-9b. ZoomOut, the flip-free choice, the polish.
  if (o.zoomout.final_size > 0) refine_spectrally(src, dst, background, o, threads, out);
  // 9c. Last, the map refined in space, on the meshes that were matched.
  if (o.extrinsic.iterations > 0) refine_extrinsically(src, dst, o, threads, out);
  // 10. A map of proxies: lifted to the given meshes.
  if (!src.proxy.empty() || !dst.proxy.empty()) lift_from_proxies(src, dst, o, threads, out);
  out.timings.total = seconds_since(t_start);
  return out;
}

}  // namespace detail

/// \brief One shape's own work over a caller-provided geodesic solver: length unit, largest
/// component, even sampling (with its geodesic rows), base-vertex embedding (MDS), normals and,
/// when the spectral refinement is on, the Laplace–Beltrami basis of the largest component.
/// Nothing here depends on the shape it will be matched to.
/// \param mesh    V #V by 3, F #F by 3
/// \param solver  built on \p mesh (see match_with for the Solver concept); kept in the result
/// \pre \p mesh passes validate_mesh
/// \throw InvalidInputError (zero surface area, bad sampling options), SolverError
template <class Solver>
BasicPreparedShape<Solver> prepare_shape_with(Mesh mesh, std::shared_ptr<const Solver> solver,
                                              const PipelineOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  BasicPreparedShape<Solver> out;
  out.unit = detail::length_unit(mesh);
  out.components = largest_component(mesh);
  out.sampling = even_sampling(*solver, detail::sampling_options(o, out.unit), out.components.mask);
  // fewer than 4 base vertices: match_prepared says so for the pair (naming both counts)
  if (out.sampling.base_vertices.size() >= 4) out.embedding = embed_base_vertices(out.sampling);
  out.normals = vertex_normals(mesh);
  out.sampling_seconds = detail::seconds_since(t0);
  if (o.zoomout.final_size > 0 && out.sampling.base_vertices.size() >= 4) {
    const auto t1 = std::chrono::steady_clock::now();
    out.basis = laplace_basis(cotan_laplacian(mesh, out.components.mask), detail::basis_options(o));
    out.basis_seconds = detail::seconds_since(t1);
  }
  out.mesh = std::move(mesh);
  out.solver = std::move(solver);
  return out;
}

/// \brief The per-pair part of the pipeline on two prepared shapes (prepare_shape_with): align,
/// solve each hypothesis, improve, compose with the source's symmetries, choose, refine the
/// anchors (with the target's solver), dense map. The shapes are only read, so one prepared shape
/// may serve several pairs at once. timings.geodesic_setup and timings.sampling stay 0 and
/// timings.spectral_refinement leaves out the two eigenbases (per-shape work; match() adds them).
/// \throw InvalidInputError (fewer than 4 base vertices; a target without solver when
///        refinement is on), SolverError
template <class Solver>
MatchResult match_prepared_with(const BasicPreparedShape<Solver>& src, const BasicPreparedShape<Solver>& dst,
                                const PipelineOptions& o) {
  return detail::match_prepared_impl(src, dst, o, [] {});
}

/// \brief match_prepared_with() consuming both shapes: their sampling rows are freed as soon as
/// the anchors hold the rows still needed (lower peak memory; match() and match_with() use it).
template <class Solver>
MatchResult match_prepared_with(BasicPreparedShape<Solver>&& src, BasicPreparedShape<Solver>&& dst,
                                const PipelineOptions& o) {
  return detail::match_prepared_impl(src, dst, o, [&] {
    src.sampling.distances.resize(0, 0);
    dst.sampling.distances.resize(0, 0);
  });
}

/// \brief The full pipeline over caller-provided geodesic solvers: prepare_shape_with() for
/// both shapes (side by side when threads allow), then match_prepared_with().
/// \tparam Solver  `Eigen::VectorXd distances_from(int) const`, `Eigen::Index num_vertices() const`;
///                 distances_from is called from several threads at once on the same solver, so it
///                 must be thread-safe (GeodesicSolver is)
/// \pre both meshes pass validate_mesh; solvers were built on them and outlive the call
/// \throw InvalidInputError, SolverError
template <class Solver>
MatchResult match_with(const Mesh& src, const Solver& src_solver, const Mesh& dst, const Solver& dst_solver,
                       const PipelineOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  if (o.progress) o.progress("sampling base vertices");
  // the solvers are the caller's: shared_ptrs that own nothing
  BasicPreparedShape<Solver> S, T;
  parallel_invoke(
      resolve_threads(o.threads) >= 2,
      [&] { S = prepare_shape_with(src, std::shared_ptr<const Solver>(std::shared_ptr<const Solver>(), &src_solver), o); },
      [&] { T = prepare_shape_with(dst, std::shared_ptr<const Solver>(std::shared_ptr<const Solver>(), &dst_solver), o); });
  const double prepared = detail::seconds_since(t_start);
  const double sampling = std::max(S.sampling_seconds, T.sampling_seconds);
  const double basis = std::max(S.basis_seconds, T.basis_seconds);
  MatchResult result = match_prepared_with(std::move(S), std::move(T), o);
  result.timings.sampling = sampling;
  result.timings.spectral_refinement += basis;  // the bases are computed per shape
  result.timings.total += prepared;
  return result;
}

/// \brief One shape's own work with the CGAL geodesic solver of options.geodesics: validates
/// the mesh (validate_mesh), builds its solver (factorization), then prepare_shape_with().
/// \param where  names the mesh in error messages (a file name, "source mesh")
/// \throw InvalidInputError, SolverError
PreparedShape prepare_shape(const Mesh& mesh, const PipelineOptions& options = {}, const std::string& where = "mesh");

/// \brief match_prepared_with() on two shapes from prepare_shape(); neither is modified, so a
/// prepared shape serves any number of pairs, also at the same time.
MatchResult match_prepared(const PreparedShape& src, const PreparedShape& dst, const PipelineOptions& options = {});

/// \brief As above, consuming the shapes (frees their sampling rows before refinement).
MatchResult match_prepared(PreparedShape&& src, PreparedShape&& dst, const PipelineOptions& options = {});

/// \brief Match two meshes with the CGAL geodesic solver selected by options.geodesics:
/// validates both meshes, then prepare_shape() of each (side by side when threads allow), then
/// match_prepared(). The map equals match_prepared(prepare_shape(src), prepare_shape(dst)).
MatchResult match(const Mesh& src, const Mesh& dst, const PipelineOptions& options = {});

}  // namespace spectral_corr
