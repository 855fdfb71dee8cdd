#pragma once
/// \file procedural_meshes.h
/// \brief Small meshes generated in code: for tests, the bundled default pair, and examples.

#include <spectral_corr/types.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace spectral_corr {
namespace procedural {

/// \brief Unit icosphere: an icosahedron subdivided \p subdivisions times, projected to radius 1.
/// #V = 10·4^s + 2 (12, 42, 162, 642, 2562, ...). Winding is outward.
inline Mesh icosphere(int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> verts = {
      {-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
      {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> faces = {
      {0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
      {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& v : verts) v.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      verts.push_back((verts[a] + verts[b]).normalized());
      const int id = static_cast<int>(verts.size()) - 1;
      midpoint.emplace(key, id);
      return id;
    };
    std::vector<Eigen::Vector3i> next;
    next.reserve(faces.size() * 4);
    for (const auto& f : faces) {
      const int a = mid(f[0], f[1]), b = mid(f[1], f[2]), c = mid(f[2], f[0]);
      next.push_back({f[0], a, c});
      next.push_back({f[1], b, a});
      next.push_back({f[2], c, b});
      next.push_back({a, b, c});
    }
    faces.swap(next);
  }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = verts[i].transpose();
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = faces[i].transpose();
  return m;
}

/// \brief One 1-to-4 midpoint subdivision of \p mesh (new vertices at the edge midpoints, not
/// projected): the same surface with three collinear vertices along every old edge.
inline Mesh midpoint_subdivided(const Mesh& mesh) {
  std::vector<Eigen::RowVector3d> verts;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) verts.push_back(mesh.V.row(v));
  std::map<std::pair<int, int>, int> midpoint;
  auto mid = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    verts.push_back(0.5 * (verts[static_cast<size_t>(a)] + verts[static_cast<size_t>(b)]));
    const int id = static_cast<int>(verts.size()) - 1;
    midpoint.emplace(key, id);
    return id;
  };
  Mesh m;
  m.F.resize(4 * mesh.F.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int p = mesh.F(f, 0), q = mesh.F(f, 1), r = mesh.F(f, 2);
    const int a = mid(p, q), b = mid(q, r), c = mid(r, p);
    m.F.row(4 * f) << p, a, c;
    m.F.row(4 * f + 1) << q, b, a;
    m.F.row(4 * f + 2) << r, c, b;
    m.F.row(4 * f + 3) << a, b, c;
  }
  m.V.resize(static_cast<Eigen::Index>(verts.size()), 3);
  for (size_t i = 0; i < verts.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = verts[i];
  return m;
}

/// \brief Flat rectangular grid in the z = 0 plane: nx by ny vertices over [0, width] x [0, height].
/// Vertex (i, j) has index j·nx + i. Each cell is split into two triangles.
inline Mesh grid(int nx, int ny, double width = 1.0, double height = 1.0) {
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(nx) * ny, 3);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      m.V.row(j * nx + i) << width * i / (nx - 1), height * j / (ny - 1), 0.0;
  m.F.resize(2 * static_cast<Eigen::Index>(nx - 1) * (ny - 1), 3);
  Eigen::Index f = 0;
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

/// \brief Closed tube along x from 0 to \p length with a pole vertex capping each end.
///
/// The radius varies along the tube (thicker at x = 0), the cross-section is an ellipse, and
/// three bumps at different positions and angles leave the shape with no intrinsic symmetry.
/// \param rings     number of cross-section rings (>= 3)
/// \param segments  vertices per ring (>= 3)
/// Vertex order: ring-major (ring r, segment k at 1 + r·segments + k), pole 0 at x = 0, last pole at x = length.
inline Mesh tube(int rings, int segments, double length = 4.0) {
  const int nv = rings * segments + 2;
  Mesh m;
  m.V.resize(nv, 3);
  const double pi = 3.14159265358979323846;
  auto radius = [&](double u) {  // u in [0,1] along the tube; a capsule-like profile
    const double base = 0.45 - 0.2 * u;
    const double cap = std::sqrt(std::max(0.0, 1.0 - std::pow(2.0 * u - 1.0, 16.0)));
    return base * cap;
  };
  m.V.row(0) << -0.02 * length, 0, 0;
  for (int r = 0; r < rings; ++r) {
    const double u = (r + 0.5) / rings;
    const double rad = radius(u);
    for (int k = 0; k < segments; ++k) {
      const double phi = 2 * pi * k / segments;
      // elliptic cross-section (1.0 by 0.7) plus three bumps at different places and angles:
      // they break the tube's rotational and mirror symmetries (a unique ground truth)
      double bump = 0.0;
      const double bumps[3][3] = {{0.22, pi / 2, 0.9}, {0.52, 0.0, 0.7}, {0.80, 4 * pi / 3, 0.8}};  // u, phi, height
      for (const auto& b : bumps) {
        double dphi = std::remainder(phi - b[1], 2 * pi);
        bump += b[2] * std::exp(-std::pow(dphi / 0.6, 2)) * std::exp(-std::pow((u - b[0]) / 0.06, 2));
      }
      m.V.row(1 + r * segments + k) << u * length, (1.0 + bump) * rad * std::cos(phi),
          0.7 * (1.0 + bump) * rad * std::sin(phi);
    }
  }
  m.V.row(nv - 1) << 1.02 * length, 0, 0;
  std::vector<Eigen::Vector3i> faces;
  for (int k = 0; k < segments; ++k) {
    const int k1 = (k + 1) % segments;
    faces.push_back({0, 1 + k1, 1 + k});
    for (int r = 0; r + 1 < rings; ++r) {
      const int a = 1 + r * segments + k, b = 1 + r * segments + k1;
      const int c = a + segments, d = b + segments;
      faces.push_back({a, b, d});
      faces.push_back({a, d, c});
    }
    const int last = 1 + (rings - 1) * segments;
    faces.push_back({nv - 1, last + k, last + k1});
  }
  m.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = faces[i].transpose();
  return m;
}

/// \brief Near-isometric articulation: bend the part of the mesh beyond x = \p joint_x by
/// \p angle radians about the z axis, blending over a joint of half-width \p joint_width
/// (a "bend deformer": arc length along the x axis is preserved, off-axis points stretch
/// by (R - y)/R only inside the joint). Connectivity and vertex order are unchanged.
inline Mesh bend(const Mesh& mesh, double joint_x, double joint_width, double angle) {
  Mesh out = mesh;
  const double x0 = joint_x - joint_width, x1 = joint_x + joint_width;
  const double arc = x1 - x0;
  if (std::abs(angle) < 1e-12 || arc <= 0) return out;
  const double R = arc / angle;  // bend radius of the axis inside the joint
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) {
    const double x = mesh.V(i, 0), y = mesh.V(i, 1);
    if (x <= x0) continue;
    const double s = std::min(x, x1) - x0;  // arc length consumed inside the joint
    const double theta = s / R;
    // point on the bent axis plus the offset y along the rotated normal
    double px = x0 + (R - y) * std::sin(theta);
    double py = R - (R - y) * std::cos(theta);
    if (x > x1) {  // rigid continuation beyond the joint
      const double rest = x - x1;
      px += rest * std::cos(theta);
      py += rest * std::sin(theta);
    }
    out.V(i, 0) = px;
    out.V(i, 1) = py;
  }
  return out;
}

/// \brief The bundled default pair's shape: a tube with two joints, bent by the given angles.
inline Mesh articulated_tube(int rings, int segments, double angle1, double angle2) {
  const double length = 4.0;
  Mesh m = tube(rings, segments, length);
  // bend the far joint first so the near joint carries the far segment along with it
  m = bend(m, 0.68 * length, 0.08 * length, angle2);
  // a second joint bends about the z axis too, applied in the frame of the first segment
  m = bend(m, 0.36 * length, 0.08 * length, angle1);
  return m;
}

/// Rotate every vertex (used by the generators below).
inline Mesh rigidly_moved_impl(const Mesh& mesh, const Eigen::Matrix3d& R) {
  Mesh out = mesh;
  out.V = mesh.V * R.transpose();
  return out;
}

/// A lobe of lobed_sphere(): the radius grows by `length` · exp(-(angle / width)^2) at an angle
/// (radians) from `direction`.
struct Lobe {
  Eigen::Vector3d direction;  ///< unit vector
  double length, width;
};

/// \brief The unit icosphere(subdivisions) with lobes: vertex x moves to r(x) · x with
/// r = 1 + the sum of the lobes' bumps. Vertex order = icosphere(subdivisions).
inline Mesh lobed_sphere(int subdivisions, const std::vector<Lobe>& lobes) {
  Mesh m = icosphere(subdivisions);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) {
    const Eigen::Vector3d x = m.V.row(i).transpose();
    double r = 1.0;
    for (const Lobe& lobe : lobes) {
      const double angle = std::acos(std::max(-1.0, std::min(1.0, x.dot(lobe.direction))));
      r += lobe.length * std::exp(-std::pow(angle / lobe.width, 2));
    }
    m.V.row(i) = (r * x).transpose();
  }
  return m;
}

/// \brief A sphere with four limb-like lobes of different lengths in asymmetric directions:
/// no intrinsic symmetry, so the ground truth of a self-match is unique.
/// #V = 10·4^s + 2 (2562 for s = 4). Vertex order = procedural::icosphere(s).
inline Mesh lobed_blob(int subdivisions) {
  return lobed_sphere(subdivisions, {{Eigen::Vector3d(1, 0.1, 0).normalized(), 1.6, 0.45},
                                     {Eigen::Vector3d(-0.3, 1, 0.2).normalized(), 1.1, 0.5},
                                     {Eigen::Vector3d(-0.5, -0.6, 0.7).normalized(), 0.8, 0.55},
                                     {Eigen::Vector3d(0.2, -0.3, -1).normalized(), 1.3, 0.4}});
}

/// \brief lobed_blob with its two longest lobes bent at a joint by the given angles (radians), a
/// near-isometric change of pose (the tests' articulated shape; nearly symmetric lobes, so a
/// harder case than creature()).
inline Mesh articulated_blob(int subdivisions, double angle1, double angle2) {
  Mesh m = lobed_blob(subdivisions);
  const Eigen::Vector3d lobe_dirs[2] = {Eigen::Vector3d(1, 0.1, 0).normalized(), Eigen::Vector3d(0.2, -0.3, -1).normalized()};
  const double angles[2] = {angle1, angle2};
  for (int l = 0; l < 2; ++l) {
    // frame whose x axis is the lobe: bend() works along x
    const Eigen::Matrix3d R = Eigen::Quaterniond::FromTwoVectors(lobe_dirs[l], Eigen::Vector3d::UnitX()).toRotationMatrix();
    Mesh local = rigidly_moved_impl(m, R);
    local = bend(local, 1.55, 0.25, angles[l]);
    m = rigidly_moved_impl(local, R.transpose());
  }
  return m;
}

/// The lobes of creature(): a head, a long tail and four legs of unequal lengths, none mirrored
/// by another, so the shape has no intrinsic symmetry.
inline std::vector<Lobe> creature_lobes() {
  using V3 = Eigen::Vector3d;
  return {{V3(1, 0, 0.3).normalized(), 0.9, 0.5},      // head
          {V3(-1, 0.1, 0.2).normalized(), 1.8, 0.25},  // tail
          {V3(0.5, 0.6, -1).normalized(), 1.4, 0.3},   // legs
          {V3(0.5, -0.6, -1).normalized(), 1.1, 0.3},
          {V3(-0.5, 0.6, -1).normalized(), 1.3, 0.3},
          {V3(-0.5, -0.7, -1).normalized(), 0.8, 0.35}};
}

/// \brief The bundled default pair's shape: an asymmetric four-legged creature (creature_lobes on
/// icosphere(subdivisions)) whose tail and two front legs are bent at a joint by the given angles
/// (radians): a near-isometric change of pose. Vertex order = icosphere(subdivisions).
inline Mesh creature(int subdivisions, double tail_angle, double leg1_angle, double leg2_angle) {
  const std::vector<Lobe> lobes = creature_lobes();
  Mesh m = lobed_sphere(subdivisions, lobes);
  const double angles[3] = {tail_angle, leg1_angle, leg2_angle};
  for (int l = 0; l < 3; ++l) {
    const Lobe& lobe = lobes[l + 1];
    // frame whose x axis is the lobe: bend() works along x; the joint halfway along the lobe
    const Eigen::Matrix3d R = Eigen::Quaterniond::FromTwoVectors(lobe.direction, Eigen::Vector3d::UnitX()).toRotationMatrix();
    Mesh local = rigidly_moved_impl(m, R);
    local = bend(local, 1.0 + 0.5 * lobe.length, 0.25, angles[l]);
    m = rigidly_moved_impl(local, R.transpose());
  }
  return m;
}

/// \brief Apply a rigid motion x -> R x + t to every vertex.
inline Mesh rigidly_moved(const Mesh& mesh, const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Mesh out = mesh;
  out.V = (mesh.V * R.transpose()).rowwise() + t.transpose();
  return out;
}

/// \brief Renumber vertices: new vertex i is old vertex perm(i). Faces are rewritten to match.
/// \param perm  #V permutation of 0..#V-1
inline Mesh permuted(const Mesh& mesh, const Eigen::VectorXi& perm) {
  Mesh out;
  out.V.resize(mesh.V.rows(), 3);
  Eigen::VectorXi inverse(perm.size());
  for (Eigen::Index i = 0; i < perm.size(); ++i) {
    out.V.row(i) = mesh.V.row(perm(i));
    inverse(perm(i)) = static_cast<int>(i);
  }
  out.F.resize(mesh.F.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) out.F(f, c) = inverse(mesh.F(f, c));
  return out;
}

}  // namespace procedural
}  // namespace spectral_corr
