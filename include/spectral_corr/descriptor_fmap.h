#pragma once
/// \file descriptor_fmap.h
/// \brief An orientation-aware functional map from local descriptors alone (no seed map):
/// descriptor preservation, Laplacian commutativity, descriptor commutativity and the
/// orientation-preserving term of Ren, Poulenard, Wonka, Ovsjanikov (2018, "Continuous and
/// orientation-preserving correspondences via functional maps"), solved as one linear
/// least-squares problem in the k^2 entries of the map.
///
/// Geodesic distances (and so the spectral assignment) cannot tell a human from its mirror
/// image, nor, once arms and legs are symmetric, from its half-turn about the vertical axis. The
/// orientation term can tell the mirror: for descriptors f, the operator g -> <n x grad f, grad g>
/// (the area form df ^ dg) commutes with an orientation-preserving map and anticommutes with a
/// reversing one. The descriptors (wave_kernel_signature.h) see the rest: front and back differ
/// locally. The result is an independent candidate map, which map_choice.h weighs against the
/// pipeline's.
///
/// Convention (as zoomout.h): C is k by k and pulls target functions back to the source, i.e.
/// for a map T, Φt[T] ≈ Φs C; the point map sends v to the w with Φt[w] C^T nearest Φs[v].

#include <spectral_corr/exceptions.h>
#include <spectral_corr/knn.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/types.h>
#include <spectral_corr/wave_kernel_signature.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <limits>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of descriptor_functional_map. The weights are pyFM's (w_descr, w_lap, w_dcomm,
/// w_orient); each applies to its term divided by the term's typical size (functional_map_energy).
struct DescriptorMapOptions {
  int size = 30;                   ///< k: basis size of the functional map (clamped to both bases)
  WaveKernelOptions descriptors;   ///< the local descriptors (from the full bases given)
  double descriptor_weight = 1.0;  ///< ||C A_t - A_s||^2 (descriptor coefficients)
  double laplacian_weight = 0.1;   ///< sum_ij C_ij^2 (lambda_s(i) - lambda_t(j))^2
  double commutativity_weight = 1.0;  ///< sum over descriptors of ||C D_t - D_s C||^2 (multiplication operators)
  /// sum over descriptors of ||C O_t - O_s C||^2 (orientation operators); 0 = off
  double orientation_weight = 1.0;
  bool reverse_orientation = false;  ///< look for an orientation-reversing map instead (C O_t ≈ -O_s C)
};

/// Result of descriptor_functional_map.
struct DescriptorMapResult {
  Eigen::MatrixXd functional_map;  ///< k by k C: target coefficients to source coefficients
  VertexMap map;                   ///< #V(src mesh) point map it induces (-1 outside the source basis)
  double energy = 0;               ///< the minimized energy (all terms, weighted)
  double orientation_energy = 0;   ///< its orientation term, before weighting
  double solve_residual = 0;       ///< |H x - b| / |b| of the normal equations
};

