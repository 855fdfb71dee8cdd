#include <spectral_corr/evaluation.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/pipeline.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/proxy.h>

#include <catch2/catch.hpp>

#include <cmath>

using namespace spectral_corr;

namespace {
double mean_edge_length(const Mesh& m) {
  double sum = 0;
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) sum += (m.V.row(m.F(f, c)) - m.V.row(m.F(f, (c + 1) % 3))).norm();
  return sum / (3.0 * static_cast<double>(m.F.rows()));
}

// The pipeline on two threads and 200 samples, through proxies of `vertices` vertices for meshes
// above `max_vertices`.
MatchResult match_through_proxies(const Mesh& src, const Mesh& dst, int max_vertices, int vertices) {
  PipelineOptions o;
  o.threads = 2;
  o.num_samples = 200;
  o.proxy.max_vertices = max_vertices;
  o.proxy.vertices = vertices;
  return match(src, dst, o);
}

// Mean geodesic error (direct) of a map whose true image of vertex v is dst's vertex v, scored on
// every 10th vertex: one geodesic row per scored vertex, so a subset keeps the tests fast.
double mean_error_on_every_10th(const VertexMap& map, const Mesh& dst) {
  const GeodesicSolver solver(dst);
  GroundTruth every_10th;
  for (int v = 0; v < static_cast<int>(map.size()); v += 10) {
    every_10th.src.push_back(v);
    every_10th.dst.push_back(v);
  }
  return evaluate_map(map, every_10th, solver, surface_area(dst), 2).mean_direct;
}
}  // namespace

TEST_CASE("closest_point_barycentric: inside, on an edge, at a corner", "[proxy]") {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  double d2 = 0;
  Eigen::Vector3d w = detail::closest_point_barycentric(Eigen::Vector3d(0.25, 0.25, 2), a, b, c, d2);
  CHECK(w.isApprox(Eigen::Vector3d(0.5, 0.25, 0.25)));
  CHECK(d2 == Approx(4.0));
  w = detail::closest_point_barycentric(Eigen::Vector3d(0.5, -1, 0), a, b, c, d2);  // below edge ab
  CHECK(w.isApprox(Eigen::Vector3d(0.5, 0.5, 0)));
  CHECK(d2 == Approx(1.0));
  w = detail::closest_point_barycentric(Eigen::Vector3d(-1, -1, 0), a, b, c, d2);  // beyond corner a
  CHECK(w.isApprox(Eigen::Vector3d(1, 0, 0)));
  CHECK(d2 == Approx(2.0));
}

TEST_CASE("decimate_to_proxy keeps a subset of the vertices where they were, and lifts every vertex onto it",
          "[proxy]") {
  const Mesh mesh = procedural::creature(4, 0.3, -0.2, 0.2);  // 2562 vertices
  const ProxyMesh proxy = decimate_to_proxy(mesh, 600);
  const Eigen::Index np = proxy.mesh.V.rows();
  CHECK(np >= 600);
  CHECK(np <= 620);
  CHECK(proxy.mesh.F.rows() == 2 * np - 4);  // still a closed genus-0 surface
  REQUIRE(proxy.lift.original.size() == np);
  for (Eigen::Index p = 0; p < np; ++p) CHECK(proxy.mesh.V.row(p) == mesh.V.row(proxy.lift.original(p)));
  const ProxyLift& lift = proxy.lift;
  REQUIRE(lift.owner.size() == mesh.V.rows());
  CHECK(lift.owner.minCoeff() >= 0);
  const double edge = mean_edge_length(proxy.mesh);
  double worst = 0, sum = 0;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    CHECK(lift.weights.row(v).sum() == Approx(1.0));
    CHECK(lift.weights.row(v).minCoeff() >= 0);
    Eigen::RowVector3d on_proxy = Eigen::RowVector3d::Zero();
    for (int c = 0; c < 3; ++c) on_proxy += lift.weights(v, c) * proxy.mesh.V.row(lift.corners(v, c));
    worst = std::max(worst, (on_proxy - mesh.V.row(v)).norm());
    sum += (on_proxy - mesh.V.row(v)).norm();
  }
  const double mean = sum / static_cast<double>(mesh.V.rows());
  for (Eigen::Index p = 0; p < np; ++p) CHECK(lift.owner(lift.original(p)) == p);  // a proxy vertex owns itself
  INFO("distance to the proxy: mean " << mean << ", largest " << worst << "; mean proxy edge " << edge);
  CHECK(mean < 0.05 * edge);
  CHECK(worst < edge);  // at the tips of the lobes, which the decimation blunts
  CHECK_THROWS_AS(decimate_to_proxy(mesh, 3), InvalidInputError);
}

