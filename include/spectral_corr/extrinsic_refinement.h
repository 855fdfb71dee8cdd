#pragma once
/// \file extrinsic_refinement.h
/// \brief A dense map refined in space: the source is deformed as rigidly as possible towards
/// the images the map gives it, and each image then walks on the target to the vertex nearest
/// the deformed source vertex's position and normal (non-rigid ICP with an as-rigid-as-possible energy, Sorkine
/// and Alexa 2007; Amberg et al. 2007).
///
/// Why it helps after ZoomOut: the spectral stages choose each image by a smooth embedding, so
/// an image is often a vertex or two away from where the source vertex's neighbours put it, and
/// on thin parts sometimes on the wrong side. A deformation that keeps the source's edges and
/// follows the images only on average puts every vertex where its neighbours agree it should be,
/// and the normal keeps its image on the side that faces the same way. Each image moves by a
/// walk on the target's surface, so parts that touch in space cannot trade images. Measured offline on 21
/// FAUST and 7 TOSCA 5k pairs (our final maps as seeds, the prototype of this header): mean
/// direct error 0.0159 -> 0.0143 and 0.0157 -> 0.0140, every TOSCA pair and 20 of 21 FAUST
/// pairs better (bench/results/extrinsic_2026-12-21.md). What it does not remove is a smooth
/// slide along a limb: a rigid-as-possible deformation follows a slide of a few rings along a
/// procedural tube almost for free (mean error 0.051 -> 0.049).
///
/// Both shapes are scaled to unit area, so the weights do not depend on the mesh units. The
/// refinement cannot repair a map that is wrong (a flipped map stays flipped): it is a polish.

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/laplace_basis.h>
#include <spectral_corr/types.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <string>
#include <vector>

