// Tests for heat_geodesics.h: our heat method on an intrinsic Delaunay triangulation, against
// analytic distances, against CGAL's exact and heat methods (geodesics.h), invariants, heat
// underflow on long strips, components, batches and threads.
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/heat_geodesics.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/procedural_meshes.h>

#include "test_helpers.h"

#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

using namespace spectral_corr;

namespace {

using sc_test::great_circle;
using sc_test::relative_mean_error;

Eigen::VectorXd euclidean_from(const Mesh& m, int s) { return (m.V.rowwise() - m.V.row(s)).rowwise().norm(); }

/// A flat grid whose cells are split into very obtuse triangles: every cell is a thin
/// parallelogram (sheared by \p shear cell widths), so the cotan Laplacian as given has negative
/// weights and the intrinsic Delaunay flips matter.
Mesh sheared_grid(int nx, int ny, double shear) {
  Mesh m = procedural::grid(nx, ny, 1.0, 1.0);
  const double dx = 1.0 / (nx - 1);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) m.V(i, 0) += shear * dx * static_cast<double>(i / nx);
  return m;
}

}  // namespace

TEST_CASE("heat geodesics: icosphere against the great-circle distance", "[heat_geodesics]") {
  const Mesh m = procedural::icosphere(4);  // 2562 vertices
  const HeatGeodesics ours(m);
  const GeodesicSolver cgal(m, GeodesicMethod::HeatIntrinsicDelaunay);
  for (int s : {0, 17, 500, 2000}) {
    const Eigen::VectorXd d = ours.distances_from(s);
    const Eigen::VectorXd g = great_circle(m, s);
    const double rel = relative_mean_error(d, g), rel_cgal = relative_mean_error(cgal.distances_from(s), g);
    INFO("source " << s << ": ours " << rel << ", CGAL heat " << rel_cgal << ", max abs "
                   << (d - g).cwiseAbs().maxCoeff());
    CHECK(d(s) == 0.0);
    CHECK(d.allFinite());
    CHECK(d.minCoeff() >= 0.0);
    // measured: ours 0.0090-0.0094, CGAL heat the same to 3 digits (same Laplacian, same t)
    CHECK(rel < 0.015);
    CHECK(rel < 1.1 * rel_cgal + 1e-3);
    CHECK((d - g).cwiseAbs().maxCoeff() < 0.06);
  }
}

TEST_CASE("heat geodesics: flat grid against the Euclidean distance", "[heat_geodesics]") {
  const Mesh m = procedural::grid(31, 21, 3.0, 2.0);
  const HeatGeodesics ours(m);
  for (int s : {0, 15 + 10 * 31, 30}) {
    const double rel = relative_mean_error(ours.distances_from(s), euclidean_from(m, s));
    INFO("source " << s << ": relative mean error " << rel);
    CHECK(rel < 0.03);
  }
}

TEST_CASE("heat geodesics: intrinsic Delaunay flips fix an obtuse mesh", "[heat_geodesics]") {
  const Mesh m = sheared_grid(41, 41, 2.0);  // every input triangle has an angle of 135 degrees
  const HeatGeodesics idt(m);
  HeatGeodesicsOptions plain_options;
  plain_options.intrinsic_delaunay = false;
  const HeatGeodesics plain(m, plain_options);
  INFO("flips " << idt.stats().flips << ", left non-Delaunay " << idt.stats().non_delaunay_edges);
  CHECK(idt.stats().flips > 1000);
  CHECK(idt.stats().non_delaunay_edges == 0);
  CHECK(plain.stats().flips == 0);
  const int s = 20 + 20 * 41;
  const Eigen::VectorXd e = euclidean_from(m, s);
  const double rel_idt = relative_mean_error(idt.distances_from(s), e);
  const double rel_plain = relative_mean_error(plain.distances_from(s), e);
  INFO("relative mean error: intrinsic Delaunay " << rel_idt << ", plain cotan " << rel_plain);
  // measured: 3160 flips; intrinsic Delaunay 0.0092 (CGAL's intrinsic Delaunay mode 0.011), plain
  // cotan 0.142. (At shear 6, slivers along the long slanted boundary edges, which no flip can
  // remove, make both ours (0.21) and CGAL's (0.65) fail at t = h^2; t = 8 h^2 gives 0.009.)
  CHECK(rel_idt < 0.05);
  CHECK(rel_idt < 0.5 * rel_plain);
}

