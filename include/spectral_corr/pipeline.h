#pragma once
/// \file pipeline.h
/// \brief The whole method wired together: sample → distances → MDS → align → candidates →
/// affinity → leading eigenvector → greedy assignment → reassignment (candidates re-derived from
/// the solution, then only orientation-consistent ones) → symmetry composition → choice by
/// consistency and orientation → anchor refinement → dense extension.
///
/// `match()` runs it with the CGAL geodesic solver chosen in the options. `match_with()` is the
/// same pipeline over any geodesic solver type (compile-time swap: a test double, another library).

#include <spectral_corr/affinity.h>
#include <spectral_corr/alignment.h>
#include <spectral_corr/assignment.h>
#include <spectral_corr/candidates.h>
#include <spectral_corr/consistent_candidates.h>
#include <spectral_corr/dense_map.h>
#include <spectral_corr/eigensolver.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/mds.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/orientation.h>
#include <spectral_corr/refinement.h>
#include <spectral_corr/sampling.h>
#include <spectral_corr/types.h>

#include <Spectra/MatOp/SparseSymMatProd.h>
#include <chrono>
#include <cmath>
#include <functional>
#include <numeric>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace spectral_corr {

/// Every option of the pipeline, one struct per stage.
struct PipelineOptions {
  GeodesicMethod geodesics = GeodesicMethod::HeatIntrinsicDelaunay;  ///< used by match()
  /// Base vertices per shape. Ignored when radius_factor > 0. 400 rather than 300: the front and
  /// back of a human differ in small parts (face, feet) that 300 samples barely resolve (FAUST 5k,
  /// 10 pairs: 2 flips at 400, 4 at 300; TOSCA 5k 48 pairs: equal, mean 0.031).
  int num_samples = 400;
  /// Sampling radius as a fraction of sqrt(surface area) of each shape (0 = use num_samples).
  double radius_factor = 0.0;
  unsigned seed = 0;  ///< seeds the sampling start vertex
  AlignmentOptions alignment;
  CandidateOptions candidates;
  AffinityOptions affinity;
  EigenOptions eigen;
  AssignmentOptions assignment;
  OrientationOptions orientation;
  RefinementOptions refinement;
  DenseMapOptions dense;
  /// Alignment hypotheses (best chamfer first) carried through the full spectral assignment;
  /// the final one is chosen by isometric error and orientation. 1 = the paper.
  int hypotheses = 8;
  /// Rounds of re-deriving each hypothesis's candidates from its own assignment
  /// (candidates_from_assignment) and solving again, kept while the consistency score grows.
  /// 0 = the paper (candidates from the alignment only).
  int reassign_rounds = 2;
  /// Then rounds of the same with only candidates that agree with the assignment's majority
  /// orientation (pair_orientation_vote against each vertex's nearest anchors), kept while the
  /// orientation vote grows in magnitude and the consistency stays within isometry_tolerance.
  /// Turns mixed maps (a limb or the torso mirrored) into clean ones. 0 = off.
  int orientation_rounds = 2;
  /// Pick the orientation-preserving solution among near-equally consistent ones and try the
  /// symmetry compositions (fixes left/right flips). Off = the paper's behaviour.
  bool prefer_orientation_preserving = true;
  /// A hypothesis competes for orientation only if its consistency score is at least the best
  /// one's divided by this factor.
  double isometry_tolerance = 1.25;
  /// The most consistent non-identity self-maps of the source (its intrinsic symmetries) whose
  /// composition with the best solution is tried as a further hypothesis (0 = none).
  int symmetry_maps = 3;
  /// Relative scale of the two shapes from their mean base-to-base geodesic distance (an
  /// isometry invariant) instead of sqrt(surface area). They agree on isometric shapes; on
  /// near-isometric ones the area drifts more than the metric (TOSCA victoria21, curled up, has
  /// about the area of victoria0 but geodesics 9 % shorter), and a wrong scale makes the true map
  /// look inconsistent at long range. Used only if alignment.normalize_scale.
  bool geodesic_scale = true;
  int threads = 1;  ///< worker threads (0 = hardware concurrency)
  /// Called with a short line at the start of each stage (progress on long work); may be empty.
  std::function<void(const std::string&)> progress;
};