TEST_CASE("decimate_to_proxy: a midpoint-subdivided mesh gets a proxy without faces of zero area", "[proxy]") {
  // three collinear vertices along every old edge: collapsing along them made slivers of zero
  // area (a few to dozens at these sizes without the aspect-ratio rule), which the pipeline rejects
  const Mesh mesh = procedural::midpoint_subdivided(procedural::creature(3, 0.3, -0.2, 0.2));  // 2562 vertices
  for (const int vertices : {600, 1500}) {
    INFO(vertices << " proxy vertices");
    const ProxyMesh proxy = decimate_to_proxy(mesh, vertices);
    CHECK(proxy.mesh.V.rows() <= vertices + vertices / 20);
    CHECK(count_degenerate_faces(proxy.mesh) == 0);
    CHECK_NOTHROW(validate_mesh(proxy.mesh, "proxy"));
    CHECK(proxy.mesh.F.rows() == 2 * proxy.mesh.V.rows() - 4);
  }
}

namespace {
/// \p mesh followed by \p count vertices that no face uses, scattered around it.
Mesh with_unreferenced_vertices(const Mesh& mesh, int count) {
  Mesh out = mesh;
  out.V.conservativeResize(mesh.V.rows() + count, 3);
  for (int i = 0; i < count; ++i)
    out.V.row(mesh.V.rows() + i) = Eigen::RowVector3d(3 + 0.001 * i, std::sin(0.37 * i), std::cos(0.61 * i));
  return out;
}
}  // namespace

TEST_CASE("unreferenced vertices neither send a mesh through a proxy nor eat into its proxy's vertices",
          "[proxy][pipeline]") {
  // Found by a robustness sweep (2026-12-21): 12000 stray points beside a 2562-vertex surface
  // counted against the proxy threshold, and the decimation, unable to remove them, collapsed the
  // surface to 4 vertices: the map sent 2562 vertices to 5 targets, with exit 0.
  const Mesh surface = procedural::creature(4, 0.3, -0.2, 0.2);  // 2562 vertices
  SECTION("decimate_to_proxy keeps the requested surface vertices") {
    const ProxyMesh proxy = decimate_to_proxy(with_unreferenced_vertices(surface, 3000), 600);
    const Eigen::Index kept = referenced_vertex_count(proxy.mesh);
    CHECK(kept >= 600);
    CHECK(kept <= 620);
    CHECK(proxy.mesh.V.rows() == kept + 3000);
  }
  SECTION("the pipeline matches the surface itself when only the stray points exceed the threshold") {
    const Mesh src = with_unreferenced_vertices(surface, 3000);
    const MatchResult r = match_through_proxies(src, surface, 5000, 2500);  // 5562 vertices, 2562 used
    CHECK(r.src_proxy_vertices == 0);
    REQUIRE(r.map.size() == src.num_vertices());
    CHECK((r.map.tail(3000).array() == -1).all());  // stray points are not matched
    const double err = mean_error_on_every_10th(r.map.head(surface.num_vertices()), surface);
    INFO("mean geodesic error " << err);
    CHECK(err < 0.01);  // the identity pair: exact up to the symmetric creature's noise
  }
}

TEST_CASE("decimate_to_proxy: a mesh OpenMesh cannot take is a clear error", "[proxy]") {
  // two spheres joined at one vertex: a vertex with two fans of faces
  const Mesh a = procedural::icosphere(2);
  Mesh b = procedural::rigidly_moved(a, Eigen::Matrix3d::Identity(), Eigen::Vector3d(2, 0, 0));
  Mesh joined;
  joined.V.resize(a.V.rows() + b.V.rows(), 3);
  joined.V << a.V, b.V;
  // vertex 0 of b becomes the vertex of a nearest to it
  Eigen::Index nearest = 0;
  (a.V.rowwise() - b.V.row(0)).rowwise().norm().minCoeff(&nearest);
  Eigen::MatrixXi Fb = b.F.array() + static_cast<int>(a.V.rows());
  for (Eigen::Index i = 0; i < Fb.size(); ++i)
    if (Fb(i) == a.V.rows()) Fb(i) = static_cast<int>(nearest);
  joined.F.resize(a.F.rows() + Fb.rows(), 3);
  joined.F << a.F, Fb;
  CHECK_THROWS_WITH(decimate_to_proxy(joined, 100), Catch::Contains("--proxy-above 0"));
  CHECK_THROWS(validate_mesh(joined, "joined"));  // so the pipeline never gets this far with it
}