TEST_CASE("heat geodesics: as close to CGAL exact as CGAL's heat method", "[heat_geodesics]") {
  const Mesh m = procedural::creature(3, 0.4, -0.3, 0.5);
  const GeodesicSolver exact(m, GeodesicMethod::Exact);
  const GeodesicSolver cgal(m, GeodesicMethod::HeatIntrinsicDelaunay);
  const HeatGeodesics ours(m);
  for (int s : {0, 123, 400}) {
    const Eigen::VectorXd e = exact.distances_from(s);
    const double rel = relative_mean_error(ours.distances_from(s), e);
    const double rel_cgal = relative_mean_error(cgal.distances_from(s), e);
    INFO("source " << s << ": ours vs exact " << rel << ", CGAL heat vs exact " << rel_cgal);
    // measured: ours 0.0382 / 0.0347 at sources 0 / 400, CGAL 0.0376 / 0.0341 (a coarse mesh)
    CHECK(rel < 0.05);
    CHECK(rel < 1.1 * rel_cgal + 1e-3);
  }
}

TEST_CASE("heat geodesics: TOSCA cat0 (5k) against exact", "[heat_geodesics][data]") {
  const std::string path = sc_test::shared_data("tosca_r5k/meshes/cat0.off.gz");
  if (path.empty()) SC_SKIP("../shared/data not found");
  Mesh m = read_mesh(path);
  orient_faces_consistently(m, path);
  const GeodesicSolver exact(m, GeodesicMethod::Exact);
  const GeodesicSolver cgal(m, GeodesicMethod::HeatIntrinsicDelaunay);
  const HeatGeodesics ours(m);
  HeatGeodesicsOptions no_flips;
  no_flips.intrinsic_delaunay = false;
  const HeatGeodesics plain(m, no_flips);
  for (int s : {0, 2500}) {
    const Eigen::VectorXd e = exact.distances_from(s);
    const double rel = relative_mean_error(ours.distances_from(s), e);
    const double rel_cgal = relative_mean_error(cgal.distances_from(s), e);
    const double rel_plain = relative_mean_error(plain.distances_from(s), e);
    INFO("source " << s << ": ours vs exact " << rel << ", CGAL heat (intrinsic Delaunay) vs exact " << rel_cgal
                   << ", ours without flips " << rel_plain);
    CHECK(rel < 0.03);
    CHECK(rel < 1.1 * rel_cgal + 1e-3);
    // without flips the far heat turns negative on some faces; their direction must come from the
    // fallback level (measured 0.028 with it, 0.43 when negative heat was used as it is)
    CHECK(rel_plain < 0.06);
  }
}

TEST_CASE("heat geodesics: d(a, b) is close to d(b, a)", "[heat_geodesics]") {
  const Mesh m = procedural::tube(40, 24);
  std::vector<int> sources;
  for (int i = 0; i < 20; ++i) sources.push_back((i * 97 + 5) % static_cast<int>(m.num_vertices()));
  const Eigen::MatrixXd D = HeatGeodesics(m).distances_from(sources, 2);
  Eigen::MatrixXd S(20, 20);
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) S(i, j) = D(i, sources[static_cast<size_t>(j)]);
  const double asym = (S - S.transpose()).cwiseAbs().maxCoeff() / S.maxCoeff();
  INFO("max |d(a,b) - d(b,a)| / max d = " << asym);
  CHECK(asym < 0.03);
}

