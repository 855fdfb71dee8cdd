#pragma once
/// \file map_choice.h
/// \brief Choose among dense candidate maps of one pair (the pipeline's refined map, the
/// descriptor functional map's, ...) by an intrinsic, orientation-aware criterion: the energy of
/// descriptor_fmap.h (descriptor preservation, Laplacian and descriptor commutativity,
/// orientation) at the functional map each candidate induces.
///
/// Why this criterion: on humans the spectral assignment can return the half-turn of the truth
/// (left/right mirror composed with front/back), which keeps orientation, so a triple-product
/// vote cannot see it, and which is nearly an isometry, so a map's own spectral residual barely
/// sees it. The descriptor energy is evaluated on the same terms for every candidate, in the same
/// basis: the descriptors see front from back, the orientation term sees the mirror.

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/descriptor_fmap.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/mean_curvature.h>
#include <spectral_corr/types.h>
#include <spectral_corr/zoomout.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace spectral_corr {

/// \brief The k by k functional map a point map induces: the least-squares C with
/// Φt[T(v)] ≈ Φs[v] C over the source basis rows with an image (mass-weighted; zoomout.h's fit).
/// \param map  #V(src mesh) target vertex of each source vertex (-1: none)
/// \throw InvalidInputError when no source row has an image in the target basis
inline Eigen::MatrixXd functional_map_of(const LaplaceBasis& src, const LaplaceBasis& dst, const VertexMap& map, int k) {
  int dst_vertices = 0;
  for (int w : dst.vertices) dst_vertices = std::max(dst_vertices, w + 1);
  std::vector<int> dst_row(dst_vertices, -1);
  for (size_t r = 0; r < dst.vertices.size(); ++r) dst_row[dst.vertices[r]] = static_cast<int>(r);
  std::vector<std::pair<int, int>> rows;  // (source row, target row)
  for (size_t r = 0; r < src.vertices.size(); ++r) {
    const int v = src.vertices[r];
    const int w = v < map.size() ? map(v) : -1;
    if (w >= 0 && w < dst_vertices && dst_row[w] >= 0) rows.emplace_back(static_cast<int>(r), dst_row[w]);
  }
  if (rows.empty()) throw InvalidInputError("functional_map_of: no source vertex has an image in the target basis");
  Eigen::MatrixXd A(rows.size(), k), B(rows.size(), k);
  Eigen::VectorXd weight(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    A.row(i) = src.functions.row(rows[i].first).head(k);
    B.row(i) = dst.functions.row(rows[i].second).head(k);
    weight(i) = src.mass(rows[i].first);
  }
  const Eigen::MatrixXd AtW = A.transpose() * weight.asDiagonal();
  return (AtW * A).ldlt().solve(AtW * B);
}

/// The two shapes' smoothed signed mean curvature (mean_curvature.h) at their bases' rows.
struct CurvatureFields {
  Eigen::VectorXd src, dst;
};

/// \brief curvature_fields over the vertices of \p src and \p dst (each mesh with the basis
/// built on it).
/// \throw InvalidInputError, SolverError as cotan_laplacian and mean_curvature
inline CurvatureFields curvature_fields(const Mesh& src_mesh, const LaplaceBasis& src, const Mesh& dst_mesh,
                                        const LaplaceBasis& dst, const MeanCurvatureOptions& options = {}) {
  auto field = [&](const Mesh& mesh, const LaplaceBasis& basis) {
    Eigen::VectorXi mask = Eigen::VectorXi::Zero(mesh.num_vertices());
    for (int v : basis.vertices) mask(v) = 1;
    const CotanLaplacian laplacian = cotan_laplacian(mesh, mask);
    if (laplacian.vertices != basis.vertices)
      throw InvalidInputError("curvature_fields: the basis was not built on this mesh's vertices");
    return mean_curvature(mesh, laplacian, options);
  };
  return {field(src_mesh, src), field(dst_mesh, dst)};
}

namespace detail {
/// (source row mass, squared curvature difference) of every source basis row whose image under
/// \p map is a target basis row
inline std::vector<std::pair<double, double>> curvature_differences(const LaplaceBasis& src, const LaplaceBasis& dst,
                                                                   const CurvatureFields& curvature,
                                                                   const VertexMap& map) {
  int dst_vertices = 0;
  for (int w : dst.vertices) dst_vertices = std::max(dst_vertices, w + 1);
  std::vector<int> dst_row(dst_vertices, -1);
  for (size_t r = 0; r < dst.vertices.size(); ++r) dst_row[dst.vertices[r]] = static_cast<int>(r);
  std::vector<std::pair<double, double>> out;
  out.reserve(src.vertices.size());
  for (size_t r = 0; r < src.vertices.size(); ++r) {
    const int v = src.vertices[r];
    const int w = v < map.size() ? map(v) : -1;
    if (w < 0 || w >= dst_vertices || dst_row[w] < 0) continue;
    const double d = curvature.src(r) - curvature.dst(dst_row[w]);
    out.emplace_back(src.mass(r), d * d);
  }
  return out;
}
}  // namespace detail

