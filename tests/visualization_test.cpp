// Colors for looking at a map (visualization.h): the position coloring's known values and range,
// and the transfer of colors through known maps (permutation, many-to-one, unmatched -1).
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/visualization.h>

#include <catch2/catch.hpp>

#include <numeric>
#include <random>

using namespace spectral_corr;

namespace {

/// Points only (transfer_colors and position_colors read no faces).
Mesh points(const Eigen::MatrixXd& V) {
  Mesh m;
  m.V = V;
  return m;
}

}  // namespace

TEST_CASE("position colors: known values on a grid, a flat axis gives its lowest color", "[visualization]") {
  // 5 by 3 vertices over [0, 4] x [0, 2], z = 0: u_x = i/4 and u_y = j/2, each channel 0.15 + 0.7 u
  const Mesh g = procedural::grid(5, 3, 4.0, 2.0);
  const Eigen::MatrixXd C = position_colors(g);
  REQUIRE(C.rows() == g.num_vertices());
  REQUIRE(C.cols() == 3);
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 5; ++i) {
      INFO("vertex (" << i << ", " << j << ")");
      const Eigen::Index v = j * 5 + i;
      CHECK(C(v, 0) == Approx(0.15 + 0.7 * i / 4.0).margin(1e-6));
      CHECK(C(v, 1) == Approx(0.15 + 0.7 * j / 2.0).margin(1e-6));
      CHECK(C(v, 2) == Approx(0.15).margin(1e-12));  // no extent along z: no division by zero
    }
}

TEST_CASE("position colors: in [0, 1], finite, and independent of position and size", "[visualization]") {
  const Mesh m = procedural::lobed_blob(3);
  const Eigen::MatrixXd C = position_colors(m);
  REQUIRE(C.rows() == m.num_vertices());
  CHECK(C.allFinite());
  CHECK(C.minCoeff() >= 0.0);
  CHECK(C.maxCoeff() <= 1.0);
  // the vertex lowest along an axis gets 0.15 in that channel, the highest 0.85 (u = 0 and 1)
  for (int c = 0; c < 3; ++c) {
    Eigen::Index lo, hi;
    m.V.col(c).minCoeff(&lo);
    m.V.col(c).maxCoeff(&hi);
    CHECK(C(lo, c) == Approx(0.15).margin(1e-6));
    CHECK(C(hi, c) == Approx(0.85).margin(1e-6));
  }
  // smooth: along every edge each channel changes by at most 0.7 |dx_c| / extent_c (no bands)
  const Eigen::RowVector3d ext = m.V.colwise().maxCoeff() - m.V.colwise().minCoeff();
  for (Eigen::Index f = 0; f < m.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      for (int c = 0; c < 3; ++c)
        CHECK(std::abs(C(a, c) - C(b, c)) <= 0.7 * std::abs(m.V(a, c) - m.V(b, c)) / ext(c) + 1e-12);
    }
  Mesh moved = m;
  moved.V = (m.V * 250.0).rowwise() + Eigen::RowVector3d(-3, 7, 1e3);
  CHECK((position_colors(moved) - C).cwiseAbs().maxCoeff() < 1e-9);
}

TEST_CASE("transfer colors: through a vertex permutation each target vertex gets its source's color",
          "[visualization]") {
  const Mesh src = procedural::icosphere(2);
  Eigen::VectorXi perm(src.num_vertices());
  std::iota(perm.data(), perm.data() + perm.size(), 0);
  std::mt19937 rng(3);
  std::shuffle(perm.data(), perm.data() + perm.size(), rng);
  const Mesh dst = procedural::permuted(src, perm);  // dst vertex i is src vertex perm(i)
  VertexMap map(src.num_vertices());
  for (Eigen::Index i = 0; i < perm.size(); ++i) map(perm(i)) = static_cast<int>(i);
  const Eigen::MatrixXd C = position_colors(src);
  const Eigen::MatrixXd T = transfer_colors(C, map, dst);
  REQUIRE(T.rows() == dst.num_vertices());
  for (Eigen::Index i = 0; i < T.rows(); ++i) CHECK(T.row(i) == C.row(perm(i)));
  // and through the identity onto the mesh itself, the same colors
  const int n = static_cast<int>(src.num_vertices());
  CHECK(transfer_colors(C, VertexMap(Eigen::VectorXi::LinSpaced(n, 0, n - 1)), src) == C);
}

TEST_CASE("transfer colors: mean of the sources mapped together, unmatched (-1) and out-of-range entries "
          "ignored, unreached targets colored like the nearest reached one",
          "[visualization]") {
  Eigen::MatrixXd src_colors(6, 3);
  src_colors << 1, 0, 0,   // 0 -> target 0
      0, 0, 1,             // 1 -> target 4
      0, 1, 0,             // 2 unmatched
      0, 1, 1,             // 3 -> index 7, outside the target
      0, 0, 0,             // 4 -> target 4 (with 1: the mean)
      1, 1, 0;             // 5 unmatched
  VertexMap map(6);
  map << 0, 4, -1, 7, 4, -1;
  Eigen::MatrixXd tv(6, 3);  // six target points on a line, x = 0 .. 5
  for (int i = 0; i < 6; ++i) tv.row(i) << i, 0, 0;
  const Eigen::MatrixXd T = transfer_colors(src_colors, map, points(tv));
  REQUIRE(T.rows() == 6);
  const Eigen::RowVector3d red(1, 0, 0), half_blue(0, 0, 0.5);
  CHECK(T.row(0) == red);
  CHECK(T.row(4) == half_blue);
  CHECK(T.row(1) == red);        // nearest reached: target 0
  CHECK(T.row(3) == half_blue);  // nearest reached: target 4
  CHECK(T.row(5) == half_blue);
  CHECK(T.row(2) == red);        // 2 from both targets 0 and 4: the tie goes to the lower index
  // no green anywhere: the unmatched and the out-of-range sources contributed nothing
  CHECK(T.col(1).maxCoeff() == 0.0);
}

TEST_CASE("transfer colors: a map that reaches nothing gives uniform grey", "[visualization]") {
  const Mesh dst = procedural::icosphere(1);
  const Eigen::MatrixXd C = Eigen::MatrixXd::Constant(10, 3, 0.9);
  const Eigen::MatrixXd T = transfer_colors(C, VertexMap::Constant(10, -1), dst);
  REQUIRE(T.rows() == dst.num_vertices());
  CHECK((T.array() == 0.5).all());
}
