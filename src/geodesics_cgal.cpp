/// \file geodesics_cgal.cpp
/// \brief GeodesicSolver on CGAL: Heat_method_3 (Direct, Intrinsic_Delaunay) and
/// Surface_mesh_shortest_path (exact). The only translation unit of the library that includes CGAL.
///
/// Layout of the implementation:
///  - the mesh is split into connected components (union-find over face corners); each component
///    with faces gets its own normalized copy (centred, scaled to mean edge length 1) and its own
///    CGAL objects; a vertex used by no face is a component of its own;
///  - CGAL's solver objects keep per-query state (source set, heat vector, gradient field, ...),
///    so they are not safe for concurrent queries. Each component keeps a small pool of "engines"
///    (CGAL surface mesh + CGAL solver); a query borrows an idle engine or builds a new one, so
///    concurrent queries never share an engine. A pool holds at most as many engines as there
///    were concurrent queries on that component (one per thread of a batch).

#include <spectral_corr/core/parallel.h>
#include <spectral_corr/core/face_components.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/heat_geodesics.h>

// The heat method's default linear algebra (Eigen SimplicialLDLT) needs this. The top-level
// CMakeLists only links CGAL::Eigen3_support when that target exists (it needs
// include(CGAL_Eigen3_support)), so define it here; Eigen's include path comes with the library.
#ifndef CGAL_EIGEN3_ENABLED
#define CGAL_EIGEN3_ENABLED 1
#endif

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Heat_method_3/Surface_mesh_geodesic_distances_3.h>
#include <CGAL/Surface_mesh_shortest_path.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <sstream>
#include <string>
#include <utility>

namespace spectral_corr {

GeodesicMethod parse_geodesic_method(const std::string& name) {
  if (name == "heat") return GeodesicMethod::HeatIntrinsicDelaunay;
  if (name == "heat-direct") return GeodesicMethod::HeatDirect;
  if (name == "exact") return GeodesicMethod::Exact;
  if (name == "fast-heat") return GeodesicMethod::FastHeat;
  throw InvalidInputError("geodesic method: unknown name '" + name +
                          "' (expected heat, heat-direct, exact or fast-heat)");
}

std::string to_string(GeodesicMethod method) {
  switch (method) {
    case GeodesicMethod::HeatIntrinsicDelaunay: return "heat";
    case GeodesicMethod::HeatDirect: return "heat-direct";
    case GeodesicMethod::Exact: return "exact";
    case GeodesicMethod::FastHeat: return "fast-heat";
  }
  return "unknown";
}

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using VertexIndex = SurfaceMesh::Vertex_index;
using DistanceMap = SurfaceMesh::Property_map<VertexIndex, double>;

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Above this many vertices in a component, a heat row that underflows is an error, not an exact
/// re-solve (CGAL's exact method needs memory far beyond the machine there; bug 6).
constexpr size_t kMaxExactFallbackVertices = 100000;

/// One connected component with faces, in local indices and normalized coordinates.
struct Component {
  std::vector<int> global_vertex;        ///< local vertex -> mesh vertex
  std::vector<Eigen::Index> global_face;  ///< local face -> mesh face (for messages)
  Eigen::MatrixXd V;                     ///< #Vc by 3, centred and scaled to mean edge length 1
  Eigen::MatrixXi F;                     ///< #Fc by 3, local indices
  double scale = 1.0;                    ///< mesh units per normalized unit
};

/// Build a CGAL surface mesh from a component; vertex i of the result is local vertex i.
SurfaceMesh build_surface_mesh(const Component& c) {
  SurfaceMesh sm;
  sm.reserve(static_cast<SurfaceMesh::size_type>(c.V.rows()),
             static_cast<SurfaceMesh::size_type>(3 * c.F.rows()),
             static_cast<SurfaceMesh::size_type>(c.F.rows()));
  for (Eigen::Index i = 0; i < c.V.rows(); ++i) sm.add_vertex(Point(c.V(i, 0), c.V(i, 1), c.V(i, 2)));
  for (Eigen::Index f = 0; f < c.F.rows(); ++f) {
    const auto face = sm.add_face(VertexIndex(static_cast<SurfaceMesh::size_type>(c.F(f, 0))),
                                  VertexIndex(static_cast<SurfaceMesh::size_type>(c.F(f, 1))),
                                  VertexIndex(static_cast<SurfaceMesh::size_type>(c.F(f, 2))));
    if (face == SurfaceMesh::null_face()) {
      std::ostringstream msg;
      msg << "geodesics: cannot build a halfedge mesh: face " << c.global_face[static_cast<size_t>(f)]
          << " (" << c.global_vertex[static_cast<size_t>(c.F(f, 0))] << ", "
          << c.global_vertex[static_cast<size_t>(c.F(f, 1))] << ", "
          << c.global_vertex[static_cast<size_t>(c.F(f, 2))]
          << ") makes a vertex or edge non-manifold or disagrees in orientation with a neighbour "
             "(orient faces consistently first)";
      throw InvalidInputError(msg.str());
    }
  }
  return sm;
}

/// One CGAL solver with its own mesh copy and per-query state. Not thread-safe; not movable
/// (the CGAL objects hold references to the mesh member), hence always held by unique_ptr.
class Engine {
 public:
  virtual ~Engine() = default;
  /// Distances in normalized units from local vertex \p source, written to out[0..#Vc).
  virtual void solve(int source, double* out) = 0;
};

template <class Mode>
class HeatEngine final : public Engine {
 public:
  explicit HeatEngine(const Component& c)
      : mesh_(build_surface_mesh(c)),
        dist_(mesh_.add_property_map<VertexIndex, double>("v:sc_distance", 0.0).first),
        heat_(mesh_) {}  // builds the matrices and factors (M + tL) and L here