/// \brief How differently a map bends the surface: the mass-weighted mean of (H_src(v) -
/// H_dst(T v))^2 over the source basis rows whose image is a target basis row (lower = better).
/// \throw InvalidInputError when no source row has such an image
inline double curvature_error(const LaplaceBasis& src, const LaplaceBasis& dst, const CurvatureFields& curvature,
                              const VertexMap& map) {
  double sum = 0, mass = 0;
  for (const auto& [m, d2] : detail::curvature_differences(src, dst, curvature, map)) {
    sum += m * d2;
    mass += m;
  }
  if (!(mass > 0)) throw InvalidInputError("curvature_error: no source vertex has an image in the target basis");
  return sum / mass;
}

/// \brief curvature_error over the part of the map that bends alike: the mass-weighted mean of the
/// squared differences over the rows with the smallest ones, \p keep of the mass (0 < keep <= 1).
///
/// Why trimmed: the mean of squares is ruled by a few regions of extreme curvature (fingers, toes,
/// the nose) where a map a vertex off differs by a lot. On FAUST tr_reg_004 -> tr_reg_062 the true
/// map had the highest curvature error of the four orientation-preserving candidates (18.2 against
/// 11.3-20.0) and the lowest but one with 80 % of the mass kept.
/// \throw InvalidInputError when no source row has an image, or keep is not in (0, 1]
inline double trimmed_curvature_error(const LaplaceBasis& src, const LaplaceBasis& dst,
                                      const CurvatureFields& curvature, const VertexMap& map, double keep) {
  if (!(keep > 0 && keep <= 1))
    throw InvalidInputError("trimmed_curvature_error: keep must be in (0, 1], got " + std::to_string(keep));
  std::vector<std::pair<double, double>> diffs = detail::curvature_differences(src, dst, curvature, map);
  double total = 0;
  for (const auto& md : diffs) total += md.first;
  if (!(total > 0))
    throw InvalidInputError("trimmed_curvature_error: no source vertex has an image in the target basis");
  std::sort(diffs.begin(), diffs.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  double sum = 0, mass = 0;
  for (const auto& [m, d2] : diffs) {
    if (mass > 0 && mass + m > keep * total) break;
    sum += m * d2;
    mass += m;
  }
  return sum / mass;
}

/// How one candidate map is judged (choose_map).
struct CandidateScore {
  /// min over C of the mass-weighted |Φs C - Φt[T]|^2 per unit mass and per eigenfunction, in
  /// energy.k eigenfunctions, or choose_map's residual_size (zoomout.h's spectral_residual): how
  /// far the map is from a smooth one
  double residual = 0;
  double refined_residual = 0;  ///< the same in energy.k eigenfunctions (= residual without residual_size)
  /// the orientation term of \p energy at that C over the same term for the reversed orientation:
  /// below 1 the map preserves orientation, above 1 it mirrors (nan without orientation operators)
  double orientation_ratio = 0;
  double energy = 0;  ///< the whole energy at that C (reported, not used in the choice)
  /// curvature_error of the map (nan when choose_map was given no curvature fields)
  double curvature_error = std::numeric_limits<double>::quiet_NaN();
  /// trimmed_curvature_error of the map with the rule's curvature_keep (nan likewise)
  double trimmed_curvature_error = std::numeric_limits<double>::quiet_NaN();
};

/// Result of choose_map.
struct MapChoice {
  size_t chosen = 0;                   ///< index into the candidates
  std::vector<CandidateScore> scores;  ///< one per candidate
};

/// How choose_map decides between the scored candidates.
struct MapChoiceRule {
  /// A challenger replaces the incumbent (candidate 0) only with a residual lower by this fraction.
  double margin = 0.1;
  /// Eigenfunctions the residual is measured in (0 = energy.k; clamped to both bases).
  int residual_size = 0;
  /// With residual_size: the residual in residual_size functions judges only a challenger whose
  /// map lies farther than this from the chosen one's (map_separation), with twin_margin; a
  /// nearer challenger is judged by its residual in energy.k functions with margin (0 = every
  /// challenger by the residual in residual_size functions, with margin). Why: the functions a map
  /// was not refined in tell a human from its half-turned twin (the feet, the face, the hands),
  /// which lies 0.2-0.3 away, but between two variants of one map (0.06 apart on TOSCA) they
  /// pick the variant that is worse (bench/results/twin_judges_2026-12-18.md).
  double twin_separation = 0;
  double twin_margin = 0.05;  ///< the margin of a challenger beyond twin_separation
  /// With twin_separation: a twin (a challenger beyond it) replaces the chosen map only if it also
  /// bends the surface less (a lower curvature_error; choose_map then needs the curvature fields),
  /// and then by either residual: in residual_size functions with twin_margin, or in energy.k
  /// functions with margin. Why: two near-isometries are what neither residual tells apart
  /// reliably. On a decimated proxy (TOSCA michael0 -> michael11 at full resolution) the residual
  /// in 150 functions preferred a wrong map to the truth by 10 % while the truth won by 12.5 % in
  /// 30 functions and had 0.68 times the wrong map's curvature error; on the 209 5k pairs the
  /// rule chooses as twin_separation alone (bench/results/twin_curvature_2026-12-18.md).
  bool twin_curvature = false;
  /// Judge every challenger by one score, refined_residual (energy.k functions) times
  /// trimmed_curvature_error (lower = better), and replace the incumbent only with a score lower
  /// by joint_margin; residual_size and the twin rules then do not decide (choose_map needs the
  /// curvature fields). Why: on humans the truth and its half-turned or partly flipped twins are
  /// all near-isometries, and neither judge alone ranks them: the residual prefers a twin on some
  /// pairs, the curvature on others, and rarely both on the same pair. Measured on the verified
  /// candidates of FAUST 5k (161 pairs) and TOSCA 5k (48), 2026-12-20
  /// (bench/results/joint_judge_2026-12-20.md): among orientation-preserving candidates the
  /// product picks a right map wherever one exists; the residual in 150 functions alone failed on
  /// 4 FAUST pairs, the twin rules on 5.
  bool joint = false;
  double joint_margin = 0.05;  ///< the margin of a challenger against the incumbent in the joint score
  double curvature_keep = 0.8;  ///< the mass fraction trimmed_curvature_error keeps
};

/// \brief How far apart two maps into one target are: the mean distance between the images of a
/// source vertex under \p a and under \p b (over the vertices both map), divided by \p unit.
/// \param dst_positions  #V(dst mesh) by 3
/// \throw InvalidInputError when no source vertex has an image under both
inline double map_separation(const Eigen::MatrixXd& dst_positions, double unit, const VertexMap& a,
                             const VertexMap& b) {
  double sum = 0;
  Eigen::Index count = 0;
  const Eigen::Index n = std::min(a.size(), b.size());
  for (Eigen::Index v = 0; v < n; ++v) {
    if (a(v) < 0 || b(v) < 0 || a(v) >= dst_positions.rows() || b(v) >= dst_positions.rows()) continue;
    sum += (dst_positions.row(a(v)) - dst_positions.row(b(v))).norm();
    ++count;
  }
  if (count == 0) throw InvalidInputError("map_separation: no source vertex has an image under both maps");
  return sum / static_cast<double>(count) / unit;
}

namespace detail {
/// choose_map()'s score of one candidate map \p m (k: energy.k; kr: the residual's size;
/// dst_row: the target basis row of each target vertex, -1 outside the basis).
inline CandidateScore candidate_score(const FunctionalMapEnergy& energy, const LaplaceBasis& src,
                                      const LaplaceBasis& dst, const VertexMap& m, int k, int kr,
                                      const std::vector<int>& dst_row, const MapChoiceRule& rule,
                                      const CurvatureFields* curvature) {
  const int dst_vertices = static_cast<int>(dst_row.size());
  CandidateScore score;
  const Eigen::MatrixXd C = functional_map_of(src, dst, m, k);
  const Eigen::MatrixXd Cr = kr == k ? C : functional_map_of(src, dst, m, kr);
  double sum = 0, refined_sum = 0, mass = 0;
  for (size_t r = 0; r < src.vertices.size(); ++r) {
    const int v = src.vertices[r];
    const int w = v < m.size() ? m(v) : -1;
    if (w < 0 || w >= dst_vertices || dst_row[w] < 0) continue;
    sum += src.mass(r) * (src.functions.row(r).head(kr) * Cr - dst.functions.row(dst_row[w]).head(kr)).squaredNorm();
    if (kr != k)
      refined_sum +=
          src.mass(r) * (src.functions.row(r).head(k) * C - dst.functions.row(dst_row[w]).head(k)).squaredNorm();
    mass += src.mass(r);
  }
  score.residual = sum / mass / kr;
  score.refined_residual = kr == k ? score.residual : refined_sum / mass / k;
  const double preserving = commutator_energy(C, energy.Ot, energy.Os, energy.orientation_sign);
  const double reversing = commutator_energy(C, energy.Ot, energy.Os, -energy.orientation_sign);
  score.orientation_ratio = reversing > 0 ? preserving / reversing : std::numeric_limits<double>::quiet_NaN();
  score.energy = energy(C);
  if (curvature) {
    score.curvature_error = curvature_error(src, dst, *curvature, m);
    score.trimmed_curvature_error = trimmed_curvature_error(src, dst, *curvature, m, rule.curvature_keep);
  }
  return score;
}
}  // namespace detail

/// \brief Score each candidate by the functional map it induces in energy.k eigenfunctions
/// (functional_map_of), then choose: candidates that reverse orientation (ratio > 1) are out
/// unless all do; among the rest the lowest residual, but a challenger replaces candidate 0
/// (the incumbent) only with a residual lower by the factor \p margin (< (1 - margin) times).
///
/// With rule.joint the eligible candidates are ranked by refined_residual times
/// trimmed_curvature_error instead (MapChoiceRule::joint), with rule.joint_margin against the
/// incumbent.
///
/// The residual after ZoomOut separates the half-turned human from the true map (a half-turn is
/// only nearly an isometry: feet, face and hands do not fit), the orientation ratio the mirror
/// (which fits as well as the truth).
/// \param energy      built with orientation operators (orientation_weight > 0) for the filter
/// \param candidates  each #V(src mesh) (-1: unmatched); the pipeline's map first
/// \param rule        the margins and the residual's size (the orientation ratio is always taken
///                    at energy.k)
/// \param dst_positions  the target mesh's #V by 3 vertices, and \p dst_unit the length the
///                       separations are measured in (the target's sqrt(area)); needed with
///                       rule.twin_separation
/// \param curvature  the two shapes' curvature_fields over the bases' rows: each score's
///                   curvature errors; needed with rule.twin_curvature or rule.joint
/// \param threads    the candidates are scored side by side on up to this many threads (0 = all
///                   cores); the scores and the choice do not depend on it
/// \throw InvalidInputError for no candidates, a candidate without any matched basis vertex (the
///        first such candidate's), a twin_separation without positions or unit, a twin_curvature
///        or joint rule without curvature fields, or a curvature_keep outside (0, 1]
inline MapChoice choose_map(const FunctionalMapEnergy& energy, const LaplaceBasis& src, const LaplaceBasis& dst,
                            const std::vector<VertexMap>& candidates, const MapChoiceRule& rule,
                            const Eigen::MatrixXd& dst_positions = Eigen::MatrixXd(), double dst_unit = 0,
                            const CurvatureFields* curvature = nullptr, int threads = 1) {
  if (candidates.empty()) throw InvalidInputError("choose_map: no candidate map");
  const bool twins = rule.residual_size > 0 && rule.twin_separation > 0;
  if (twins && (dst_positions.rows() == 0 || !(dst_unit > 0)))
    throw InvalidInputError(
        "choose_map: a twin separation needs the target's vertex positions and length unit (pass them, or set "
        "twin_separation to 0)");
  const bool twin_curvature = twins && rule.twin_curvature && !rule.joint;
  if (rule.joint && !curvature)
    throw InvalidInputError(
        "choose_map: the joint rule needs the two shapes' curvature fields (pass them, or set joint to false)");
  if (twin_curvature && !curvature)
    throw InvalidInputError(
        "choose_map: twin_curvature needs the two shapes' curvature fields (pass them, or set twin_curvature to "
        "false)");
  const int k = energy.k;
  const int bases = static_cast<int>(std::min(src.functions.cols(), dst.functions.cols()));
  const int kr = rule.residual_size > 0 ? std::min(rule.residual_size, bases) : k;
  int dst_vertices = 0;
  for (int w : dst.vertices) dst_vertices = std::max(dst_vertices, w + 1);
  std::vector<int> dst_row(dst_vertices, -1);
  for (size_t r = 0; r < dst.vertices.size(); ++r) dst_row[dst.vertices[r]] = static_cast<int>(r);
  MapChoice out;
  out.scores.resize(candidates.size());
  // each candidate's score on its own; a failure is reported for the first failing candidate,
  // whichever thread met it first
  std::vector<std::exception_ptr> failures(candidates.size());
  parallel_for_each(static_cast<int>(candidates.size()), threads, [&](int c) {
    try {
      out.scores[c] = detail::candidate_score(energy, src, dst, candidates[c], k, kr, dst_row, rule, curvature);
    } catch (...) {
      failures[c] = std::current_exception();
    }
  });
  for (const std::exception_ptr& failure : failures)
    if (failure) std::rethrow_exception(failure);
  auto reversed = [&](size_t c) { return out.scores[c].orientation_ratio > 1.0; };

  bool any_preserving = false;
  for (size_t c = 0; c < candidates.size(); ++c) any_preserving = any_preserving || !reversed(c);
  auto eligible = [&](size_t c) { return !any_preserving || !reversed(c); };
  // The incumbent, or the first eligible candidate if the incumbent is out; then each challenger
  // against the one chosen so far, with the margin only against the incumbent.
  const size_t none = candidates.size();
  size_t chosen = eligible(0) ? 0 : none;
  auto joint_score = [&](size_t c) { return out.scores[c].refined_residual * out.scores[c].trimmed_curvature_error; };
  for (size_t c = 1; c < candidates.size(); ++c) {
    if (!eligible(c)) continue;
    if (chosen == none) {
      chosen = c;
      continue;
    }
    if (rule.joint) {
      const double margin = chosen == 0 ? rule.joint_margin : 0.0;
      if (joint_score(c) < (1.0 - margin) * joint_score(chosen)) chosen = c;
      continue;
    }
    const bool twin = !twins || map_separation(dst_positions, dst_unit, candidates[c], candidates[chosen]) > rule.twin_separation;
    const CandidateScore &challenger = out.scores[c], &current = out.scores[chosen];
    const bool against_incumbent = chosen == 0;  // the margins apply only against the incumbent
    const double margin = against_incumbent ? rule.margin : 0.0;
    const bool wins_refined = challenger.refined_residual < (1.0 - margin) * current.refined_residual;
    if (!(twins && twin)) {
      // judged in energy.k functions (or, without twin_separation, in residual_size with margin)
      const bool wins = twins ? wins_refined : challenger.residual < (1.0 - margin) * current.residual;
      if (wins) chosen = c;
      continue;
    }
    const double twin_margin = against_incumbent ? rule.twin_margin : 0.0;
    const bool wins_residual = challenger.residual < (1.0 - twin_margin) * current.residual;
    if (!twin_curvature) {
      if (wins_residual) chosen = c;
    } else if (challenger.curvature_error < current.curvature_error && (wins_residual || wins_refined)) {
      chosen = c;
    }
  }
  out.chosen = chosen == none ? 0 : chosen;
  return out;
}

/// choose_map with MapChoiceRule{margin, residual_size}.
inline MapChoice choose_map(const FunctionalMapEnergy& energy, const LaplaceBasis& src, const LaplaceBasis& dst,
                            const std::vector<VertexMap>& candidates, double margin = 0.1, int residual_size = 0) {
  MapChoiceRule rule;
  rule.margin = margin;
  rule.residual_size = residual_size;
  return choose_map(energy, src, dst, candidates, rule);
}

/// Options of flip_free_choice.
struct FlipFreeOptions {
  /// Compute the descriptor functional map's candidate and choose (off: the pipeline's map stays)
  bool enabled = true;
  /// The candidate's functional map: k = 30 (pyFM's), WKS from the first 30 eigenpairs (pyFM: 128;
  /// measured on 20 FAUST 5k pairs, the candidate alone was wrong on 6 pairs, against 9 with WKS
  /// from all 120 eigenpairs and 5 of 8 hard pairs without the orientation term; all with the
  /// earlier fixed term weights). With the normalized terms (descriptor_fmap.h), on the 20 FAUST
  /// pairs whose map was wrong and 20 others (2026-12-18), the median error of the point map before
  /// ZoomOut was 0.236 / 0.078 (wrong / other pairs) from 30 eigenpairs, 0.238 / 0.061 from 60,
  /// 0.197 / 0.060 from 120, 0.230 / 0.097 with k = 40; each below 0.15 on 4-5 of the 20: kept.
  DescriptorMapOptions descriptors = [] {
    DescriptorMapOptions d;
    d.size = 30;
    d.descriptors.basis_size = 30;
    return d;
  }();
  double margin = 0.1;  ///< a challenger's residual must be this fraction below the pipeline map's
  /// An orientation-preserving challenger also wins with a curvature error (curvature_error) this
  /// fraction below the pipeline map's (0 = off) and a residual at most curvature_residual_ratio
  /// times the pipeline map's. The residual cannot see a human's half-turn (the half-turned map
  /// often fits a functional map better than the truth); the curvature can. Measured on the
  /// pipeline's own maps and candidates (2026-12-17, FAUST 5k all 161 pairs, TOSCA 5k 48): the 5
  /// half-turned maps whose candidate was right had 0.46-0.65 times its curvature error; of the
  /// wrong candidates, the one with the lowest ratio had 0.71 (TOSCA michael0 -> michael2, its
  /// residual 2.4 times the map's), the next 0.79. Right candidates of right maps ranged down to
  /// 0.31 (swapping one right map for another, within 0.012 of each other).
  double curvature_margin = 0.3;
  /// The curvature's challenger must not fit a functional map much worse: the right candidates
  /// above had 0.92-1.88 times the map's residual, the wrong ones with the lowest curvature
  /// ratios 2.4 and 1.75-2.15 (first measurement, 2.0 chosen). With the normalized descriptor
  /// terms (2026-12-18, same 209 pairs) the candidates that won by curvature had 0.96-1.66 times
  /// the map's residual, and three wrong candidates of right maps passed the curvature margin
  /// (ratios 0.66-0.70) with 2.02, 2.02 and 3.1 times it: 1.8 sits in that gap.
  double curvature_residual_ratio = 1.8;
  /// With the curvature fields, a candidate that wins by its residual alone but has a higher
  /// curvature error than the pipeline's map, when that map preserves orientation, is kept out
  /// (both judges must agree, as for the verification's twins, VerificationOptions::twin_curvature;
  /// a mirror image bends the surface alike, so a reversing map is not protected). Measured (2026-12-20, bases at
  /// unit area): TOSCA 5k victoria0 -> victoria21, a candidate 10.6 % lower in residual and
  /// 4.5 % higher in curvature error, 0.33 direct error against the map's 0.05.
  bool curvature_veto = true;
  MeanCurvatureOptions curvature;  ///< the curvature fields' smoothing
  /// Basis growth per iteration of the candidate's ZoomOut (the pipeline's step is for the
  /// final map; the candidate only has to be good enough to be judged and, when chosen, accurate).
  /// Measured on TOSCA 5k (48 pairs) and FAUST 5k (20 pairs): 10 instead of 5 chose the same map
  /// on every pair, every error within 0.001, and took 0.5 s less per pair.
  int refinement_step = 10;
  /// The candidate is judged after a cheaper ZoomOut: global searches up to this basis size,
  /// local ones beyond (zoomout.h's global_search_size). Only a chosen candidate is refined again
  /// with global searches throughout, which is more accurate for a map that starts far from sharp.
  /// 0 = judge the fully refined candidate. Measured on TOSCA 5k (48 pairs) and FAUST 5k (20):
  /// global up to 60 chose the same map as global throughout on 67 of 68 pairs, at half the cost.
  int screening_global_size = 60;
  /// Screen only when the source basis has at most this many vertices. At 52k vertices (TOSCA
  /// michael0 -> michael1) the screening's local searches made the step slower, 55 s against
  /// 37 s: its rows outside the fit start the last, local iteration from the descriptor map's
  /// images and walk far. Between 5k (a gain) and 52k (a loss) the break-even is not measured.
  int screening_max_vertices = 20000;
};

/// Result of flip_free_choice.
struct FlipFreeResult {
  VertexMap map;                 ///< the chosen map
  bool descriptor_map_chosen = false;
  MapChoice choice;              ///< scores of (0) the pipeline's map, (1) the descriptor candidate
  /// curvature_error of (0) the pipeline's map and (1) the candidate (empty without curvature fields)
  std::vector<double> curvature_errors;
  bool chosen_by_curvature = false;  ///< the candidate won by its curvature error, not its residual
  bool vetoed_by_curvature = false;  ///< the candidate won by its residual, lost by its curvature error
  double descriptor_solve_residual = 0;  ///< of the least-squares functional map
};

namespace detail {
/// The ZoomOut of the flip-free candidate: the pipeline's, from the functional map's own size,
/// in steps of options.refinement_step, with global searches throughout (\p screening false) or
/// up to options.screening_global_size (\p screening, at most options.screening_max_vertices).
inline ZoomOutOptions candidate_zoomout(const FunctionalMapEnergy& energy, const LaplaceBasis& src_basis,
                                        const FlipFreeOptions& options, const ZoomOutOptions& zoomout_options,
                                        bool screening) {
  // The descriptor map is a global guess, not a map to sharpen: its refinement searches every
  // target vertex well beyond the pipeline's 30 functions (with the local search beyond 30,
  // TOSCA michael0 -> michael1 stayed flipped: 0.52 direct vs 0.016). It starts at the functional
  // map's own size, as pyFM's ZoomOut does: refitting at 20 functions first discards part of
  // what the 30 by 30 map knows (michael0 -> michael1: 0.0157 from 20, 0.0091 from 30; the 48
  // TOSCA pairs 0.0189 -> 0.0187, the 20 FAUST pairs 0.0442 -> 0.0443).
  ZoomOutOptions out = zoomout_options;
  out.global_search_size = 0;
  out.initial_size = std::max(zoomout_options.initial_size, energy.k);
  out.step = std::max(1, options.refinement_step);
  const bool screen = static_cast<Eigen::Index>(src_basis.vertices.size()) <= options.screening_max_vertices;
  if (screening && screen) out.global_search_size = std::max(0, options.screening_global_size);
  return out;
}
}  // namespace detail

/// The flip-free step's challenger before the choice (descriptor_candidate).
struct DescriptorCandidate {
  VertexMap seed;      ///< the descriptor functional map's point map (the ZoomOut seed)
  VertexMap screened;  ///< that seed after the screening ZoomOut: the map judged
  bool screened_locally = false;  ///< the screening searched locally: a chosen candidate is refined again
  double solve_residual = 0;      ///< of the least-squares functional map
};

/// \brief The flip-free step's candidate: the descriptor functional map (descriptor_fmap.h), its
/// point map and the screening ZoomOut. It needs neither the pipeline's map nor its anchors, so
/// the pipeline computes it in the background from the start of the pair's work, with an empty
/// \p outside_basis, and completes it with its dense map later (complete_outside_basis).
/// \param energy           functional_map_energy() of the two shapes with options.descriptors
/// \param src_mesh         the mesh the source basis is over
/// \param outside_basis    #V(src mesh) images of the source vertices outside the source basis
///                         (which no functional map reaches): the pipeline's dense map; where it
///                         is shorter (empty) those vertices keep -1, which ZoomOut never reads
/// \param zoomout_options  the refinement of the candidate (the pipeline's)
/// \throw InvalidInputError, SolverError as descriptor_functional_map
inline DescriptorCandidate descriptor_candidate(const FunctionalMapEnergy& energy, const Mesh& src_mesh,
                                                const LaplaceBasis& src_basis, const LaplaceBasis& dst_basis,
                                                const VertexMap& outside_basis, const FlipFreeOptions& options,
                                                const ZoomOutOptions& zoomout_options, int threads = 1) {
  DescriptorCandidate out;
  const Eigen::MatrixXd C = minimize_functional_map_energy(energy, &out.solve_residual);
  out.seed = point_map_from_functional_map(src_basis, dst_basis, C, src_mesh.num_vertices(), threads);
  for (Eigen::Index v = 0; v < out.seed.size(); ++v)
    if (out.seed(v) < 0 && v < outside_basis.size()) out.seed(v) = outside_basis(v);
  const ZoomOutOptions screening = detail::candidate_zoomout(energy, src_basis, options, zoomout_options, true);
  out.screened_locally = screening.global_search_size > 0;
  out.screened = zoomout(src_basis, dst_basis, out.seed, screening, threads).map;
  return out;
}

/// \brief Give the source vertices outside the basis that \p candidate left unmatched (-1) their
/// image in \p outside_basis: the same candidate as descriptor_candidate() given that map, since
/// neither the functional map nor ZoomOut reads or moves those vertices.
inline void complete_outside_basis(DescriptorCandidate& candidate, const VertexMap& outside_basis) {
  for (VertexMap* m : {&candidate.seed, &candidate.screened})
    for (Eigen::Index v = 0; v < m->size() && v < outside_basis.size(); ++v)
      if ((*m)(v) < 0) (*m)(v) = outside_basis(v);
}

/// \brief The flip-free choice between the pipeline's refined \p map and \p candidate
/// (descriptor_candidate() with the same options): choose_map, or with \p curvature (the two
/// shapes' curvature_fields) also an orientation-preserving candidate whose curvature error is
/// options.curvature_margin lower and a residual at most options.curvature_residual_ratio times
/// the map's, and (options.curvature_veto) no candidate whose curvature error is higher than an
/// orientation-preserving map's; a chosen candidate screened locally is refined again with
/// global searches throughout.
/// \param map  #V(src mesh) the pipeline's refined map (outside the source basis the same images
///             as the candidate's outside_basis: ZoomOut does not move them)
inline FlipFreeResult choose_flip_free(const FunctionalMapEnergy& energy, const LaplaceBasis& src_basis,
                                       const LaplaceBasis& dst_basis, const VertexMap& map,
                                       DescriptorCandidate candidate, const FlipFreeOptions& options,
                                       const ZoomOutOptions& zoomout_options, int threads = 1,
                                       const CurvatureFields* curvature = nullptr) {
  FlipFreeResult out;
  out.descriptor_solve_residual = candidate.solve_residual;
  MapChoiceRule rule;
  rule.margin = options.margin;
  out.choice = choose_map(energy, src_basis, dst_basis, {map, candidate.screened}, rule, Eigen::MatrixXd(), 0, nullptr,
                          threads);
  out.descriptor_map_chosen = out.choice.chosen == 1;
  if (curvature && options.curvature_margin > 0) {
    for (const VertexMap* m : {&map, static_cast<const VertexMap*>(&candidate.screened)})
      out.curvature_errors.push_back(curvature_error(src_basis, dst_basis, *curvature, *m));
    const bool preserving = !(out.choice.scores[1].orientation_ratio > 1.0);
    const bool smooth_enough =
        out.choice.scores[1].residual <= options.curvature_residual_ratio * out.choice.scores[0].residual;
    // (a map that reverses orientation is not protected: curvature cannot tell a mirror image)
    const bool map_preserving = !(out.choice.scores[0].orientation_ratio > 1.0);
    if (out.descriptor_map_chosen && options.curvature_veto && map_preserving &&
        out.curvature_errors[1] > out.curvature_errors[0]) {
      out.descriptor_map_chosen = false;
      out.vetoed_by_curvature = true;
    } else if (!out.descriptor_map_chosen && preserving && smooth_enough &&
        out.curvature_errors[1] < (1.0 - options.curvature_margin) * out.curvature_errors[0]) {
      out.descriptor_map_chosen = out.chosen_by_curvature = true;
    }
  }
  if (!out.descriptor_map_chosen) {
    out.map = map;
  } else if (candidate.screened_locally) {
    const ZoomOutOptions full = detail::candidate_zoomout(energy, src_basis, options, zoomout_options, false);
    out.map = zoomout(src_basis, dst_basis, candidate.seed, full, threads).map;
  } else {
    out.map = std::move(candidate.screened);
  }
  return out;
}

/// \brief The flip-free step after the spectral refinement: a second, independent candidate map
/// from the descriptor functional map (descriptor_fmap.h) refined by ZoomOut, then choose_map
/// between it and the pipeline's refined map; a chosen candidate is refined again, globally
/// (FlipFreeOptions::screening_global_size). descriptor_candidate() then choose_flip_free().
/// \param energy               functional_map_energy() of the two shapes with options.descriptors
/// \param src_mesh             the mesh the source basis is over
/// \param src_basis, dst_basis  the bases zoomout used (at least descriptors.size eigenfunctions)
/// \param map                   #V(src mesh) the pipeline's refined map
/// \param zoomout_options       the refinement of the candidate (the pipeline's)
/// \throw InvalidInputError, SolverError as descriptor_functional_map
inline FlipFreeResult flip_free_choice(const FunctionalMapEnergy& energy, const Mesh& src_mesh,
                                       const LaplaceBasis& src_basis, const LaplaceBasis& dst_basis,
                                       const VertexMap& map, const FlipFreeOptions& options,
                                       const ZoomOutOptions& zoomout_options, int threads = 1,
                                       const CurvatureFields* curvature = nullptr) {
  return choose_flip_free(energy, src_basis, dst_basis, map,
                          descriptor_candidate(energy, src_mesh, src_basis, dst_basis, map, options, zoomout_options,
                                               threads),
                          options, zoomout_options, threads, curvature);
}

/// \brief flip_free_choice() with the energy of options.descriptors and, when
/// options.curvature_margin > 0, the curvature fields built here.
inline FlipFreeResult flip_free_choice(const Mesh& src_mesh, const LaplaceBasis& src_basis, const Mesh& dst_mesh,
                                       const LaplaceBasis& dst_basis, const VertexMap& map,
                                       const FlipFreeOptions& options, const ZoomOutOptions& zoomout_options,
                                       int threads = 1) {
  const FunctionalMapEnergy energy =
      functional_map_energy(src_mesh, src_basis, dst_mesh, dst_basis, options.descriptors);
  std::optional<CurvatureFields> curvature;
  if (options.curvature_margin > 0)
    curvature = curvature_fields(src_mesh, src_basis, dst_mesh, dst_basis, options.curvature);
  return flip_free_choice(energy, src_mesh, src_basis, dst_basis, map, options, zoomout_options, threads,
                          curvature ? &*curvature : nullptr);
}

}  // namespace spectral_corr
