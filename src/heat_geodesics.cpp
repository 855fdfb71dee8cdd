/// \file heat_geodesics.cpp
/// \brief HeatGeodesics: intrinsic Delaunay edge flips, intrinsic cotan operators, LDLT factors
/// with blocked triangular sweeps, and the heat-method query (no CGAL here).
///
/// Layout of the intrinsic triangulation: face f has corners fv[3f + k] (k = 0, 1, 2) and
/// halfedge 3f + k runs from corner k to corner k + 1; twin[h] is the opposite halfedge (-1 on
/// the boundary) and len[h] its intrinsic length. A flip rewrites the corners of its two faces in
/// place, so the face count and the halfedge numbering scheme never change.

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/core/face_components.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/heat_geodesics.h>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>

namespace spectral_corr {

namespace {

using SpMat = Eigen::SparseMatrix<double>;
constexpr double kInf = std::numeric_limits<double>::infinity();
/// Heat right-hand side at the source: 2^800 (u <= rhs / vertex area, far below DBL_MAX).
const double kHeatScale = std::ldexp(1.0, 800);
/// Heat below this (or negative) on a corner of a face: the face's gradient is taken from a
/// fallback level (normal doubles keep full precision down to 2.2e-308; keep a margin for the
/// differences). Negative heat only comes from a Laplacian with negative weights (no flips, or
/// slivers at a boundary that no flip can change): far from the source such heat oscillates in
/// sign and its gradient direction is noise (measured: using it anyway, the no-flips mode's error
/// vs exact grew from 0.028 to 0.43 on cat0-5k), so it is treated like underflow.
constexpr double kMinHeat = 1e-290;

inline int next_he(int h) { return h - h % 3 + (h % 3 + 1) % 3; }
inline int prev_he(int h) { return h - h % 3 + (h % 3 + 2) % 3; }

/// Triangle area from its edge lengths (Kahan's stable Heron); 0 when the lengths violate the
/// triangle inequality.
double triangle_area(double a, double b, double c) {
  if (a < b) std::swap(a, b);
  if (b < c) std::swap(b, c);
  if (a < b) std::swap(a, b);
  const double s = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
  return s > 0 ? 0.25 * std::sqrt(s) : 0.0;
}

/// |v| that does not underflow for tiny meshes (the plain norm squares the components).
double safe_norm(const Eigen::Vector3d& v) {
  const double n = v.norm();
  return (n > 0 && std::isfinite(n)) ? n : v.stableNorm();
}

/// Intrinsic triangulation of one component (see the file comment for the layout).
struct Triangulation {
  std::vector<int> fv;      ///< 3 #F corner vertices (local indices)
  std::vector<int> twin;    ///< 3 #F opposite halfedge, -1 on the boundary
  std::vector<double> len;  ///< 3 #F intrinsic lengths

  int num_faces() const { return static_cast<int>(fv.size() / 3); }
  double area(int f) const { return triangle_area(len[3 * f], len[3 * f + 1], len[3 * f + 2]); }
  /// cot of the angle opposite halfedge h in its face
  double cot_opposite(int h) const {
    const double l0 = len[h], l1 = len[next_he(h)], l2 = len[prev_he(h)];
    const double a = triangle_area(l0, l1, l2);
    return (l1 * l1 + l2 * l2 - l0 * l0) / (4.0 * std::max(a, 1e-300));
  }
  bool is_delaunay(int h, double tolerance) const {
    return twin[h] < 0 || cot_opposite(h) + cot_opposite(twin[h]) >= -tolerance;
  }

