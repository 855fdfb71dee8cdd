// The descriptor functional map (descriptor_fmap.h) and its WKS descriptors
// (wave_kernel_signature.h) on procedural shapes with a known answer: a mesh against itself and
// a rotated copy (C ≈ I), and a bilaterally symmetric shape against itself, where the
// orientation term alone tells the identity from the mirror.
#include <spectral_corr/descriptor_fmap.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include <cmath>

#include "spectral_test_shapes.h"

using namespace spectral_corr;

using namespace sc_test;  // the shared shapes and errors (spectral_test_shapes.h)

TEST_CASE("wave_kernel_signature: positive, unit M-norm, and the same on a rotated copy") {
  const Mesh m = procedural::lobed_blob(3);
  const Mesh r = procedural::rigidly_moved(m, Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                                           Eigen::Vector3d(0.5, -1, 2));
  const LaplaceBasis bm = basis_of(m, 40), br = basis_of(r, 40);
  WaveKernelOptions options;
  options.energies = 20;
  options.subsample = 2;
  const Eigen::MatrixXd dm = wave_kernel_signature(bm, options), dr = wave_kernel_signature(br, options);
  REQUIRE(dm.cols() == 10);
  CHECK(dm.minCoeff() > 0);
  for (Eigen::Index t = 0; t < dm.cols(); ++t) CHECK(bm.mass.dot(dm.col(t).array().square().matrix()) == Approx(1.0));
  CHECK((dm - dr).norm() < 1e-6 * dm.norm());
}

TEST_CASE("orientation_operators: antisymmetric in the mass inner product, sign flips with the winding") {
  const Mesh m = procedural::lobed_blob(3);
  Mesh flipped = m;
  flipped.F.col(1).swap(flipped.F.col(2));
  const LaplaceBasis b = basis_of(m, 20);
  const Eigen::MatrixXd d = wave_kernel_signature(b);
  const std::vector<Eigen::MatrixXd> O = orientation_operators(m, b, d.leftCols(3), 20);
  const std::vector<Eigen::MatrixXd> Of = orientation_operators(flipped, b, d.leftCols(3), 20);
  REQUIRE(O.size() == 3);
  for (size_t i = 0; i < O.size(); ++i) {
    // ∫ g <n x grad f, grad h> = -∫ h <n x grad f, grad g> on a closed surface
    CHECK((O[i] + O[i].transpose()).norm() < 1e-8 * O[i].norm());
    CHECK((O[i] + Of[i]).norm() < 1e-12 * O[i].norm());
    CHECK(O[i].norm() > 0);
  }
}

