#pragma once
// Shared helpers for the tests: a Euclidean "geodesic" test double, geodesic error measures,
// data-folder lookup.
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <sys/stat.h>

namespace sc_test {

/// Distances = Euclidean distances between vertices: exact geodesics on a flat mesh, and a
/// cheap, deterministic stand-in for stage tests (satisfies the Solver concept of sampling.h).
struct EuclideanSolver {
  explicit EuclideanSolver(const Eigen::MatrixXd& V) : V_(V) {}
  Eigen::VectorXd distances_from(int s) const { return (V_.rowwise() - V_.row(s)).rowwise().norm(); }
  Eigen::Index num_vertices() const { return V_.rows(); }
  Eigen::MatrixXd V_;
};

/// #n by #n Euclidean distances between the rows of X.
inline Eigen::MatrixXd pairwise(const Eigen::MatrixXd& X) {
  Eigen::MatrixXd D(X.rows(), X.rows());
  for (Eigen::Index i = 0; i < X.rows(); ++i) D.row(i) = (X.rowwise() - X.row(i)).rowwise().norm().transpose();
  return D;
}

/// Mean of |d - ref| / mean(ref) over all vertices: a relative mean error.
inline double relative_mean_error(const Eigen::VectorXd& d, const Eigen::VectorXd& ref) {
  return (d - ref).cwiseAbs().mean() / ref.mean();
}

/// Great-circle distances on the unit sphere from vertex \p source (vertices projected to it).
inline Eigen::VectorXd great_circle(const spectral_corr::Mesh& m, int source) {
  Eigen::VectorXd g(m.num_vertices());
  const Eigen::Vector3d p = m.V.row(source).normalized();
  for (Eigen::Index i = 0; i < m.num_vertices(); ++i)
    g(i) = std::acos(std::max(-1.0, std::min(1.0, p.dot(m.V.row(i).normalized()))));
  return g;
}

inline bool exists(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0;
}

/// Path under ../shared/data, or "" when the folder is absent (tests then skip, saying so).
inline std::string shared_data(const std::string& rel) {
  const std::string p = std::string(SC_SHARED_DATA) + "/" + rel;
  return exists(p) ? p : std::string();
}

}  // namespace sc_test

/// Skip the rest of a test case, visibly (ctest marks "SKIPPED:" output as skipped).
#define SC_SKIP(msg)             \
  do {                           \
    WARN("SKIPPED: " << msg);    \
    return;                      \
  } while (0)