TEST_CASE("heat geodesics: units and rigid motions do not change the distances", "[heat_geodesics]") {
  const Mesh m = procedural::icosphere(3);
  const Eigen::VectorXd ref = HeatGeodesics(m).distances_from(10);
  for (double s : {1e-150, 1e-4, 1e4, 1e150}) {
    Mesh scaled = m;
    scaled.V *= s;
    scaled.V.col(0).array() += 3.0 * s;
    const Eigen::VectorXd d = HeatGeodesics(scaled).distances_from(10);
    INFO("scale " << s);
    REQUIRE(d.allFinite());
    CHECK((d / s - ref).cwiseAbs().maxCoeff() < 1e-9 * ref.maxCoeff());
  }
  // The open tube of docs/robustness.md bug 4 (near-cocircular quads): CGAL's intrinsic
  // Delaunay distances differ by up to 0.064 between the tube and its rigid copy.
  Mesh tube = procedural::articulated_tube(16, 10, 0.3, -0.4);
  const Mesh moved = procedural::rigidly_moved(
      tube, Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
      Eigen::Vector3d(0.3, -1, 2));
  const HeatGeodesics a(tube), b(moved);
  for (int s = 0; s < tube.num_vertices(); s += 7) {
    const double diff = (a.distances_from(s) - b.distances_from(s)).cwiseAbs().maxCoeff();
    INFO("source " << s << ": max difference " << diff);
    CHECK(diff < 1e-9);
  }
}

