#pragma once
/// \file selection.h
/// \brief The choice among the solutions of all hypotheses: the most consistent one (highest
/// SolutionScore::consistency, the spectral objective), unless it reverses orientation and an
/// orientation-preserving solution is nearly as consistent.
///
/// Geodesics cannot tell a shape from its mirror image, so on a bilaterally symmetric shape the
/// direct and the left/right-flipped map are about equally consistent; the orientation vote
/// (orientation.h) breaks the tie. The mean isometric error is reported but not used: it could not
/// tell TOSCA victoria0 → victoria7's wrong solution from right ones.

#include <spectral_corr/spectral_solve.h>

#include <vector>

namespace spectral_corr {

/// Options of choose_solution().
struct SelectionOptions {
  /// Prefer an orientation-preserving solution over a more consistent reversed one (off = the
  /// paper: the most consistent wins).
  bool prefer_orientation_preserving = true;
  /// "Nearly as consistent": at least the best consistency divided by this factor (>= 1).
  double consistency_factor = 1.25;
};

/// Result of choose_solution().
struct Selection {
  size_t chosen = 0;  ///< index into the scores
  /// The most consistent solution reverses orientation and no orientation-preserving one is
  /// close (only with prefer_orientation_preserving): the map may be left/right flipped.
  bool possibly_flipped = false;
};

/// Index of the highest consistency (the first on ties); 0 for an empty list.
inline size_t most_consistent(const std::vector<SolutionScore>& scores) {
  size_t best = 0;
  for (size_t h = 1; h < scores.size(); ++h)
    if (scores[h].consistency > scores[best].consistency) best = h;
  return best;
}

/// \brief The final choice: most_consistent(), or, if that one's orientation vote is negative, the
/// most consistent solution with a positive vote and consistency >= best / consistency_factor.
inline Selection choose_solution(const std::vector<SolutionScore>& scores, const SelectionOptions& options = {}) {
  Selection out;
  out.chosen = most_consistent(scores);
  if (!options.prefer_orientation_preserving || scores.empty() || scores[out.chosen].orientation >= 0) return out;
  const size_t best = out.chosen;
  const double bound = scores[best].consistency / options.consistency_factor;
  size_t alt = best;
  for (size_t h = 0; h < scores.size(); ++h) {
    const SolutionScore& s = scores[h];
    if (s.orientation > 0 && s.consistency >= bound && (alt == best || s.consistency > scores[alt].consistency))
      alt = h;
  }
  out.possibly_flipped = alt == best;
  out.chosen = alt;
  return out;
}

}  // namespace spectral_corr