  void solve(int source, double* out) override {
    // One source per solve: CGAL's multi-source mode does not compute min over sources correctly.
    heat_.clear_sources();
    heat_.add_source(VertexIndex(static_cast<SurfaceMesh::size_type>(source)));
    heat_.estimate_geodesic_distances(dist_);
    for (VertexIndex v : mesh_.vertices()) out[v.idx()] = dist_[v];
  }

 private:
  SurfaceMesh mesh_;
  DistanceMap dist_;
  CGAL::Heat_method_3::Surface_mesh_geodesic_distances_3<SurfaceMesh, Mode> heat_;
};

class ExactEngine final : public Engine {
 public:
  using Traits = CGAL::Surface_mesh_shortest_path_traits<Kernel, SurfaceMesh>;
  explicit ExactEngine(const Component& c) : mesh_(build_surface_mesh(c)), paths_(mesh_) {}

  void solve(int source, double* out) override {
    paths_.remove_all_source_points();
    paths_.add_source_point(VertexIndex(static_cast<SurfaceMesh::size_type>(source)));
    paths_.build_sequence_tree();
    for (VertexIndex v : mesh_.vertices()) {
      const double d = CGAL::to_double(paths_.shortest_distance_to_source_points(v).first);
      out[v.idx()] = d < 0 ? kInf : d;  // negative = unreachable (cannot happen within a component)
    }
  }

 private:
  SurfaceMesh mesh_;
  CGAL::Surface_mesh_shortest_path<Traits> paths_;
};

std::unique_ptr<Engine> make_engine(const Component& c, GeodesicMethod method) {
  switch (method) {
    case GeodesicMethod::HeatIntrinsicDelaunay:
      return std::make_unique<HeatEngine<CGAL::Heat_method_3::Intrinsic_Delaunay>>(c);
    case GeodesicMethod::HeatDirect:
      return std::make_unique<HeatEngine<CGAL::Heat_method_3::Direct>>(c);
    case GeodesicMethod::Exact:
      return std::make_unique<ExactEngine>(c);
    case GeodesicMethod::FastHeat:
      break;  // not a CGAL engine: GeodesicSolver forwards to HeatGeodesics
  }
  throw InvalidInputError("geodesics: unknown GeodesicMethod value " +
                          std::to_string(static_cast<int>(method)));
}

/// Idle engines of one component and one method; borrow/return under a mutex.
class EnginePool {
 public:
  EnginePool(const Component* c, GeodesicMethod method) : component_(c), method_(method) {}

