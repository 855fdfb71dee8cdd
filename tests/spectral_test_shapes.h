#pragma once
// Shared by the map-refinement tests (zoomout, extrinsic refinement, descriptor functional map,
// map choice): a basis over a whole mesh, a mirror-symmetric creature with its mirror map, noisy
// maps and map errors.
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/types.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <utility>
#include <vector>

namespace sc_test {

/// The first \p size Laplace–Beltrami eigenfunctions over every vertex of \p m.
inline spectral_corr::LaplaceBasis basis_of(const spectral_corr::Mesh& m, int size) {
  spectral_corr::LaplaceBasisOptions options;
  options.size = size;
  return spectral_corr::laplace_basis(spectral_corr::cotan_laplacian(m, Eigen::VectorXi::Ones(m.num_vertices())),
                                      options);
}

/// An asymmetric articulated blob in two poses with the same vertices (the index identity is the
/// true map), each with basis_of() over all its vertices.
struct TwoPoses {
  spectral_corr::Mesh a, b;
  spectral_corr::LaplaceBasis ba, bb;
};
inline TwoPoses blob_in_two_poses(int basis_size) {
  TwoPoses p;
  p.a = spectral_corr::procedural::articulated_blob(3, 0.0, 0.0);
  p.b = spectral_corr::procedural::articulated_blob(3, 0.6, -0.4);
  p.ba = basis_of(p.a, basis_size);
  p.bb = basis_of(p.b, basis_size);
  return p;
}

/// The identity on \p n vertices with every 5th vertex sent to an unrelated one.
inline spectral_corr::VertexMap scrambled_identity(Eigen::Index n) {
  spectral_corr::VertexMap out(n);
  for (Eigen::Index v = 0; v < n; ++v) out(v) = static_cast<int>(v % 5 == 0 ? (v * 7919) % n : v);
  return out;
}

/// A creature with a head, a tail and two pairs of legs mirrored across the plane x = 0 (and the
/// icosphere's vertices are mirrored too): its only self-isometries are the identity and the mirror.
inline spectral_corr::Mesh symmetric_creature(int subdivisions) {
  using V3 = Eigen::Vector3d;
  return spectral_corr::procedural::lobed_sphere(subdivisions, {{V3(0, 1, 0.3).normalized(), 0.9, 0.5},
                                                                {V3(0, -1, 0.1).normalized(), 1.7, 0.3},
                                                                {V3(0.6, 0.5, -1).normalized(), 1.3, 0.3},
                                                                {V3(-0.6, 0.5, -1).normalized(), 1.3, 0.3},
                                                                {V3(0.6, -0.6, -1).normalized(), 0.9, 0.35},
                                                                {V3(-0.6, -0.6, -1).normalized(), 0.9, 0.35}});
}

/// The vertex at the mirror image (x -> -x) of each vertex.
inline spectral_corr::VertexMap mirror_vertices(const spectral_corr::Mesh& m) {
  spectral_corr::VertexMap out(m.num_vertices());
  for (Eigen::Index v = 0; v < m.num_vertices(); ++v) {
    Eigen::RowVector3d p = m.V.row(v);
    p.x() = -p.x();
    Eigen::Index best;
    (m.V.rowwise() - p).rowwise().squaredNorm().minCoeff(&best);
    out(v) = static_cast<int>(best);
  }
  return out;
}

/// The identity map on \p n vertices.
inline spectral_corr::VertexMap identity(Eigen::Index n) {
  return spectral_corr::VertexMap::LinSpaced(n, 0, static_cast<int>(n - 1));
}

/// Mean Euclidean distance on \p dst between each vertex's image and its image under \p truth,
/// in units of sqrt(area).
inline double mean_error(const spectral_corr::Mesh& dst, const spectral_corr::VertexMap& map,
                         const spectral_corr::VertexMap& truth) {
  double sum = 0;
  for (Eigen::Index v = 0; v < map.size(); ++v) sum += (dst.V.row(map(v)) - dst.V.row(truth(v))).norm();
  return sum / map.size() / std::sqrt(spectral_corr::surface_area(dst));
}

/// mean_error against the identity (the same vertices in two poses).
inline double mean_error(const spectral_corr::Mesh& dst, const spectral_corr::VertexMap& map) {
  return mean_error(dst, map, identity(map.size()));
}

/// Each vertex to the vertex nearest its position turned half around the z axis (on the
/// creatures: head and tail swapped, orientation kept).
inline spectral_corr::VertexMap half_turned(const spectral_corr::Mesh& m) {
  const Eigen::Matrix3d half_turn = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  spectral_corr::VertexMap turned(m.num_vertices());
  for (Eigen::Index v = 0; v < m.num_vertices(); ++v) {
    Eigen::Index nearest = 0;
    (m.V.rowwise() - (half_turn * m.V.row(v).transpose()).transpose()).rowwise().squaredNorm().minCoeff(&nearest);
    turned(v) = static_cast<int>(nearest);
  }
  return turned;
}

/// The identity with every vertex moved to a random vertex among its \p nearest (Euclidean) in
/// \p dst: a noisy map that still has the right global layout.
inline spectral_corr::VertexMap perturbed_identity(const spectral_corr::Mesh& dst, int nearest, unsigned seed) {
  std::mt19937 rng(seed);
  spectral_corr::VertexMap map(dst.num_vertices());
  std::vector<std::pair<double, int>> by_distance(dst.num_vertices());
  for (Eigen::Index v = 0; v < dst.num_vertices(); ++v) {
    for (Eigen::Index w = 0; w < dst.num_vertices(); ++w)
      by_distance[w] = {(dst.V.row(w) - dst.V.row(v)).squaredNorm(), static_cast<int>(w)};
    std::partial_sort(by_distance.begin(), by_distance.begin() + nearest, by_distance.end());
    map(v) = by_distance[std::uniform_int_distribution<int>(0, nearest - 1)(rng)].second;
  }
  return map;
}

}  // namespace sc_test