namespace spectral_corr {

/// Options of extrinsic_refinement.
struct ExtrinsicRefinementOptions {
  /// Deformation-and-matching rounds (0 = off). Ten rounds reach a fixed point on the 28
  /// measured pairs; twenty change the mean error by less than 1 %.
  int iterations = 10;
  /// Alternations of the as-rigid-as-possible local step (best rotation per vertex) and global
  /// step (one sparse solve) in each round.
  int rigidity_steps = 3;
  /// Weight of the pull towards the map's images relative to the rigidity, per vertex of average
  /// area, growing geometrically from the first round's to the last's: a stiff start keeps the
  /// deformation from following the map's errors, a softer end lets it fit the target closely.
  /// (0.03 -> 1 and 0.1 -> 0.1 were worse; 0.3 -> 3 was equal on FAUST, worse on TOSCA.)
  double initial_data_weight = 0.1, final_data_weight = 1.0;
  /// Weight of the unit normals beside the positions (unit-area lengths) in the nearest-vertex
  /// walk: keeps an image on the side of a thin part that faces the same way. 0.02-0.05 gave
  /// 10 % lower errors than 0; 0.1 was worse.
  double normal_weight = 0.02;
  /// Cotangent weights below this are raised to it: remeshed shapes have many obtuse triangles,
  /// whose negative weights make the rigidity energy indefinite (on TOSCA 5k the plain weights
  /// doubled the error).
  double min_edge_weight = 1e-3;
};

/// Result of extrinsic_refinement.
struct ExtrinsicRefinementResult {
  VertexMap map;  ///< the refined map, or the seed when rejected
  /// The criterion, for the seed and for the refined map: the as-rigid-as-possible energy of the
  /// source deformed towards the map's images, plus the final data weight times their distance
  /// (both after the same rigidity steps from the same start, the images themselves).
  double energy = 0, seed_energy = 0;
  bool rejected = false;  ///< the refined map's energy was above the seed's: the seed is kept
  int changed = 0;        ///< source vertices whose image changed
};

namespace detail {

/// \brief The rotation R that maximizes trace(R^T A): the rotation of A's polar decomposition,
/// with the axis of the smallest singular value turned when det A < 0 (the local step of
/// as-rigid-as-possible deformation).
///
/// From the two leading eigenvectors v1, v2 of A^T A (Eigen's closed-form 3 by 3 solver) and
/// u_i = A v_i / |A v_i|: R = u1 v1^T + u2 v2^T + (u1 x u2)(v1 x v2)^T, a rotation by construction.
/// Why not a JacobiSVD: one per vertex and step was half of this stage's time. This is about 3
/// times cheaper (0.6 against 2 microseconds) and agrees with the SVD to 1e-5 or better
/// (closer where the singular values are apart). Of the pipeline's maps of the 209 shared 5k
/// pairs, 200 stayed the same and 9 changed in 2-5 of 5000 images (the same scores).
/// When the second singular value is below 1e-4 of the first (an edge fan that lies on a line
/// after the deformation, or on a point), the rotation is not well defined: the SVD decides.
inline Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& A) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(A.transpose() * A);
  const Eigen::Vector3d& lambda = eigen.eigenvalues();  // increasing
  if (lambda(2) > 0 && lambda(1) > 1e-8 * lambda(2)) {
    const Eigen::Vector3d v1 = eigen.eigenvectors().col(2), v2 = eigen.eigenvectors().col(1);
    // |A v1|^2 = lambda(2) > 0; u2 is made orthogonal to u1 against rounding
    const Eigen::Vector3d u1 = (A * v1).normalized();
    Eigen::Vector3d u2 = A * v2;
    u2 -= u1.dot(u2) * u1;
    if (u2.norm() > 1e-4 * std::sqrt(lambda(2))) {
      u2.normalize();
      return u1 * v1.transpose() + u2 * v2.transpose() + u1.cross(u2) * v1.cross(v2).transpose();
    }
  }
  // A^T = U S V^T, R = V U^T. The SVD of A^T, not of A: where A's rank is below 2 the rotation
  // is not unique, and this one is the choice the stage made before (same maps). Square: no QR
  // preconditioning needed.
  Eigen::JacobiSVD<Eigen::Matrix3d, Eigen::NoQRPreconditioner> svd(A.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d U = svd.matrixU();
  if ((svd.matrixV() * U.transpose()).determinant() < 0) U.col(2) *= -1;  // a reflection: turn the smallest axis
  return svd.matrixV() * U.transpose();
}

/// The deformation side of extrinsic_refinement: the source's rows, their clamped cotangent
/// edge weights, masses and unit-area positions, and the local/global steps.
struct RigidDeformation {
  std::vector<int> vertices;                  // mesh vertex of each row
  std::vector<int> start, neighbour;          // CSR of the rows' edges
  std::vector<double> weight;                 // clamped cotangent weight of each CSR entry
  Eigen::SparseMatrix<double> laplacian;      // D - W of the clamped weights
  Eigen::VectorXd mass;                       // per row, scaled so that the mean is 1
  Eigen::MatrixXd rest;                       // #rows by 3, unit-area positions
  std::vector<int> row_of;                    // mesh vertex -> row, or -1
  std::vector<Eigen::Vector3d> weighted_rest_edge;  // w_ij (x_i - x_j) of each CSR entry

  RigidDeformation(const Mesh& mesh, const Eigen::VectorXi& mask, double min_weight) {
    const CotanLaplacian lap = cotan_laplacian(mesh, mask);
    vertices = lap.vertices;
    const int n = static_cast<int>(vertices.size());
    row_of.assign(mesh.num_vertices(), -1);
    for (int r = 0; r < n; ++r) row_of[vertices[r]] = r;
    const double area = lap.mass.sum() * lap.length_unit * lap.length_unit;
    const double scale = 1.0 / std::sqrt(area);
    rest.resize(n, 3);
    for (int r = 0; r < n; ++r) rest.row(r) = mesh.V.row(vertices[r]) * scale;
    mass = lap.mass * (n / lap.mass.sum());
    start.assign(n + 1, 0);
    std::vector<Eigen::Triplet<double>> entries;
    for (int r = 0; r < n; ++r) {
      double diagonal = 0;
      for (Eigen::SparseMatrix<double>::InnerIterator it(lap.stiffness, r); it; ++it) {
        if (it.row() == r) continue;
        const double w = std::max(-it.value(), min_weight);
        neighbour.push_back(static_cast<int>(it.row()));
        weight.push_back(w);
        entries.emplace_back(static_cast<int>(it.row()), r, -w);
        diagonal += w;
      }
      entries.emplace_back(r, r, diagonal);
      start[r + 1] = static_cast<int>(neighbour.size());
    }
    laplacian.resize(n, n);
    laplacian.setFromTriplets(entries.begin(), entries.end());
    weighted_rest_edge.resize(neighbour.size());
    for (int r = 0; r < n; ++r)
      for (int e = start[r]; e < start[r + 1]; ++e)
        weighted_rest_edge[e] = weight[e] * (rest.row(r) - rest.row(neighbour[e])).transpose();
  }

