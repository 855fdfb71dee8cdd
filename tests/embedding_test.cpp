#include <spectral_corr/embedding.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>
#include <Eigen/Geometry>
#include <algorithm>
#include <numeric>
#include <random>

using namespace spectral_corr;

namespace {
/// Sampling of \p mesh at given base vertices, exact geodesic rows.
Sampling sampling_at(const Mesh& mesh, const std::vector<int>& base) {
  const GeodesicSolver solver(mesh, GeodesicMethod::Exact);
  Sampling s;
  s.base_vertices = base;
  s.distances = solver.distances_from(base);
  return s;
}
Sampling farthest_point_sampling(const Mesh& mesh, int n) {
  const GeodesicSolver solver(mesh, GeodesicMethod::Exact);
  SamplingOptions o;
  o.num_samples = n;
  return even_sampling(solver, o);
}
Mesh scaled_rotated(const Mesh& m, double s) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.9, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
  Mesh out = procedural::rigidly_moved(m, s * R, Eigen::Vector3d(-1, 4, 2));
  return out;
}
}  // namespace

TEST_CASE("base_to_base: the sampling rows' columns at the base vertices, symmetrised", "[embedding]") {
  Sampling s;
  s.base_vertices = {4, 1, 2};
  s.distances.resize(3, 6);
  s.distances << 9, 1, 2, 9, 0, 9,  //
      9, 0, 3, 9, 1.4, 9,           //
      9, 2.2, 0, 9, 2, 9;
  const Eigen::MatrixXd D = base_to_base(s);
  REQUIRE(D.rows() == 3);
  REQUIRE(D.cols() == 3);
  CHECK(D.isApprox(D.transpose(), 0.0));
  CHECK(D(0, 0) == 0.0);
  CHECK(D(0, 1) == Approx(0.5 * (1 + 1.4)));  // rows(0, base 1) and rows(1, base 0)
  CHECK(D(0, 2) == Approx(0.5 * (2 + 2)));
  CHECK(D(1, 2) == Approx(0.5 * (3 + 2.2)));
  CHECK(D(1, 1) == 0.0);
  CHECK(D(2, 2) == 0.0);
}

