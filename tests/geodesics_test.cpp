// Tests for geodesics.h: heat (intrinsic Delaunay, direct) and exact geodesics against analytic
// distances, invariants (symmetry, scale), and the CGAL pitfalls the solver must hide.
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>
#include <zlib.h>

#include "test_helpers.h"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

using namespace spectral_corr;

namespace {

const GeodesicMethod kAllMethods[] = {GeodesicMethod::HeatIntrinsicDelaunay, GeodesicMethod::HeatDirect,
                                      GeodesicMethod::Exact, GeodesicMethod::FastHeat};

/// Minimal reader for the shared data's gzipped triangle OFF files (header counts checked).
/// Kept here so that this test does not depend on mesh_io.
bool read_off_gz(const std::string& path, Mesh& mesh) {
  gzFile gz = gzopen(path.c_str(), "rb");
  if (!gz) return false;
  std::string text;
  char buf[1 << 16];
  int n;
  while ((n = gzread(gz, buf, sizeof buf)) > 0) text.append(buf, static_cast<size_t>(n));
  gzclose(gz);
  std::istringstream in(text);
  std::string magic;
  long nv = 0, nf = 0, ne = 0;
  in >> magic >> nv >> nf >> ne;
  if (magic != "OFF" || nv <= 0 || nf <= 0) return false;
  mesh.V.resize(nv, 3);
  mesh.F.resize(nf, 3);
  for (long i = 0; i < nv; ++i) in >> mesh.V(i, 0) >> mesh.V(i, 1) >> mesh.V(i, 2);
  for (long f = 0; f < nf; ++f) {
    int k = 0;
    in >> k >> mesh.F(f, 0) >> mesh.F(f, 1) >> mesh.F(f, 2);
    if (k != 3) return false;
  }
  return static_cast<bool>(in);
}

bool shared_data_present() {
  std::ifstream f(std::string(SC_SHARED_DATA) + "/README.md");
  return f.good();
}

using sc_test::great_circle;
using sc_test::relative_mean_error;

/// Two meshes side by side (the second's indices shifted) plus trailing isolated vertices.
Mesh disjoint_union(const Mesh& a, const Mesh& b, int isolated) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows() + isolated, 3);
  m.V << a.V, b.V, Eigen::MatrixXd::Constant(isolated, 3, 7.0);
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

}  // namespace

TEST_CASE("geodesic method names round-trip", "[geodesics]") {
  for (GeodesicMethod m : kAllMethods) CHECK(parse_geodesic_method(to_string(m)) == m);
  CHECK(parse_geodesic_method("heat") == GeodesicMethod::HeatIntrinsicDelaunay);
  CHECK_THROWS_AS(parse_geodesic_method("dijkstra"), InvalidInputError);
}

TEST_CASE("icosphere: distances against the great-circle distance", "[geodesics]") {
  const Mesh m = procedural::icosphere(4);  // 2562 vertices, mean edge ~0.048
  // Measured (relative mean error over 4 sources): heat ~1.5e-2 ... see the CHECKs; exact sits on the
  // inscribed polyhedron, which is shorter than the sphere by O(h^2).
  struct Case {
    GeodesicMethod method;
    double tol_rel_mean;
    double tol_max_abs;
  };
  const Case cases[] = {{GeodesicMethod::HeatIntrinsicDelaunay, 0.02, 0.06},
                        {GeodesicMethod::HeatDirect, 0.02, 0.06},
                        {GeodesicMethod::Exact, 0.002, 0.005},
                        {GeodesicMethod::FastHeat, 0.02, 0.06}};
  for (const Case& c : cases) {
    GeodesicSolver solver(m, c.method);
    for (int s : {0, 17, 500, 2000}) {
      const Eigen::VectorXd d = solver.distances_from(s);
      const Eigen::VectorXd g = great_circle(m, s);
      const double rel = relative_mean_error(d, g);
      const double max_abs = (d - g).cwiseAbs().maxCoeff();
      INFO(to_string(c.method) << " source " << s << ": relative mean error " << rel << ", max abs error "
                               << max_abs);
      CHECK(d(s) == 0.0);
      CHECK(d.allFinite());
      CHECK(rel < c.tol_rel_mean);
      CHECK(max_abs < c.tol_max_abs);
    }
  }
}