  /// \brief Flip the edge of interior halfedge h (i -> j in face (i, j, k), twin in (j, i, l)) to
  /// k -- l. Faces become (l, j, k) and (k, i, l). Writes the four outer halfedges' new ids to
  /// \p outer. false (nothing changed) when the flip would create a degree-1 vertex or a
  /// degenerate triangle.
  bool flip(int h, int outer[4]) {
    const int t = twin[h];
    const int f = h / 3, g = t / 3;
    if (t < 0 || f == g) return false;
    const int a = h, b = next_he(a), c = next_he(b);
    const int b2 = next_he(t), c2 = next_he(b2);
    if (twin[b] == c2 || twin[c] == b2) return false;  // j or i would keep a single edge
    const int i = fv[a], j = fv[b], k = fv[c], l = fv[c2];
    const double lij = len[a], ljk = len[b], lki = len[c], lil = len[b2], llj = len[c2];
    const double af = triangle_area(lij, ljk, lki), ag = triangle_area(lij, lil, llj);
    // layout: i = (0, 0), j = (lij, 0), k above, l below
    const double kx = (lij * lij + lki * lki - ljk * ljk) / (2.0 * lij), ky = 2.0 * af / lij;
    const double lx = (lij * lij + lil * lil - llj * llj) / (2.0 * lij), ly = -2.0 * ag / lij;
    const double lkl = std::hypot(kx - lx, ky - ly);
    if (!(triangle_area(llj, ljk, lkl) > 0) || !(triangle_area(lki, lil, lkl) > 0)) return false;
    const int f0 = 3 * f, f1 = 3 * f + 1, f2 = 3 * f + 2, g0 = 3 * g, g1 = 3 * g + 1, g2 = 3 * g + 2;
    // old id -> new id for the four outer halfedges (their twins may be among them)
    auto renamed = [&](int x) {
      if (x == b) return f1;
      if (x == c) return g0;
      if (x == b2) return g1;
      if (x == c2) return f0;
      return x;
    };
    const int tw_f0 = renamed(twin[c2]), tw_f1 = renamed(twin[b]), tw_g0 = renamed(twin[c]),
              tw_g1 = renamed(twin[b2]);
    fv[f0] = l, fv[f1] = j, fv[f2] = k;
    fv[g0] = k, fv[g1] = i, fv[g2] = l;
    len[f0] = llj, len[f1] = ljk, len[f2] = lkl;
    len[g0] = lki, len[g1] = lil, len[g2] = lkl;
    twin[f2] = g2, twin[g2] = f2;
    const int news[4] = {f0, f1, g0, g1}, olds[4] = {tw_f0, tw_f1, tw_g0, tw_g1};
    for (int q = 0; q < 4; ++q) {
      twin[news[q]] = olds[q];
      if (olds[q] >= 0) twin[olds[q]] = news[q];
      outer[q] = news[q];
    }
    return true;
  }
};

/// \brief Sparse LDLT factor of an SPD matrix, kept as raw CSC arrays so that a block of k
/// right-hand sides (row-major, k values per row) is solved in one sweep over the factor.
class Factor {
 public:
  /// \throw SolverError when the factorization fails (message names \p what)
  void compute(const SpMat& A, const std::string& what) {
    Eigen::SimplicialLDLT<SpMat> ldlt(A);
    if (ldlt.info() != Eigen::Success)
      throw SolverError("heat geodesics: factorization of " + what + " failed (" + std::to_string(A.rows()) +
                        " by " + std::to_string(A.cols()) + ", Eigen info " + std::to_string(ldlt.info()) + ")");
    n_ = static_cast<int>(A.rows());
    const SpMat& L = ldlt.matrixL().nestedExpression();
    col_start_.assign(1, 0);
    row_.clear();
    val_.clear();
    row_.reserve(static_cast<size_t>(L.nonZeros()));
    val_.reserve(static_cast<size_t>(L.nonZeros()));
    for (int j = 0; j < n_; ++j) {
      for (SpMat::InnerIterator it(L, j); it; ++it)
        if (it.row() > j) {
          row_.push_back(static_cast<int>(it.row()));
          val_.push_back(it.value());
        }
      col_start_.push_back(static_cast<int>(row_.size()));
    }
    parent_.assign(static_cast<size_t>(n_), -1);
    for (int j = 0; j < n_; ++j)
      for (int p = col_start_[static_cast<size_t>(j)]; p < col_start_[static_cast<size_t>(j) + 1]; ++p) {
        int& par = parent_[static_cast<size_t>(j)];
        if (par < 0 || row_[static_cast<size_t>(p)] < par) par = row_[static_cast<size_t>(p)];
      }
    inv_diag_.resize(static_cast<size_t>(n_));
    const Eigen::VectorXd d = ldlt.vectorD();
    for (int j = 0; j < n_; ++j) {
      if (!(d(j) > 0) || !std::isfinite(d(j)))
        throw SolverError("heat geodesics: factorization of " + what + " has pivot " + std::to_string(d(j)) +
                          " at " + std::to_string(j) + " (matrix not positive definite)");
      inv_diag_[static_cast<size_t>(j)] = 1.0 / d(j);
    }
    perm_.resize(static_cast<size_t>(n_));
    if (ldlt.permutationP().size() == n_) {
      for (int i = 0; i < n_; ++i) perm_[static_cast<size_t>(i)] = ldlt.permutationP().indices()(i);
    } else {
      for (int i = 0; i < n_; ++i) perm_[static_cast<size_t>(i)] = i;
    }
  }

  long nonzeros() const { return static_cast<long>(val_.size()); }

  /// Solve A X = B in place: x is #rows by k, row-major (entry (i, r) at x[i k + r]); work is
  /// resized to the same size.
  void solve_in_place(double* x, int k, std::vector<double>& work) const {
    dispatch(k, [&](auto kc) {
      constexpr int K = decltype(kc)::value;
      const int kk = K > 0 ? K : k;
      work.resize(static_cast<size_t>(n_) * static_cast<size_t>(kk));
      for (size_t i = 0; i < static_cast<size_t>(n_); ++i)  // y = P b (Eigen: (P b)(perm(i)) = b(i))
        for (int r = 0; r < kk; ++r) work[static_cast<size_t>(perm_[i]) * kk + r] = x[i * kk + r];
      forward<K>(work.data(), kk);
      backward<K>(work.data(), kk);
      unpermute(work.data(), kk, x);
    });
  }

