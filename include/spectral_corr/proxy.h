#pragma once
/// \file proxy.h
/// \brief Matching large meshes through coarse proxies: decimate each large mesh
/// (decimate_to_proxy: OpenMesh's quadric decimater, halfedge collapses, so every proxy vertex is
/// a vertex of the mesh at its own position), match the proxies, then lift the proxies' map to
/// every vertex of the meshes (lift_map).
///
/// Why: every stage of the pipeline costs at least linear time in #V, and the eigenbases and the
/// geodesic rows much more; a 52k-vertex TOSCA pair took 88 s at full resolution. The method
/// needs a few thousand vertices to resolve the shape; the rest is interpolation, which the lift
/// does in linear time with local work only (no global search, no #V by #V matrix).
///
/// The lift of a source vertex x: x's closest point on the source proxy lies in a proxy triangle
/// (barycentric weights w); the map sends the triangle's corners to target proxy vertices q_i;
/// when these are neighbours on the target proxy (the map is continuous there) x goes to the
/// target vertex nearest to sum_i w_i q_i among the vertices the dominant corner's image and its
/// proxy neighbours own, else to the one nearest to the dominant corner's image. Lifting a map
/// of proxies that were not decimated is the identity.

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/types.h>

#include <Eigen/Core>
#include <algorithm>
#include <functional>
#include <limits>
#include <queue>
#include <utility>
#include <vector>

namespace spectral_corr {

/// When and how coarsely a mesh is matched through a proxy.
struct ProxyOptions {
  /// Meshes with more vertices than this are matched through a proxy (0 = never).
  int max_vertices = 12000;
  /// Vertex count of the proxy (the shared TOSCA and FAUST sets the defaults are tuned on have ~5000).
  int vertices = 5000;
};

/// \brief How the vertices of a mesh lie on its proxy. Empty (no proxy vertices) when the mesh
/// is matched itself.
struct ProxyLift {
  Eigen::VectorXi original;        ///< #P: the mesh vertex each proxy vertex is
  Eigen::MatrixXd full_positions;  ///< #V by 3: the mesh's vertex positions
  /// #V: the proxy vertex nearest along the mesh's edges (-1: a component no proxy vertex reached)
  Eigen::VectorXi owner;
  Eigen::MatrixXi corners;  ///< #V by 3: the proxy triangle of the vertex's closest point (around its owner)
  Eigen::MatrixXd weights;  ///< #V by 3: that point's barycentric coordinates (0 for every corner: no owner)

  bool empty() const { return original.size() == 0; }
};

/// A proxy mesh with the lift of the mesh it was made from.
struct ProxyMesh {
  Mesh mesh;       ///< V #P by 3 (a subset of the mesh's vertices), F its triangles
  ProxyLift lift;  ///< how the mesh's vertices lie on it
};

/// \brief \p mesh decimated to about \p vertices vertices by quadric-error halfedge collapses
/// that never flip a face normal nor leave a sliver face (OpenMesh ModQuadric + ModNormalFlipping
/// + ModAspectRatio at 1e5), with its lift.
/// The decimater may stop above the count (every further collapse would flip a face).
/// \pre \p mesh passes validate_mesh
/// \throw InvalidInputError when \p vertices < 4 or OpenMesh cannot take a face of \p mesh
///        (a non-manifold configuration)
ProxyMesh decimate_to_proxy(const Mesh& mesh, int vertices);

namespace detail {

/// Compressed adjacency lists: the neighbours of item i are items[start[i] .. start[i+1]).
struct Adjacency {
  std::vector<int> start, items;
  template <class Visit>
  void for_each(int i, Visit&& visit) const {
    for (int k = start[i]; k < start[i + 1]; ++k) visit(items[k]);
  }
};

/// Vertex-vertex adjacency of the triangles \p F over \p n vertices (each edge listed once per side).
inline Adjacency vertex_neighbours(const Eigen::MatrixXi& F, Eigen::Index n) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(static_cast<size_t>(F.rows()) * 6);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = F(f, c), b = F(f, (c + 1) % 3);
      edges.emplace_back(a, b);
      edges.emplace_back(b, a);
    }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  Adjacency adj;
  adj.start.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& e : edges) ++adj.start[e.first + 1];
  for (Eigen::Index i = 0; i < n; ++i) adj.start[i + 1] += adj.start[i];
  adj.items.reserve(edges.size());
  for (const auto& e : edges) adj.items.push_back(e.second);
  return adj;
}

/// The triangles around each of \p n vertices.
inline Adjacency vertex_faces(const Eigen::MatrixXi& F, Eigen::Index n) {
  Adjacency adj;
  adj.start.assign(static_cast<size_t>(n) + 1, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) ++adj.start[F(f, c) + 1];
  for (Eigen::Index i = 0; i < n; ++i) adj.start[i + 1] += adj.start[i];
  adj.items.resize(static_cast<size_t>(adj.start.back()));
  std::vector<int> fill(adj.start.begin(), adj.start.end() - 1);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) adj.items[fill[F(f, c)]++] = static_cast<int>(f);
  return adj;
}

