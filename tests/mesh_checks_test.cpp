#include <spectral_corr/exceptions.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "test_files.h"

#include <cmath>
#include <set>

using namespace spectral_corr;

namespace {

using sc_test::same_winding;

Mesh two_spheres() {
  const Mesh a = procedural::icosphere(2);
  Mesh m;
  m.V.resize(2 * a.V.rows(), 3);
  m.V << a.V, (a.V.rowwise() + Eigen::RowVector3d(3, 0, 0));
  m.F.resize(2 * a.F.rows(), 3);
  m.F << a.F, (a.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

/// Moebius strip: a band of n quads whose ends are glued with a half twist.
Mesh moebius(int n) {
  Mesh m;
  m.V.resize(2 * n, 3);
  const double pi = 3.14159265358979323846;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * pi * i / n, w = 0.3 * std::cos(t / 2), h = 0.3 * std::sin(t / 2);
    m.V.row(2 * i) << (1 + w) * std::cos(t), (1 + w) * std::sin(t), h;
    m.V.row(2 * i + 1) << (1 - w) * std::cos(t), (1 - w) * std::sin(t), -h;
  }
  m.F.resize(2 * n, 3);
  for (int i = 0; i < n; ++i) {
    const int a = 2 * i, b = 2 * i + 1;
    int c = 2 * ((i + 1) % n), d = c + 1;
    if (i == n - 1) std::swap(c, d);  // the half twist
    m.F.row(2 * i) << a, b, d;
    m.F.row(2 * i + 1) << a, d, c;
  }
  return m;
}

/// True when every row of A is a cyclic rotation of the same row of B (same indices, same winding).
}  // namespace

TEST_CASE("validate_mesh accepts a clean icosphere", "[mesh_checks]") {
  REQUIRE_NOTHROW(validate_mesh(procedural::icosphere(2), "sphere"));
  REQUIRE_NOTHROW(validate_mesh(procedural::grid(4, 3), "grid"));
}

TEST_CASE("validate_mesh rejects each violated precondition with a message naming the source", "[mesh_checks]") {
  Mesh m = procedural::icosphere(1);
  SECTION("no faces") {
    m.F.resize(0, 3);
    REQUIRE_THROWS_WITH(validate_mesh(m, "src"), Catch::Contains("src") && Catch::Contains("no faces"));
  }
  SECTION("non-finite coordinate") {
    m.V(5, 1) = std::nan("");
    REQUIRE_THROWS_AS(validate_mesh(m, "src"), InvalidInputError);
    REQUIRE_THROWS_WITH(validate_mesh(m, "src"), Catch::Contains("vertex 5"));
  }
  SECTION("index out of range") {
    m.F(3, 2) = static_cast<int>(m.V.rows());
    REQUIRE_THROWS_WITH(validate_mesh(m, "src"), Catch::Contains("face 3") && Catch::Contains("outside"));
    m.F(3, 2) = -1;
    REQUIRE_THROWS_AS(validate_mesh(m, "src"), InvalidInputError);
  }
  SECTION("repeated index") {
    m.F(7, 1) = m.F(7, 0);
    REQUIRE_THROWS_WITH(validate_mesh(m, "src"), Catch::Contains("face 7") && Catch::Contains("repeats"));
  }
  SECTION("non-manifold edge") {
    Mesh fan;
    fan.V.resize(5, 3);
    fan.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1;
    fan.F.resize(3, 3);
    fan.F << 0, 1, 2, 1, 0, 3, 0, 1, 4;  // edge (0,1) in three faces
    REQUIRE_THROWS_AS(validate_mesh(fan, "fan"), InvalidInputError);
    REQUIRE_THROWS_WITH(validate_mesh(fan, "fan"), Catch::Contains("non-manifold edge (0, 1)"));
  }
  SECTION("non-manifold vertex: two tetrahedra touching at a corner") {
    Mesh bowtie;
    bowtie.V.resize(7, 3);
    bowtie.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, -1, 0, 0, 0, -1, 0, 0, 0, -1;
    bowtie.F.resize(8, 3);
    bowtie.F << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3, 0, 5, 4, 0, 4, 6, 0, 6, 5, 4, 5, 6;
    REQUIRE_THROWS_AS(validate_mesh(bowtie, "bowtie"), InvalidInputError);
    REQUIRE_THROWS_WITH(validate_mesh(bowtie, "bowtie"), Catch::Contains("bowtie") && Catch::Contains("non-manifold vertex 0"));
    // either tetrahedron alone is fine, and so is a boundary vertex (an open fan)
    Mesh one = bowtie;
    one.F.conservativeResize(4, 3);
    REQUIRE_NOTHROW(validate_mesh(one, "one"));
    REQUIRE_NOTHROW(validate_mesh(procedural::grid(4, 4), "grid"));
  }
  SECTION("zero-area face") {
    Mesh g = procedural::grid(3, 3);
    g.V.row(1) = g.V.row(0);  // face (0, 1, 4) now has two coincident corners
    REQUIRE_THROWS_WITH(validate_mesh(g, "g"), Catch::Contains("zero area"));
    REQUIRE_NOTHROW(validate_mesh(g, "g", /*allow_degenerate=*/true));
    REQUIRE(count_degenerate_faces(g) >= 1);
    // the check alone (the CLI's, after read_mesh validated): validate_mesh's message, same face
    std::string full, alone;
    try {
      validate_mesh(g, "g");
    } catch (const InvalidInputError& e) {
      full = e.what();
    }
    try {
      require_nondegenerate_faces(g, "g");
    } catch (const InvalidInputError& e) {
      alone = e.what();
    }
    CHECK_THAT(alone, Catch::StartsWith("g: face ") && Catch::Contains("has zero area"));
    CHECK(alone == full);
    REQUIRE_NOTHROW(require_nondegenerate_faces(procedural::grid(3, 3), "grid"));
  }
  SECTION("all faces of zero area, even when degenerate faces are allowed") {
    m.V.col(2).setZero();
    m.V.col(1).setZero();  // everything on the x axis
    REQUIRE_THROWS_WITH(validate_mesh(m, "flat", true), Catch::Contains("all") && Catch::Contains("zero area"));
  }
}

TEST_CASE("connected_components separates two icospheres and isolates unreferenced vertices", "[mesh_checks]") {
  Mesh m = two_spheres();
  Eigen::VectorXi comp;
  REQUIRE(connected_components(m, comp) == 2);
  const Eigen::Index n = procedural::icosphere(2).V.rows();
  REQUIRE(comp.size() == 2 * n);
  REQUIRE((comp.head(n).array() == 0).all());
  REQUIRE((comp.tail(n).array() == 1).all());
  // an extra unreferenced vertex gets its own id
  m.V.conservativeResize(m.V.rows() + 1, 3);
  m.V.row(m.V.rows() - 1) << 10, 10, 10;
  REQUIRE(connected_components(m, comp) == 3);
  REQUIRE(comp(m.V.rows() - 1) == 2);
}

TEST_CASE("surface area of an icosphere approaches 4 pi", "[mesh_checks]") {
  const double pi = 3.14159265358979323846;
  // inscribed polyhedron: area below 4 pi, error shrinks ~4x per subdivision
  const double a3 = surface_area(procedural::icosphere(3));
  const double a4 = surface_area(procedural::icosphere(4));
  REQUIRE(a3 < 4 * pi);
  REQUIRE(a4 < 4 * pi);
  REQUIRE(a4 == Approx(4 * pi).epsilon(2e-3));  // stated tolerance: 0.2 %
  REQUIRE(std::abs(4 * pi - a4) < std::abs(4 * pi - a3) / 3);
  REQUIRE(surface_area(procedural::grid(5, 4, 2.0, 3.0)) == Approx(6.0).epsilon(1e-12));
  REQUIRE(vertex_areas(procedural::icosphere(3)).sum() == Approx(a3).epsilon(1e-12));
}

TEST_CASE("vertex normals point outward on an icosphere", "[mesh_checks]") {
  const Mesh m = procedural::icosphere(3);
  const Eigen::MatrixXd N = vertex_normals(m);
  REQUIRE(N.rows() == m.V.rows());
  for (Eigen::Index v = 0; v < m.V.rows(); ++v) {
    REQUIRE(N.row(v).norm() == Approx(1.0).epsilon(1e-12));
    REQUIRE(N.row(v).dot(m.V.row(v)) > 0.999);  // on the unit sphere the normal is the position
  }
  Mesh extra = m;
  extra.V.conservativeResize(m.V.rows() + 1, 3);
  extra.V.row(m.V.rows()) << 5, 5, 5;
  REQUIRE(vertex_normals(extra).row(m.V.rows()).norm() == 0.0);
  REQUIRE(vertex_areas(extra)(m.V.rows()) == 0.0);
}

TEST_CASE("orient_faces_consistently repairs a reversed patch and keeps indices", "[mesh_checks]") {
  const Mesh ref = procedural::icosphere(2);
  Mesh m = ref;
  std::set<Eigen::Index> flipped = {0, 1, 2, 3, 4, 17, 100, 101};
  for (auto f : flipped) std::swap(m.F(f, 0), m.F(f, 1));
  REQUIRE(orient_faces_consistently(m, "sphere") == static_cast<Eigen::Index>(flipped.size()));
  REQUIRE(same_winding(m.F, ref.F));  // face 0 was flipped too, the outward rule restores it
  REQUIRE(m.F.row(50) == ref.F.row(50));  // untouched rows keep their exact order

  SECTION("a fully inverted sphere is turned outward") {
    Mesh inv = ref;
    inv.F.col(1).swap(inv.F.col(2));
    REQUIRE(orient_faces_consistently(inv, "inv") == inv.F.rows());
    REQUIRE(inv.F == ref.F);
  }
  SECTION("each component of two spheres is oriented on its own") {
    Mesh two = two_spheres();
    const Mesh two_ref = two;
    for (Eigen::Index f = ref.F.rows(); f < two.F.rows(); ++f) std::swap(two.F(f, 1), two.F(f, 2));
    std::swap(two.F(5, 1), two.F(5, 2));
    REQUIRE(orient_faces_consistently(two, "two") == ref.F.rows() + 1);
    REQUIRE(two.F == two_ref.F);
  }
}

TEST_CASE("orient_faces_consistently rejects a Moebius strip", "[mesh_checks]") {
  Mesh m = moebius(12);
  REQUIRE_THROWS_AS(orient_faces_consistently(m, "strip"), InvalidInputError);
  REQUIRE_THROWS_WITH(orient_faces_consistently(m, "strip"),
                      Catch::Contains("strip") && Catch::Contains("non-orientable"));
}

TEST_CASE("the zero-area test is scale-invariant: tiny and huge meshes are not degenerate (bug 5)", "[mesh_checks]") {
  const Mesh base = procedural::icosphere(2);
  REQUIRE(count_degenerate_faces(base) == 0);
  for (double scale : {1e-150, 1e-85, 1e-30, 1e30, 1e150}) {
    Mesh scaled = base;
    scaled.V *= scale;
    INFO("scale " << scale);
    CHECK(count_degenerate_faces(scaled) == 0);
    CHECK_NOTHROW(validate_mesh(scaled, "scaled"));
  }
  // a sliver stays a sliver at any scale
  Mesh sliver;
  sliver.V.resize(3, 3);
  sliver.V << 0, 0, 0, 1, 0, 0, 0.5, 1e-14, 0;
  sliver.F.resize(1, 3);
  sliver.F << 0, 1, 2;
  for (double scale : {1e-100, 1.0, 1e100}) {
    Mesh s = sliver;
    s.V *= scale;
    CHECK(count_degenerate_faces(s) == 1);
  }
}