  /// rief Solve A X = scale [e_src[0] ... e_src[k-1]] into x (#rows by k, row-major). The
  /// forward sweep of column r visits only the elimination-tree path of src[r] (the nonzeros of
  /// L^-1 P e_s), so a point source costs about one triangular sweep instead of two.
  void solve_point_sources(const int* src, int k, double scale, double* x, std::vector<double>& work) const {
    dispatch(k, [&](auto kc) {
      constexpr int K = decltype(kc)::value;
      const int kk = K > 0 ? K : k;
      work.assign(static_cast<size_t>(n_) * static_cast<size_t>(kk), 0.0);
      double* y = work.data();
      for (int r = 0; r < kk; ++r) {
        int j = perm_[static_cast<size_t>(src[r])];
        y[static_cast<size_t>(j) * kk + r] = scale;
        for (; j >= 0; j = parent_[static_cast<size_t>(j)]) {
          const double yj = y[static_cast<size_t>(j) * kk + r];
          for (int p = col_start_[static_cast<size_t>(j)]; p < col_start_[static_cast<size_t>(j) + 1]; ++p)
            y[static_cast<size_t>(row_[static_cast<size_t>(p)]) * kk + r] -= val_[static_cast<size_t>(p)] * yj;
        }
      }
      backward<K>(y, kk);
      unpermute(y, kk, x);
    });
  }

 private:
  /// Call f with std::integral_constant<int, K>: K = k for the compiled widths, else 0 (runtime).
  template <class F>
  static void dispatch(int k, F&& f) {
    switch (k) {
      case 1: return f(std::integral_constant<int, 1>());
      case 2: return f(std::integral_constant<int, 2>());
      case 4: return f(std::integral_constant<int, 4>());
      case 8: return f(std::integral_constant<int, 8>());
      case 16: return f(std::integral_constant<int, 16>());
      default: return f(std::integral_constant<int, 0>());
    }
  }

  /// unit lower L y = y, y row-major n by k
  template <int K>
  void forward(double* y, int k_runtime) const {
    const int k = K > 0 ? K : k_runtime;
    const int* rows = row_.data();
    const double* vals = val_.data();
    for (size_t j = 0; j < static_cast<size_t>(n_); ++j) {
      const double* yj = y + j * static_cast<size_t>(k);
      for (int p = col_start_[j]; p < col_start_[j + 1]; ++p) {
        double* yi = y + static_cast<size_t>(rows[p]) * static_cast<size_t>(k);
        const double v = vals[p];
        for (int r = 0; r < k; ++r) yi[r] -= v * yj[r];
      }
    }
  }

  /// L^T y = D^-1 y
  template <int K>
  void backward(double* y, int k_runtime) const {
    const int k = K > 0 ? K : k_runtime;
    const int* rows = row_.data();
    const double* vals = val_.data();
    for (size_t jj = static_cast<size_t>(n_); jj-- > 0;) {
      double* yj = y + jj * static_cast<size_t>(k);
      const double dinv = inv_diag_[jj];
      if constexpr (K > 0) {
        double acc[K];
        for (int r = 0; r < K; ++r) acc[r] = yj[r] * dinv;
        for (int p = col_start_[jj]; p < col_start_[jj + 1]; ++p) {
          const double* yi = y + static_cast<size_t>(rows[p]) * static_cast<size_t>(K);
          const double v = vals[p];
          for (int r = 0; r < K; ++r) acc[r] -= v * yi[r];
        }
        for (int r = 0; r < K; ++r) yj[r] = acc[r];
      } else {
        for (int r = 0; r < k; ++r) yj[r] *= dinv;
        for (int p = col_start_[jj]; p < col_start_[jj + 1]; ++p) {
          const double* yi = y + static_cast<size_t>(rows[p]) * static_cast<size_t>(k);
          const double v = vals[p];
          for (int r = 0; r < k; ++r) yj[r] -= v * yi[r];
        }
      }
    }
  }

  /// x = P^-1 y
  void unpermute(const double* y, int k, double* x) const {
    for (size_t i = 0; i < static_cast<size_t>(n_); ++i) {
      const double* src = y + static_cast<size_t>(perm_[i]) * static_cast<size_t>(k);
      double* dst = x + i * static_cast<size_t>(k);
      for (int r = 0; r < k; ++r) dst[r] = src[r];
    }
  }