  std::unique_ptr<Engine> borrow() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!idle_.empty()) {
        auto e = std::move(idle_.back());
        idle_.pop_back();
        return e;
      }
    }
    return make_engine(*component_, method_);  // outside the lock: may factor a matrix
  }

  void give_back(std::unique_ptr<Engine> e) {
    std::lock_guard<std::mutex> lock(mutex_);
    idle_.push_back(std::move(e));
  }

  size_t size() {
    std::lock_guard<std::mutex> lock(mutex_);
    return idle_.size();
  }

 private:
  const Component* component_;
  GeodesicMethod method_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Engine>> idle_;
};

/// Own minimal checks (CGAL's preconditions vanish in release builds); validate_mesh does more.
void check_mesh(const Mesh& mesh) {
  if (mesh.V.cols() != 3 || mesh.F.cols() != 3) {
    throw InvalidInputError("geodesics: mesh must have V #V by 3 and F #F by 3, got V " +
                            std::to_string(mesh.V.rows()) + " by " + std::to_string(mesh.V.cols()) +
                            " and F " + std::to_string(mesh.F.rows()) + " by " +
                            std::to_string(mesh.F.cols()));
  }
  if (mesh.V.rows() == 0 || mesh.F.rows() == 0)
    throw InvalidInputError("geodesics: mesh has no vertices or no faces (#V = " +
                            std::to_string(mesh.V.rows()) + ", #F = " + std::to_string(mesh.F.rows()) + ")");
  if (mesh.V.rows() > std::numeric_limits<int>::max())
    throw InvalidInputError("geodesics: too many vertices: " + std::to_string(mesh.V.rows()));
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
    if (!mesh.V.row(i).allFinite())
      throw InvalidInputError("geodesics: vertex " + std::to_string(i) + " has a non-finite coordinate");
  const Eigen::Index nv = mesh.V.rows();
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    for (int k : {a, b, c})
      if (k < 0 || k >= nv)
        throw InvalidInputError("geodesics: face " + std::to_string(f) + " has vertex index " +
                                std::to_string(k) + " outside [0, " + std::to_string(nv) + ")");
    if (a == b || b == c || a == c)
      throw InvalidInputError("geodesics: face " + std::to_string(f) + " repeats a vertex (" +
                              std::to_string(a) + ", " + std::to_string(b) + ", " + std::to_string(c) + ")");
  }
}

