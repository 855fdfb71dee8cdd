#pragma once
// Shapes for the stage tests (spectral_solve, reassignment, symmetry, embedding): a mesh with its
// base vertices, exact base-to-base geodesics and outward normals, owned here so that a
// SampledShape (references only) can point at it; isometric and mirror copies with their ground
// truth on base indices.
#include <spectral_corr/core/k_smallest.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/sampling.h>
#include <spectral_corr/spectral_solve.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

namespace sc_test {

/// A mesh, its base vertices, their #N by #V geodesic rows, the symmetrised #N by #N base-to-base
/// block and #V by 3 normals.
struct OwnedShape {
  spectral_corr::Mesh mesh;
  std::vector<int> base;
  Eigen::MatrixXd rows, D, normals;
  spectral_corr::SampledShape view() const { return {mesh, base, D, normals}; }
  double unit() const { return std::sqrt(spectral_corr::surface_area(mesh)); }
};

/// Exact geodesics from the given base vertices.
inline OwnedShape make_shape(const spectral_corr::Mesh& mesh, const std::vector<int>& base) {
  OwnedShape s;
  s.mesh = mesh;
  s.base = base;
  const spectral_corr::GeodesicSolver solver(mesh, spectral_corr::GeodesicMethod::Exact);
  s.rows = solver.distances_from(base);
  const Eigen::Index n = static_cast<Eigen::Index>(base.size());
  Eigen::MatrixXd D(n, n);
  for (Eigen::Index j = 0; j < n; ++j) D.col(j) = s.rows.col(base[static_cast<size_t>(j)]);
  s.D = 0.5 * (D + D.transpose());
  s.normals = spectral_corr::vertex_normals(mesh);
  return s;
}

/// Farthest-point sampling of \p n base vertices (exact geodesics), then make_shape.
inline OwnedShape sampled_shape(const spectral_corr::Mesh& mesh, int n, double* radius = nullptr) {
  const spectral_corr::GeodesicSolver solver(mesh, spectral_corr::GeodesicMethod::Exact);
  spectral_corr::SamplingOptions o;
  o.num_samples = n;
  const spectral_corr::Sampling s = spectral_corr::even_sampling(solver, o);
  if (radius) *radius = s.radius;
  return make_shape(mesh, s.base_vertices);
}

/// A copy of a shape and, per source base index i, the target base index of the same point.
/// The stage tests' shared asymmetric shape: lobed_blob(2) (162 vertices) with 30 base
/// vertices and exact geodesics, built once.
struct SmallBlob {
  double radius = 0;  ///< sampling radius
  OwnedShape shape;
  SmallBlob() : shape(sampled_shape(spectral_corr::procedural::lobed_blob(2), 30, &radius)) {}
};
inline const SmallBlob& small_blob() {
  static const SmallBlob blob;
  return blob;
}

struct Copy {
  OwnedShape shape;
  std::vector<int> truth;  ///< #N: source base index -> target base index
};

/// Rigidly moved, vertex-permuted copy of \p a whose base-vertex list is also shuffled; its
/// distances are computed on the copy itself (not copied from \p a). With \p mirror the
/// coordinates are reflected (x -> -x) and the faces reversed, so the normals stay outward.
inline Copy isometric_copy(const OwnedShape& a, unsigned seed, bool mirror = false) {
  using namespace spectral_corr;
  const Eigen::Index nv = a.mesh.num_vertices();
  Eigen::VectorXi perm(nv);
  std::iota(perm.data(), perm.data() + nv, 0);
  std::mt19937 rng(seed);
  std::shuffle(perm.data(), perm.data() + nv, rng);
  Mesh m = a.mesh;
  if (mirror) {
    m.V.col(0) *= -1.0;
    m.F.col(1).swap(m.F.col(2));
  }
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.3, Eigen::Vector3d(0.2, -1, 0.6).normalized()).toRotationMatrix();
  m = procedural::permuted(procedural::rigidly_moved(m, R, Eigen::Vector3d(2, -1, 0.5)), perm);
  Eigen::VectorXi inverse(nv);  // old vertex v is new vertex inverse(v)
  for (Eigen::Index i = 0; i < nv; ++i) inverse(perm(i)) = static_cast<int>(i);
  const int n = static_cast<int>(a.base.size());
  std::vector<int> order(static_cast<size_t>(n));  // target base index t is source base index order[t]
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int> base(static_cast<size_t>(n));
  Copy out;
  out.truth.resize(static_cast<size_t>(n));
  for (int t = 0; t < n; ++t) {
    base[static_cast<size_t>(t)] = inverse(a.base[static_cast<size_t>(order[static_cast<size_t>(t)])]);
    out.truth[static_cast<size_t>(order[static_cast<size_t>(t)])] = t;
  }
  out.shape = make_shape(m, base);
  return out;
}