/// \brief The orientation operators of descriptors in a basis: for each column f of \p
/// descriptors, the k by k matrix Φ^T M O_f Φ, with O_f g = <n x grad f, grad g> per vertex
/// (the face values lumped to the corners, divided by the vertex mass, as pyFM's
/// get_orientation_op).
///
/// On a linear triangle with consistent winding the integral of <n x grad f, grad g> is
/// sum over corners c of g_c (f_{c-1} - f_{c+1}) / 2 (corners in winding order), so the operator
/// in the basis needs no geometry beyond the winding: it is scale-invariant, and a mirror image
/// (reversed winding) flips its sign.
/// \param mesh         F #F by 3 consistently oriented (read_mesh orients); V unused
/// \param basis        #n by >= k eigenfunctions over basis.vertices
/// \param descriptors  #n by #D functions on the basis rows
/// \param k            basis size
/// \return #D operators, each k by k
inline std::vector<Eigen::MatrixXd> orientation_operators(const Mesh& mesh, const LaplaceBasis& basis,
                                                          const Eigen::MatrixXd& descriptors, int k) {
  const Eigen::Index n = basis.functions.rows(), nd = descriptors.cols();
  std::vector<int> row(mesh.num_vertices(), -1);
  for (size_t r = 0; r < basis.vertices.size(); ++r) row[basis.vertices[r]] = static_cast<int>(r);
  // Y^T = (Wraw Φ)^T for all descriptors stacked (k * #D by #n), where face (a, b, c) adds to
  // column r of each corner a third of its integral sum_c g_c (f_{c-1} - f_{c+1}) / 2.
  const Eigen::MatrixXd PhiT = basis.functions.leftCols(k).transpose();  // k by #n
  const Eigen::MatrixXd descT = descriptors.transpose();                // #D by #n
  Eigen::MatrixXd YT = Eigen::MatrixXd::Zero(k * nd, n);
  Eigen::Matrix<double, Eigen::Dynamic, 3> corners(k, 3);
  Eigen::Matrix<double, 3, Eigen::Dynamic> coefficients(3, nd);
  Eigen::MatrixXd G(k, nd);
  for (Eigen::Index f = 0; f < mesh.num_faces(); ++f) {
    const int r[3] = {row[mesh.F(f, 0)], row[mesh.F(f, 1)], row[mesh.F(f, 2)]};
    if (r[0] < 0 || r[1] < 0 || r[2] < 0) continue;
    for (int c = 0; c < 3; ++c) {
      corners.col(c) = PhiT.col(r[c]);
      coefficients.row(c) = (descT.col(r[(c + 2) % 3]) - descT.col(r[(c + 1) % 3])).transpose() / 6.0;
    }
    G.noalias() = corners * coefficients;  // column d: the face's g for descriptor d
    const Eigen::Map<const Eigen::VectorXd> g(G.data(), k * nd);
    for (int c = 0; c < 3; ++c) YT.col(r[c]) += g;
  }
  const Eigen::MatrixXd all = YT * PhiT.transpose();  // k * #D by k: block d is (Φ^T Y_d)^T
  std::vector<Eigen::MatrixXd> out(nd);
  for (Eigen::Index d = 0; d < nd; ++d) out[d] = all.middleRows(d * k, k).transpose();
  return out;
}

/// \brief Multiplication operators of descriptors in a basis: Φ^T M diag(f) Φ for each column f.
/// \param basis        #n by >= k eigenfunctions
/// \param descriptors  #n by #D
/// \return #D operators, each k by k (symmetric)
inline std::vector<Eigen::MatrixXd> multiplication_operators(const LaplaceBasis& basis,
                                                             const Eigen::MatrixXd& descriptors, int k) {
  const Eigen::Index nd = descriptors.cols();
  const Eigen::MatrixXd Phi = basis.functions.leftCols(k);
  Eigen::MatrixXd Z(Phi.rows(), k * nd);
  for (Eigen::Index d = 0; d < nd; ++d)
    Z.middleCols(d * k, k) = (basis.mass.array() * descriptors.col(d).array()).matrix().asDiagonal() * Phi;
  const Eigen::MatrixXd all = Phi.transpose() * Z;
  std::vector<Eigen::MatrixXd> out(nd);
  for (Eigen::Index d = 0; d < nd; ++d) out[d] = all.middleCols(d * k, k);
  return out;
}

namespace detail {
/// Adds w * (K^T K) to H for K = X^T ⊗ I - I ⊗ Y, i.e. the normal matrix of ||C X - Y C||^2 in
/// vec(C) (column-major, index i + k j); every matrix k by k, H k^2 by k^2.
inline void add_commutator_normal(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, double w, Eigen::MatrixXd& H) {
  const Eigen::Index k = X.rows();
  const Eigen::MatrixXd XXt = X * X.transpose(), YtY = Y.transpose() * Y, Yt = Y.transpose();
  for (Eigen::Index j = 0; j < k; ++j)
    for (Eigen::Index jj = 0; jj < k; ++jj) {
      auto block = H.block(j * k, jj * k, k, k);
      block -= w * (X(j, jj) * Y + X(jj, j) * Yt);
      block.diagonal().array() += w * XXt(j, jj);
      if (j == jj) block += w * YtY;
    }
}
/// ||C X - Y C||^2 summed over pairs.
inline double commutator_energy(const Eigen::MatrixXd& C, const std::vector<Eigen::MatrixXd>& X,
                                const std::vector<Eigen::MatrixXd>& Y, double sign) {
  double e = 0;
  for (size_t d = 0; d < X.size(); ++d) e += (C * X[d] - sign * Y[d] * C).squaredNorm();
  return e;
}
}  // namespace detail

