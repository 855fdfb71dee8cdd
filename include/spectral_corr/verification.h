#pragma once
/// \file verification.h
/// \brief Dense verification of the assignment's best solutions: the solutions nearly as
/// consistent as the chosen one are each extended to a dense map, refined by a short ZoomOut and
/// judged by map_choice.h's orientation-aware criterion; the best replaces the chosen one.
///
/// Why: on humans the spectral assignment finds the true map g and its twins g o s for the
/// body's near-symmetries s (the left/right mirror, the front/back mirror, their product, the
/// half-turn about the vertical axis) with nearly the same consistency, and its selection
/// (selection.h) cannot tell them apart: geodesics do not see front from back, and the half-turn
/// keeps orientation, so the triple-product vote does not see it either. Measured on FAUST 5k
/// (2026-12-17, pair tr_reg_013 -> tr_reg_019): the chosen solution (the half-turn, consistency
/// 0.0552) and the true one (0.0543) differ by 2 % in consistency, but after ZoomOut their
/// spectral residuals are 0.023 and 0.010. A dense map shows what sparse anchors cannot: the
/// feet, the face and the hands fit a functional map only the right way round, and the
/// orientation term (descriptor_fmap.h) sees a mirror.

#include <spectral_corr/assignment.h>
#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/map_choice.h>
#include <spectral_corr/spectral_solve.h>
#include <spectral_corr/types.h>
#include <spectral_corr/zoomout.h>

#include <algorithm>
#include <numeric>
#include <vector>

namespace spectral_corr {

/// Options of verification_candidates() and verify_maps().
struct VerificationOptions {
  /// Solutions verified, the chosen one included (0 or 1 = off: the selection's choice stands).
  int max_candidates = 6;
  /// A solution is verified when its consistency is at least this fraction of the chosen one's.
  /// The twins of the true map score within a few percent of each other (FAUST); wrong solutions
  /// of other alignments score far lower (0.02 against 0.055 on the same pairs).
  double consistency_band = 0.9;
  /// A challenger replaces the chosen solution only with a residual lower by this fraction
  /// (choose_map's margin): a near tie keeps the selection's choice. Measured (2026-12-17): at
  /// 0.05, TOSCA 5k victoria0 -> victoria21 went wrong (a challenger 7.6 % lower, 0.33 direct
  /// error) while FAUST tr_reg_008 -> tr_reg_058 was fixed (the true map 7.9 % lower); at 0.1
  /// the first stays right and the second stays half-turned.
  double margin = 0.1;
  /// The ZoomOut each candidate is judged after (the chosen one is refined again later, from its
  /// refined anchors): basis sizes from initial_size to final_size in steps of step. Up to 60
  /// functions the twins were not told apart (FAUST tr_reg_008 -> tr_reg_058: residuals within
  /// 1 %, the half-turn kept); up to 120 the true map's residual was 7 % lower and it was chosen.
  /// The residual the screened maps are judged by is measured in this many eigenfunctions (0 = the
  /// energy's k, 30). Above the screening's final size it measures how a map holds up in functions
  /// it was not refined in (bench/results/twin_judges_2026-12-18.md). The bases are made this large
  /// (detail::basis_options).
  int residual_size = 150;
  /// With residual_size: the residual in residual_size functions judges only a challenger whose
  /// screened map lies farther than this from the chosen one's (map_choice.h's map_separation:
  /// mean image distance over the target's sqrt(area)), with twin_margin; a nearer challenger is
  /// judged as without residual_size (0 = off: every challenger in residual_size functions).
  /// Measured (2026-12-18, FAUST 5k 161 pairs, TOSCA 5k 48; twin_judges §5): the half-turned
  /// twins that 150 functions tell from the truth lie 0.167-0.306 from it; the variants it picks
  /// wrongly 0.06, and one wrong TOSCA twin (michael0 -> 14) 0.160. 0.18 is the middle of
  /// 0.160-0.204. At 0.2 the pipeline went from 2 incorrect + 4 flips to 1 + 2 on FAUST (mean
  /// direct 0.0373 -> 0.0278), TOSCA staying at 0 (0.0189); 0.18 changes one choice more (FAUST
  /// tr_reg_060 -> 076, to the true hypothesis). Without residual_size (150 -> 0) the choice is
  /// the earlier one.
  double twin_separation = 0.18;
  double twin_margin = 0.05;  ///< the margin of a challenger beyond twin_separation
  /// A twin (beyond twin_separation) must also have a lower curvature error than the chosen map,
  /// and then wins by either residual (MapChoiceRule::twin_curvature; verify_maps then needs the
  /// curvature fields). Measured (2026-12-18): it chooses as before on all 209 5k pairs and keeps
  /// the truth on TOSCA michael0 -> michael11 at full resolution, which twin_separation alone
  /// lost (bench/results/twin_curvature_2026-12-18.md).
  bool twin_curvature = true;
  /// Rank the screened maps by their residual in the energy's 30 functions times their trimmed
  /// curvature error (MapChoiceRule::joint, with joint_margin against the selection's choice and
  /// curvature_keep of the mass); residual_size and the twin rules then do not decide. Measured
  /// on the verified candidates of FAUST 5k (161 pairs) and TOSCA 5k (48), 2026-12-20
  /// (bench/results/joint_judge_2026-12-20.md): a right map is chosen wherever one is among them.
  /// The margins it tolerates: a switch to the truth needed joint_margin < 0.12 (FAUST
  /// tr_reg_013 -> tr_reg_032), and no wrong switch happened at any margin; with 90 % of the mass
  /// kept a wrong one (TOSCA cat0 -> cat9) did below 0.048.
  bool joint = true;
  double joint_margin = 0.05;
  double curvature_keep = 0.8;
  ZoomOutOptions screening = [] {
    ZoomOutOptions z;
    z.initial_size = 20;
    z.step = 10;
    z.final_size = 120;
    return z;
  }();
};

/// \brief The solutions to verify: \p chosen first, then those of \p twins within the band, then
/// the others whose consistency is at least options.consistency_band times the chosen one's, most
/// consistent first, skipping a solution whose assignment equals one already taken; at most
/// options.max_candidates in all.
/// \param twins  solutions verified before the others in the band, whatever their rank: the
///               pipeline passes the most consistent solutions composed with the source's most
///               consistent self-map. Such a twin is often the truth when its seed is a mirror,
///               but a twin's consistency is a few percent lower than its seed's, so more
///               consistent wrong solutions could fill the places before it (FAUST tr_reg_044 ->
///               tr_reg_046: the true twin ranked 9th of 15, at 0.92 of the chosen one's).
inline std::vector<size_t> verification_candidates(const std::vector<SolutionScore>& scores,
                                                   const std::vector<BaseAssignment>& assignments, size_t chosen,
                                                   const VerificationOptions& options,
                                                   const std::vector<size_t>& twins = {}) {
  if (chosen >= scores.size() || scores.size() != assignments.size())
    throw InvalidInputError("verification_candidates: chosen index or assignment count does not match the scores");
  for (size_t t : twins)
    if (t >= scores.size()) throw InvalidInputError("verification_candidates: a twin index is not a solution");
  std::vector<size_t> out = {chosen};
  if (options.max_candidates <= 1) return out;
  std::vector<size_t> order(scores.size());
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return scores[a].consistency > scores[b].consistency; });
  order.insert(order.begin(), twins.begin(), twins.end());
  const double floor = options.consistency_band * scores[chosen].consistency;
  auto same = [&](size_t a, size_t b) {
    return assignments[a].src == assignments[b].src && assignments[a].dst == assignments[b].dst;
  };
  for (size_t h : order) {
    if (static_cast<int>(out.size()) >= options.max_candidates) break;
    if (scores[h].consistency < floor || assignments[h].size() == 0) continue;
    if (std::none_of(out.begin(), out.end(), [&](size_t t) { return t == h || same(t, h); })) out.push_back(h);
  }
  return out;
}