TEST_CASE("lift_map: the identity of a proxy lifts to (nearly) the identity, undecimated sides pass the map through",
          "[proxy]") {
  const Mesh mesh = procedural::creature(4, 0.3, -0.2, 0.2);
  const ProxyMesh proxy = decimate_to_proxy(mesh, 600);
  const Eigen::Index np = proxy.mesh.V.rows();
  VertexMap identity(np);
  for (Eigen::Index p = 0; p < np; ++p) identity(p) = static_cast<int>(p);
  const VertexMap lifted = lift_map(identity, proxy.mesh, proxy.lift, proxy.mesh, proxy.lift, 2);
  REQUIRE(lifted.size() == mesh.V.rows());
  Eigen::Index exact = 0;
  double worst = 0;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
    exact += lifted(v) == v;
    worst = std::max(worst, (mesh.V.row(lifted(v)) - mesh.V.row(v)).norm());
  }
  INFO(exact << " of " << mesh.V.rows() << " vertices map to themselves, worst displacement " << worst);
  CHECK(exact >= 0.95 * static_cast<double>(mesh.V.rows()));
  CHECK(worst < mean_edge_length(proxy.mesh));
  // threads do not change the lift
  CHECK(lift_map(identity, proxy.mesh, proxy.lift, proxy.mesh, proxy.lift, 1) == lifted);

  // neither side decimated: the map itself (also its -1 entries)
  VertexMap some(mesh.V.rows());
  for (Eigen::Index v = 0; v < some.size(); ++v) some(v) = static_cast<int>((v * 7) % some.size());
  some(5) = -1;
  CHECK(lift_map(some, mesh, ProxyLift{}, mesh, ProxyLift{}) == some);
  // only the target decimated: every source vertex goes to the mesh vertex its proxy image is
  VertexMap to_proxy(mesh.V.rows());
  for (Eigen::Index v = 0; v < to_proxy.size(); ++v) to_proxy(v) = proxy.lift.owner(v);
  const VertexMap to_mesh = lift_map(to_proxy, mesh, ProxyLift{}, proxy.mesh, proxy.lift);
  for (Eigen::Index v = 0; v < to_mesh.size(); ++v) CHECK(to_mesh(v) == proxy.lift.original(to_proxy(v)));
  CHECK_THROWS_AS(lift_map(identity, mesh, ProxyLift{}, proxy.mesh, proxy.lift), InvalidInputError);
}

TEST_CASE("a pair above proxy.max_vertices is matched through proxies: accurate, in the given meshes' vertices",
          "[proxy][pipeline]") {
  const Mesh a = procedural::creature(5, 0.3, -0.2, 0.2);  // 10242 vertices
  const Mesh b = procedural::creature(5, -0.7, 0.6, -0.5);
  const MatchResult r = match_through_proxies(a, b, 5000, 2500);
  REQUIRE(r.map.size() == a.num_vertices());
  CHECK(r.src_proxy_vertices >= 2500);
  CHECK(r.src_proxy_vertices < 2600);
  CHECK(r.dst_proxy_vertices >= 2500);
  CHECK(r.map.minCoeff() >= 0);
  CHECK(r.map.maxCoeff() < b.num_vertices());
  REQUIRE(r.base_src.size() == r.base_dst.size());
  for (size_t i = 0; i < r.base_src.size(); ++i) {  // base pairs in the given meshes' numbering
    CHECK(r.base_src[i] < a.num_vertices());
    CHECK(r.base_dst[i] < b.num_vertices());
  }
  const double err = mean_error_on_every_10th(r.map, b);
  INFO("mean geodesic error through the proxies " << err);
  CHECK(err < 0.03);  // the bundled pair (this shape at 2562 vertices, no proxy) gets 0.008
  CHECK(r.timings.proxy > 0);
}

// Known failure: bug 8 in docs/robustness.md. A nearly flat open sheet loses its border and its
// flat parts to the decimation (the quadric error sees no cost in moving within a plane), and
// its map through proxies is wrong although the full-resolution map is exact (0.0000 with
// proxy.max_vertices 0). [!shouldfail] keeps ctest green while the bug is open and turns red once
// it is fixed: then drop the tag.
TEST_CASE("bug 8: a bumpy flat sheet matched through proxies to its rigid copy", "[proxy][bug8][!shouldfail]") {
  Mesh sheet = procedural::grid(60, 40, 1.5, 1.0);  // 2400 vertices
  for (Eigen::Index v = 0; v < sheet.V.rows(); ++v) {  // a bump off the centre: no symmetry
    const double x = sheet.V(v, 0) - 0.5, y = sheet.V(v, 1) - 0.4;
    sheet.V(v, 2) = 0.15 * std::exp(-(x * x + y * y) / 0.02);
  }
  const Mesh moved = procedural::rigidly_moved(
      sheet, Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(), Eigen::Vector3d(1, 2, 3));
  const MatchResult r = match_through_proxies(sheet, moved, 1000, 1000);
  REQUIRE(r.src_proxy_vertices > 0);
  const double err = mean_error_on_every_10th(r.map, moved);
  WARN("bug 8: mean geodesic error through the proxies " << err << " (0 at full resolution)");
  CHECK(err < 0.02);
}