/// \brief Barycentric coordinates of the point of triangle (a, b, c) closest to \p p
/// (Ericson, Real-Time Collision Detection, 5.1.5); squared distance in \p dist2.
inline Eigen::Vector3d closest_point_barycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                                 const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                                 double& dist2) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  Eigen::Vector3d w;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  if (d1 <= 0 && d2 <= 0) {
    w << 1, 0, 0;
  } else if (d3 >= 0 && d4 <= d3) {
    w << 0, 1, 0;
  } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    w << 1 - v, v, 0;
  } else if (d6 >= 0 && d5 <= d6) {
    w << 0, 0, 1;
  } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    w << 1 - t, 0, t;
  } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    w << 0, 1 - t, t;
  } else {
    const double denom = va + vb + vc;
    if (!(denom > 0)) {  // degenerate triangle: its nearest corner
      const double da = ap.squaredNorm(), db = bp.squaredNorm(), dc = cp.squaredNorm();
      w << (da <= db && da <= dc), (db < da && db <= dc), (dc < da && dc < db);
    } else {
      const double v = vb / denom, t = vc / denom;
      w << 1 - v - t, v, t;
    }
  }
  dist2 = (p - (w(0) * a + w(1) * b + w(2) * c)).squaredNorm();
  return w;
}

}  // namespace detail

