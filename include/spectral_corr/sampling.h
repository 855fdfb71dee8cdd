#pragma once
/// \file sampling.h
/// \brief Even sampling of base vertices by farthest-point geodesic sampling (paper, section 4.1).

#include <spectral_corr/exceptions.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace spectral_corr {

/// The default number of base vertices per shape (SamplingOptions, PipelineOptions, the CLI).
/// 400 rather than the 300 we started with: the front and back of a human differ in small parts
/// (face, feet) that 300 samples barely resolve (FAUST 5k, 10 pairs: 2 flips at 400, 4 at 300;
/// TOSCA 5k, 48 pairs: mean error 0.031 at both). Asked again with the whole pipeline
/// (2026-12-22, bench/results/samples_and_seeds_2026-12-22.md): 300 gave the same 5k means, but
/// TOSCA full resolution 0.0106 against 0.0099 (one pair 0.0075 -> 0.0478), and the flip-free
/// step had to rescue more maps (FAUST 2 against 0): the assignment is right less often.
inline constexpr int default_sample_count = 400;

/// Options of even_sampling.
struct SamplingOptions {
  /// Number of base vertices wanted (used when radius <= 0). Clamped to the vertex count.
  int num_samples = default_sample_count;
  /// Geodesic radius r: sampling stops once every vertex lies within r of a base vertex.
  /// In mesh units; <= 0 means "use num_samples".
  double radius = 0.0;
  /// Seeds the choice of the start vertex (the first base vertex is the one farthest from it,
  /// so the result hardly depends on the seed or on the vertex order).
  unsigned seed = 0;
};

/// Result of even_sampling.
struct Sampling {
  std::vector<int> base_vertices;  ///< #N base vertex indices, in the order they were chosen
  /// #N by #V geodesic distances, row i from base_vertices[i]. Every later stage reuses these rows.
  Eigen::MatrixXd distances;
  /// Final covering radius: max over vertices of the distance to the nearest base vertex
  /// (base vertices are at least this far apart, up to the discretisation of the distances).
  /// When every vertex is a base vertex, the mean distance to the nearest other base vertex.
  double radius = 0.0;
};

/// \brief Farthest-point sampling: repeatedly take the vertex farthest from all base vertices
/// chosen so far, i.e. mark geodesic disks of radius r and seed the next one at the farthest
/// unmarked vertex (paper 4.1). Base vertices are then at least r apart.
///
/// \tparam Solver  anything with `Eigen::VectorXd distances_from(int) const` and `num_vertices()`
///                 (GeodesicSolver, or a test double)
/// \param solver   geodesic solver of the mesh (#V vertices)
/// \param options  count or radius, seed
/// \param active   optional #V mask: only vertices with active(v) != 0 are eligible (e.g. the
///                 largest connected component); empty = all
/// \return base vertices and their distance rows (#N by #V)
/// \throw InvalidInputError when there are no eligible vertices or the options are invalid
template <class Solver>
Sampling even_sampling(const Solver& solver, const SamplingOptions& options,
                       const Eigen::VectorXi& active = Eigen::VectorXi()) {
  const Eigen::Index nv = solver.num_vertices();
  if (nv == 0) throw InvalidInputError("even_sampling: mesh has no vertices");
  if (options.radius <= 0 && options.num_samples < 1)
    throw InvalidInputError("even_sampling: num_samples must be >= 1 (got " +
                            std::to_string(options.num_samples) + ")");
  std::vector<int> eligible;
  for (Eigen::Index v = 0; v < nv; ++v)
    if (active.size() == 0 || active(v) != 0) eligible.push_back(static_cast<int>(v));
  if (eligible.empty()) throw InvalidInputError("even_sampling: no eligible vertex");
  const int max_count = options.radius > 0 ? static_cast<int>(eligible.size())
                                           : std::min<int>(options.num_samples, static_cast<int>(eligible.size()));

  const double inf = std::numeric_limits<double>::infinity();
  std::mt19937 rng(options.seed);
  const int start = eligible[std::uniform_int_distribution<size_t>(0, eligible.size() - 1)(rng)];

  // nearest[v]: distance from v to the closest base vertex so far (ineligible vertices: -inf,
  // so they are never picked).
  Eigen::VectorXd nearest = Eigen::VectorXd::Constant(nv, -inf);
  for (int v : eligible) nearest(v) = inf;
  auto farthest = [&](const Eigen::VectorXd& d) {
    // Largest finite distance among eligible vertices; ties go to the smaller index.
    int best = -1;
    double best_d = -inf;
    for (int v : eligible)
      if (std::isfinite(d(v)) && d(v) > best_d) {
        best_d = d(v);
        best = v;
      }
    return best;
  };
  int next = farthest(solver.distances_from(start));
  if (next < 0) next = start;

  // Rows go straight into the result (one copy of #N x #V, not two): sized for the requested
  // count, grown by doubling only in radius mode, trimmed at the end.
  Sampling out;
  Eigen::Index filled = 0;
  out.distances.resize(options.radius > 0 ? std::min<Eigen::Index>(max_count, 64) : max_count, nv);
  while (static_cast<int>(out.base_vertices.size()) < max_count) {
    const Eigen::VectorXd row = solver.distances_from(next);
    out.base_vertices.push_back(next);
    nearest = nearest.cwiseMin(row);
    // vertices in other components stay at +inf in `row`; `nearest` handles them through min
    if (filled == out.distances.rows())
      out.distances.conservativeResize(std::min<Eigen::Index>(2 * filled, max_count), Eigen::NoChange);
    out.distances.row(filled++) = row.transpose();
    // farthest vertex from the current base set; unreachable (inf) vertices are skipped, the
    // caller restricts sampling to one component through `active`
    int cand = -1;
    double cand_d = -inf;
    for (int v : eligible)
      if (std::isfinite(nearest(v)) && nearest(v) > cand_d) {
        cand_d = nearest(v);
        cand = v;
      }
    out.radius = std::max(0.0, cand_d);
    if (cand < 0 || cand_d <= 0.0) break;
    if (options.radius > 0 && cand_d < options.radius) break;
    next = cand;
  }
  if (filled < out.distances.rows()) out.distances.conservativeResize(filled, Eigen::NoChange);
  if (out.radius <= 0 && out.base_vertices.size() >= 2) {
    // every eligible vertex is a base vertex (covering radius 0): report the mean spacing instead,
    // the length scale later stages need
    double sum = 0;
    for (size_t i = 0; i < out.base_vertices.size(); ++i) {
      double nearest_other = inf;
      for (size_t j = 0; j < out.base_vertices.size(); ++j)
        if (j != i) nearest_other = std::min(nearest_other, out.distances(i, out.base_vertices[j]));
      if (std::isfinite(nearest_other)) sum += nearest_other;
    }
    out.radius = sum / double(out.base_vertices.size());
  }
  return out;
}

