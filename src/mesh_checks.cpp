/// \file mesh_checks.cpp
/// \brief Mesh validation and small topology utilities: plain Eigen and the standard library only.

#include <spectral_corr/core/union_find.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/mesh_checks.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <queue>
#include <sstream>
#include <vector>

namespace spectral_corr {
namespace {

std::string prefix(const std::string& where) { return where.empty() ? std::string("mesh: ") : where + ": "; }

Eigen::Vector3d corner(const Mesh& mesh, Eigen::Index f, int c) {
  return mesh.V.row(mesh.F(f, c)).transpose();
}

/// Twice the area vector of face f (cross product of two edges).
Eigen::Vector3d area_vector(const Mesh& mesh, Eigen::Index f) {
  const Eigen::Vector3d a = corner(mesh, f, 0), b = corner(mesh, f, 1), c = corner(mesh, f, 2);
  return (b - a).cross(c - a);
}

/// |v|, also when the squares of v's components underflow (a mesh scaled by 1e-85): the plain
/// norm where it is non-zero (bit-identical results for ordinary meshes), else the scaled one.
template <class Vec>
double robust_norm(const Vec& v) {
  const double n = v.norm();
  return n > 0.0 || v.isZero(0.0) ? n : v.stableNorm();
}

/// The (at most two) faces incident to an undirected edge.
struct EdgeFaces {
  Eigen::Index face[2] = {-1, -1};
  int count = 0;
};

/// The faces incident to each undirected edge, grouped by the edge's lower vertex (compressed
/// rows: a few entries per vertex, sorted). Why not a hash map of edges: validate_mesh runs up to
/// four times per mesh on the way into the pipeline, and at 52k vertices the hash map made it
/// ~85 ms; sorted small groups are several times faster.
class EdgeFaceTable {
 public:
  /// Throws when an edge has more than two faces, naming the first face (in face order) that is
  /// an edge's third. Assumes indices are valid (checked by the caller).
  EdgeFaceTable(const Mesh& mesh, const std::string& where) {
    const Eigen::Index nf = mesh.F.rows();
    start_.assign(static_cast<size_t>(mesh.V.rows()) + 1, 0);
    for (Eigen::Index f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) ++start_[static_cast<size_t>(std::min(mesh.F(f, c), mesh.F(f, (c + 1) % 3))) + 1];
    for (size_t v = 1; v < start_.size(); ++v) start_[v] += start_[v - 1];
    entries_.resize(static_cast<size_t>(3 * nf));
    std::vector<int> cursor(start_.begin(), start_.end() - 1);
    for (Eigen::Index f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) {
        const int a = mesh.F(f, c), b = mesh.F(f, (c + 1) % 3);
        entries_[static_cast<size_t>(cursor[std::min(a, b)]++)] = {std::max(a, b), static_cast<int>(f)};
      }
    // by upper vertex, then face: an edge's faces in face order
    for (size_t v = 0; v + 1 < start_.size(); ++v)
      std::sort(entries_.begin() + start_[v], entries_.begin() + start_[v + 1]);
    throw_on_non_manifold_edge(mesh, where);
  }

  /// The faces of edge (a, b) in face order; count 0 when it is no edge.
  EdgeFaces at(int a, int b) const {
    const int lo = std::min(a, b), hi = std::max(a, b);
    EdgeFaces out;
    for (int k = start_[static_cast<size_t>(lo)]; k < start_[static_cast<size_t>(lo) + 1]; ++k) {
      const auto& [upper, face] = entries_[static_cast<size_t>(k)];
      if (upper < hi) continue;
      if (upper > hi || out.count == 2) break;
      out.face[out.count++] = face;
    }
    return out;
  }