/// \brief The point map of a functional map: v goes to the target row w with Φt[w] C^T nearest Φs[v].
/// \param C  k by k (target coefficients to source coefficients)
/// \return \p num_src_vertices target vertices (mesh ids); -1 for vertices outside the source basis
inline VertexMap point_map_from_functional_map(const LaplaceBasis& src, const LaplaceBasis& dst,
                                               const Eigen::MatrixXd& C, Eigen::Index num_src_vertices,
                                               int threads = 1) {
  const Eigen::Index k = C.rows();
  // Up to 10k target vertices the exact linear scan (one GEMM per block of queries): at k = 30 on
  // 5k-vertex TOSCA and FAUST pairs it took 0.08 s against the exact kd-tree's 0.18-0.25 s, with
  // the same map. Its cost grows with #Vs * #Vt, the tree's about with #V log #V: at 52k
  // vertices the scan made the flip-free step 1.6x slower (TOSCA michael0 -> michael1).
  KnnIndexOptions search;
  if (dst.functions.rows() > 10000) search.max_tree_dimension = static_cast<int>(k);
  const KnnIndex index(dst.functions.leftCols(k) * C.transpose(), search);
  const Eigen::VectorXi nearest = index.query(src.functions.leftCols(k), 1, threads).indices.col(0);
  VertexMap map = VertexMap::Constant(num_src_vertices, -1);
  for (Eigen::Index r = 0; r < nearest.size(); ++r) map(src.vertices[r]) = dst.vertices[nearest(r)];
  return map;
}

/// The energy of descriptor_functional_map, its terms precomputed for one pair of shapes in a
/// basis of size k: evaluate it at any C (map_choice.h judges candidate maps by it) or minimize it.
struct FunctionalMapEnergy {
  int k = 0;                       ///< basis size
  Eigen::MatrixXd As, At;          ///< k by #D descriptor coefficients on the source, the target
  Eigen::MatrixXd laplacian;       ///< k by k (λs_i - λt_j)^2, normalized to sum 1
  std::vector<Eigen::MatrixXd> Ds, Dt;  ///< #D multiplication operators, each k by k
  std::vector<Eigen::MatrixXd> Os, Ot;  ///< #D orientation operators, each k by k
  /// The terms' weights: the options' weights over the terms' typical sizes (functional_map_energy)
  double descriptor_weight = 1, laplacian_weight = 0, commutativity_weight = 0, orientation_weight = 0;
  double orientation_sign = 1;     ///< +1 preserving, -1 reversing

  /// The four terms at \p C (k by k), unweighted.
  struct Terms {
    double descriptors = 0, laplacian = 0, commutativity = 0, orientation = 0;
  };
  Terms terms(const Eigen::MatrixXd& C) const {
    Terms t;
    t.descriptors = (C * At - As).squaredNorm();
    t.laplacian = (C.array().square() * laplacian.array()).sum();
    t.commutativity = detail::commutator_energy(C, Dt, Ds, 1.0);
    t.orientation = detail::commutator_energy(C, Ot, Os, orientation_sign);
    return t;
  }
  /// The weighted sum of the terms at \p C.
  double operator()(const Eigen::MatrixXd& C) const {
    const Terms t = terms(C);
    return descriptor_weight * t.descriptors + laplacian_weight * t.laplacian + commutativity_weight * t.commutativity +
           orientation_weight * t.orientation;
  }
};

