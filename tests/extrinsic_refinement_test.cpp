// The extrinsic refinement (extrinsic_refinement.h) on procedural shapes with a known answer:
// a mesh and a rigidly moved copy, an articulated shape in two poses seeded with a noisy map, the
// true map of an articulated tube (a fixed point), the parts of a map it must not touch and its
// errors.
#include <spectral_corr/extrinsic_refinement.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include <random>

#include "spectral_test_shapes.h"

using namespace spectral_corr;
using namespace sc_test;

namespace {

Eigen::VectorXi all_vertices(const Mesh& m) { return Eigen::VectorXi::Ones(m.num_vertices()); }

double fraction_exact(const VertexMap& map) {
  int exact = 0;
  for (Eigen::Index v = 0; v < map.size(); ++v) exact += map(v) == v;
  return double(exact) / double(map.size());
}
}  // namespace

TEST_CASE("extrinsic_refinement: a noisy map of a rigidly moved copy becomes the identity") {
  const Mesh src = procedural::lobed_blob(3);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  // moved and scaled: both shapes are measured in units of their own sqrt(area)
  Mesh dst = procedural::rigidly_moved(src, R, Eigen::Vector3d(5, -2, 1));
  dst.V *= 3.0;
  const VertexMap seed = perturbed_identity(dst, 8, 1);
  REQUIRE(fraction_exact(seed) < 0.3);
  const ExtrinsicRefinementResult r = extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed, {}, 2);
  INFO("exact " << fraction_exact(seed) << " -> " << fraction_exact(r.map) << ", criterion " << r.seed_energy
                << " -> " << r.energy);
  CHECK_FALSE(r.rejected);
  CHECK(r.energy < r.seed_energy);
  CHECK(fraction_exact(r.map) > 0.99);
  CHECK(r.changed > 0);
  // the result does not depend on the thread count
  CHECK(extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed, {}, 1).map == r.map);
}

TEST_CASE("extrinsic_refinement: a target whose faces wind the other way is matched as well") {
  // inward normals on one mesh: the normal term must not send images to the far side of thin parts
  const Mesh src = procedural::articulated_blob(3, 0.0, 0.0);
  Mesh dst = procedural::articulated_blob(3, 0.7, -0.5);
  const VertexMap seed = perturbed_identity(dst, 12, 3);
  const ExtrinsicRefinementResult same = extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed);
  dst.F.col(1).swap(dst.F.col(2));
  const ExtrinsicRefinementResult reversed = extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed);
  CHECK(reversed.map == same.map);
}

TEST_CASE("extrinsic_refinement: a noisy map of an articulated shape in two poses gets closer to the truth") {
  const Mesh src = procedural::articulated_blob(3, 0.0, 0.0), dst = procedural::articulated_blob(3, 0.7, -0.5);
  const VertexMap seed = perturbed_identity(dst, 12, 3);
  const ExtrinsicRefinementResult r = extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed);
  const double before = mean_error(dst, seed), after = mean_error(dst, r.map);
  INFO("mean error " << before << " -> " << after << ", exact " << fraction_exact(r.map));
  CHECK_FALSE(r.rejected);
  CHECK(after < 0.3 * before);
  CHECK(fraction_exact(r.map) > 0.8);
}

TEST_CASE("extrinsic_refinement: the true map of an articulated tube in two poses stays the truth") {
  // a fixed point: the deformation fits the true images almost exactly, and their nearest
  // target vertices are the images themselves
  const Mesh src = procedural::articulated_tube(40, 16, 0.0, 0.0);
  const Mesh dst = procedural::articulated_tube(40, 16, 0.6, -0.5);
  const VertexMap truth = identity(src.num_vertices());
  const ExtrinsicRefinementResult r = extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), truth);
  INFO("exact " << fraction_exact(r.map) << ", mean error " << mean_error(dst, r.map) << ", criterion "
                << r.seed_energy << " -> " << r.energy << (r.rejected ? " (rejected)" : ""));
  CHECK(fraction_exact(r.map) > 0.98);
  CHECK(mean_error(dst, r.map) < 0.002);
}