/// Per-stage wall time in seconds.
struct StageTimings {
  double geodesic_setup = 0, sampling = 0, embedding = 0, assignment = 0, refinement = 0, dense = 0, total = 0;
};

/// What was tried for one alignment hypothesis.
struct HypothesisReport {
  double chamfer = 0;          ///< alignment error in normalized units
  bool mirror = false;         ///< PCA-frame reflection
  Eigen::Index candidates = 0; ///< |P|
  Eigen::Index nonzeros = 0;   ///< nnz(M)
  int eigen_iterations = 0;
  double eigenvalue = 0;
  size_t matched = 0;          ///< base pairs accepted by the greedy stage
  double isometric_error = 0;  ///< mean |g_S - g_T| over matched base pairs, / sqrt(area(src))
  double orientation = 0;      ///< orientation_agreement in [-1, 1]
  /// x^T M x / (N_src^2 c) for the binary assignment x: the objective the spectral method
  /// maximizes, normalized by the best possible (every source base vertex matched, all pairs
  /// perfectly isometric). Unlike the mean error it rewards matching many vertices consistently.
  double consistency = 0;
  bool symmetry_composed = false;  ///< seeded by the best solution composed with a source self-map
  size_t repaired = 0;             ///< base vertices seeded through the self-map (composed ones)
  int reassignments = 0;           ///< accepted rounds of candidates_from_assignment
  int orientation_rounds = 0;      ///< accepted rounds of orientation-filtered candidates
};

/// The result of match().
struct MatchResult {
  VertexMap map;                   ///< #V(src): target vertex of each source vertex (-1: unmatched)
  std::vector<int> base_src;       ///< matched source base vertices (vertex ids)
  std::vector<int> base_dst;       ///< their target vertices (vertex ids)
  std::vector<double> base_score;  ///< eigenvector entry of each matched pair
  int num_src_samples = 0, num_dst_samples = 0;
  double src_radius = 0, dst_radius = 0;  ///< sampling radii (mesh units)
  std::vector<HypothesisReport> hypotheses;
  int chosen_hypothesis = 0;       ///< index into hypotheses
  StageTimings timings;
  std::vector<std::string> warnings;
};

namespace detail {
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Columns `cols` of the rows: the base-to-base distance block.
inline Eigen::MatrixXd columns(const Eigen::MatrixXd& rows, const std::vector<int>& cols) {
  Eigen::MatrixXd out(rows.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t j = 0; j < cols.size(); ++j) out.col(static_cast<Eigen::Index>(j)) = rows.col(cols[j]);
  return out;
}

/// Run two independent jobs, side by side when `parallel`; always joins, then rethrows the
/// first exception (a std::thread left joinable would terminate the process).
template <class F1, class F2>
void run_both(bool parallel, F1&& first, F2&& second) {
  if (!parallel) {
    first();
    second();
    return;
  }
  std::exception_ptr err_second;
  std::thread worker([&] {
    try {
      second();
    } catch (...) {
      err_second = std::current_exception();
    }
  });
  std::exception_ptr err_first;
  try {
    first();
  } catch (...) {
    err_first = std::current_exception();
  }
  worker.join();
  if (err_first) std::rethrow_exception(err_first);
  if (err_second) std::rethrow_exception(err_second);
}

/// Rows from several sources, computed on up to `threads` threads (Solver::distances_from is const
/// and thread-safe). Row i is from sources[i].
template <class Solver>
Eigen::MatrixXd rows_from(const Solver& solver, const std::vector<int>& sources, int threads) {
  Eigen::MatrixXd rows(static_cast<Eigen::Index>(sources.size()), solver.num_vertices());
  std::exception_ptr err;
  std::mutex err_mutex;
  auto work = [&](size_t begin, size_t end) {
    try {
      for (size_t i = begin; i < end; ++i) rows.row(static_cast<Eigen::Index>(i)) = solver.distances_from(sources[i]).transpose();
    } catch (...) {
      std::lock_guard<std::mutex> lock(err_mutex);
      err = std::current_exception();
    }
  };
  threads = std::max(1, std::min<int>(threads, static_cast<int>(sources.size())));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, sources.size() * t / threads, sources.size() * (t + 1) / threads);
  work(0, sources.size() / threads);
  for (auto& th : pool) th.join();
  if (err) std::rethrow_exception(err);
  return rows;
}