/// Candidates: each source base index i with its true image and the k - 1 target base vertices
/// geodesically nearest to it (what a good alignment gives).
inline spectral_corr::CandidateSet candidates_around(const std::vector<int>& truth, const Eigen::MatrixXd& Dt, int k) {
  std::vector<int> ps, pd;
  for (size_t i = 0; i < truth.size(); ++i) {
    const int t = truth[i];
    for (int j : spectral_corr::k_smallest(static_cast<int>(Dt.rows()), k, [&](int x) { return Dt(t, x); })) {
      ps.push_back(static_cast<int>(i));
      pd.push_back(j);
    }
  }
  spectral_corr::CandidateSet P;
  P.src = Eigen::Map<Eigen::VectorXi>(ps.data(), static_cast<Eigen::Index>(ps.size()));
  P.dst = Eigen::Map<Eigen::VectorXi>(pd.data(), static_cast<Eigen::Index>(pd.size()));
  return P;
}

/// Number of pairs of \p a that match \p truth.
inline int correct_pairs(const spectral_corr::BaseAssignment& a, const std::vector<int>& truth) {
  int n = 0;
  for (int q = 0; q < a.size(); ++q) n += truth[static_cast<size_t>(a.src[q])] == a.dst[q];
  return n;
}

/// The assignment i -> truth[i] for every source base index.
inline spectral_corr::BaseAssignment truth_assignment(const std::vector<int>& truth) {
  spectral_corr::BaseAssignment a;
  for (size_t i = 0; i < truth.size(); ++i) {
    a.src.push_back(static_cast<int>(i));
    a.dst.push_back(truth[i]);
    a.score.push_back(1.0);
    a.candidate.push_back(static_cast<int>(i));
  }
  return a;
}

/// \brief A sphere with two equal "arms" mirrored in x and two unequal lobes in the plane x = 0:
/// symmetric under x -> -x (vertex for vertex: the icosphere's vertex set is), with no other
/// near-isometry. Vertex order = procedural::icosphere(s); its first 42 vertices (icosphere(1))
/// form a mirror-symmetric base set for s >= 1.
inline spectral_corr::Mesh symmetric_blob(int subdivisions) {
  using V3 = Eigen::Vector3d;
  return spectral_corr::procedural::lobed_sphere(subdivisions, {{V3(0.7, 0.5, 0.3).normalized(), 1.2, 0.45},
                                                                {V3(-0.7, 0.5, 0.3).normalized(), 1.2, 0.45},
                                                                {V3(0, -0.4, 1).normalized(), 0.7, 0.55},
                                                                {V3(0, -1, -0.5).normalized(), 1.5, 0.4}});
}

/// Per vertex, the vertex at its mirror position (x -> -x); -1 where there is none.
inline std::vector<int> mirror_vertices(const spectral_corr::Mesh& m) {
  std::vector<int> out(static_cast<size_t>(m.num_vertices()), -1);
  for (Eigen::Index v = 0; v < m.num_vertices(); ++v) {
    const Eigen::RowVector3d p(-m.V(v, 0), m.V(v, 1), m.V(v, 2));
    Eigen::Index j;
    const double d = (m.V.rowwise() - p).rowwise().squaredNorm().minCoeff(&j);
    if (d < 1e-20) out[static_cast<size_t>(v)] = static_cast<int>(j);
  }
  return out;
}

/// The mirror map on base indices of a shape whose base set is mirror-symmetric.
inline std::vector<int> mirror_on_base(const OwnedShape& s) {
  const std::vector<int> mv = mirror_vertices(s.mesh);
  std::vector<int> out;
  for (int v : s.base) {
    const int w = mv[static_cast<size_t>(v)];
    const auto it = std::find(s.base.begin(), s.base.end(), w);
    out.push_back(it == s.base.end() ? -1 : static_cast<int>(it - s.base.begin()));
  }
  return out;
}

/// Mean distance from each base vertex to its nearest other one (a sampling radius).
inline double mean_spacing(const Eigen::MatrixXd& D) {
  double sum = 0;
  for (Eigen::Index i = 0; i < D.rows(); ++i) {
    double nearest = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < D.cols(); ++j)
      if (j != i) nearest = std::min(nearest, D(i, j));
    sum += nearest;
  }
  return sum / double(D.rows());
}

/// The first n vertex ids.
inline std::vector<int> first_vertices(int n) {
  std::vector<int> v(static_cast<size_t>(n));
  std::iota(v.begin(), v.end(), 0);
  return v;
}

}  // namespace sc_test
