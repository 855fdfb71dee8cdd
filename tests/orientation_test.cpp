#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/orientation.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"
#include <algorithm>
#include <cmath>
#include <numeric>

using namespace spectral_corr;
using sc_test::pairwise;


TEST_CASE("orientation agreement: +1 for a rigid motion, -1 for a mirror map", "[orientation]") {
  const Mesh m = procedural::icosphere(3);
  const Eigen::MatrixXd N = vertex_normals(m);
  std::vector<int> ids;
  for (int i = 0; i < m.V.rows(); i += 7) ids.push_back(i);
  Eigen::MatrixXd P(ids.size(), 3), Pn(ids.size(), 3);
  for (size_t k = 0; k < ids.size(); ++k) {
    P.row(k) = m.V.row(ids[k]);
    Pn.row(k) = N.row(ids[k]);
  }
  const Eigen::MatrixXd D = pairwise(P);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  CHECK(orientation_agreement(P, Pn, P * R.transpose(), Pn * R.transpose(), D) == Approx(1.0));
  // mirror map: reflect positions and normals (a mirrored mesh keeps outward normals outward)
  const Eigen::Matrix3d S = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  CHECK(orientation_agreement(P, Pn, P * S, Pn * S, D) == Approx(-1.0));
}

TEST_CASE("orientation agreement tells the direct from the flipped map on a symmetric mesh", "[orientation]") {
  // The icosphere is symmetric under the half-turn about z, (x, y, z) -> (-x, -y, z), an
  // orientation-preserving self-map, and under the mirror x -> -x. Two genuinely different
  // correspondences, both read from the mesh (nearest vertex, that vertex's own normal):
  //   direct:  each sample to the vertex at its half-turn image      -> +1
  //   flipped: the direct map followed by the mirror, i.e. (x, -y, z) -> -1
  const Mesh m = procedural::icosphere(3);
  const Eigen::MatrixXd N = vertex_normals(m);
  std::vector<int> ids;
  for (int i = 0; i < m.V.rows(); i += 5) ids.push_back(i);
  const Eigen::Index n = static_cast<Eigen::Index>(ids.size());
  auto image_of = [&](const Eigen::Matrix3d& T, Eigen::MatrixXd& Q, Eigen::MatrixXd& Qn) {
    Q.resize(n, 3);
    Qn.resize(n, 3);
    double worst = 0;  // how far the nearest vertex is from the exact image (the symmetry is exact)
    for (Eigen::Index k = 0; k < n; ++k) {
      const Eigen::RowVector3d target = m.V.row(ids[static_cast<size_t>(k)]) * T.transpose();
      Eigen::Index j;
      worst = std::max(worst, std::sqrt((m.V.rowwise() - target).rowwise().squaredNorm().minCoeff(&j)));
      Q.row(k) = m.V.row(j);
      Qn.row(k) = N.row(j);
    }
    return worst;
  };
  Eigen::MatrixXd P(n, 3), Pn(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) {
    P.row(k) = m.V.row(ids[static_cast<size_t>(k)]);
    Pn.row(k) = N.row(ids[static_cast<size_t>(k)]);
  }
  const Eigen::Matrix3d half_turn = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  const Eigen::Matrix3d mirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();
  Eigen::MatrixXd Q, Qn, R, Rn;
  REQUIRE(image_of(half_turn, Q, Qn) < 1e-9);
  REQUIRE(image_of(mirror * half_turn, R, Rn) < 1e-9);
  // both maps really move the samples (mean displacement about a radius), and differ from each other
  CHECK((Q - P).rowwise().norm().mean() > 0.5);
  CHECK((R - P).rowwise().norm().mean() > 0.5);
  CHECK((R - Q).rowwise().norm().mean() > 0.5);
  const Eigen::MatrixXd D = pairwise(P);
  CHECK(orientation_agreement(P, Pn, Q, Qn, D) == Approx(1.0).margin(1e-6));
  CHECK(orientation_agreement(P, Pn, R, Rn, D) == Approx(-1.0).margin(1e-6));
  // per anchor too: every anchor votes +1 under the half-turn and -1 under the flipped map
  CHECK(orientation_votes(P, Pn, Q, Qn, D).minCoeff() > 1 - 1e-6);
  CHECK(orientation_votes(P, Pn, R, Rn, D).maxCoeff() < -1 + 1e-6);
}

TEST_CASE("pair orientation vote: a point placed consistently with its neighbours' map votes +1, mirrored -1",
          "[orientation]") {
  const Mesh m = procedural::icosphere(3);
  const Eigen::MatrixXd N = vertex_normals(m);
  const int centre = 17;
  // the 6 vertices nearest to the centre vertex
  std::vector<int> order(static_cast<size_t>(m.V.rows()));
  std::iota(order.begin(), order.end(), 0);
  std::partial_sort(order.begin(), order.begin() + 7, order.end(), [&](int a, int b) {
    return (m.V.row(a) - m.V.row(centre)).squaredNorm() < (m.V.row(b) - m.V.row(centre)).squaredNorm();
  });
  Eigen::MatrixXd nb(6, 3);
  for (int k = 0; k < 6; ++k) nb.row(k) = m.V.row(order[static_cast<size_t>(k + 1)]);
  const Eigen::Vector3d p = m.V.row(centre).transpose(), n = N.row(centre).transpose();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  CHECK(pair_orientation_vote(p, n, R * p, R * n, nb, nb * R.transpose()) == Approx(1.0));
  const Eigen::Matrix3d S = Eigen::Vector3d(1, -1, 1).asDiagonal();
  CHECK(pair_orientation_vote(p, n, S * p, S * n, nb, nb * S) == Approx(-1.0));
  CHECK(pair_orientation_vote(p, n, p, n, Eigen::MatrixXd(1, 3), Eigen::MatrixXd(1, 3)) == 0.0);  // no triangle
}