  int n_ = 0;
  std::vector<int> col_start_, row_, perm_, parent_;  ///< parent_: elimination tree (-1 = root)
  std::vector<double> val_, inv_diag_;
};

/// Own minimal input checks (validate_mesh does more).
void check_mesh(const Mesh& mesh) {
  if (mesh.V.cols() != 3 || mesh.F.cols() != 3)
    throw InvalidInputError("heat geodesics: mesh must have V #V by 3 and F #F by 3, got V " +
                            std::to_string(mesh.V.rows()) + " by " + std::to_string(mesh.V.cols()) + " and F " +
                            std::to_string(mesh.F.rows()) + " by " + std::to_string(mesh.F.cols()));
  if (mesh.V.rows() == 0 || mesh.F.rows() == 0)
    throw InvalidInputError("heat geodesics: mesh has no vertices or no faces (#V = " +
                            std::to_string(mesh.V.rows()) + ", #F = " + std::to_string(mesh.F.rows()) + ")");
  if (mesh.V.rows() > std::numeric_limits<int>::max() / 2 || mesh.F.rows() > std::numeric_limits<int>::max() / 4)
    throw InvalidInputError("heat geodesics: mesh too large (#V = " + std::to_string(mesh.V.rows()) +
                            ", #F = " + std::to_string(mesh.F.rows()) + ")");
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    if (!mesh.V.row(i).allFinite())
      throw InvalidInputError("heat geodesics: vertex " + std::to_string(i) + " has a non-finite coordinate");
  const Eigen::Index nv = mesh.V.rows();
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    for (int k : {a, b, c})
      if (k < 0 || k >= nv)
        throw InvalidInputError("heat geodesics: face " + std::to_string(f) + " has vertex index " +
                                std::to_string(k) + " outside [0, " + std::to_string(nv) + ")");
    if (a == b || b == c || a == c)
      throw InvalidInputError("heat geodesics: face " + std::to_string(f) + " repeats a vertex (" +
                              std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + ")");
  }
}

}  // namespace

/// One connected component with faces: its intrinsic operators and factors, local indices.
struct HeatComponent {
  std::vector<int> global_vertex;         ///< local vertex -> mesh vertex
  std::vector<Eigen::Index> global_face;  ///< local face -> mesh face (messages only)
  double scale = 1.0;                     ///< mesh units per normalized unit (mean edge length)
  double length_bound = 0;                ///< sum of all halfedge lengths (normalized): no distance exceeds it
  int nv = 0, nf = 0;
  std::vector<int> fv;       ///< 3 #F intrinsic face corners
  std::vector<double> grad;  ///< 6 #F: for corner k of face f, (gx, gy) of its hat function at 6f + 2k
  std::vector<double> area;  ///< #F intrinsic face areas
  SpMat mass_plus;           ///< M (diagonal) and L, kept to factor fallback levels on demand
  SpMat laplacian;
  double t = 1.0;  ///< time step (normalized units)
  Factor poisson;  ///< L with vertex 0 pinned
  int pin = 0;
  /// heat factors: level 0 = M + t L (built in the constructor); level k = M + t m^k L
  mutable std::vector<std::unique_ptr<Factor>> levels;
  mutable std::mutex level_mutex;
  const Factor* heat = nullptr;  ///< levels[0], for queries without the lock

  const Factor& level(int k, double multiplier) const {
    std::lock_guard<std::mutex> lock(level_mutex);
    if (levels.size() <= static_cast<size_t>(k)) levels.resize(static_cast<size_t>(k) + 1);
    if (!levels[static_cast<size_t>(k)]) {
      auto fac = std::make_unique<Factor>();
      const double tk = t * std::pow(multiplier, k);
      fac->compute(SpMat(mass_plus + tk * laplacian), "M + t L at t = " + std::to_string(tk) + " (mean input edge)^2");
      levels[static_cast<size_t>(k)] = std::move(fac);
    }
    return *levels[static_cast<size_t>(k)];
  }
};

struct HeatGeodesics::Impl {
  HeatGeodesicsOptions options;
  HeatGeodesicsStats stats;
  Eigen::Index num_vertices = 0;
  std::vector<int> component_of;  ///< per mesh vertex: component index, -1 = used by no face
  std::vector<int> local_index;   ///< per mesh vertex: index inside its component
  std::vector<std::unique_ptr<HeatComponent>> components;
  mutable std::atomic<long> num_fallbacks{0};

  void split_into_components(const Mesh& mesh) {
    FaceComponents split = face_components(mesh);
    component_of = std::move(split.component_of);
    local_index = std::move(split.local_index);
    for (size_t c = 0; c < split.vertices.size(); ++c) {
      components.push_back(std::make_unique<HeatComponent>());
      components.back()->global_vertex = std::move(split.vertices[c]);
      components.back()->global_face = std::move(split.faces[c]);
    }
  }