/// Copy the mesh's part of a component (global_vertex and global_face set) in local indices, then
/// normalize it: centre, then scale so that the mean edge length is 1. The heat method's time step,
/// mass matrix and gradients all scale with the mesh; on meshes scaled far from unit size its
/// intermediate values under/overflow. Distances are scaled back on output.
/// \throw InvalidInputError all faces degenerate; for HeatDirect, any face degenerate
void fill_component(const Mesh& mesh, const std::vector<int>& local_index, GeodesicMethod method, Component& comp) {
  const auto ncv = static_cast<Eigen::Index>(comp.global_vertex.size());
  const auto ncf = static_cast<Eigen::Index>(comp.global_face.size());
  comp.V.resize(ncv, 3);
  for (Eigen::Index i = 0; i < ncv; ++i) comp.V.row(i) = mesh.V.row(comp.global_vertex[static_cast<size_t>(i)]);
  comp.F.resize(ncf, 3);
  for (Eigen::Index f = 0; f < ncf; ++f)
    for (int k = 0; k < 3; ++k)
      comp.F(f, k) = local_index[static_cast<size_t>(mesh.F(comp.global_face[static_cast<size_t>(f)], k))];
  const Eigen::RowVector3d centre = comp.V.colwise().mean();
  comp.V.rowwise() -= centre;
  double edge_sum = 0;
  for (Eigen::Index f = 0; f < ncf; ++f) {
    const Eigen::Vector3d a = comp.V.row(comp.F(f, 0)), b = comp.V.row(comp.F(f, 1)), c = comp.V.row(comp.F(f, 2));
    edge_sum += (b - a).norm() + (c - b).norm() + (a - c).norm();
  }
  const double mean_edge = edge_sum / (3.0 * static_cast<double>(ncf));
  auto zero_area = [&] {
    return InvalidInputError("geodesics: component with face " + std::to_string(comp.global_face[0]) +
                             " has zero area (all its faces are degenerate)");
  };
  if (!(mean_edge > 0) || !std::isfinite(mean_edge)) throw zero_area();
  comp.scale = mean_edge;
  comp.V /= mean_edge;
  // areas only after the normalization: squared areas of a mesh scaled by 1e-80 underflow to 0
  double max_area2 = 0;
  for (Eigen::Index f = 0; f < ncf; ++f) {
    const Eigen::Vector3d a = comp.V.row(comp.F(f, 0)), b = comp.V.row(comp.F(f, 1)), c = comp.V.row(comp.F(f, 2));
    max_area2 = std::max(max_area2, (b - a).cross(c - a).squaredNorm());
  }
  if (!(max_area2 > 0)) throw zero_area();
  if (method == GeodesicMethod::HeatDirect) {
    // Direct mode divides by face areas: a degenerate face gives NaN everywhere.
    for (Eigen::Index f = 0; f < ncf; ++f) {
      const Eigen::Vector3d a = comp.V.row(comp.F(f, 0)), b = comp.V.row(comp.F(f, 1)), c = comp.V.row(comp.F(f, 2));
      const double l2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
      if ((b - a).cross(c - a).norm() <= 1e-12 * l2)
        throw InvalidInputError("geodesics (heat-direct): face " +
                                std::to_string(comp.global_face[static_cast<size_t>(f)]) +
                                " is degenerate (zero area); use the intrinsic Delaunay heat method");
    }
  }
}

}  // namespace

struct GeodesicSolver::Impl {
  GeodesicMethod method = GeodesicMethod::HeatIntrinsicDelaunay;
  Eigen::Index num_vertices = 0;
  /// per mesh vertex: index into components, or -1 for a vertex used by no face
  std::vector<int> component_of;
  /// per mesh vertex: local index inside its component
  std::vector<int> local_index;
  std::vector<std::unique_ptr<Component>> components;
  std::vector<std::unique_ptr<EnginePool>> pools;  ///< one per component, same order

  /// per component: exact engines, built only when a heat solve fails (see query)
  std::vector<std::unique_ptr<EnginePool>> fallback_pools;
  mutable std::atomic<long> num_fallbacks{0};
  /// GeodesicMethod::FastHeat: everything is forwarded to it (no components or pools here)
  std::unique_ptr<HeatGeodesics> own_heat;

  /// Connected components of the face graph (union-find over face corners), numbered in order of
  /// their first (smallest) referenced vertex; sets component_of, local_index, and each
  /// component's global_vertex (ascending) and global_face (ascending).
  void split_into_components(const Mesh& mesh) {
    FaceComponents split = face_components(mesh);
    component_of = std::move(split.component_of);
    local_index = std::move(split.local_index);
    for (size_t c = 0; c < split.vertices.size(); ++c) {
      components.push_back(std::make_unique<Component>());
      components.back()->global_vertex = std::move(split.vertices[c]);
      components.back()->global_face = std::move(split.faces[c]);
    }
  }