TEST_CASE("extrinsic_refinement: vertices outside the mask, unmatched vertices and zero iterations keep their images") {
  const Mesh src = procedural::articulated_blob(2, 0.0, 0.0), dst = procedural::articulated_blob(2, 0.5, 0.3);
  VertexMap seed = perturbed_identity(dst, 6, 5);
  seed(7) = -1;
  Eigen::VectorXi mask = all_vertices(src);
  SECTION("zero iterations") {
    ExtrinsicRefinementOptions o;
    o.iterations = 0;
    const ExtrinsicRefinementResult r = extrinsic_refinement(src, mask, dst, all_vertices(dst), seed, o);
    CHECK(r.map == seed);
    CHECK(r.changed == 0);
  }
  SECTION("an unmatched vertex stays unmatched; the others are refined") {
    const ExtrinsicRefinementResult r = extrinsic_refinement(src, mask, dst, all_vertices(dst), seed);
    CHECK(r.map(7) == -1);
    CHECK(r.changed > 0);
    CHECK(mean_error(dst, r.map.cwiseMax(0)) < mean_error(dst, seed.cwiseMax(0)));
  }
  SECTION("images only among the target's masked vertices") {
    Eigen::VectorXi dst_mask = all_vertices(dst);
    const ExtrinsicRefinementResult r = extrinsic_refinement(src, mask, dst, dst_mask, seed);
    CHECK((r.map.array() >= -1).all());
    CHECK((r.map.array() < dst.num_vertices()).all());
  }
}

TEST_CASE("extrinsic_refinement: bad input is an error that says what is wrong") {
  const Mesh src = procedural::articulated_blob(2, 0.0, 0.0), dst = procedural::articulated_blob(2, 0.5, 0.3);
  const VertexMap seed = identity(src.num_vertices());
  CHECK_THROWS_WITH(extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed.head(10)),
                    Catch::Contains("10 entries for a source of"));
  VertexMap out_of_range = seed;
  out_of_range(3) = static_cast<int>(dst.num_vertices());
  CHECK_THROWS_WITH(extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), out_of_range),
                    Catch::Contains("source vertex 3 maps to"));
  CHECK_THROWS_WITH(extrinsic_refinement(src, all_vertices(src).head(5), dst, all_vertices(dst), seed),
                    Catch::Contains("mask"));
  ExtrinsicRefinementOptions o;
  o.final_data_weight = 0;
  CHECK_THROWS_AS(extrinsic_refinement(src, all_vertices(src), dst, all_vertices(dst), seed, o), InvalidInputError);
}

TEST_CASE("extrinsic_refinement: the local step's rotation is the SVD's, also for reflections and flat or collapsed fans") {
  // the rotation maximizing trace(R^T A), from an SVD as the stage computed it before
  auto svd_rotation = [](const Eigen::Matrix3d& A) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(A, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d U = svd.matrixU();
    if ((U * svd.matrixV().transpose()).determinant() < 0) U.col(2) *= -1;
    return Eigen::Matrix3d(U * svd.matrixV().transpose());
  };
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  auto random_matrix = [&] {
    Eigen::Matrix3d A;
    for (int i = 0; i < 9; ++i) A(i) = normal(rng);
    return A;
  };
  auto check_rotation = [](const Eigen::Matrix3d& R) {
    CHECK((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-12);
    CHECK(R.determinant() == Approx(1.0).margin(1e-12));
  };
  SECTION("full rank, either sign of the determinant, a flat fan (one singular value 1e-3 of the others)") {
    int reflections = 0;
    for (int k = 0; k < 3000; ++k) {
      Eigen::Matrix3d A = random_matrix();
      if (k % 3 == 1) A.col(2) *= 1e-3;  // the edge fan of a flat region: rank 2 up to 1e-3
      if (k % 3 == 2) A.row(1) *= 1e-2;
      reflections += A.determinant() < 0;
      const Eigen::Matrix3d R = detail::nearest_rotation(A), expected = svd_rotation(A);
      check_rotation(R);
      // the trace is what the local step maximizes: equal to rounding
      CHECK((R.transpose() * A).trace() == Approx((expected.transpose() * A).trace()).epsilon(1e-12));
      CHECK((R - expected).cwiseAbs().maxCoeff() < 1e-5);
    }
    CHECK(reflections > 1000);  // both signs were tested
  }
  SECTION("a rotated, stretched copy: the rotation itself") {
    const Eigen::Matrix3d Q = Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
    const Eigen::Matrix3d A = Q * Eigen::Vector3d(3, 1, 0.2).asDiagonal();
    CHECK((detail::nearest_rotation(A) - Q).cwiseAbs().maxCoeff() < 1e-12);
  }
  SECTION("a fan collapsed to a line or a point: still a rotation (the SVD decides)") {
    const Eigen::Vector3d a = Eigen::Vector3d(1, 2, 3).normalized(), b = Eigen::Vector3d(0, 1, -1).normalized();
    for (const Eigen::Matrix3d& A : {Eigen::Matrix3d(a * b.transpose()), Eigen::Matrix3d(Eigen::Matrix3d::Zero())}) {
      const Eigen::Matrix3d R = detail::nearest_rotation(A);
      check_rotation(R);
      CHECK((R.transpose() * A).trace() == Approx((svd_rotation(A).transpose() * A).trace()).margin(1e-12));
    }
  }
}