TEST_CASE("heat geodesics: other components get +infinity", "[heat_geodesics]") {
  const Mesh a = procedural::icosphere(2);  // 162 vertices
  Mesh b = procedural::grid(8, 6, 1, 1);    // 48 vertices, open
  b.V.col(0).array() += 5.0;
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows() + 2, 3);
  m.V << a.V, b.V, Eigen::MatrixXd::Constant(2, 3, 7.0);
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  const int na = 162, nb = 48;
  const double inf = std::numeric_limits<double>::infinity();
  const HeatGeodesics solver(m);
  CHECK(solver.num_components() == 4);
  const Eigen::MatrixXd D = solver.distances_from({5, na + 7, na + nb, na + nb + 1}, 2);
  CHECK_FALSE(D.hasNaN());
  CHECK(D.row(0).head(na).allFinite());
  CHECK((D.row(0).tail(nb + 2).array() == inf).all());
  CHECK((D.row(1).head(na).array() == inf).all());
  CHECK(D.row(1).segment(na, nb).allFinite());
  CHECK(D.row(1).segment(na, nb).maxCoeff() > 0.5);
  CHECK((D.row(1).tail(2).array() == inf).all());
  CHECK(D(2, na + nb) == 0.0);
  CHECK((D.row(2).head(na + nb).array() == inf).all());
  CHECK(D(2, na + nb + 1) == inf);
  CHECK(D(3, na + nb + 1) == 0.0);
  CHECK((D.row(0).head(na).transpose() - HeatGeodesics(a).distances_from(5)).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("heat geodesics: blocks and threads give the single-source rows", "[heat_geodesics]") {
  const Mesh m = procedural::icosphere(3);
  std::vector<int> sources;
  for (int i = 0; i < 21; ++i) sources.push_back((i * 31) % 642);
  sources.push_back(3);
  sources.push_back(3);
  for (int block : {1, 3, 8, 16}) {
    HeatGeodesicsOptions o;
    o.block_size = block;
    const HeatGeodesics solver(m, o);
    for (int threads : {1, 2}) {
      const Eigen::MatrixXd D = solver.distances_from(sources, threads);
      REQUIRE(D.rows() == static_cast<Eigen::Index>(sources.size()));
      REQUIRE(D.cols() == m.num_vertices());
      for (size_t i = 0; i < sources.size(); ++i) {
        const Eigen::VectorXd single = solver.distances_from(sources[i]);
        INFO("block " << block << ", threads " << threads << ", row " << i);
        CHECK((D.row(static_cast<Eigen::Index>(i)).transpose() - single).cwiseAbs().maxCoeff() < 1e-12);
      }
    }
  }
}

TEST_CASE("heat geodesics: bad sources and options are rejected", "[heat_geodesics]") {
  const Mesh m = procedural::icosphere(1);
  const HeatGeodesics solver(m);
  CHECK_THROWS_AS(solver.distances_from(std::vector<int>{}), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(-1), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(static_cast<int>(m.num_vertices())), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(std::vector<int>{0, 42}), InvalidInputError);
  CHECK_THROWS_AS(solver.distances_from(std::vector<int>{0}, -1), InvalidInputError);
  HeatGeodesicsOptions o;
  o.time_factor = 0;
  CHECK_THROWS_AS(HeatGeodesics(m, o), InvalidInputError);
  o = {};
  o.block_size = 0;
  CHECK_THROWS_AS(HeatGeodesics(m, o), InvalidInputError);
  Mesh bad = m;
  bad.F(3, 1) = 100;
  CHECK_THROWS_AS(HeatGeodesics(bad), InvalidInputError);
  bad = m;
  bad.F(3, 1) = bad.F(3, 0);
  CHECK_THROWS_AS(HeatGeodesics(bad), InvalidInputError);
  bad = m;
  std::swap(bad.F(7, 1), bad.F(7, 2));
  CHECK_THROWS_AS(HeatGeodesics(bad), InvalidInputError);
  CHECK_THROWS_AS(HeatGeodesics(Mesh()), InvalidInputError);
}

TEST_CASE("heat geodesics: degenerate faces are mollified, not fatal", "[heat_geodesics]") {
  // a grid with one row of vertices moved onto the row below's edges: zero-area faces
  Mesh m = procedural::grid(11, 11, 1.0, 1.0);
  for (int i = 0; i < 11; ++i) m.V(5 * 11 + i, 1) = m.V(4 * 11 + i, 1) + (i % 2 ? 1e-17 : 0.0);
  const HeatGeodesics solver(m);
  CHECK(solver.stats().max_mollify_epsilon > 0);
  const Eigen::VectorXd d = solver.distances_from(0);
  CHECK(d.allFinite());
  CHECK(d.maxCoeff() < 2.0);
}

TEST_CASE("heat geodesics: no underflow failure on long strips", "[heat_geodesics]") {
  // 1000 by 2: CGAL's heat kernel underflows before the far end (it falls back to exact there);
  // ours keeps u representable with its 2^800 right-hand side.
  {
    const Mesh m = procedural::grid(1000, 2, 999.0, 1.0);
    const HeatGeodesics solver(m);
    const Eigen::VectorXd d = solver.distances_from(0);
    const Eigen::VectorXd e = euclidean_from(m, 0);
    INFO("1000 x 2: relative mean error " << relative_mean_error(d, e) << ", fallbacks "
                                          << solver.num_fallback_solves());
    REQUIRE(d.allFinite());
    CHECK(solver.num_fallback_solves() == 0);
    CHECK(relative_mean_error(d, e) < 0.01);
  }
  // 4000 by 2: beyond even that range; the far faces take a larger time step
  {
    const Mesh m = procedural::grid(4000, 2, 3999.0, 1.0);
    const HeatGeodesics solver(m);
    const Eigen::VectorXd d = solver.distances_from(0);
    const Eigen::VectorXd e = euclidean_from(m, 0);
    INFO("4000 x 2: relative mean error " << relative_mean_error(d, e) << ", max abs error "
                                          << (d - e).cwiseAbs().maxCoeff());
    REQUIRE(d.allFinite());
    CHECK(solver.num_fallback_solves() == 1);
    CHECK(relative_mean_error(d, e) < 0.01);
  }
  // concurrent queries that all need the fallback level, before it exists: built once, under a
  // lock; the rows equal single queries
  {
    const Mesh m = procedural::grid(4000, 2, 3999.0, 1.0);
    HeatGeodesicsOptions o;
    o.block_size = 1;
    const HeatGeodesics solver(m, o);
    const std::vector<int> sources = {0, 1, 4000, 4001, 2, 3};
    const Eigen::MatrixXd D = solver.distances_from(sources, 2);
    CHECK(solver.num_fallback_solves() == 6);
    for (size_t i = 0; i < sources.size(); ++i)
      CHECK((D.row(static_cast<Eigen::Index>(i)).transpose() - solver.distances_from(sources[i])).cwiseAbs().maxCoeff() <
            1e-12);
  }
}