/// Radius r that gives about \p n base vertices on a surface of area \p area when disks of radius
/// r are packed hexagonally (each base vertex owns sqrt(3)/2 r^2 of area).
inline double radius_for_sample_count(double area, int n) {
  return std::sqrt(2.0 * area / (std::sqrt(3.0) * std::max(1, n)));
}

/// The largest connected component of a mesh (by referenced vertices), see largest_component().
struct ComponentMask {
  Eigen::VectorXi mask;      ///< #V 0/1: 1 on the vertices of the largest component
  int pieces = 1;            ///< components with at least one referenced vertex
  Eigen::Index largest = 0;  ///< referenced vertices of the largest component (when pieces > 1)
};

/// \brief The vertices sampling may use: the largest connected component (by referenced
/// vertices) as a #V 0/1 mask (all ones when the mesh is connected).
inline ComponentMask largest_component(const Mesh& mesh) {
  ComponentMask out;
  Eigen::VectorXi comp;
  const int n = connected_components(mesh, comp);
  out.mask = Eigen::VectorXi::Ones(mesh.num_vertices());
  if (n <= 1) return out;
  // count only referenced vertices: an unreferenced vertex is a component of its own
  Eigen::VectorXi used = Eigen::VectorXi::Zero(mesh.num_vertices());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) used(mesh.F(f, c)) = 1;
  Eigen::VectorXi size = Eigen::VectorXi::Zero(n);
  for (Eigen::Index v = 0; v < comp.size(); ++v)
    if (used(v)) ++size(comp(v));
  Eigen::Index biggest;
  size.maxCoeff(&biggest);
  out.pieces = 0;
  for (int c = 0; c < n; ++c) out.pieces += size(c) > 0;
  for (Eigen::Index v = 0; v < comp.size(); ++v) out.mask(v) = (comp(v) == biggest) ? 1 : 0;
  out.largest = size(biggest);
  return out;
}

/// \brief The warning for a mesh of several components (appended to \p warnings only then),
/// naming the mesh \p name.
inline void warn_components(const ComponentMask& c, const std::string& name, std::vector<std::string>& warnings) {
  if (c.pieces > 1)
    warnings.push_back(name + " has " + std::to_string(c.pieces) +
                       " connected components: sampling the largest (" + std::to_string(c.largest) +
                       " vertices); vertices elsewhere are mapped through it only if reachable, else -1");
}

/// \brief largest_component() as a mask; when the mesh has more than one component, a warning
/// naming \p name is appended to \p warnings.
inline Eigen::VectorXi largest_component_mask(const Mesh& mesh, const std::string& name,
                                              std::vector<std::string>& warnings) {
  ComponentMask c = largest_component(mesh);
  warn_components(c, name, warnings);
  return std::move(c.mask);
}

}  // namespace spectral_corr