  /// Halfedge twins from the face list; throws on non-manifold or inconsistently oriented edges.
  static void build_twins(const HeatComponent& comp, Triangulation& tri) {
    const size_t nh = tri.fv.size();
    std::vector<std::pair<std::uint64_t, int>> keys(nh);
    for (size_t h = 0; h < nh; ++h) {
      const auto a = static_cast<std::uint64_t>(tri.fv[h]);
      const auto b = static_cast<std::uint64_t>(tri.fv[static_cast<size_t>(next_he(static_cast<int>(h)))]);
      keys[h] = {std::min(a, b) << 32 | std::max(a, b), static_cast<int>(h)};
    }
    std::sort(keys.begin(), keys.end());
    tri.twin.assign(nh, -1);
    for (size_t i = 0; i < nh;) {
      size_t e = i + 1;
      while (e < nh && keys[e].first == keys[i].first) ++e;
      auto face_of = [&](size_t q) { return comp.global_face[static_cast<size_t>(keys[q].second / 3)]; };
      if (e - i > 2)
        throw InvalidInputError("heat geodesics: edge (" + std::to_string(comp.global_vertex[keys[i].first >> 32]) +
                                ", " + std::to_string(comp.global_vertex[keys[i].first & 0xffffffffu]) + ") of face " +
                                std::to_string(face_of(i)) + " is shared by " + std::to_string(e - i) +
                                " faces (non-manifold edge)");
      if (e - i == 2) {
        const int h1 = keys[i].second, h2 = keys[i + 1].second;
        if (tri.fv[static_cast<size_t>(h1)] == tri.fv[static_cast<size_t>(h2)])
          throw InvalidInputError("heat geodesics: face " + std::to_string(face_of(i)) + " and face " +
                                  std::to_string(face_of(i + 1)) +
                                  " disagree in orientation (orient faces consistently first)");
        tri.twin[static_cast<size_t>(h1)] = h2;
        tri.twin[static_cast<size_t>(h2)] = h1;
      }
      i = e;
    }
  }

  /// Flip every non-Delaunay interior edge (a stack of halfedges; each flip pushes its 4 outer
  /// edges). Stale stack entries just re-check some edge, so no bookkeeping of renamed ids.
  void make_delaunay(Triangulation& tri) {
    const double tol = options.delaunay_tolerance;
    std::vector<int> stack;
    const int nh = static_cast<int>(tri.fv.size());
    for (int h = 0; h < nh; ++h)
      if (tri.twin[static_cast<size_t>(h)] > h) stack.push_back(h);
    const long max_flips = 100L * nh + 1000;
    long flips = 0, refused = 0;
    int outer[4];
    while (!stack.empty() && flips < max_flips) {
      const int h = stack.back();
      stack.pop_back();
      if (tri.is_delaunay(h, tol)) continue;
      if (!tri.flip(h, outer)) {
        ++refused;
        continue;
      }
      ++flips;
      for (int q : outer)
        if (tri.twin[static_cast<size_t>(q)] >= 0) stack.push_back(q);
    }
    long non_delaunay = 0;
    for (int h = 0; h < nh; ++h)
      if (tri.twin[static_cast<size_t>(h)] > h && !tri.is_delaunay(h, tol)) ++non_delaunay;
    stats.flips += flips;
    stats.refused_flips += refused;
    stats.non_delaunay_edges += non_delaunay;
  }

  void build_component(const Mesh& mesh, HeatComponent& comp) {
    const auto nf = static_cast<int>(comp.global_face.size());
    comp.nv = static_cast<int>(comp.global_vertex.size());
    comp.nf = nf;
    Triangulation tri;
    tri.fv.resize(3 * static_cast<size_t>(nf));
    tri.len.resize(3 * static_cast<size_t>(nf));
    double sum = 0;
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) {
        const Eigen::Index gf = comp.global_face[static_cast<size_t>(f)];
        const int a = mesh.F(gf, k), b = mesh.F(gf, (k + 1) % 3);
        tri.fv[static_cast<size_t>(3 * f + k)] = local_index[static_cast<size_t>(a)];
        const double l = safe_norm((mesh.V.row(b) - mesh.V.row(a)).transpose());
        tri.len[static_cast<size_t>(3 * f + k)] = l;
        sum += l;
      }
    const double mean = sum / (3.0 * nf);
    if (!(mean > 0) || !std::isfinite(mean))
      throw InvalidInputError("heat geodesics: component with face " + std::to_string(comp.global_face[0]) +
                              " has zero or non-finite mean edge length " + std::to_string(mean));
    comp.scale = mean;
    for (double& l : tri.len) l /= mean;
    build_twins(comp, tri);

    // intrinsic mollification (Sharp & Crane 2020): the least eps with l_i + l_j >= l_k + delta
    const double delta = options.mollify_factor;
    if (delta > 0) {
      double eps = 0;
      for (int f = 0; f < nf; ++f)
        for (int k = 0; k < 3; ++k) {
          const double lk = tri.len[static_cast<size_t>(3 * f + k)];
          const double li = tri.len[static_cast<size_t>(3 * f + (k + 1) % 3)];
          const double lj = tri.len[static_cast<size_t>(3 * f + (k + 2) % 3)];
          eps = std::max(eps, delta - (li + lj - lk));
        }
      if (eps > 0)
        for (double& l : tri.len) l += eps;
      stats.max_mollify_epsilon = std::max(stats.max_mollify_epsilon, eps);
    }
    if (options.intrinsic_delaunay) make_delaunay(tri);

    comp.length_bound = 0;
    for (double l : tri.len) comp.length_bound += l;
    comp.length_bound = comp.length_bound * (1 + 1e-9) + 1e-9;

