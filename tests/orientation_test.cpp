#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/orientation.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

using namespace spectral_corr;

namespace {
Eigen::MatrixXd pairwise(const Eigen::MatrixXd& X) {
  Eigen::MatrixXd D(X.rows(), X.rows());
  for (Eigen::Index i = 0; i < X.rows(); ++i) D.row(i) = (X.rowwise() - X.row(i)).rowwise().norm().transpose();
  return D;
}
}  // namespace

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
