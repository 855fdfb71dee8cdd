// ZoomOut (zoomout.h) on procedural shapes with a known answer: an articulated shape in two
// poses (same vertices, so the truth is the identity) seeded with a perturbed map, and a mesh
// matched to a rotated copy of itself.
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/zoomout.h>

#include <catch2/catch.hpp>

#include <numeric>
#include <random>
#include <vector>

#include "spectral_test_shapes.h"

using namespace spectral_corr;

using namespace sc_test;  // the shared shapes and errors (spectral_test_shapes.h)

namespace {

/// An articulated shape in two poses (the same vertices: the truth is the identity), their
/// 40-function bases and a perturbed identity as the seed.
struct TwoPoses {
  const Mesh src = procedural::articulated_blob(3, 0.0, 0.0), dst = procedural::articulated_blob(3, 0.7, -0.5);
  const LaplaceBasis bs = basis_of(src, 40), bt = basis_of(dst, 40);
  const VertexMap seed = perturbed_identity(dst, 12, 3);
};
}  // namespace

TEST_CASE_METHOD(TwoPoses, "zoomout: a perturbed map of an articulated shape in two poses gets closer to the truth") {
  ZoomOutOptions options;
  options.initial_size = 10;
  options.final_size = 40;
  options.step = 5;
  options.global_search_size = 25;
  const ZoomOutResult r = zoomout(bs, bt, seed, options, 2);
  const double before = mean_error(dst, seed), after = mean_error(dst, r.map);
  INFO("mean error " << before << " -> " << after);
  CHECK(r.iterations == 7);  // 10, 15, ..., 40
  CHECK(after < 0.6 * before);
  // and the result does not depend on the thread count
  CHECK(zoomout(bs, bt, seed, options, 1).map == r.map);
  // the images of the bases above global_search_size (25) are found locally; searching every
  // target vertex in every iteration instead gives about the same accuracy
  options.global_search_size = 0;
  const double global = mean_error(dst, zoomout(bs, bt, seed, options, 2).map);
  INFO("global search in every iteration: " << global);
  CHECK(global < 0.6 * before);
  CHECK(after < 1.5 * global);
  // bases without their edge graph search globally too
  LaplaceBasis bs_plain = bs, bt_plain = bt;
  bs_plain.neighbour_start.clear();
  bt_plain.neighbours.clear();
  bt_plain.neighbour_start.clear();
  options.global_search_size = 25;
  CHECK(mean_error(dst, zoomout(bs_plain, bt_plain, seed, options, 2).map) == Approx(global));
}

TEST_CASE_METHOD(TwoPoses, "zoomout: a second pass seeded by the refined map, as the pipeline's polish, gets closer to the truth") {
  ZoomOutOptions first;
  first.initial_size = 10;
  first.final_size = 20;
  first.global_search_size = 15;
  const ZoomOutResult once = zoomout(bs, bt, seed, first, 2);
  ZoomOutOptions polish = first;  // the pipeline's polish, scaled to these bases: larger, local throughout
  polish.initial_size = 20;
  polish.final_size = 40;
  const ZoomOutResult twice = zoomout(bs, bt, once.map, polish, 2);
  const double before = mean_error(dst, seed), after_once = mean_error(dst, once.map),
               after_twice = mean_error(dst, twice.map);
  INFO("mean error " << before << " -> " << after_once << " -> " << after_twice);
  REQUIRE_FALSE(twice.rejected);
  CHECK(twice.residual <= twice.seed_residual);
  CHECK(after_twice < after_once);  // 0.0028 -> 0.0025: a larger basis from a refined seed
}