    // operators on the intrinsic triangulation
    comp.fv = tri.fv;
    comp.area.resize(static_cast<size_t>(nf));
    comp.grad.resize(6 * static_cast<size_t>(nf));
    std::vector<Eigen::Triplet<double>> lt;
    lt.reserve(12 * static_cast<size_t>(nf));
    Eigen::VectorXd mass = Eigen::VectorXd::Zero(comp.nv);
    for (int f = 0; f < nf; ++f) {
      const double l01 = tri.len[static_cast<size_t>(3 * f)], l12 = tri.len[static_cast<size_t>(3 * f + 1)],
                   l20 = tri.len[static_cast<size_t>(3 * f + 2)];
      const double a = triangle_area(l01, l12, l20);
      if (!(a > 0))
        throw SolverError("heat geodesics: intrinsic triangle of mesh face " +
                          std::to_string(comp.global_face[static_cast<size_t>(f)]) + " has zero area (lengths " +
                          std::to_string(l01) + ", " + std::to_string(l12) + ", " + std::to_string(l20) +
                          " mean edge units); mollification is off or too small");
      comp.area[static_cast<size_t>(f)] = a;
      for (int k = 0; k < 3; ++k) mass(tri.fv[static_cast<size_t>(3 * f + k)]) += a / 3.0;
      // 2D layout p0 = (0, 0), p1 = (l01, 0), p2 above; gradient of hat k = J e_k / (2A),
      // e_k = p_{k+2} - p_{k+1} (the edge opposite corner k, counter-clockwise), J = +90 degrees
      const double p[3][2] = {{0, 0}, {l01, 0}, {(l01 * l01 + l20 * l20 - l12 * l12) / (2 * l01), 2 * a / l01}};
      for (int k = 0; k < 3; ++k) {
        const double* p1 = p[(k + 1) % 3];
        const double* p2 = p[(k + 2) % 3];
        const double ex = p2[0] - p1[0], ey = p2[1] - p1[1];
        comp.grad[static_cast<size_t>(6 * f + 2 * k)] = -ey / (2 * a);
        comp.grad[static_cast<size_t>(6 * f + 2 * k + 1)] = ex / (2 * a);
      }
      for (int k = 0; k < 3; ++k) {
        const int h = 3 * f + k;
        const int u = tri.fv[static_cast<size_t>(h)], v = tri.fv[static_cast<size_t>(next_he(h))];
        if (u == v) continue;  // a loop edge (possible after flips) adds nothing
        const double w = 0.5 * tri.cot_opposite(h);
        lt.emplace_back(u, v, -w);
        lt.emplace_back(v, u, -w);
        lt.emplace_back(u, u, w);
        lt.emplace_back(v, v, w);
      }
    }
    comp.laplacian.resize(comp.nv, comp.nv);
    comp.laplacian.setFromTriplets(lt.begin(), lt.end());
    comp.mass_plus.resize(comp.nv, comp.nv);
    std::vector<Eigen::Triplet<double>> mt;
    for (int v = 0; v < comp.nv; ++v) mt.emplace_back(v, v, mass(v));
    comp.mass_plus.setFromTriplets(mt.begin(), mt.end());
    // t = factor h^2 with h the mean intrinsic edge length after the flips, as CGAL's intrinsic
    // Delaunay mode (Delaunay edges are shorter than the input's on obtuse meshes)
    double hsum = 0;
    for (double l : tri.len) hsum += l;
    const double h = hsum / static_cast<double>(tri.len.size());
    comp.t = options.time_factor * h * h;
    stats.min_intrinsic_mean_edge = std::min(stats.min_intrinsic_mean_edge, h);