TEST_CASE("flat grid: distances against the Euclidean distance", "[geodesics]") {
  const Mesh m = procedural::grid(31, 21, 3.0, 2.0);  // 651 vertices, spacing 0.1
  struct Case {
    GeodesicMethod method;
    double tol_rel_mean;
  };
  const Case cases[] = {{GeodesicMethod::HeatIntrinsicDelaunay, 0.03},
                        {GeodesicMethod::HeatDirect, 0.03},
                        {GeodesicMethod::Exact, 1e-12},
                        {GeodesicMethod::FastHeat, 0.03}};
  for (const Case& c : cases) {
    GeodesicSolver solver(m, c.method);
    for (int s : {0, 15 + 10 * 31, 30, 17 + 3 * 31}) {  // corner, centre, corner, off-centre
      const Eigen::VectorXd d = solver.distances_from(s);
      const Eigen::VectorXd e = (m.V.rowwise() - m.V.row(s)).rowwise().norm();
      const double rel = relative_mean_error(d, e);
      INFO(to_string(c.method) << " source " << s << ": relative mean error " << rel << ", max abs error "
                               << (d - e).cwiseAbs().maxCoeff());
      CHECK(rel < c.tol_rel_mean);
      if (c.method == GeodesicMethod::Exact) CHECK((d - e).cwiseAbs().maxCoeff() < 1e-12);
    }
  }
}

TEST_CASE("distance matrix among 20 sources is nearly symmetric", "[geodesics]") {
  const Mesh m = procedural::tube(40, 24);
  std::vector<int> sources;
  for (int i = 0; i < 20; ++i) sources.push_back((i * 97 + 5) % static_cast<int>(m.num_vertices()));
  for (GeodesicMethod method : kAllMethods) {
    GeodesicSolver solver(m, method);
    const Eigen::MatrixXd D = solver.distances_from(sources, 2);
    Eigen::MatrixXd S(20, 20);
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) S(i, j) = D(i, sources[static_cast<size_t>(j)]);
    const double asym = (S - S.transpose()).cwiseAbs().maxCoeff() / S.maxCoeff();
    INFO(to_string(method) << ": max |d(a,b) - d(b,a)| / max d = " << asym);
    CHECK(asym < (method == GeodesicMethod::Exact ? 1e-9 : 0.03));
  }
}

TEST_CASE("batch rows are single-source solves, never a multi-source union", "[geodesics]") {
  const Mesh m = procedural::icosphere(3);
  for (GeodesicMethod method : kAllMethods) {
    GeodesicSolver solver(m, method);
    const std::vector<int> sources = {3, 200, 3, 641};
    const Eigen::MatrixXd D1 = solver.distances_from(sources, 1);
    const Eigen::MatrixXd D2 = solver.distances_from(sources, 2);
    REQUIRE(D1.rows() == 4);
    REQUIRE(D1.cols() == m.num_vertices());
    for (int i = 0; i < 4; ++i) {
      const Eigen::VectorXd single = solver.distances_from(sources[static_cast<size_t>(i)]);
      CHECK((D1.row(i).transpose() - single).cwiseAbs().maxCoeff() < 1e-12);
      CHECK((D2.row(i).transpose() - single).cwiseAbs().maxCoeff() < 1e-12);
    }
    // A union of sources would give 0 at vertex 200 in row 0.
    CHECK(D1(0, 200) > 0.5);
    CHECK(D1(1, 3) == Approx(D1(0, 200)).epsilon(0.05));
  }
}

TEST_CASE("empty and out-of-range sources are rejected", "[geodesics]") {
  const Mesh m = procedural::icosphere(1);
  GeodesicSolver solver(m);
  CHECK_THROWS_AS(solver.distances_from(std::vector<int>{}), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(-1), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(static_cast<int>(m.num_vertices())), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(std::vector<int>{0, 42}), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(std::vector<int>{0}, -1), InvalidInputError);
  CHECK_NOTHROW(solver.distances_from(std::vector<int>{41}, 0));
}