  /// One engine per component now: factorization happens in the constructor, errors surface here.
  void build_pools() {
    pools.reserve(components.size());
    for (auto& cp : components) {
      auto pool = std::make_unique<EnginePool>(cp.get(), method);
      try {
        pool->give_back(make_engine(*cp, method));
      } catch (const InvalidInputError&) {
        throw;
      } catch (const std::exception& e) {
        throw SolverError("geodesics (" + to_string(method) + "): building the solver for the component with face " +
                          std::to_string(cp->global_face[0]) + " failed: " + e.what());
      }
      pools.push_back(std::move(pool));
      fallback_pools.push_back(std::make_unique<EnginePool>(cp.get(), GeodesicMethod::Exact));  // empty
    }
  }

  /// Solve on component \p c with engines from \p pool; false when the result is not plausible.
  static bool solve_checked(EnginePool& pool, const Component& comp, int local_source, std::vector<double>& out,
                            size_t& bad) {
    auto engine = pool.borrow();
    try {
      engine->solve(local_source, out.data());
    } catch (const std::exception&) {
      // CGAL reports some numerical failures by throwing (precondition or solver errors): treat
      // them as a failed solve, so the caller retries with the exact method or raises SolverError.
      // The engine may be left in an unknown state: drop it rather than returning it to the pool.
      bad = out.size();
      return false;
    }
    pool.give_back(std::move(engine));
    // No geodesic is longer than the sum of all edge lengths (3 #Fc in normalized units). CGAL's
    // heat method turns a NaN potential into DBL_MAX (value_at_source_set), hence the upper bound.
    const double bound = 3.0 * static_cast<double>(comp.F.rows()) * (1.0 + 1e-9);
    bad = 0;
    for (double d : out)
      if (!(d >= 0.0 && d <= bound)) ++bad;  // also catches NaN
    return bad == 0;
  }

  void query(int source, double* row, Eigen::Index stride) const {
    for (Eigen::Index j = 0; j < num_vertices; ++j) row[j * stride] = kInf;
    row[static_cast<Eigen::Index>(source) * stride] = 0.0;
    const int c = component_of[static_cast<size_t>(source)];
    if (c < 0) return;  // unreferenced vertex: 0 to itself, inf elsewhere
    const Component& comp = *components[static_cast<size_t>(c)];
    const int local_source = local_index[static_cast<size_t>(source)];
    std::vector<double> local(comp.global_vertex.size());
    size_t bad = 0;
    if (!solve_checked(*pools[static_cast<size_t>(c)], comp, local_source, local, bad)) {
      std::ostringstream msg;
      msg << "geodesics (" << to_string(method) << "): " << bad << " of " << local.size()
          << " distances from source vertex " << source << " are not finite or implausibly large (component "
          << c << " of " << components.size() << ", " << comp.F.rows() << " faces)";
      if (method == GeodesicMethod::Exact) throw SolverError(msg.str());
      // The heat method fails when the heat kernel underflows to 0 far from the source (about
      // 700+ edges away: long thin shapes, very fine meshes); it then returns NaN/DBL_MAX. The
      // scale is already normalized, so recover with the exact method for this source, unless
      // the component is so fine that the exact method's memory has no practical bound (a 210k
      // vertex mesh grew past 24 GB: docs/robustness.md, bug 6): then a clear error instead.
      if (comp.global_vertex.size() > kMaxExactFallbackVertices)
        throw SolverError(msg.str() + "; the exact fallback is not attempted on a component of more than " +
                          std::to_string(kMaxExactFallbackVertices) +
                          " vertices (its memory grows without bound there): use a coarser mesh");
      ++num_fallbacks;
      size_t bad_exact = 0;
      if (!solve_checked(*fallback_pools[static_cast<size_t>(c)], comp, local_source, local, bad_exact))
        throw SolverError(msg.str() + "; the exact fallback failed as well (" + std::to_string(bad_exact) +
                          " bad values)");
    }
    for (size_t j = 0; j < local.size(); ++j)
      row[static_cast<Eigen::Index>(comp.global_vertex[j]) * stride] = local[j] * comp.scale;
    row[static_cast<Eigen::Index>(source) * stride] = 0.0;
  }
};