    // Poisson matrix: L with row and column `pin` replaced by the identity's
    std::vector<Eigen::Triplet<double>> pt;
    pt.reserve(lt.size());
    for (const auto& e : lt)
      if (e.row() != comp.pin && e.col() != comp.pin) pt.push_back(e);
    pt.emplace_back(comp.pin, comp.pin, 1.0);
    SpMat P(comp.nv, comp.nv);
    P.setFromTriplets(pt.begin(), pt.end());
    comp.poisson.compute(P, "the pinned cotan Laplacian (component with face " +
                                std::to_string(comp.global_face[0]) + ")");
    comp.heat = &comp.level(0, options.fallback_time_multiplier);
  }

  /// \brief Distances from the local sources src[0..k) of component \p comp, written through
  /// out(r, local vertex, value) in mesh units.
  template <class Out>
  void solve_block(const HeatComponent& comp, const int* src, int k, Out&& out) const {
    const size_t nv = static_cast<size_t>(comp.nv);
    const size_t K = static_cast<size_t>(k);
    std::vector<double> u(nv * K), b(nv * K, 0.0), work;
    comp.heat->solve_point_sources(src, k, kHeatScale, u.data(), work);
    std::vector<std::vector<int>> underflow(K);
    const int* fv = comp.fv.data();
    const double* gc = comp.grad.data();
    // divergence of X = -grad u / |grad u| on face f from heat column (values at its corners)
    auto add_face = [&](int f, double u0, double u1, double u2, double* bcol, size_t stride) {
      const double* c = gc + 6 * static_cast<size_t>(f);
      double gx = c[0] * u0 + c[2] * u1 + c[4] * u2, gy = c[1] * u0 + c[3] * u1 + c[5] * u2;
      const double m = std::max(std::abs(gx), std::abs(gy));
      if (!(m > 0) || !std::isfinite(m)) return;  // flat heat: X = 0 there
      gx /= m, gy /= m;
      const double s = -comp.area[static_cast<size_t>(f)] / std::sqrt(gx * gx + gy * gy);
      const double xx = s * gx, xy = s * gy;
      for (int q = 0; q < 3; ++q)
        bcol[static_cast<size_t>(fv[3 * f + q]) * stride] += c[2 * q] * xx + c[2 * q + 1] * xy;
    };
    for (int f = 0; f < comp.nf; ++f) {
      const double* u0 = &u[static_cast<size_t>(fv[3 * f]) * K];
      const double* u1 = &u[static_cast<size_t>(fv[3 * f + 1]) * K];
      const double* u2 = &u[static_cast<size_t>(fv[3 * f + 2]) * K];
      for (size_t r = 0; r < K; ++r) {
        if (!(std::min({u0[r], u1[r], u2[r]}) >= kMinHeat)) {
          underflow[r].push_back(f);
          continue;
        }
        add_face(f, u0[r], u1[r], u2[r], b.data() + r, K);
      }
    }
    // faces whose heat underflowed: the direction from a heat solve at a larger time step
    for (size_t r = 0; r < K; ++r) {
      if (underflow[r].empty()) continue;
      ++num_fallbacks;
      std::vector<double> u1(nv);
      std::vector<int>& left = underflow[r];
      for (int level = 1; level <= options.max_fallback_levels && !left.empty(); ++level) {
        const Factor& fallback = comp.level(level, options.fallback_time_multiplier);
        fallback.solve_point_sources(src + r, 1, kHeatScale, u1.data(), work);
        std::vector<int> still;
        for (int f : left) {
          const double a0 = u1[static_cast<size_t>(fv[3 * f])], a1 = u1[static_cast<size_t>(fv[3 * f + 1])],
                       a2 = u1[static_cast<size_t>(fv[3 * f + 2])];
          if (!(std::min({a0, a1, a2}) >= kMinHeat)) {
            still.push_back(f);
            continue;
          }
          add_face(f, a0, a1, a2, b.data() + r, K);
        }
        left.swap(still);
      }
      if (!left.empty()) {
        std::ostringstream msg;
        msg << "heat geodesics: the heat from source vertex " << comp.global_vertex[static_cast<size_t>(src[r])]
            << " is below " << kMinHeat << " (or negative, or not finite) on " << left.size() << " of " << comp.nf
            << " faces even at t = " << comp.t * std::pow(options.fallback_time_multiplier, options.max_fallback_levels)
            << " (mean input edge)^2 (max_fallback_levels = " << options.max_fallback_levels << "), e.g. mesh face "
            << comp.global_face[static_cast<size_t>(left[0])];
        throw SolverError(msg.str());
      }
    }
    for (size_t r = 0; r < K; ++r) b[static_cast<size_t>(comp.pin) * K + r] = 0.0;
    comp.poisson.solve_in_place(b.data(), k, work);
    for (size_t r = 0; r < K; ++r) {
      const double base = b[static_cast<size_t>(src[r]) * K + r];
      size_t bad = 0;
      for (size_t j = 0; j < nv; ++j) {
        const double d = b[j * K + r] - base;
        if (!(std::abs(d) <= comp.length_bound)) ++bad;  // also NaN
      }
      if (bad > 0) {
        std::ostringstream msg;
        msg << "heat geodesics: " << bad << " of " << nv << " distances from source vertex "
            << comp.global_vertex[static_cast<size_t>(src[r])] << " are not finite or exceed the total edge length";
        throw SolverError(msg.str());
      }
    }
    std::vector<double> base(K);
    for (size_t r = 0; r < K; ++r) base[r] = b[static_cast<size_t>(src[r]) * K + r];
    for (size_t j = 0; j < nv; ++j)
      for (size_t r = 0; r < K; ++r) {
        const double d = j == static_cast<size_t>(src[r]) ? 0.0 : b[j * K + r] - base[r];
        out(static_cast<int>(r), static_cast<int>(j), (d > 0 ? d : 0.0) * comp.scale);
      }
  }
};

HeatGeodesics::HeatGeodesics(const Mesh& mesh, const HeatGeodesicsOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (!(options.time_factor > 0) || !std::isfinite(options.time_factor))
    throw InvalidInputError("heat geodesics: time_factor = " + std::to_string(options.time_factor) + " must be > 0");
  if (!(options.fallback_time_multiplier > 1) || options.max_fallback_levels < 0)
    throw InvalidInputError("heat geodesics: fallback_time_multiplier = " +
                            std::to_string(options.fallback_time_multiplier) +
                            " must be > 1 and max_fallback_levels = " +
                            std::to_string(options.max_fallback_levels) + " >= 0");
  if (!(options.mollify_factor >= 0) || !(options.delaunay_tolerance >= 0))
    throw InvalidInputError("heat geodesics: mollify_factor and delaunay_tolerance must be >= 0");
  if (options.block_size < 1)
    throw InvalidInputError("heat geodesics: block_size = " + std::to_string(options.block_size) + " must be >= 1");
  check_mesh(mesh);
  Impl& im = *impl_;
  im.options = options;
  im.num_vertices = mesh.V.rows();
  im.split_into_components(mesh);
  for (auto& c : im.components) im.build_component(mesh, *c);
}