/// Result of verify_maps.
struct Verification {
  size_t chosen = 0;   ///< index into the seed maps (0: the selection's choice stands)
  MapChoice choice;    ///< the scores of the screened maps
  std::vector<VertexMap> screened;  ///< the seed maps after the screening ZoomOut
};

/// \brief Refine each seed map by options.screening's ZoomOut, then choose_map among the refined
/// maps (seed 0, the selection's choice, is the incumbent).
/// \param energy  with orientation operators (map_choice.h), over \p src and \p dst
/// \param seeds   #V(src mesh) dense maps, one per candidate
/// \param dst_positions, dst_unit  the target mesh's #V by 3 vertices and sqrt(area) (needed with
///                                 options.twin_separation)
/// \param curvature  the two shapes' curvature_fields over the bases' rows (needed with
///                   options.joint, and with options.twin_curvature and twin_separation)
/// \throw InvalidInputError for no seeds, a seed without a matched basis vertex, a
///        twin_separation without positions or unit, or a twin_curvature without curvature fields
inline Verification verify_maps(const FunctionalMapEnergy& energy, const LaplaceBasis& src, const LaplaceBasis& dst,
                                const std::vector<VertexMap>& seeds, const VerificationOptions& options,
                                int threads = 1, const Eigen::MatrixXd& dst_positions = Eigen::MatrixXd(),
                                double dst_unit = 0, const CurvatureFields* curvature = nullptr) {
  if (seeds.empty()) throw InvalidInputError("verify_maps: no seed map");
  // One ZoomOut per thread rather than each on every thread: its solves and gathers run on one
  // core (zoomout's result does not depend on its thread count, so neither does this one's).
  const int workers = std::min(resolve_threads(threads), static_cast<int>(seeds.size()));
  const int threads_each = std::max(1, resolve_threads(threads) / workers);
  std::vector<VertexMap> screened(seeds.size());
  parallel_for_each(static_cast<int>(seeds.size()), workers, [&](int i) {
    screened[i] = zoomout(src, dst, seeds[i], options.screening, threads_each).map;
  });
  Verification out;
  MapChoiceRule rule;
  rule.margin = options.margin;
  rule.residual_size = options.residual_size;
  rule.twin_separation = options.twin_separation;
  rule.twin_margin = options.twin_margin;
  rule.twin_curvature = options.twin_curvature;
  rule.joint = options.joint;
  rule.joint_margin = options.joint_margin;
  rule.curvature_keep = options.curvature_keep;
  out.choice = choose_map(energy, src, dst, screened, rule, dst_positions, dst_unit, curvature, threads);
  out.chosen = out.choice.chosen;
  out.screened = std::move(screened);
  return out;
}

}  // namespace spectral_corr