GeodesicSolver::GeodesicSolver(const Mesh& mesh, GeodesicMethod method) : impl_(std::make_unique<Impl>()) {
  check_mesh(mesh);
  Impl& im = *impl_;
  im.method = method;
  im.num_vertices = mesh.V.rows();
  if (method == GeodesicMethod::FastHeat) {
    im.own_heat = std::make_unique<HeatGeodesics>(mesh);
    return;
  }
  im.split_into_components(mesh);
  for (auto& cp : im.components) fill_component(mesh, im.local_index, method, *cp);
  im.build_pools();
}

GeodesicSolver::~GeodesicSolver() = default;
GeodesicSolver::GeodesicSolver(GeodesicSolver&&) noexcept = default;
GeodesicSolver& GeodesicSolver::operator=(GeodesicSolver&&) noexcept = default;

Eigen::Index GeodesicSolver::num_vertices() const { return impl_->num_vertices; }
GeodesicMethod GeodesicSolver::method() const { return impl_->method; }
long GeodesicSolver::num_exact_fallbacks() const { return impl_->num_fallbacks.load(); }
int GeodesicSolver::num_components() const {
  if (impl_->own_heat) return impl_->own_heat->num_components();
  int n = static_cast<int>(impl_->components.size());
  for (int c : impl_->component_of) n += (c < 0);
  return n;
}

Eigen::VectorXd GeodesicSolver::distances_from(int source) const {
  if (source < 0 || source >= impl_->num_vertices)
    throw InvalidInputError("geodesics: source vertex " + std::to_string(source) + " outside [0, " +
                            std::to_string(impl_->num_vertices) + ")");
  if (impl_->own_heat) return impl_->own_heat->distances_from(source);
  Eigen::VectorXd d(impl_->num_vertices);
  impl_->query(source, d.data(), 1);
  return d;
}

Eigen::MatrixXd GeodesicSolver::distances_from(const std::vector<int>& sources, int threads) const {
  if (sources.empty())
    throw InvalidInputError("geodesics: empty source set (at least one source vertex is required)");
  for (size_t i = 0; i < sources.size(); ++i)
    if (sources[i] < 0 || sources[i] >= impl_->num_vertices)
      throw InvalidInputError("geodesics: sources[" + std::to_string(i) + "] = " + std::to_string(sources[i]) +
                              " outside [0, " + std::to_string(impl_->num_vertices) + ")");
  if (threads < 0) throw InvalidInputError("geodesics: threads = " + std::to_string(threads) + " must be >= 0");
  if (impl_->own_heat) return impl_->own_heat->distances_from(sources, threads);
  threads = std::min<int>(resolve_threads(threads), static_cast<int>(sources.size()));

  const auto ns = static_cast<Eigen::Index>(sources.size());
  Eigen::MatrixXd D(ns, impl_->num_vertices);
  // `threads` workers (one chunk each) take the next source until none is left: solves differ in
  // cost (an exact fallback is far slower), so sources are not split into fixed ranges. The first
  // failure stops the other workers; parallel_for joins them all and rethrows it.
  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  parallel_for(threads, threads, [&](int, int) {
    try {
      for (size_t i = next++; i < sources.size() && !failed; i = next++)
        // row i of a column-major #S by #V matrix: stride #S
        impl_->query(sources[i], D.data() + static_cast<Eigen::Index>(i), ns);
    } catch (...) {
      failed = true;
      throw;
    }
  });
  return D;
}

}  // namespace spectral_corr