TEST_CASE("descriptor_functional_map: a mesh against itself and against a rotated copy gives C = I") {
  const Mesh m = procedural::lobed_blob(3);
  const Mesh r = procedural::rigidly_moved(m, Eigen::AngleAxisd(2.0, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix(),
                                           Eigen::Vector3d(1, 2, 3));
  const LaplaceBasis bm = basis_of(m, 60), br = basis_of(r, 60);
  DescriptorMapOptions options;
  options.size = 20;
  for (const Mesh* other : {&m, &r}) {
    const LaplaceBasis& bo = other == &m ? bm : br;
    const DescriptorMapResult out = descriptor_functional_map(m, bm, *other, bo, options);
    REQUIRE(out.functional_map.rows() == 20);
    CHECK(out.solve_residual < 1e-10);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(20, 20);
    INFO("|C - I| = " << (out.functional_map - I).norm());
    CHECK((out.functional_map - I).norm() < 0.05 * std::sqrt(20.0));
    CHECK(mean_error(*other, out.map, identity(m.num_vertices())) < 0.02);
  }
}

TEST_CASE("descriptor_functional_map: the solution minimizes the energy (normal equations)") {
  const TwoPoses p = blob_in_two_poses(40);
  const Mesh &m = p.a, &n = p.b;
  const LaplaceBasis &bm = p.ba, &bn = p.bb;
  DescriptorMapOptions options;
  options.size = 12;
  const DescriptorMapResult out = descriptor_functional_map(m, bm, n, bn, options);
  CHECK(out.solve_residual < 1e-10);
  CHECK(out.energy > 0);
  CHECK(mean_error(n, out.map, identity(m.num_vertices())) < 0.1);
}

TEST_CASE("descriptor_functional_map: the orientation term tells a symmetric shape's identity from its mirror") {
  const Mesh m = symmetric_creature(3);
  const Mesh r = procedural::rigidly_moved(m, Eigen::AngleAxisd(1.0, Eigen::Vector3d(1, 0, 1).normalized()).toRotationMatrix(),
                                           Eigen::Vector3d(0, 0, 1));
  const LaplaceBasis bm = basis_of(m, 60), br = basis_of(r, 60);
  const VertexMap id = identity(m.num_vertices()), mirror = mirror_vertices(m);
  REQUIRE(mean_error(m, mirror, id) > 0.2);  // the mirror is far from the identity
  DescriptorMapOptions options;
  options.size = 20;
  const DescriptorMapResult preserving = descriptor_functional_map(m, bm, r, br, options);
  options.reverse_orientation = true;
  const DescriptorMapResult reversing = descriptor_functional_map(m, bm, r, br, options);
  const double p_id = mean_error(r, preserving.map, id), p_mirror = mean_error(r, preserving.map, mirror);
  const double r_id = mean_error(r, reversing.map, id), r_mirror = mean_error(r, reversing.map, mirror);
  INFO("preserving: to identity " << p_id << ", to mirror " << p_mirror << "; reversing: " << r_id << ", "
                                  << r_mirror);
  CHECK(p_id < 0.05);
  CHECK(p_mirror > 0.15);
  CHECK(r_mirror < 0.05);
  CHECK(r_id > 0.15);
}

TEST_CASE("functional_map_energy: each term weighs by its typical size, so a descriptor set given twice fits the same map") {
  // Duplicated descriptors double every descriptor-dependent term but carry no new information:
  // the normalization (per independent descriptor) must leave the minimizer where it was. With
  // fixed weights on raw terms the Laplacian term would lose half its weight and C would move.
  const TwoPoses p = blob_in_two_poses(40);
  const Mesh &m = p.a, &n = p.b;
  const LaplaceBasis &bm = p.ba, &bn = p.bb;
  DescriptorMapOptions options;
  options.size = 12;
  const Eigen::MatrixXd dm = wave_kernel_signature(bm, options.descriptors), dn = wave_kernel_signature(bn, options.descriptors);
  Eigen::MatrixXd dm2(dm.rows(), 2 * dm.cols()), dn2(dn.rows(), 2 * dn.cols());
  dm2 << dm, dm;
  dn2 << dn, dn;
  const FunctionalMapEnergy once = functional_map_energy(m, bm, dm, n, bn, dn, options);
  const FunctionalMapEnergy twice = functional_map_energy(m, bm, dm2, n, bn, dn2, options);
  // the WKS overload is the same energy
  const FunctionalMapEnergy wks = functional_map_energy(m, bm, n, bn, options);
  const Eigen::MatrixXd C = minimize_functional_map_energy(once);
  CHECK((minimize_functional_map_energy(wks) - C).norm() < 1e-12 * C.norm());
  const Eigen::MatrixXd C2 = minimize_functional_map_energy(twice);
  INFO("|C2 - C| / |C| = " << (C2 - C).norm() / C.norm());
  CHECK((C2 - C).norm() < 1e-6 * C.norm());
  CHECK(twice.descriptor_weight == Approx(0.5 * once.descriptor_weight));
  CHECK(twice.laplacian_weight == Approx(once.laplacian_weight));
  // and the two operator terms weigh alike: at a random orthonormal C each weighted term is about
  // its option's weight times the number of independent descriptors
  const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(Eigen::MatrixXd::Random(12, 12)).householderQ();
  const FunctionalMapEnergy::Terms t = once.terms(Q);
  const double commutativity = once.commutativity_weight * t.commutativity, orientation = once.orientation_weight * t.orientation;
  INFO("weighted at a random C: commutativity " << commutativity << ", orientation " << orientation);
  CHECK(commutativity / orientation == Approx(1.0).epsilon(0.5));
}

TEST_CASE("functional_map_energy: descriptors that do not fit the bases are an error") {
  const Mesh m = procedural::lobed_blob(3);
  const LaplaceBasis b = basis_of(m, 20);
  const Eigen::MatrixXd d = wave_kernel_signature(b);
  CHECK_THROWS_AS(functional_map_energy(m, b, d, m, b, d.leftCols(3)), InvalidInputError);
  CHECK_THROWS_AS(functional_map_energy(m, b, d.topRows(10), m, b, d.topRows(10)), InvalidInputError);
}