 private:
  void throw_on_non_manifold_edge(const Mesh& mesh, const std::string& where) const {
    // the first (face, corner) where a third face meets an edge, as a scan in face order finds it
    Eigen::Index first_face = -1;
    int first_corner = 0, lo = 0, hi = 0;
    size_t run_begin = 0;
    for (size_t v = 0; v + 1 < start_.size(); ++v)
      for (size_t k = static_cast<size_t>(start_[v]); k < static_cast<size_t>(start_[v + 1]); ++k) {
        if (k == static_cast<size_t>(start_[v]) || entries_[k].first != entries_[k - 1].first) run_begin = k;
        if (k - run_begin != 2) continue;
        const Eigen::Index f = entries_[k].second;
        int c = 0;
        while (std::min(mesh.F(f, c), mesh.F(f, (c + 1) % 3)) != static_cast<int>(v) ||
               std::max(mesh.F(f, c), mesh.F(f, (c + 1) % 3)) != entries_[k].first)
          ++c;
        if (first_face < 0 || f < first_face || (f == first_face && c < first_corner)) {
          first_face = f;
          first_corner = c;
          lo = static_cast<int>(v);
          hi = entries_[k].first;
        }
      }
    if (first_face < 0) return;
    const EdgeFaces e = at(lo, hi);
    std::ostringstream msg;
    msg << prefix(where) << "non-manifold edge (" << lo << ", " << hi << ") is shared by more than two faces (faces "
        << e.face[0] << ", " << e.face[1] << ", " << first_face << ")";
    throw InvalidInputError(msg.str());
  }

  std::vector<int> start_;                     ///< #V + 1: vertex v's entries are [start_[v], start_[v + 1])
  std::vector<std::pair<int, int>> entries_;  ///< (upper vertex, face) of each edge side
};

/// Throws when the faces around a vertex form more than one fan (two sheets touching at a point,
/// a "bowtie"): a halfedge structure cannot represent it, and geodesics would pass through it.
void check_manifold_vertices(const Mesh& mesh, const EdgeFaceTable& edges, const std::string& where) {
  // corners (f, c) = 3 f + c; two corners at the same vertex join when their faces share an edge there
  const Eigen::Index num_faces = mesh.F.rows();
  UnionFind fans(static_cast<int>(3 * num_faces));
  for (Eigen::Index f = 0; f < num_faces; ++f)
    for (int c = 0; c < 3; ++c)
      for (int side : {1, 2}) {  // both edges at the corner (orientations may still disagree here)
        const int v = mesh.F(f, c), w = mesh.F(f, (c + side) % 3);
        const EdgeFaces e = edges.at(v, w);
        if (e.count < 2) continue;
        const Eigen::Index g = e.face[0] == f ? e.face[1] : e.face[0];
        for (int d = 0; d < 3; ++d)
          if (mesh.F(g, d) == v) fans.unite(static_cast<int>(3 * f + c), static_cast<int>(3 * g + d));
      }
  std::vector<int> fan_of(static_cast<size_t>(mesh.V.rows()), -1);
  for (Eigen::Index f = 0; f < num_faces; ++f)
    for (int c = 0; c < 3; ++c) {
      const int v = mesh.F(f, c), fan = fans.find(static_cast<int>(3 * f + c));
      if (fan_of[v] < 0) fan_of[v] = fan;
      if (fan_of[v] != fan) {
        std::ostringstream msg;
        msg << prefix(where) << "non-manifold vertex " << v
            << ": its faces form separate fans (two sheets touch at it; face " << f
            << " is not connected to the others around it through an edge)";
        throw InvalidInputError(msg.str());
      }
    }
}

void check_shape_and_indices(const Mesh& mesh, const std::string& where) {
  if (mesh.V.cols() != 3 || mesh.F.cols() != 3) {
    std::ostringstream msg;
    msg << prefix(where) << "expected V #V by 3 and F #F by 3, got V " << mesh.V.rows() << " by " << mesh.V.cols()
        << " and F " << mesh.F.rows() << " by " << mesh.F.cols();
    throw InvalidInputError(msg.str());
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int i = mesh.F(f, c);
      if (i < 0 || i >= mesh.V.rows()) {
        std::ostringstream msg;
        msg << prefix(where) << "face " << f << " has vertex index " << i << " outside [0, " << mesh.V.rows()
            << ")";
        throw InvalidInputError(msg.str());
      }
    }
}

}  // namespace

double degenerate_face_tolerance() { return 1e-12; }

bool is_degenerate_face(const Mesh& mesh, Eigen::Index f) {
  const Eigen::Vector3d a = corner(mesh, f, 0), b = corner(mesh, f, 1), c = corner(mesh, f, 2);
  // Edges divided by their largest coordinate difference first: the test is scale-invariant, and
  // squaring coordinates of 1e-85 (or 1e+160) would underflow (overflow) and call a fine face
  // degenerate (docs/robustness.md, bug 5).
  const double size = std::max({(b - a).cwiseAbs().maxCoeff(), (c - b).cwiseAbs().maxCoeff(),
                                (a - c).cwiseAbs().maxCoeff()});
  if (!(size > 0)) return true;  // coincident corners
  const Eigen::Vector3d u = (b - a) / size, v = (c - a) / size, w = (c - b) / size;
  const double longest2 = std::max({u.squaredNorm(), v.squaredNorm(), w.squaredNorm()});
  const double twice_area = u.cross(v).norm();
  // zero area up to rounding: |cross| <= tol * longest^2
  return !(twice_area > degenerate_face_tolerance() * longest2);
}

Eigen::Index count_degenerate_faces(const Mesh& mesh) {
  Eigen::Index n = 0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) n += is_degenerate_face(mesh, f) ? 1 : 0;
  return n;
}