  int rows() const { return static_cast<int>(vertices.size()); }

  /// The best rotation of each row's edge fan from rest to \p deformed (the local step).
  std::vector<Eigen::Matrix3d> rotations(const Eigen::MatrixXd& deformed, int threads) const {
    std::vector<Eigen::Matrix3d> R(rows());
    parallel_for(rows(), threads, [&](int begin, int end) {
      for (int r = begin; r < end; ++r) {
        Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
        const Eigen::Vector3d here = deformed.row(r).transpose();
        for (int e = start[r]; e < start[r + 1]; ++e)
          S.noalias() += weighted_rest_edge[e] * (here - deformed.row(neighbour[e]).transpose()).transpose();
        R[r] = nearest_rotation(S.transpose());
      }
    });
    return R;
  }

  /// The global step's right-hand side without the data term: sum_j w_ij (R_i + R_j)/2 (x_i - x_j).
  Eigen::MatrixXd rotated_edges(const std::vector<Eigen::Matrix3d>& R, int threads) const {
    Eigen::MatrixXd b(rows(), 3);
    parallel_for(rows(), threads, [&](int begin, int end) {
      for (int r = begin; r < end; ++r) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (int e = start[r]; e < start[r + 1]; ++e)
          sum.noalias() += 0.5 * (R[r] + R[neighbour[e]]) * weighted_rest_edge[e];
        b.row(r) = sum.transpose();
      }
    });
    return b;
  }

  /// sum_ij w_ij |(x'_i - x'_j) - R_i (x_i - x_j)|^2 over both directions of every edge.
  double rigidity_energy(const Eigen::MatrixXd& deformed, const std::vector<Eigen::Matrix3d>& R) const {
    double energy = 0;
    for (int r = 0; r < rows(); ++r)
      for (int e = start[r]; e < start[r + 1]; ++e) {
        const Eigen::Vector3d edge = (deformed.row(r) - deformed.row(neighbour[e])).transpose();
        energy += weight[e] * (edge - R[r] * weighted_rest_edge[e] / weight[e]).squaredNorm();
      }
    return energy;
  }

  /// Unit vertex normals of the rows deformed to \p deformed (faces with all corners in rows).
  Eigen::MatrixXd normals(const Mesh& mesh, const Eigen::MatrixXd& deformed) const {
    Eigen::MatrixXd N = Eigen::MatrixXd::Zero(rows(), 3);
    for (Eigen::Index f = 0; f < mesh.num_faces(); ++f) {
      const int a = row_of[mesh.F(f, 0)], b = row_of[mesh.F(f, 1)], c = row_of[mesh.F(f, 2)];
      if (a < 0 || b < 0 || c < 0) continue;
      const Eigen::RowVector3d ab = deformed.row(b) - deformed.row(a), ac = deformed.row(c) - deformed.row(a);
      const Eigen::RowVector3d n = ab.cross(ac);
      N.row(a) += n;
      N.row(b) += n;
      N.row(c) += n;
    }
    for (int r = 0; r < rows(); ++r) {
      const double len = N.row(r).norm();
      if (len > 0) N.row(r) /= len;
    }
    return N;
  }
};

}  // namespace detail

