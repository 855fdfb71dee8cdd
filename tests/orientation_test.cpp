#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/orientation.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"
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
  // A mesh symmetric under x -> -x; the flipped self-map sends each vertex to its mirror vertex.
  const Mesh m = procedural::icosphere(3);
  const Eigen::MatrixXd N = vertex_normals(m);
  std::vector<int> ids;
  for (int i = 0; i < m.V.rows(); i += 5) ids.push_back(i);
  Eigen::MatrixXd P(ids.size(), 3), Pn(ids.size(), 3), Q(ids.size(), 3), Qn(ids.size(), 3);
  for (size_t k = 0; k < ids.size(); ++k) {
    P.row(k) = m.V.row(ids[k]);
    Pn.row(k) = N.row(ids[k]);
    // nearest vertex to the mirror point
    const Eigen::RowVector3d mirror(-P(k, 0), P(k, 1), P(k, 2));
    Eigen::Index j;
    (m.V.rowwise() - mirror).rowwise().squaredNorm().minCoeff(&j);
    Q.row(k) = m.V.row(j);
    Qn.row(k) = N.row(j);
  }
  const Eigen::MatrixXd D = pairwise(P);
  CHECK(orientation_agreement(P, Pn, P, Pn, D) == Approx(1.0));
  CHECK(orientation_agreement(P, Pn, Q, Qn, D) < -0.9);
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