void require_nondegenerate_faces(const Mesh& mesh, const std::string& where) {
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    if (is_degenerate_face(mesh, f)) {
      std::ostringstream msg;
      msg << prefix(where) << "face " << f << " (" << mesh.F(f, 0) << ", " << mesh.F(f, 1) << ", " << mesh.F(f, 2)
          << ") has zero area";
      throw InvalidInputError(msg.str());
    }
}

void validate_mesh(const Mesh& mesh, const std::string& where, bool allow_degenerate) {
  if (mesh.F.rows() == 0) throw InvalidInputError(prefix(where) + "mesh has no faces");
  check_shape_and_indices(mesh, where);
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    for (int k = 0; k < 3; ++k)
      if (!std::isfinite(mesh.V(v, k))) {
        std::ostringstream msg;
        msg << prefix(where) << "vertex " << v << " has non-finite coordinate " << mesh.V(v, k);
        throw InvalidInputError(msg.str());
      }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    if (a == b || b == c || a == c) {
      std::ostringstream msg;
      msg << prefix(where) << "face " << f << " repeats a vertex (" << a << ", " << b << ", " << c << ")";
      throw InvalidInputError(msg.str());
    }
  }
  const EdgeFaceTable edges(mesh, where);  // throws on a non-manifold edge
  if (!allow_degenerate) require_nondegenerate_faces(mesh, where);
  const Eigen::Index degenerate = allow_degenerate ? count_degenerate_faces(mesh) : 0;
  if (degenerate == mesh.F.rows()) {
    std::ostringstream msg;
    msg << prefix(where) << "all " << degenerate << " faces have zero area";
    throw InvalidInputError(msg.str());
  }
  check_manifold_vertices(mesh, edges, where);
}

int connected_components(const Mesh& mesh, Eigen::VectorXi& vertex_component) {
  const Eigen::Index nv = mesh.V.rows();
  UnionFind sets(static_cast<int>(nv));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = mesh.F(f, c), b = mesh.F(f, (c + 1) % 3);
      if (a < 0 || b < 0 || a >= nv || b >= nv) throw InvalidInputError("connected_components: index out of range");
      sets.unite(a, b);
    }
  // number components in order of their smallest vertex index (deterministic)
  vertex_component.resize(nv);
  std::vector<int> id(static_cast<size_t>(nv), -1);
  int count = 0;
  for (Eigen::Index v = 0; v < nv; ++v) {
    const int r = sets.find(static_cast<int>(v));
    if (id[r] < 0) id[r] = count++;
    vertex_component(v) = id[r];
  }
  return count;
}