/// \brief The lift of \p full onto \p proxy, whose vertex i is vertex original(i) of \p full:
/// each vertex's owner (multi-source Dijkstra from the proxy vertices over the edges of \p full,
/// so an owner never lies across a gap between two limbs) and its closest point on the proxy
/// triangles around the owner.
inline ProxyLift proxy_lift(const Mesh& full, const Mesh& proxy, const Eigen::VectorXi& original) {
  const Eigen::Index nv = full.V.rows(), np = proxy.V.rows();
  if (original.size() != np) throw InvalidInputError("proxy_lift: one original vertex per proxy vertex needed");
  ProxyLift lift;
  lift.original = original;
  lift.full_positions = full.V;
  lift.owner = Eigen::VectorXi::Constant(nv, -1);
  lift.corners = Eigen::MatrixXi::Zero(nv, 3);
  lift.weights = Eigen::MatrixXd::Zero(nv, 3);

  const detail::Adjacency edges = detail::vertex_neighbours(full.F, nv);
  std::vector<double> dist(static_cast<size_t>(nv), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (Eigen::Index p = 0; p < np; ++p) {
    const int v = original(p);
    if (v < 0 || v >= nv) throw InvalidInputError("proxy_lift: original vertex out of range");
    dist[v] = 0;
    lift.owner(v) = static_cast<int>(p);
    queue.emplace(0.0, v);
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    edges.for_each(v, [&](int w) {
      const double dw = d + (full.V.row(v) - full.V.row(w)).norm();
      if (dw < dist[w]) {
        dist[w] = dw;
        lift.owner(w) = lift.owner(v);
        queue.emplace(dw, w);
      }
    });
  }

  const detail::Adjacency faces = detail::vertex_faces(proxy.F, np);
  for (Eigen::Index v = 0; v < nv; ++v) {
    const int p = lift.owner(v);
    if (p < 0) continue;
    double best = std::numeric_limits<double>::infinity();
    lift.corners.row(v).setConstant(p);  // an isolated proxy vertex: the vertex sits on it
    lift.weights(v, 0) = 1;
    const Eigen::Vector3d x = full.V.row(v).transpose();
    faces.for_each(p, [&](int f) {
      double d2 = 0;
      const Eigen::Vector3d w = detail::closest_point_barycentric(
          x, proxy.V.row(proxy.F(f, 0)).transpose(), proxy.V.row(proxy.F(f, 1)).transpose(),
          proxy.V.row(proxy.F(f, 2)).transpose(), d2);
      if (d2 < best) {
        best = d2;
        lift.corners.row(v) = proxy.F.row(f);
        lift.weights.row(v) = w.transpose();
      }
    });
  }
  return lift;
}

/// \brief The map of two proxies lifted to the meshes they were made from (see the file
/// comment). Either side may be empty (a mesh matched itself).
/// \param proxy_map  #P(src proxy): target proxy vertex of each source proxy vertex (-1 unmatched)
/// \return #V(src): target mesh vertex of each source mesh vertex (-1: its proxy corners are unmatched)
inline VertexMap lift_map(const VertexMap& proxy_map, const Mesh& src_proxy, const ProxyLift& src,
                          const Mesh& dst_proxy, const ProxyLift& dst, int threads = 1) {
  if (proxy_map.size() != src_proxy.V.rows())
    throw InvalidInputError("lift_map: the map has " + std::to_string(proxy_map.size()) + " entries, the source proxy " +
                            std::to_string(src_proxy.V.rows()) + " vertices");
  const Eigen::Index n_src = src.empty() ? src_proxy.V.rows() : src.owner.size();
  const Eigen::Index n_dst_proxy = dst_proxy.V.rows();
  const Eigen::MatrixXd& dst_positions = dst.empty() ? dst_proxy.V : dst.full_positions;
  const detail::Adjacency ring = detail::vertex_neighbours(dst_proxy.F, n_dst_proxy);
  // the target mesh vertices each target proxy vertex owns (itself when not decimated)
  detail::Adjacency owned;
  if (dst.empty()) {
    owned.start.resize(static_cast<size_t>(n_dst_proxy) + 1);
    for (Eigen::Index i = 0; i <= n_dst_proxy; ++i) owned.start[i] = static_cast<int>(i);
    owned.items.resize(static_cast<size_t>(n_dst_proxy));
    for (Eigen::Index i = 0; i < n_dst_proxy; ++i) owned.items[i] = static_cast<int>(i);
  } else {
    owned.start.assign(static_cast<size_t>(n_dst_proxy) + 1, 0);
    for (Eigen::Index v = 0; v < dst.owner.size(); ++v)
      if (dst.owner(v) >= 0) ++owned.start[dst.owner(v) + 1];
    for (Eigen::Index i = 0; i < n_dst_proxy; ++i) owned.start[i + 1] += owned.start[i];
    owned.items.resize(static_cast<size_t>(owned.start.back()));
    std::vector<int> fill(owned.start.begin(), owned.start.end() - 1);
    for (Eigen::Index v = 0; v < dst.owner.size(); ++v)
      if (dst.owner(v) >= 0) owned.items[fill[dst.owner(v)]++] = static_cast<int>(v);
  }
  auto image = [&](int p) {
    const int q = proxy_map(p);
    return q >= 0 && q < n_dst_proxy ? q : -1;
  };

  VertexMap out = VertexMap::Constant(n_src, -1);
  auto lift_one = [&](Eigen::Index x) -> int {
    int corner[3] = {static_cast<int>(x), -1, -1};
    double weight[3] = {1, 0, 0};
    if (!src.empty()) {
      if (src.owner(x) < 0) return -1;
      for (int c = 0; c < 3; ++c) {
        corner[c] = src.corners(x, c);
        weight[c] = src.weights(x, c);
      }
    }
    int q[3], dominant = -1;
    for (int c = 0; c < 3; ++c) {
      q[c] = weight[c] > 0 ? image(corner[c]) : -1;
      if (q[c] >= 0 && (dominant < 0 || weight[c] > weight[dominant])) dominant = c;
    }
    if (dominant < 0) {  // every corner with weight is unmatched: the owner's image, if any
      if (src.empty() || image(src.owner(x)) < 0) return -1;
      q[0] = image(src.owner(x));
      weight[0] = 1;
      q[1] = q[2] = -1;
      dominant = 0;
    }
    const int qd = q[dominant];
    // blend the images only where the map is continuous: every image is qd or next to it
    bool continuous = true;
    for (int c = 0; c < 3; ++c) {
      if (q[c] < 0 || q[c] == qd) continue;
      bool adjacent = false;
      ring.for_each(qd, [&](int w) { adjacent = adjacent || w == q[c]; });
      continuous = continuous && adjacent;
    }
    Eigen::Vector3d goal = Eigen::Vector3d::Zero();
    if (continuous) {
      double total = 0;
      for (int c = 0; c < 3; ++c)
        if (q[c] >= 0) {
          goal += weight[c] * dst_proxy.V.row(q[c]).transpose();
          total += weight[c];
        }
      goal /= total;
    } else {
      goal = dst_proxy.V.row(qd).transpose();
    }
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    auto consider_owned = [&](int p) {
      owned.for_each(p, [&](int y) {
        const double d2 = (dst_positions.row(y).transpose() - goal).squaredNorm();
        if (d2 < best_d2 || (d2 == best_d2 && y < best)) {
          best_d2 = d2;
          best = y;
        }
      });
    };
    consider_owned(qd);
    ring.for_each(qd, consider_owned);
    return best >= 0 ? best : (dst.empty() ? qd : dst.original(qd));  // qd owns itself: defensive
  };
  parallel_for(n_src, threads, [&](Eigen::Index begin, Eigen::Index end) {
    for (Eigen::Index x = begin; x < end; ++x) out(x) = lift_one(x);
  });
  return out;
}

}  // namespace spectral_corr