/// Mean |g_S(s_k, s_l) - g_T(t_k, t_l)| over pairs of matched base vertices.
inline double isometric_error(const BaseAssignment& a, const Eigen::MatrixXd& Ds, const Eigen::MatrixXd& Dt) {
  double sum = 0;
  size_t count = 0;
  for (size_t k = 0; k < a.size(); ++k)
    for (size_t l = k + 1; l < a.size(); ++l) {
      sum += std::abs(Ds(a.src[k], a.src[l]) - Dt(a.dst[k], a.dst[l]));
      ++count;
    }
  return count ? sum / double(count) : std::numeric_limits<double>::infinity();
}

/// Sum over pairs of matched base vertices of their affinity (pair_affinity), divided by (num_src^2 c).
inline double consistency_score(const BaseAssignment& a, const Eigen::MatrixXd& Ds, const Eigen::MatrixXd& Dt,
                                const AffinityParameters& params, int num_src) {
  double sum = 0;
  for (size_t k = 0; k < a.size(); ++k)
    for (size_t l = 0; l < a.size(); ++l)
      if (k != l) sum += pair_affinity(Ds(a.src[k], a.src[l]), Dt(a.dst[k], a.dst[l]), params);
  return sum / (double(num_src) * num_src * params.c);
}

/// Largest connected component as a #V 0/1 mask, with a warning when there is more than one.
inline Eigen::VectorXi largest_component_mask(const Mesh& mesh, const std::string& name,
                                              std::vector<std::string>& warnings) {
  Eigen::VectorXi comp;
  const int n = connected_components(mesh, comp);
  Eigen::VectorXi mask = Eigen::VectorXi::Ones(mesh.num_vertices());
  if (n <= 1) return mask;
  // count only referenced vertices: an unreferenced vertex is a component of its own
  Eigen::VectorXi used = Eigen::VectorXi::Zero(mesh.num_vertices());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) used(mesh.F(f, c)) = 1;
  Eigen::VectorXi size = Eigen::VectorXi::Zero(n);
  for (Eigen::Index v = 0; v < comp.size(); ++v)
    if (used(v)) ++size(comp(v));
  Eigen::Index biggest;
  size.maxCoeff(&biggest);
  int pieces = 0;
  for (int c = 0; c < n; ++c) pieces += size(c) > 0;
  for (Eigen::Index v = 0; v < comp.size(); ++v) mask(v) = (comp(v) == biggest) ? 1 : 0;
  if (pieces > 1)
    warnings.push_back(name + " has " + std::to_string(pieces) +
                       " connected components: sampling the largest (" + std::to_string(size(biggest)) +
                       " vertices); vertices elsewhere are mapped through it only if reachable, else -1");
  return mask;
}
}  // namespace detail