/// A strip rolled into most of a cylinder: an isometry of the flat strip that brings its vertices
/// closer together, so cotan_laplacian's length unit (their RMS spread) shrinks and the two shapes
/// have different areas in their own units.
Mesh rolled_strip(const Mesh& flat, double length, double angle) {
  Mesh m = flat;
  const double radius = length / angle;
  for (Eigen::Index v = 0; v < m.num_vertices(); ++v) {
    const double t = flat.V(v, 0) / radius;
    m.V.row(v) << radius * std::sin(t), flat.V(v, 1), radius * (1 - std::cos(t));
  }
  return m;
}

TEST_CASE("zoomout: a strip and its rolled copy, an isometry that changes the vertices' spread, are compared at unit area") {
  const Mesh flat = procedural::grid(61, 9, 6.0, 0.8), rolled = rolled_strip(flat, 6.0, 1.6 * M_PI);
  const Eigen::VectorXi all = Eigen::VectorXi::Ones(flat.num_vertices());
  const double area_ratio = cotan_laplacian(flat, all).mass.sum() / cotan_laplacian(rolled, all).mass.sum();
  INFO("areas in the shapes' own length units: ratio " << area_ratio);
  REQUIRE(std::abs(std::log(area_ratio)) > std::log(1.5));  // the premise: unscaled, the bases differ
  const LaplaceBasis bs = basis_of(flat, 30), bt = basis_of(rolled, 30);
  CHECK(bs.mass.sum() == Approx(1.0).epsilon(1e-12));
  CHECK(bt.mass.sum() == Approx(1.0).epsilon(1e-12));
  for (int i = 1; i < 10; ++i) CHECK(bt.values(i) == Approx(bs.values(i)).epsilon(0.01));
  // so ZoomOut's nearest neighbours compare like with like: a perturbed seed moves to the truth
  // (without the scaling, functions whose amplitudes differ by the area ratio's root, 31 % of the
  // vertices ended right; 2026-12-20)
  const VertexMap seed = perturbed_identity(rolled, 8, 5);
  ZoomOutOptions options;
  options.initial_size = 10;
  options.final_size = 30;
  options.global_search_size = 0;
  const ZoomOutResult r = zoomout(bs, bt, seed, options);
  VertexMap identity(flat.num_vertices());
  std::iota(identity.data(), identity.data() + identity.size(), 0);
  const double seed_right = (seed.array() == identity.array()).cast<double>().mean(),
               refined_right = (r.map.array() == identity.array()).cast<double>().mean();
  INFO("vertices mapped to themselves: seed " << seed_right << ", refined " << refined_right);
  CHECK(refined_right > 0.9);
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

TEST_CASE("zoomout: its products in row blocks are the whole products, on any thread count") {
  // ZoomOut's two products per iteration: the target embedding (#nt by k times k by k) and the
  // normal equations' right-hand side (k by #fit times #fit by k), at ZoomOut's sizes
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto random = [&](Eigen::Index r, Eigen::Index c) {
    return Eigen::MatrixXd(Eigen::MatrixXd::NullaryExpr(r, c, [&] { return u(rng); }));
  };
  struct Case {
    Eigen::Index rows, depth, cols, block;
  };
  // (ZoomOut's blocks: 1200 target rows; half the functions, rounded down to a multiple of 24)
  for (const Case& c : {Case{5000, 150, 150, 1200}, Case{4999, 47, 47, 1200}, Case{2401, 20, 20, 1200},
                        Case{1201, 20, 20, 1200}, Case{150, 5000, 150, 72}, Case{49, 2000, 49, 24},
                        Case{25, 5300, 25, 24}, Case{100, 4800, 100, 48}}) {
    INFO(c.rows << " by " << c.depth << " times " << c.depth << " by " << c.cols << ", blocks of " << c.block);
    const Eigen::MatrixXd lhs = random(c.rows, c.depth), rhs = random(c.depth, c.cols);
    const Eigen::MatrixXd whole = lhs * rhs;
    Eigen::MatrixXd transposed;
    const Eigen::MatrixXd one = detail::product_in_row_blocks(lhs, rhs, c.block, 1);
    const Eigen::MatrixXd three = detail::product_in_row_blocks(lhs, rhs, c.block, 3, &transposed);
    CHECK((one.array() == three.array()).all());    // the blocks, not the threads, decide
    CHECK((one.array() == whole.array()).all());    // blocks of a multiple of 24 rows: bit for bit
    CHECK((transposed.array() == three.transpose().array()).all());
  }
}

TEST_CASE("zoomout: no usable seed is an error") {
  const Mesh m = procedural::lobed_blob(2);
  const LaplaceBasis b = basis_of(m, 20);
  VertexMap none = VertexMap::Constant(m.num_vertices(), -1);
  CHECK_THROWS_AS(zoomout(b, b, none), InvalidInputError);
}

TEST_CASE("zoomout: the refined map fits its functional map better than the seed, or the seed is kept") {
  const Mesh src = procedural::articulated_blob(3, 0.0, 0.0), dst = procedural::articulated_blob(3, 0.7, -0.5);
  const LaplaceBasis bs = basis_of(src, 30), bt = basis_of(dst, 30);
  ZoomOutOptions options;
  options.final_size = 30;
  const ZoomOutResult r = zoomout(bs, bt, perturbed_identity(dst, 12, 4), options);
  CHECK_FALSE(r.rejected);
  CHECK(r.residual < r.seed_residual);
  // the true map is (nearly) a functional map: its residual is far below a random map's
  VertexMap identity(src.num_vertices()), scrambled(src.num_vertices());
  std::mt19937 rng(2);
  for (Eigen::Index v = 0; v < identity.size(); ++v) {
    identity(v) = static_cast<int>(v);
    scrambled(v) = static_cast<int>(rng() % dst.num_vertices());
  }
  CHECK(spectral_residual(bs, bt, identity, 30) < 0.1 * spectral_residual(bs, bt, scrambled, 30));
  // several maps at once: each as alone, also when their rows differ (a map with unmatched rows
  // between two complete ones: the shared factorization must not be reused across row sets)
  VertexMap partial = scrambled;
  for (Eigen::Index v = 0; v < partial.size(); v += 3) partial(v) = -1;
  const std::vector<double> together = spectral_residuals(bs, bt, {&identity, &partial, &scrambled, &identity}, 30);
  REQUIRE(together.size() == 4);
  CHECK(together[0] == Approx(spectral_residual(bs, bt, identity, 30)).epsilon(1e-12));
  CHECK(together[1] == Approx(spectral_residual(bs, bt, partial, 30)).epsilon(1e-12));
  CHECK(together[2] == Approx(spectral_residual(bs, bt, scrambled, 30)).epsilon(1e-12));
  CHECK(together[3] == Approx(together[0]).epsilon(1e-12));
  CHECK(together[1] != Approx(together[2]).epsilon(1e-3));
  // a seed already at the optimum is kept as it is (rejected or not, the map is the seed's)
  options.initial_size = 30;
  CHECK(zoomout(bs, bt, identity, options).map == identity);
}

TEST_CASE("zoomout: the local search walks to the nearest target vertex and propagates images") {
  // On an icosphere (a Delaunay triangulation of the sphere) greedy walking towards a vertex's
  // position always finds a nearer neighbour, so every start reaches the vertex itself.
  const Mesh sphere = procedural::icosphere(3);
  const LaplaceBasis basis = basis_of(sphere, 4);
  const Eigen::Index n = sphere.num_vertices();
  Eigen::VectorXi image(n);
  std::mt19937 rng(5);
  for (Eigen::Index v = 0; v < n; ++v) image(v) = std::uniform_int_distribution<int>(0, int(n) - 1)(rng);
  image.head(n / 2).setConstant(-1);  // rows without an image start from a neighbour's
  const Eigen::VectorXi found = detail::local_nearest(sphere.V.transpose(), sphere.V.transpose(), basis, basis, image, {}, 2);
  int identity = 0, missing = 0;
  for (Eigen::Index v = 0; v < n; ++v) {
    identity += found(v) == v;
    missing += found(v) < 0;
    if (found(v) >= 0) CHECK(found(v) == v);
  }
  // a row is left without an image only when it and all its neighbours had none
  for (Eigen::Index v = 0; v < n; ++v) {
    bool any = image(v) >= 0;
    for (int i = basis.neighbour_start[v]; i < basis.neighbour_start[v + 1]; ++i) any |= image(basis.neighbours[i]) >= 0;
    CHECK((found(v) >= 0) == any);
  }
  CHECK(identity + missing == n);
  CHECK(missing < n / 2);  // some rows without an image took a neighbour's
  CHECK(detail::local_nearest(sphere.V.transpose(), sphere.V.transpose(), basis, basis, image, {}, 1) == found);
  // moving some rows only leaves the others as they were
  const std::vector<int> some = {1, 5, int(n) - 1};
  const Eigen::VectorXi part = detail::local_nearest(sphere.V.transpose(), sphere.V.transpose(), basis, basis, image, some, 2);
  for (Eigen::Index v = 0; v < n; ++v)
    CHECK(part(v) == (std::find(some.begin(), some.end(), int(v)) != some.end() ? found(v) : image(v)));
}

TEST_CASE("zoomout: the local search moves along edges only") {
  // Ten target vertices on a line (1-D embedding) and the query at 0. Vertex 9 is the query
  // itself, but from vertex 0 the walk goes downhill to 7 (its only neighbour) and stops there:
  // 7's neighbours 0 and 8 are farther. Vertex 1 lists 9 as a neighbour; a walk that read the
  // neighbour lists between the old and the new index after a move would have jumped to it.
  LaplaceBasis dst;
  const std::vector<std::vector<int>> edges = {{7}, {2, 9}, {1, 3}, {2, 4}, {3, 5}, {4, 6}, {5}, {0, 8}, {7, 9}, {1, 8}};
  dst.neighbour_start = {0};
  for (const auto& e : edges) {
    dst.neighbours.insert(dst.neighbours.end(), e.begin(), e.end());
    dst.neighbour_start.push_back(static_cast<int>(dst.neighbours.size()));
  }
  dst.vertices.resize(10);
  std::iota(dst.vertices.begin(), dst.vertices.end(), 0);
  Eigen::MatrixXd targets(1, 10);
  targets << 10, 20, 20, 20, 20, 20, 20, 5, 8, 0;
  LaplaceBasis src;  // one source row without neighbours, starting at target vertex 0
  src.vertices = {0};
  src.neighbour_start = {0, 0};
  const Eigen::MatrixXd query = Eigen::MatrixXd::Zero(1, 1);
  const Eigen::VectorXi start = Eigen::VectorXi::Zero(1);
  CHECK(detail::local_nearest(targets, query, src, dst, start, {}, 1)(0) == 7);
  // from 8 it reaches 9 over the edge between them
  CHECK(detail::local_nearest(targets, query, src, dst, Eigen::VectorXi::Constant(1, 8), {}, 1)(0) == 9);
}

TEST_CASE("zoomout: the basis carries the mesh's edge graph") {
  const Mesh sphere = procedural::icosphere(2);
  const LaplaceBasis basis = basis_of(sphere, 4);
  const Eigen::Index n = sphere.num_vertices();
  REQUIRE(basis.neighbour_start.size() == size_t(n) + 1);
  CHECK(basis.neighbours.size() == size_t(3 * sphere.num_faces()));  // closed mesh: 2 E = 3 F
  for (Eigen::Index f = 0; f < sphere.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = sphere.F(f, c), b = sphere.F(f, (c + 1) % 3);
      const auto first = basis.neighbours.begin() + basis.neighbour_start[a];
      const auto last = basis.neighbours.begin() + basis.neighbour_start[a + 1];
      CHECK(std::binary_search(first, last, b));
    }
}