HeatGeodesics::~HeatGeodesics() = default;
HeatGeodesics::HeatGeodesics(HeatGeodesics&&) noexcept = default;
HeatGeodesics& HeatGeodesics::operator=(HeatGeodesics&&) noexcept = default;

Eigen::Index HeatGeodesics::num_vertices() const { return impl_->num_vertices; }
const HeatGeodesicsOptions& HeatGeodesics::options() const { return impl_->options; }
const HeatGeodesicsStats& HeatGeodesics::stats() const { return impl_->stats; }
long HeatGeodesics::num_fallback_solves() const { return impl_->num_fallbacks.load(); }
int HeatGeodesics::num_components() const {
  int n = static_cast<int>(impl_->components.size());
  for (int c : impl_->component_of) n += (c < 0);
  return n;
}

Eigen::VectorXd HeatGeodesics::distances_from(int source) const {
  if (source < 0 || source >= impl_->num_vertices)
    throw InvalidInputError("heat geodesics: source vertex " + std::to_string(source) + " outside [0, " +
                            std::to_string(impl_->num_vertices) + ")");
  Eigen::VectorXd d = Eigen::VectorXd::Constant(impl_->num_vertices, kInf);
  d(source) = 0.0;
  const int c = impl_->component_of[static_cast<size_t>(source)];
  if (c < 0) return d;
  const HeatComponent& comp = *impl_->components[static_cast<size_t>(c)];
  const int local = impl_->local_index[static_cast<size_t>(source)];
  impl_->solve_block(comp, &local, 1, [&](int, int j, double v) { d(comp.global_vertex[static_cast<size_t>(j)]) = v; });
  return d;
}

Eigen::MatrixXd HeatGeodesics::distances_from(const std::vector<int>& sources, int threads) const {
  if (sources.empty())
    throw InvalidInputError("heat geodesics: empty source set (at least one source vertex is required)");
  for (size_t i = 0; i < sources.size(); ++i)
    if (sources[i] < 0 || sources[i] >= impl_->num_vertices)
      throw InvalidInputError("heat geodesics: sources[" + std::to_string(i) + "] = " + std::to_string(sources[i]) +
                              " outside [0, " + std::to_string(impl_->num_vertices) + ")");
  if (threads < 0) throw InvalidInputError("heat geodesics: threads = " + std::to_string(threads) + " must be >= 0");
  const Impl& im = *impl_;
  const auto ns = static_cast<Eigen::Index>(sources.size());
  Eigen::MatrixXd D(ns, im.num_vertices);
  // blocks of up to block_size consecutive sources of one component
  struct Block {
    size_t begin, count;
    int component;
  };
  std::vector<Block> blocks;
  for (size_t i = 0; i < sources.size();) {
    const int c = im.component_of[static_cast<size_t>(sources[i])];
    size_t e = i + 1;
    while (e < sources.size() && e - i < static_cast<size_t>(im.options.block_size) &&
           im.component_of[static_cast<size_t>(sources[e])] == c && c >= 0)
      ++e;
    blocks.push_back({i, e - i, c});
    i = e;
  }
  const int nb = static_cast<int>(blocks.size());
  parallel_for_each(nb, std::min(resolve_threads(threads), nb), [&](int bi) {
    const Block& blk = blocks[static_cast<size_t>(bi)];
    const auto row0 = static_cast<Eigen::Index>(blk.begin);
    const auto cnt = static_cast<Eigen::Index>(blk.count);
    const bool covers_all =
        blk.component >= 0 &&
        static_cast<Eigen::Index>(im.components[static_cast<size_t>(blk.component)]->nv) == im.num_vertices;
    if (!covers_all) D.middleRows(row0, cnt).setConstant(kInf);
    for (Eigen::Index r = 0; r < cnt; ++r) D(row0 + r, sources[blk.begin + static_cast<size_t>(r)]) = 0.0;
    if (blk.component < 0) return;
    const HeatComponent& comp = *im.components[static_cast<size_t>(blk.component)];
    std::vector<int> local(blk.count);
    for (size_t r = 0; r < blk.count; ++r) local[r] = im.local_index[static_cast<size_t>(sources[blk.begin + r])];
    im.solve_block(comp, local.data(), static_cast<int>(blk.count), [&](int r, int j, double v) {
      D(row0 + r, comp.global_vertex[static_cast<size_t>(j)]) = v;
    });
  });
  return D;
}

}  // namespace spectral_corr