TEST_CASE("base_to_base on exact geodesics equals the rows' columns", "[embedding]") {
  const Sampling s = farthest_point_sampling(procedural::lobed_blob(2), 25);
  const Eigen::MatrixXd D = base_to_base(s);
  REQUIRE(D.rows() == 25);
  CHECK((D - D.transpose()).cwiseAbs().maxCoeff() == 0.0);
  double worst = 0;
  for (Eigen::Index i = 0; i < 25; ++i)
    for (Eigen::Index j = 0; j < 25; ++j)
      worst = std::max(worst, std::abs(D(i, j) - s.distances(i, s.base_vertices[static_cast<size_t>(j)])));
  CHECK(worst < 1e-9 * s.distances.maxCoeff());
  CHECK(D.diagonal().cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("embed_and_align: a uniformly scaled copy at the same base vertices", "[embedding]") {
  const double factor = 2.5;
  const Mesh a = procedural::lobed_blob(2);
  const Mesh b = scaled_rotated(a, factor);
  const Sampling sa = farthest_point_sampling(a, 30);
  const Sampling sb = sampling_at(b, sa.base_vertices);
  const double ua = std::sqrt(surface_area(a)), ub = std::sqrt(surface_area(b));
  REQUIRE(ub == Approx(factor * ua));
  for (bool geodesic_scale : {true, false}) {
    INFO("geodesic_scale " << geodesic_scale);
    const BaseEmbedding e = embed_and_align(sa, sb, ua, ub, AlignmentOptions{}, geodesic_scale);
    // `scale` converts target lengths into source units: 1 / factor here
    CHECK(e.scale == Approx(1.0 / factor).epsilon(1e-9));
    CHECK(e.dst_distances.isApprox(e.src_distances, 1e-9));
    // the unscaled MDS spectra differ by factor^2
    CHECK(e.dst.eigenvalues.isApprox(factor * factor * e.src.eigenvalues, 1e-8));
    REQUIRE(e.alignment.hypotheses.size() == 48);
    CHECK(e.alignment.hypotheses[0].chamfer < 1e-8);
    CHECK(e.alignment.hypotheses.back().chamfer > 0.05);  // the hypotheses are not all alike
    // both embeddings in source units: the aligned source lands on the target's points
    CHECK(e.alignment.aligned_src(0).isApprox(e.alignment.dst_points, 1e-6));
  }
  AlignmentOptions raw;
  raw.normalize_scale = false;
  const BaseEmbedding e = embed_and_align(sa, sb, ua, ub, raw, true);
  CHECK(e.scale == 1.0);
  CHECK(e.dst_distances.isApprox(factor * e.src_distances, 1e-9));
}

TEST_CASE("embed_and_align: a scaled, permuted copy sampled on its own", "[embedding]") {
  const double factor = 0.6;
  const Mesh a = procedural::lobed_blob(2);
  Eigen::VectorXi perm(a.num_vertices());
  std::iota(perm.data(), perm.data() + perm.size(), 0);
  std::mt19937 rng(3);
  std::shuffle(perm.data(), perm.data() + perm.size(), rng);
  const Mesh b = procedural::permuted(scaled_rotated(a, factor), perm);
  const Sampling sa = farthest_point_sampling(a, 40), sb = farthest_point_sampling(b, 40);
  const double ua = std::sqrt(surface_area(a)), ub = std::sqrt(surface_area(b));
  // the area ratio is exact; the mean geodesic ratio depends on the two samplings
  const BaseEmbedding area = embed_and_align(sa, sb, ua, ub, AlignmentOptions{}, false);
  CHECK(area.scale == Approx(1.0 / factor).epsilon(1e-9));
  const BaseEmbedding geo = embed_and_align(sa, sb, ua, ub, AlignmentOptions{}, true);
  CHECK(geo.scale == Approx(1.0 / factor).epsilon(0.05));
  CHECK(geo.dst_distances.mean() == Approx(geo.src_distances.mean()).epsilon(1e-9));
  // The samplings differ, so no chamfer is near 0, and on 40 of 162 vertices the hypotheses'
  // chamfers lie close together (the best one here is a mirror). The right hypothesis -- the one
  // that puts each source base vertex nearest the target base vertex geodesically nearest its
  // true image (b's vertex i is a's vertex perm(i)) -- is among the 8 the pipeline carries.
  Eigen::VectorXi inverse(perm.size());
  for (Eigen::Index i = 0; i < perm.size(); ++i) inverse(perm(i)) = static_cast<int>(i);
  const GeodesicSolver solver_b(b, GeodesicMethod::Exact);
  std::vector<Eigen::Index> nearest_base;  // per source base vertex
  for (int v : sa.base_vertices) {
    const Eigen::VectorXd d = solver_b.distances_from(inverse(v));
    Eigen::Index best = 0;
    for (Eigen::Index t = 1; t < static_cast<Eigen::Index>(sb.base_vertices.size()); ++t)
      if (d(sb.base_vertices[static_cast<size_t>(t)]) < d(sb.base_vertices[static_cast<size_t>(best)])) best = t;
    nearest_base.push_back(best);
  }
  std::vector<double> truth_error;  // mean distance to the true image's point, per hypothesis
  for (size_t h = 0; h < geo.alignment.hypotheses.size(); ++h) {
    const Eigen::MatrixXd moved = geo.alignment.aligned_src(h);
    double sum = 0;
    for (Eigen::Index i = 0; i < moved.rows(); ++i)
      sum += (moved.row(i) - geo.alignment.dst_points.row(nearest_base[static_cast<size_t>(i)])).norm();
    truth_error.push_back(sum / double(moved.rows()));
  }
  const size_t right = static_cast<size_t>(std::min_element(truth_error.begin(), truth_error.end()) - truth_error.begin());
  INFO("right hypothesis " << right << ": chamfer " << geo.alignment.hypotheses[right].chamfer << ", error "
                           << truth_error[right] << "; best chamfer " << geo.alignment.hypotheses[0].chamfer);
  CHECK(right < 8);
  CHECK(truth_error[right] < 0.1);
  for (size_t h = 0; h < truth_error.size(); ++h)
    if (h != right) CHECK(truth_error[h] > 2 * truth_error[right]);
  for (size_t h = 1; h < geo.alignment.hypotheses.size(); ++h)
    CHECK(geo.alignment.hypotheses[h - 1].chamfer <= geo.alignment.hypotheses[h].chamfer);
}

TEST_CASE("embed_and_align: fewer than 4 base vertices is an input error", "[embedding]") {
  const Mesh a = procedural::lobed_blob(1);
  const Sampling s = farthest_point_sampling(a, 3);
  REQUIRE(s.base_vertices.size() == 3);
  CHECK_THROWS_AS(embed_and_align(s, s, 1.0, 1.0, AlignmentOptions{}, true), InvalidInputError);
}