/// \brief Refines a dense map by deforming the source as rigidly as possible towards its images
/// and moving each image, by a walk on the target's edges, to the target vertex nearest the
/// deformed vertex (position and normal), in rounds (see the file comment).
/// \param src, dst     the meshes the map is between (V #V by 3, F #F by 3)
/// \param src_mask     #V(src), nonzero for the source vertices to refine (a union of connected
///                     components, each with at least one vertex that has an image: a component
///                     without one would leave the deformation free to float; others keep their
///                     images). The pipeline passes the largest component.
/// \param dst_mask     #V(dst), nonzero for the target vertices that may be images
/// \param seed         #V(src) target vertex per source vertex, -1 = none (kept as it is)
/// \return the refined map, or the seed when its own criterion is lower (result.rejected)
/// \throw InvalidInputError for sizes that do not match, an image out of range, an empty mask
inline ExtrinsicRefinementResult extrinsic_refinement(const Mesh& src, const Eigen::VectorXi& src_mask,
                                                      const Mesh& dst, const Eigen::VectorXi& dst_mask,
                                                      const VertexMap& seed,
                                                      const ExtrinsicRefinementOptions& o = {}, int threads = 1) {
  const std::string where = "extrinsic_refinement: ";
  if (seed.size() != src.num_vertices())
    throw InvalidInputError(where + "the map has " + std::to_string(seed.size()) + " entries for a source of " +
                            std::to_string(src.num_vertices()) + " vertices");
  if (src_mask.size() != src.num_vertices() || dst_mask.size() != dst.num_vertices())
    throw InvalidInputError(where + "a vertex mask does not have one entry per vertex");
  for (Eigen::Index v = 0; v < seed.size(); ++v)
    if (seed(v) < -1 || seed(v) >= dst.num_vertices())
      throw InvalidInputError(where + "source vertex " + std::to_string(v) + " maps to " + std::to_string(seed(v)) +
                              ", outside the target's " + std::to_string(dst.num_vertices()) + " vertices");
  if (!(o.initial_data_weight > 0) || !(o.final_data_weight > 0) || !(o.normal_weight >= 0) ||
      !(o.min_edge_weight > 0) || o.rigidity_steps < 1)
    throw InvalidInputError(where + "the data weights and the minimum edge weight must be positive, the normal "
                            "weight not negative, and rigidity_steps at least 1");
  ExtrinsicRefinementResult out;
  out.map = seed;
  if (o.iterations <= 0) return out;

  const detail::RigidDeformation source(src, src_mask, o.min_edge_weight);
  const int n = source.rows();
  // the target's candidate vertices, unit-area positions and normals side by side
  const detail::RigidDeformation target(dst, dst_mask, o.min_edge_weight);
  const Eigen::MatrixXd target_normals = target.normals(dst, target.rest);
  // the target's normals are turned around if its faces wind the other way from the source's
  // (decided in the first round)
  double normal_sign = 1.0;
  // the seed's images: target rows (a source row whose image is not a candidate has no data)
  auto rows_of_map = [&](const VertexMap& map) {
    Eigen::VectorXi images(n);
    for (int r = 0; r < n; ++r) {
      const int image = map(source.vertices[r]);
      images(r) = image < 0 ? -1 : target.row_of[image];
    }
    return images;
  };
  const Eigen::VectorXi seed_rows = rows_of_map(seed);
  Eigen::VectorXd has_data(n);
  for (int r = 0; r < n; ++r) has_data(r) = seed_rows(r) >= 0 ? 1.0 : 0.0;
  if (has_data.sum() == 0) return out;

  auto image_positions = [&](const Eigen::VectorXi& images) {
    Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(n, 3);
    for (int r = 0; r < n; ++r)
      if (images(r) >= 0) Y.row(r) = target.rest.row(images(r));
    return Y;
  };
  // every system has the Laplacian's pattern (its diagonal is stored): one ordering serves all
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  solver.analyzePattern(source.laplacian);
  auto factor = [&](double data_weight) {
    Eigen::SparseMatrix<double> A = source.laplacian;
    for (int r = 0; r < n; ++r) A.coeffRef(r, r) += data_weight * source.mass(r) * has_data(r);
    solver.factorize(A);
    if (solver.info() != Eigen::Success) throw SolverError(where + "the deformation system could not be factored");
  };
  // `steps` local/global alternations towards \p images from \p deformed, with the factored
  // weight; returns the energy
  auto deform = [&](double data_weight, const Eigen::MatrixXd& images, Eigen::MatrixXd& deformed, int steps) {
    Eigen::MatrixXd pull = images;
    for (int r = 0; r < n; ++r) pull.row(r) *= data_weight * source.mass(r) * has_data(r);
    for (int s = 0; s < steps; ++s) {
      const std::vector<Eigen::Matrix3d> R = source.rotations(deformed, threads);
      deformed = solver.solve(source.rotated_edges(R, threads) + pull);
      if (solver.info() != Eigen::Success) throw SolverError(where + "a deformation solve failed");
    }
    const std::vector<Eigen::Matrix3d> R = source.rotations(deformed, threads);
    double energy = source.rigidity_energy(deformed, R);
    for (int r = 0; r < n; ++r)
      if (has_data(r) > 0) energy += data_weight * source.mass(r) * (deformed.row(r) - images.row(r)).squaredNorm();
    return energy;
  };

  Eigen::VectorXi images = seed_rows;
  Eigen::MatrixXd deformed = image_positions(images);
  for (int it = 0; it < o.iterations; ++it) {
    const double t = o.iterations > 1 ? double(it) / (o.iterations - 1) : 1.0;
    const double data_weight = o.initial_data_weight * std::pow(o.final_data_weight / o.initial_data_weight, t);
    factor(data_weight);
    deform(data_weight, image_positions(images), deformed, o.rigidity_steps);
    const Eigen::MatrixXd normals = source.normals(src, deformed);
    if (it == 0) {
      // the two meshes' windings agree when the deformed normals mostly agree with their
      // images' normals (a mesh given with inward normals would otherwise be matched to the
      // far side of every thin part)
      double agreement = 0;
      for (int r = 0; r < n; ++r)
        if (has_data(r) > 0) agreement += source.mass(r) * normals.row(r).dot(target_normals.row(images(r)));
      if (agreement < 0) normal_sign = -1.0;
    }
    // Each image walks downhill on the target's edge graph to the vertex nearest (position and
    // normal) the deformed source vertex. A walk, not a global search: two parts that touch in
    // space (a hand at a thigh) are far apart on the surface, and a global search let whole
    // regions jump across (victoria0 -> victoria21: 1.2 % -> 8 % of points beyond 0.25).
    parallel_for(n, threads, [&](int begin, int end) {
      for (int r = begin; r < end; ++r) {
        if (!(has_data(r) > 0)) continue;
        const Eigen::RowVector3d p = deformed.row(r), q = o.normal_weight * normals.row(r);
        auto distance = [&](int t) {
          return (target.rest.row(t) - p).squaredNorm() +
                 (normal_sign * o.normal_weight * target_normals.row(t) - q).squaredNorm();
        };
        int here = images(r);
        double best = distance(here);
        for (bool moved = true; moved;) {  // steepest descent; strictly downhill, so it ends
          moved = false;
          const int from = here;
          for (int e = target.start[from]; e < target.start[from + 1]; ++e) {
            const int t = target.neighbour[e];
            const double d = distance(t);
            if (d < best) {
              best = d;
              here = t;
              moved = true;
            }
          }
        }
        images(r) = here;
      }
    });
  }
  // the criterion of a map: the source deformed from the map's own images at the final weight
  factor(o.final_data_weight);
  auto criterion = [&](const Eigen::VectorXi& map_rows) {
    const Eigen::MatrixXd Y = image_positions(map_rows);
    Eigen::MatrixXd from_images = Y;
    return deform(o.final_data_weight, Y, from_images, o.rigidity_steps);
  };
  out.seed_energy = criterion(seed_rows);
  out.energy = criterion(images);
  if (!(out.energy <= out.seed_energy)) {
    out.rejected = true;
    return out;
  }
  for (int r = 0; r < n; ++r)
    if (has_data(r) > 0) {
      const int v = source.vertices[r];
      const int image = target.vertices[images(r)];
      if (image != out.map(v)) ++out.changed;
      out.map(v) = image;
    }
  return out;
}

}  // namespace spectral_corr