Eigen::Index orient_faces_consistently(Mesh& mesh, const std::string& where) {
  check_shape_and_indices(mesh, where);
  const Eigen::Index nf = mesh.F.rows();
  const EdgeFaceTable edges(mesh, where);
  // flip[f]: 0 keep, 1 flip, -1 not yet visited
  std::vector<signed char> flip(static_cast<size_t>(nf), -1);
  auto has_directed_edge = [&](Eigen::Index f, int a, int b) {
    for (int c = 0; c < 3; ++c)
      if (mesh.F(f, c) == a && mesh.F(f, (c + 1) % 3) == b) return true;
    return false;
  };
  Eigen::Index flipped = 0;
  std::vector<Eigen::Index> component;
  for (Eigen::Index seed = 0; seed < nf; ++seed) {
    if (flip[seed] >= 0) continue;
    component.clear();
    flip[seed] = 0;
    std::queue<Eigen::Index> queue;
    queue.push(seed);
    while (!queue.empty()) {
      const Eigen::Index f = queue.front();
      queue.pop();
      component.push_back(f);
      for (int c = 0; c < 3; ++c) {
        const int a = mesh.F(f, c), b = mesh.F(f, (c + 1) % 3);
        const EdgeFaces ef = edges.at(a, b);
        for (int j = 0; j < ef.count; ++j) {
          const Eigen::Index g = ef.face[j];
          if (g == f) continue;
          // consistent neighbours traverse the shared edge in opposite directions
          const signed char want = has_directed_edge(g, a, b) ? static_cast<signed char>(1 - flip[f]) : flip[f];
          if (flip[g] < 0) {
            flip[g] = want;
            queue.push(g);
          } else if (flip[g] != want) {
            std::ostringstream msg;
            msg << prefix(where) << "non-orientable surface: faces " << f << " and " << g
                << " cannot be oriented consistently across edge (" << std::min(a, b) << ", " << std::max(a, b)
                << ")";
            throw InvalidInputError(msg.str());
          }
        }
      }
    }
    // outward: signed volume of the component (about its centroid) with the chosen orientation
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    Eigen::AlignedBox3d box;
    for (const Eigen::Index f : component)
      for (int c = 0; c < 3; ++c) {
        centroid += corner(mesh, f, c);
        box.extend(corner(mesh, f, c));
      }
    centroid /= 3.0 * static_cast<double>(component.size());
    double volume = 0.0;
    for (const Eigen::Index f : component) {
      const Eigen::Vector3d a = corner(mesh, f, 0) - centroid, b = corner(mesh, f, 1) - centroid,
                            c = corner(mesh, f, 2) - centroid;
      const double v = a.dot(b.cross(c)) / 6.0;
      volume += flip[f] ? -v : v;
    }
    const double scale = box.diagonal().norm();
    if (std::isfinite(volume) && volume < -1e-9 * scale * scale * scale)
      for (const Eigen::Index f : component) flip[f] = static_cast<signed char>(1 - flip[f]);
    for (const Eigen::Index f : component)
      if (flip[f]) {
        std::swap(mesh.F(f, 1), mesh.F(f, 2));
        ++flipped;
      }
  }
  return flipped;
}

double surface_area(const Mesh& mesh) {
  double area = 0.0;
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) area += 0.5 * robust_norm(area_vector(mesh, f));
  return area;
}

Eigen::MatrixXd vertex_normals(const Mesh& mesh) {
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(mesh.V.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const Eigen::RowVector3d n = area_vector(mesh, f).transpose();  // |n| = 2 area: area weighting
    for (int c = 0; c < 3; ++c) N.row(mesh.F(f, c)) += n;
  }
  for (Eigen::Index v = 0; v < N.rows(); ++v) {
    const double len = robust_norm(N.row(v));
    if (len > 0.0) N.row(v) /= len;
  }
  return N;
}

Eigen::VectorXd vertex_areas(const Mesh& mesh) {
  Eigen::VectorXd A = Eigen::VectorXd::Zero(mesh.V.rows());
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const double third = robust_norm(area_vector(mesh, f)) / 6.0;
    for (int c = 0; c < 3; ++c) A(mesh.F(f, c)) += third;
  }
  return A;
}

}  // namespace spectral_corr