/// \brief Precompute the energy's terms for given descriptors: their coefficients,
/// multiplication and orientation operators in the first k eigenfunctions.
/// \param src_mesh, dst_mesh    the meshes the bases were computed on (faces for the orientation term)
/// \param src_basis, dst_basis  bases with at least 2 eigenfunctions
/// \param src_descriptors, dst_descriptors  #n by #D functions on each basis's rows, column d of
///        one corresponding to column d of the other (options.descriptors is not used)
/// \throw InvalidInputError (too small a basis, descriptors that do not fit the bases)
inline FunctionalMapEnergy functional_map_energy(const Mesh& src_mesh, const LaplaceBasis& src_basis,
                                                 const Eigen::MatrixXd& src_descriptors, const Mesh& dst_mesh,
                                                 const LaplaceBasis& dst_basis,
                                                 const Eigen::MatrixXd& dst_descriptors,
                                                 const DescriptorMapOptions& options = {}) {
  FunctionalMapEnergy e;
  e.k = static_cast<int>(
      std::min<Eigen::Index>(options.size, std::min(src_basis.functions.cols(), dst_basis.functions.cols())));
  if (e.k < 2) throw InvalidInputError("functional_map_energy: basis size " + std::to_string(e.k) + " < 2");
  if (src_descriptors.rows() != src_basis.functions.rows() || dst_descriptors.rows() != dst_basis.functions.rows() ||
      src_descriptors.cols() != dst_descriptors.cols() || src_descriptors.cols() == 0)
    throw InvalidInputError("functional_map_energy: descriptors " + std::to_string(src_descriptors.rows()) + " by " +
                            std::to_string(src_descriptors.cols()) + " and " + std::to_string(dst_descriptors.rows()) +
                            " by " + std::to_string(dst_descriptors.cols()) + " for bases of " +
                            std::to_string(src_basis.functions.rows()) + " and " +
                            std::to_string(dst_basis.functions.rows()) + " rows");
  const int k = e.k;
  const Eigen::MatrixXd& ds = src_descriptors;
  const Eigen::MatrixXd& dt = dst_descriptors;
  e.As = src_basis.functions.leftCols(k).transpose() * src_basis.mass.asDiagonal() * ds;
  e.At = dst_basis.functions.leftCols(k).transpose() * dst_basis.mass.asDiagonal() * dt;
  e.laplacian.resize(k, k);
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) e.laplacian(i, j) = std::pow(src_basis.values(i) - dst_basis.values(j), 2);
  e.laplacian /= std::max(e.laplacian.sum(), 1e-300);
  if (options.commutativity_weight > 0) {
    e.Ds = multiplication_operators(src_basis, ds, k);
    e.Dt = multiplication_operators(dst_basis, dt, k);
  }
  e.orientation_sign = options.reverse_orientation ? -1.0 : 1.0;
  if (options.orientation_weight > 0) {
    e.Os = orientation_operators(src_mesh, src_basis, ds, k);
    e.Ot = orientation_operators(dst_mesh, dst_basis, dt, k);
  }
  // Each weight applies to its term divided by the term's typical size (pyFM 1.3's canonical
  // normalization): the terms' raw sizes grow differently with k and the number of descriptors,
  // so fixed weights on raw terms favour one term or another from pair to pair. A term's size is
  // about its mean at a random orthonormal C, for the descriptor terms divided by p_eff, the
  // effective number of independent descriptors ((tr G)^2 / |G|^2 for the Gram matrix G of the
  // coefficients without the constant): a descriptor set given twice fits the same map. Measured against the previous fixed scaling (descriptors 1, Laplacian normalized to
  // sum 1, commutativity raw, orientation as heavy as the rest at C = I), on the 20 FAUST 5k pairs
  // whose map was wrong (2026-12-18): the candidate's point map before ZoomOut 0.280 -> 0.236
  // median error, right after ZoomOut on 6 pairs instead of 3.
  const auto effective_count = [](const Eigen::MatrixXd& A) {
    const Eigen::MatrixXd G = A.bottomRows(A.rows() - 1).transpose() * A.bottomRows(A.rows() - 1);
    const double norm2 = G.squaredNorm();
    return norm2 > 0 ? G.trace() * G.trace() / norm2 : 1.0;
  };
  const double p_eff = std::max(0.5 * (effective_count(e.As) + effective_count(e.At)), 1e-12);
  const auto squared_norms = [](const std::vector<Eigen::MatrixXd>& ops) {
    double sum = 0;
    for (const Eigen::MatrixXd& op : ops) sum += op.squaredNorm();
    return sum;
  };
  const auto weight = [](double w, double size) { return size > 0 ? w / size : w; };
  e.descriptor_weight = weight(options.descriptor_weight, e.As.bottomRows(k - 1).squaredNorm() / p_eff);
  e.laplacian_weight = weight(options.laplacian_weight, 1.0 / k);  // the normalized mask sums to 1
  if (!e.Ds.empty()) {
    double traces = 0;
    for (size_t d = 0; d < e.Ds.size(); ++d) traces += e.Ds[d].trace() * e.Dt[d].trace();
    const double size = (k * squared_norms(e.Ds) + k * squared_norms(e.Dt) - 2 * traces) / (k * p_eff);
    e.commutativity_weight = weight(options.commutativity_weight, size);
  }
  if (!e.Os.empty())
    e.orientation_weight =
        weight(options.orientation_weight, (k * squared_norms(e.Os) + k * squared_norms(e.Ot)) / (k * p_eff));
  return e;
}

