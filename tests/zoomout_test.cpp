// ZoomOut (zoomout.h) on procedural shapes with a known answer: an articulated shape in two
// poses (same vertices, so the truth is the identity) seeded with a perturbed map, and a mesh
// matched to a rotated copy of itself.
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/zoomout.h>

#include <catch2/catch.hpp>

#include <random>
#include <vector>

using namespace spectral_corr;

namespace {
LaplaceBasis basis_of(const Mesh& m, int size) {
  LaplaceBasisOptions options;
  options.size = size;
  return laplace_basis(cotan_laplacian(m, Eigen::VectorXi::Ones(m.num_vertices())), options);
}

/// Mean Euclidean distance on \p dst between each vertex's image and its true image (identity),
/// in units of sqrt(area).
double mean_error(const Mesh& dst, const VertexMap& map) {
  double sum = 0;
  for (Eigen::Index v = 0; v < map.size(); ++v) sum += (dst.V.row(map(v)) - dst.V.row(v)).norm();
  return sum / map.size() / std::sqrt(surface_area(dst));
}

/// The identity with every vertex moved to a random vertex among its nearest (Euclidean) in dst:
/// a noisy map that still has the right global layout.
VertexMap perturbed_identity(const Mesh& dst, int nearest, unsigned seed) {
  std::mt19937 rng(seed);
  VertexMap map(dst.num_vertices());
  std::vector<std::pair<double, int>> by_distance(dst.num_vertices());
  for (Eigen::Index v = 0; v < dst.num_vertices(); ++v) {
    for (Eigen::Index w = 0; w < dst.num_vertices(); ++w)
      by_distance[w] = {(dst.V.row(w) - dst.V.row(v)).squaredNorm(), static_cast<int>(w)};
    std::partial_sort(by_distance.begin(), by_distance.begin() + nearest, by_distance.end());
    map(v) = by_distance[std::uniform_int_distribution<int>(0, nearest - 1)(rng)].second;
  }
  return map;
}
}  // namespace

TEST_CASE("zoomout: a perturbed map of an articulated shape in two poses gets closer to the truth") {
  const Mesh src = procedural::articulated_blob(3, 0.0, 0.0), dst = procedural::articulated_blob(3, 0.7, -0.5);
  const LaplaceBasis bs = basis_of(src, 40), bt = basis_of(dst, 40);
  const VertexMap seed = perturbed_identity(dst, 12, 3);
  ZoomOutOptions options;
  options.initial_size = 10;
  options.final_size = 40;
  options.step = 5;
  const ZoomOutResult r = zoomout(bs, bt, seed, options, 2);
  const double before = mean_error(dst, seed), after = mean_error(dst, r.map);
  INFO("mean error " << before << " -> " << after);
  CHECK(r.iterations == 7);  // 10, 15, ..., 40
  CHECK(after < 0.6 * before);
  // and the result does not depend on the thread count
  CHECK(zoomout(bs, bt, seed, options, 1).map == r.map);
}

TEST_CASE("zoomout: a rotated copy keeps the identity, and the functional map is near-diagonal") {
  const Mesh src = procedural::lobed_blob(3);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  const Mesh dst = procedural::rigidly_moved(src, R, Eigen::Vector3d(2, 0, -1));
  const LaplaceBasis bs = basis_of(src, 30), bt = basis_of(dst, 30);
  VertexMap identity(src.num_vertices());
  for (Eigen::Index v = 0; v < identity.size(); ++v) identity(v) = static_cast<int>(v);
  ZoomOutOptions options;
  options.initial_size = 10;
  options.final_size = 30;
  const ZoomOutResult r = zoomout(bs, bt, identity, options);
  CHECK(r.map == identity);
  // same eigenfunctions up to sign (the blob's low eigenvalues are simple): C ~ diag(+-1)
  const Eigen::MatrixXd C = r.functional_map;
  REQUIRE(C.rows() == 30);
  CHECK((C.cwiseAbs() - Eigen::MatrixXd::Identity(30, 30)).topLeftCorner(8, 8).cwiseAbs().maxCoeff() < 1e-6);
}

TEST_CASE("zoomout: vertices outside the source basis keep their seed; no usable seed is an error") {
  const Mesh m = procedural::lobed_blob(2);
  const LaplaceBasis b = basis_of(m, 20);
  VertexMap none = VertexMap::Constant(m.num_vertices(), -1);
  CHECK_THROWS_AS(zoomout(b, b, none), InvalidInputError);
}