TEST_CASE("disconnected components give +infinity, never 0 or NaN", "[geodesics]") {
  Mesh a = procedural::icosphere(2);       // 162 vertices
  Mesh b = procedural::grid(8, 6, 1, 1);   // 48 vertices, an open patch
  b.V.col(0).array() += 5.0;
  const Mesh m = disjoint_union(a, b, 2);  // vertices 210 and 211 used by no face
  const int na = static_cast<int>(a.num_vertices()), nb = static_cast<int>(b.num_vertices());
  const double inf = std::numeric_limits<double>::infinity();
  for (GeodesicMethod method : kAllMethods) {
    INFO(to_string(method));
    GeodesicSolver solver(m, method);
    CHECK(solver.num_components() == 4);
    const Eigen::MatrixXd D = solver.distances_from({5, na + 7, na + nb, na + nb + 1}, 2);
    CHECK_FALSE(D.hasNaN());
    // source on the sphere
    CHECK(D.row(0).head(na).allFinite());
    CHECK((D.row(0).tail(nb + 2).array() == inf).all());
    // source on the grid
    CHECK((D.row(1).head(na).array() == inf).all());
    CHECK(D.row(1).segment(na, nb).allFinite());
    CHECK(D.row(1).segment(na, nb).maxCoeff() > 0.5);
    CHECK((D.row(1).tail(2).array() == inf).all());
    // unreferenced vertices: 0 to themselves, inf elsewhere
    CHECK(D(2, na + nb) == 0.0);
    CHECK(D(2, na + nb + 1) == inf);
    CHECK((D.row(2).head(na + nb).array() == inf).all());
    CHECK(D(3, na + nb + 1) == 0.0);
    CHECK(D(3, 0) == inf);
    // the sphere's distances do not depend on the other components
    GeodesicSolver alone(a, method);
    CHECK((D.row(0).head(na).transpose() - alone.distances_from(5)).cwiseAbs().maxCoeff() < 1e-9);
  }
}

TEST_CASE("distances scale with the mesh (1e-4 and 1e4)", "[geodesics]") {
  const Mesh m = procedural::icosphere(3);
  for (GeodesicMethod method : kAllMethods) {
    const Eigen::VectorXd ref = GeodesicSolver(m, method).distances_from(10);
    for (double s : {1e-4, 1e4}) {
      Mesh scaled = m;
      scaled.V *= s;
      scaled.V.col(0).array() += 3.0 * s;  // off-centre, too
      const Eigen::VectorXd d = GeodesicSolver(scaled, method).distances_from(10);
      INFO(to_string(method) << " scale " << s);
      REQUIRE(d.allFinite());
      CHECK((d / s - ref).cwiseAbs().maxCoeff() < 1e-6 * ref.maxCoeff());
    }
  }
}

TEST_CASE("heat underflow far from the source is detected and recovered", "[geodesics]") {
  // A 1000 by 2 strip: ~1000 edges from end to end, where CGAL's heat kernel underflows and its
  // result is NaN internally (returned as DBL_MAX). The solver must not pass that on.
  const Mesh m = procedural::grid(1000, 2, 999.0, 1.0);
  for (GeodesicMethod method : {GeodesicMethod::HeatIntrinsicDelaunay, GeodesicMethod::HeatDirect}) {
    GeodesicSolver solver(m, method);
    const Eigen::VectorXd d = solver.distances_from(0);
    const Eigen::VectorXd e = (m.V.rowwise() - m.V.row(0)).rowwise().norm();
    INFO(to_string(method) << ": fallbacks " << solver.num_exact_fallbacks() << ", max abs error "
                           << (d - e).cwiseAbs().maxCoeff());
    REQUIRE(d.allFinite());
    CHECK(solver.num_exact_fallbacks() == 1);
    CHECK((d - e).cwiseAbs().maxCoeff() < 1e-9);  // answered by the exact method
  }
  // a short strip stays with the heat method
  GeodesicSolver short_strip(procedural::grid(200, 2, 199.0, 1.0));
  CHECK(short_strip.distances_from(0).allFinite());
  CHECK(short_strip.num_exact_fallbacks() == 0);
}