/// \brief functional_map_energy() with the WKS descriptors of both bases (options.descriptors).
/// \param src_basis, dst_basis  bases with at least 3 positive eigenvalues
/// \throw InvalidInputError (too small a basis)
inline FunctionalMapEnergy functional_map_energy(const Mesh& src_mesh, const LaplaceBasis& src_basis,
                                                 const Mesh& dst_mesh, const LaplaceBasis& dst_basis,
                                                 const DescriptorMapOptions& options = {}) {
  return functional_map_energy(src_mesh, src_basis, wave_kernel_signature(src_basis, options.descriptors), dst_mesh,
                               dst_basis, wave_kernel_signature(dst_basis, options.descriptors), options);
}

/// \brief The C minimizing \p energy: its normal equations in vec(C) (column-major, k^2
/// unknowns), one dense Cholesky solve.
/// \param[out] residual  optional |H x - b| / |b| of the normal equations
/// \return k by k C
/// \throw SolverError when the normal matrix is not positive definite
inline Eigen::MatrixXd minimize_functional_map_energy(const FunctionalMapEnergy& energy, double* residual = nullptr) {
  const int k = energy.k, N = k * k;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(N, N);
  // descriptor preservation ||C A_t - A_s||^2: (A_t A_t^T ⊗ I) vec C = vec(A_s A_t^T)
  const Eigen::MatrixXd AAt = energy.At * energy.At.transpose(), rhs = energy.As * energy.At.transpose();
  for (int j = 0; j < k; ++j)
    for (int jj = 0; jj < k; ++jj) H.block(j * k, jj * k, k, k).diagonal().array() += energy.descriptor_weight * AAt(j, jj);
  const Eigen::VectorXd b = energy.descriptor_weight * Eigen::Map<const Eigen::VectorXd>(rhs.data(), N);
  H.diagonal() += energy.laplacian_weight * Eigen::Map<const Eigen::VectorXd>(energy.laplacian.data(), N);
  for (size_t d = 0; d < energy.Ds.size(); ++d)
    detail::add_commutator_normal(energy.Dt[d], energy.Ds[d], energy.commutativity_weight, H);
  for (size_t d = 0; d < energy.Os.size(); ++d)
    detail::add_commutator_normal(energy.Ot[d], energy.orientation_sign * energy.Os[d], energy.orientation_weight, H);
  // A ridge of 1e-9 times the mean diagonal: negligible on a well-posed pair, but a shape with
  // repeated eigenvalues (a near-sphere of 162 vertices: some (λs_i - λt_j) vanish and the
  // descriptors span fewer than k directions) has a singular H without it.
  H.diagonal().array() += 1e-9 * H.diagonal().mean() + std::numeric_limits<double>::min();
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success)
    throw SolverError("minimize_functional_map_energy: the " + std::to_string(N) + " by " + std::to_string(N) +
                      " normal matrix is not positive definite");
  const Eigen::VectorXd x = llt.solve(b);
  if (residual) *residual = (H * x - b).norm() / std::max(b.norm(), 1e-300);
  return Eigen::Map<const Eigen::MatrixXd>(x.data(), k, k);
}

/// \brief A functional map fitted to the two shapes' descriptors (no seed map), and its point map.
///
/// Minimizes, over k by k C, w_d ||C A_t - A_s||^2 + w_l sum_ij C_ij^2 (λs_i - λt_j)^2 / S
/// + w_c sum_f ||C D_t(f) - D_s(f) C||^2 + w_o sum_f ||C O_t(f) ∓ O_s(f) C||^2, where A are the
/// descriptors' coefficients (Φ^T M desc), D and O the multiplication and orientation operators
/// of descriptor f (functional_map_energy). Every term is quadratic in C: one dense k^2 by k^2
/// normal system (minimize_functional_map_energy).
/// \param threads  worker threads of the nearest-neighbour queries (0 = all cores); the result does not depend on it
/// \throw InvalidInputError (too small a basis), SolverError (the normal matrix is not positive definite)
inline DescriptorMapResult descriptor_functional_map(const Mesh& src_mesh, const LaplaceBasis& src_basis,
                                                     const Mesh& dst_mesh, const LaplaceBasis& dst_basis,
                                                     const DescriptorMapOptions& options = {}, int threads = 1) {
  const FunctionalMapEnergy energy = functional_map_energy(src_mesh, src_basis, dst_mesh, dst_basis, options);
  DescriptorMapResult out;
  out.functional_map = minimize_functional_map_energy(energy, &out.solve_residual);
  out.energy = energy(out.functional_map);
  out.orientation_energy = energy.terms(out.functional_map).orientation;
  out.map = point_map_from_functional_map(src_basis, dst_basis, out.functional_map, src_mesh.num_vertices(), threads);
  return out;
}

}  // namespace spectral_corr