/// \brief The full pipeline over caller-provided geodesic solvers.
/// \tparam Solver  `Eigen::VectorXd distances_from(int) const`, `Eigen::Index num_vertices() const`;
///                 distances_from must be safe to call concurrently on two different solvers
/// \pre both meshes pass validate_mesh; solvers were built on them
/// \throw InvalidInputError, SolverError
template <class Solver>
MatchResult match_with(const Mesh& src, const Solver& src_solver, const Mesh& dst, const Solver& dst_solver,
                       const PipelineOptions& o) {
  using clock = std::chrono::steady_clock;
  const auto t_start = clock::now();
  MatchResult out;
  auto say = [&](const std::string& s) {
    if (o.progress) o.progress(s);
  };
  const double src_area = surface_area(src), dst_area = surface_area(dst);
  if (!(src_area > 0) || !(dst_area > 0)) throw InvalidInputError("match: a mesh has zero surface area");
  const double src_unit = std::sqrt(src_area), dst_unit = std::sqrt(dst_area);

  // 1. Even sampling on both shapes (in parallel: they are independent).
  auto t0 = clock::now();
  const Eigen::VectorXi src_mask = detail::largest_component_mask(src, "source mesh", out.warnings);
  const Eigen::VectorXi dst_mask = detail::largest_component_mask(dst, "target mesh", out.warnings);
  SamplingOptions so, to;
  so.seed = to.seed = o.seed;
  so.num_samples = to.num_samples = o.num_samples;
  if (o.radius_factor > 0) {
    so.radius = o.radius_factor * src_unit;
    to.radius = o.radius_factor * dst_unit;
  }
  if (o.radius_factor <= 0) {
    const Eigen::Index smallest = std::min(src_mask.sum(), dst_mask.sum());
    if (o.num_samples > smallest)
      out.warnings.push_back("requested " + std::to_string(o.num_samples) + " samples but a mesh has only " +
                             std::to_string(smallest) + " usable vertices: using " + std::to_string(smallest));
  }
  say("sampling base vertices");
  Sampling S, T;
  const int threads = o.threads <= 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : o.threads;
  detail::run_both(
      threads >= 2, [&] { S = even_sampling(src_solver, so, src_mask); },
      [&] { T = even_sampling(dst_solver, to, dst_mask); });
  out.num_src_samples = static_cast<int>(S.base_vertices.size());
  out.num_dst_samples = static_cast<int>(T.base_vertices.size());
  out.src_radius = S.radius;
  out.dst_radius = T.radius;
  if (out.num_src_samples < 4 || out.num_dst_samples < 4)
    throw InvalidInputError("match: fewer than 4 base vertices (source " + std::to_string(out.num_src_samples) +
                            ", target " + std::to_string(out.num_dst_samples) + "): mesh too small");
  out.timings.sampling = detail::seconds_since(t0);

  // 2. MDS embeddings of the base-to-base distances and their alignment hypotheses.
  t0 = clock::now();
  say("embedding (MDS) and alignment");
  const Eigen::MatrixXd Ds = detail::columns(S.distances, S.base_vertices);
  const Eigen::MatrixXd Dt = detail::columns(T.distances, T.base_vertices);
  const Eigen::MatrixXd Ds_sym = 0.5 * (Ds + Ds.transpose()), Dt_sym = 0.5 * (Dt + Dt.transpose());
  const MdsEmbedding es = classical_mds(Ds_sym, 3), et = classical_mds(Dt_sym, 3);
  // target-to-source length ratio: distances of the two shapes are compared after scaling the target
  const double scale = !o.alignment.normalize_scale ? 1.0
                       : o.geodesic_scale        ? Ds_sym.mean() / Dt_sym.mean()
                                                 : src_unit / dst_unit;
  const Alignment alignment = align_embeddings(es.points, et.points, src_unit, src_unit / scale, o.alignment);
  out.timings.embedding = detail::seconds_since(t0);

  // 3. Spectral assignment for each kept hypothesis.
  t0 = clock::now();
  // c and the locality bound are relative to the mean of the two radii, in source units
  const Eigen::MatrixXd Dt_scaled = Dt_sym * scale;
  const AffinityParameters params = resolve_affinity(o.affinity, 0.5 * (S.radius + T.radius * scale));
  const Eigen::MatrixXd src_normals_all = vertex_normals(src), dst_normals_all = vertex_normals(dst);
  const size_t num_h = std::min<size_t>(std::max(1, o.hypotheses), alignment.hypotheses.size());
  std::vector<BaseAssignment> solutions;

  // Spectral assignment of one candidate set between shape A and shape B (base-vertex lists,
  // base-to-base distances, positions and normals), with its isometric and orientation scores.
  struct Side {
    const Mesh* mesh;
    const std::vector<int>* base;
    const Eigen::MatrixXd* D;
    const Eigen::MatrixXd* normals;
  };
  // Per-anchor orientation votes of an assignment (orientation.h).
  auto anchor_votes = [&](const BaseAssignment& a, const Side& A, const Side& B, Eigen::VectorXd* weight) {
    Eigen::MatrixXd ap(a.size(), 3), an(a.size(), 3), bp(a.size(), 3), bn(a.size(), 3);
    Eigen::MatrixXd dist(a.size(), a.size());
    for (size_t k = 0; k < a.size(); ++k) {
      const int va = (*A.base)[static_cast<size_t>(a.src[k])], vb = (*B.base)[static_cast<size_t>(a.dst[k])];
      ap.row(k) = A.mesh->V.row(va);
      an.row(k) = A.normals->row(va);
      bp.row(k) = B.mesh->V.row(vb);
      bn.row(k) = B.normals->row(vb);
      for (size_t l = 0; l < a.size(); ++l) dist(k, l) = (*A.D)(a.src[k], a.src[l]);
    }
    return orientation_votes(ap, an, bp, bn, dist, o.orientation, weight);
  };
  auto assign = [&](const CandidateSet& P, const Side& A, const Side& B, HypothesisReport& rep) {
    const Eigen::SparseMatrix<double> M = affinity_matrix(P, *A.D, *B.D, params);
    rep.candidates = P.size();
    rep.nonzeros = M.nonZeros();
    Spectra::SparseSymMatProd<double> op(M);
    const LeadingEigen lead = leading_eigenvector(op, o.eigen);
    rep.eigen_iterations = lead.iterations;
    rep.eigenvalue = lead.value;
    BaseAssignment a = greedy_assignment(P, lead.vector, static_cast<int>(A.base->size()),
                                         static_cast<int>(B.base->size()), o.assignment);
    rep.matched = a.size();
    rep.isometric_error = detail::isometric_error(a, *A.D, *B.D) / src_unit;
    rep.consistency = detail::consistency_score(a, *A.D, *B.D, params, static_cast<int>(A.base->size()));
    Eigen::VectorXd weight;
    const Eigen::VectorXd votes = anchor_votes(a, A, B, &weight);
    rep.orientation = weight.sum() > 0 ? votes.dot(weight) / weight.sum() : 0.0;
    return a;
  };
  const Side src_side{&src, &S.base_vertices, &Ds_sym, &src_normals_all};
  const Side dst_side{&dst, &T.base_vertices, &Dt_scaled, &dst_normals_all};
  // assign(), then re-derive the candidates from the solution while that makes it more consistent
  auto assign_and_improve = [&](const CandidateSet& P, const Side& A, const Side& B, HypothesisReport& rep) {
    BaseAssignment a = assign(P, A, B, rep);
    for (int round = 0; round < o.reassign_rounds; ++round) {
      HypothesisReport next = rep;
      const CandidateSet Q = candidates_from_assignment(a, *A.D, *B.D, params, o.candidates);
      if (Q.size() == 0) break;
      BaseAssignment b = assign(Q, A, B, next);
      if (!(next.consistency > rep.consistency)) break;
      next.reassignments = rep.reassignments + 1;
      rep = next;
      a = std::move(b);
    }
    for (int round = 0; round < o.orientation_rounds && a.size() >= 3; ++round) {
      const double sign = rep.orientation >= 0 ? 1.0 : -1.0;
      // the nearest matched anchors of every source base vertex (itself excluded)
      const int ns = static_cast<int>(A.base->size());
      const int nb = static_cast<int>(std::min<size_t>(static_cast<size_t>(o.orientation.neighbours), a.size() - 1));
      std::vector<Eigen::MatrixXd> src_nb(static_cast<size_t>(ns)), dst_nb(static_cast<size_t>(ns));
      std::vector<int> order(a.size());
      for (int i = 0; i < ns; ++i) {
        std::iota(order.begin(), order.end(), 0);
        std::partial_sort(order.begin(), order.begin() + nb + 1, order.end(), [&](int x, int y) {
          const double dx = (*A.D)(i, a.src[static_cast<size_t>(x)]), dy = (*A.D)(i, a.src[static_cast<size_t>(y)]);
          return dx < dy || (dx == dy && x < y);
        });
        src_nb[static_cast<size_t>(i)].resize(nb, 3);
        dst_nb[static_cast<size_t>(i)].resize(nb, 3);
        int row = 0;
        for (int q = 0; q <= nb && row < nb; ++q) {
          const size_t l = static_cast<size_t>(order[static_cast<size_t>(q)]);
          if (a.src[l] == i) continue;
          src_nb[static_cast<size_t>(i)].row(row) = A.mesh->V.row((*A.base)[static_cast<size_t>(a.src[l])]);
          dst_nb[static_cast<size_t>(i)].row(row) = B.mesh->V.row((*B.base)[static_cast<size_t>(a.dst[l])]);
          ++row;
        }
        src_nb[static_cast<size_t>(i)].conservativeResize(row, 3);
        dst_nb[static_cast<size_t>(i)].conservativeResize(row, 3);
      }
      auto agrees = [&](int i, int j) {
        const int vi = (*A.base)[static_cast<size_t>(i)], vj = (*B.base)[static_cast<size_t>(j)];
        const double vote = pair_orientation_vote(A.mesh->V.row(vi).transpose(), A.normals->row(vi).transpose(),
                                                  B.mesh->V.row(vj).transpose(), B.normals->row(vj).transpose(),
                                                  src_nb[static_cast<size_t>(i)], dst_nb[static_cast<size_t>(i)]);
        return sign * vote > 0;
      };
      const CandidateSet Q = candidates_from_assignment(a, *A.D, *B.D, params, o.candidates, agrees);
      if (Q.size() == 0) break;
      HypothesisReport next = rep;
      BaseAssignment b = assign(Q, A, B, next);
      if (!(std::abs(next.orientation) > std::abs(rep.orientation) &&
            next.consistency >= rep.consistency / o.isometry_tolerance))
        break;
      next.orientation_rounds = rep.orientation_rounds + 1;
      rep = next;
      a = std::move(b);
    }
    return a;
  };

  for (size_t h = 0; h < num_h; ++h) {
    say("spectral assignment, hypothesis " + std::to_string(h + 1) + "/" + std::to_string(num_h));
    HypothesisReport rep;
    rep.chamfer = alignment.hypotheses[h].chamfer;
    rep.mirror = alignment.hypotheses[h].mirror;
    const CandidateSet P = nearest_candidates(alignment.aligned_src(h), alignment.dst_points, o.candidates);
    solutions.push_back(assign_and_improve(P, src_side, dst_side, rep));
    out.hypotheses.push_back(rep);
  }
  auto most_isometric = [&]() {
    size_t b = 0;
    for (size_t h = 1; h < out.hypotheses.size(); ++h)
      if (out.hypotheses[h].consistency > out.hypotheses[b].consistency) b = h;
    return b;
  };
  size_t best = most_isometric();

  // Symmetry composition. A near-symmetric shape has near-isometric self-maps sigma besides the
  // identity: the left/right mirror (orientation-reversing) and, for a human, the front/back
  // half-turn (orientation-preserving). A solution phi that is the true map g composed with one
  // of them (phi = g o sigma, everywhere or on most of the shape) is as consistent as g at long
  // range; phi o sigma = g then. The self-maps come from the same spectral assignment from the
  // source to itself (no new geodesic solve); each composition seeds a fresh candidate set,
  // solved and improved like any other hypothesis, and the final choice below decides.
  if (o.prefer_orientation_preserving && o.symmetry_maps > 0) {
    say("symmetry test: composing with the source's intrinsic self-maps");
    const Alignment self = align_embeddings(es.points, es.points, src_unit, src_unit, o.alignment);
    struct SelfMap {
      BaseAssignment map;
      double consistency;
    };
    std::vector<SelfMap> self_maps;
    size_t tried = 0;
    for (size_t h = 0; h < self.hypotheses.size() && tried < num_h; ++h) {
      if (self.hypotheses[h].chamfer < 1e-12) continue;  // the identity
      ++tried;
      HypothesisReport rep;
      const CandidateSet P = nearest_candidates(self.aligned_src(h), self.dst_points, o.candidates);
      BaseAssignment sigma = assign(P, src_side, src_side, rep);
      // a self-map that leaves most points near where they are is the identity again
      double moved = 0;
      for (size_t q = 0; q < sigma.size(); ++q) moved += Ds_sym(sigma.src[q], sigma.dst[q]);
      if (sigma.size() == 0 || moved / double(sigma.size()) < 4 * S.radius) continue;
      self_maps.push_back({std::move(sigma), rep.consistency});
    }
    std::stable_sort(self_maps.begin(), self_maps.end(),
                     [](const SelfMap& x, const SelfMap& y) { return x.consistency > y.consistency; });
    if (self_maps.size() > static_cast<size_t>(o.symmetry_maps)) self_maps.resize(static_cast<size_t>(o.symmetry_maps));
    const BaseAssignment& phi = solutions[best];
    std::vector<int> image(static_cast<size_t>(out.num_src_samples), -1);  // phi on source base indices
    for (size_t k = 0; k < phi.size(); ++k) image[static_cast<size_t>(phi.src[k])] = phi.dst[k];
    const int k = std::max(1, std::min(o.candidates.k, out.num_dst_samples));
    std::vector<int> dst_order(static_cast<size_t>(out.num_dst_samples));
    for (const SelfMap& sm : self_maps) {
      // candidates of source base i: the K target base vertices nearest (geodesically) to phi(sigma(i))
      std::vector<int> ps, pd;
      size_t seeded = 0;
      for (size_t q = 0; q < sm.map.size(); ++q) {
        const int i = sm.map.src[q], j = image[static_cast<size_t>(sm.map.dst[q])];
        if (j < 0) continue;
        ++seeded;
        std::iota(dst_order.begin(), dst_order.end(), 0);
        std::partial_sort(dst_order.begin(), dst_order.begin() + k, dst_order.end(), [&](int x, int y) {
          return Dt_scaled(j, x) < Dt_scaled(j, y) || (Dt_scaled(j, x) == Dt_scaled(j, y) && x < y);
        });
        for (int c = 0; c < k; ++c) {
          ps.push_back(i);
          pd.push_back(dst_order[static_cast<size_t>(c)]);
        }
      }
      if (seeded < 4) continue;
      CandidateSet P;
      P.src = Eigen::Map<Eigen::VectorXi>(ps.data(), static_cast<Eigen::Index>(ps.size()));
      P.dst = Eigen::Map<Eigen::VectorXi>(pd.data(), static_cast<Eigen::Index>(pd.size()));
      HypothesisReport rep;
      rep.chamfer = std::numeric_limits<double>::quiet_NaN();  // not from an alignment
      rep.symmetry_composed = true;
      rep.repaired = seeded;
      solutions.push_back(assign_and_improve(P, src_side, dst_side, rep));
      out.hypotheses.push_back(rep);
    }
  }
  // Choose: the lowest isometric error, unless an orientation-preserving solution is nearly as good.
  best = most_isometric();
  if (o.prefer_orientation_preserving && out.hypotheses[best].orientation < 0) {
    const double bound = out.hypotheses[best].consistency / o.isometry_tolerance;
    size_t alt = best;
    for (size_t h = 0; h < out.hypotheses.size(); ++h) {
      const auto& r = out.hypotheses[h];
      if (r.orientation > 0 && r.consistency >= bound &&
          (alt == best || r.consistency > out.hypotheses[alt].consistency))
        alt = h;
    }
    if (alt == best)
      out.warnings.push_back("the most isometric solution reverses orientation and no orientation-preserving one "
                             "is close: the map may be left/right flipped");
    best = alt;
  }
  out.chosen_hypothesis = static_cast<int>(best);
  const BaseAssignment& chosen = solutions[best];
  out.timings.assignment = detail::seconds_since(t0);

  // 4. Anchor refinement: move the target anchors off the base-vertex grid (refinement.h).
  t0 = clock::now();
  const size_t m = chosen.size();
  std::vector<int> anchor_src(m), anchor_dst(m);
  Eigen::MatrixXd src_rows(static_cast<Eigen::Index>(m), src.num_vertices());
  Eigen::MatrixXd dst_rows(static_cast<Eigen::Index>(m), dst.num_vertices());
  for (size_t k = 0; k < m; ++k) {
    anchor_src[k] = S.base_vertices[static_cast<size_t>(chosen.src[k])];
    anchor_dst[k] = T.base_vertices[static_cast<size_t>(chosen.dst[k])];
    src_rows.row(static_cast<Eigen::Index>(k)) = S.distances.row(chosen.src[k]);
    dst_rows.row(static_cast<Eigen::Index>(k)) = T.distances.row(chosen.dst[k]) * scale;
  }
  for (int it = 0; it < o.refinement.iterations; ++it) {
    say("refining anchors, round " + std::to_string(it + 1) + "/" + std::to_string(o.refinement.iterations));
    const std::vector<int> moved =
        refine_anchor_images(src_rows, anchor_src, dst_rows, anchor_dst, T.radius * scale, o.refinement);
    std::vector<int> changed;
    for (size_t k = 0; k < m; ++k)
      if (moved[k] != anchor_dst[k]) changed.push_back(static_cast<int>(k));
    if (changed.empty()) break;
    std::vector<int> sources;
    for (int k : changed) sources.push_back(moved[static_cast<size_t>(k)]);
    const Eigen::MatrixXd fresh = detail::rows_from(dst_solver, sources, threads);
    for (size_t i = 0; i < changed.size(); ++i) {
      dst_rows.row(changed[i]) = fresh.row(static_cast<Eigen::Index>(i)) * scale;
      anchor_dst[static_cast<size_t>(changed[i])] = moved[static_cast<size_t>(changed[i])];
    }
  }
  for (size_t k = 0; k < m; ++k) {
    out.base_src.push_back(anchor_src[k]);
    out.base_dst.push_back(anchor_dst[k]);
    out.base_score.push_back(chosen.score[k]);
  }
  out.timings.refinement = detail::seconds_since(t0);

  // 5. Dense extension.
  t0 = clock::now();
  say("dense map");
  DenseMapOptions dopt = o.dense;
  dopt.threads = threads;
  std::vector<int> identity(m);
  std::iota(identity.begin(), identity.end(), 0);
  out.map = dense_map(src_rows, dst_rows, identity, identity, T.radius * scale, dopt);
  out.timings.dense = detail::seconds_since(t0);
  out.timings.total = detail::seconds_since(t_start);
  return out;
}

/// \brief Match two meshes with the CGAL geodesic solver selected by options.geodesics.
/// Validates both meshes first (validate_mesh) and builds one solver per mesh.
MatchResult match(const Mesh& src, const Mesh& dst, const PipelineOptions& options = {});

}  // namespace spectral_corr