TEST_CASE("meshes CGAL cannot represent are rejected, naming the face", "[geodesics]") {
  SECTION("a face with the opposite winding of its neighbours") {
    Mesh m = procedural::icosphere(1);
    std::swap(m.F(7, 1), m.F(7, 2));
    for (GeodesicMethod method : kAllMethods) {
      try {
        GeodesicSolver solver(m, method);
        FAIL("no exception for " << to_string(method));
      } catch (const InvalidInputError& e) {
        CHECK(std::string(e.what()).find("face ") != std::string::npos);
      }
    }
  }
  SECTION("an edge shared by three faces") {
    Mesh m = procedural::grid(3, 3);
    m.V.conservativeResize(10, 3);
    m.V.row(9) << 0.5, 0.5, 1.0;
    m.F.conservativeResize(m.F.rows() + 1, 3);
    m.F.row(m.F.rows() - 1) << 0, 4, 9;  // edge 0-4 already has two faces
    CHECK_THROWS_AS(GeodesicSolver(m), InvalidInputError);
  }
  SECTION("bad indices and degenerate input") {
    Mesh m = procedural::icosphere(1);
    m.F(3, 1) = 100;
    CHECK_THROWS_AS(GeodesicSolver(m), InvalidInputError);
    m = procedural::icosphere(1);
    m.F(3, 1) = m.F(3, 0);
    CHECK_THROWS_AS(GeodesicSolver(m), InvalidInputError);
    m = procedural::icosphere(1);
    m.V(4, 2) = std::nan("");
    CHECK_THROWS_AS(GeodesicSolver(m), InvalidInputError);
    CHECK_THROWS_AS(GeodesicSolver(Mesh()), InvalidInputError);
  }
}

TEST_CASE("solver can be moved and queried concurrently", "[geodesics]") {
  const Mesh m = procedural::icosphere(3);
  GeodesicSolver a(m, GeodesicMethod::HeatDirect);
  GeodesicSolver b = std::move(a);
  CHECK(b.num_vertices() == m.num_vertices());
  CHECK(b.method() == GeodesicMethod::HeatDirect);
  std::vector<int> sources(40);
  for (int i = 0; i < 40; ++i) sources[static_cast<size_t>(i)] = i * 16;
  const Eigen::MatrixXd serial = b.distances_from(sources, 1);
  const Eigen::MatrixXd parallel = b.distances_from(sources, 4);
  CHECK((serial - parallel).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("TOSCA cat0 (5k): heat agrees with exact", "[geodesics][data]") {
  if (!shared_data_present()) {
    WARN("SKIPPED: ../shared/data not found");
    return;
  }
  Mesh m;
  REQUIRE(read_off_gz(std::string(SC_SHARED_DATA) + "/tosca_r5k/meshes/cat0.off.gz", m));
  REQUIRE(m.num_vertices() == 5000);
  GeodesicSolver exact(m, GeodesicMethod::Exact);
  GeodesicSolver heat(m, GeodesicMethod::HeatIntrinsicDelaunay);
  GeodesicSolver direct(m, GeodesicMethod::HeatDirect);
  for (int s : {0, 2500}) {
    const Eigen::VectorXd e = exact.distances_from(s);
    REQUIRE(e.allFinite());
    const double rel_id = relative_mean_error(heat.distances_from(s), e);
    const double rel_direct = relative_mean_error(direct.distances_from(s), e);
    INFO("source " << s << ": heat-ID vs exact " << rel_id << ", heat-direct vs exact " << rel_direct);
    // Measured: heat-ID ~1.5e-2, heat-direct ~0.08-0.13 (20% of this remesh's angles are obtuse,
    // some below 2 degrees: the direct cotan Laplacian is poor there; CGAL alone gives the same).
    CHECK(rel_id < 0.03);
    CHECK(rel_direct < 0.2);
  }
}
