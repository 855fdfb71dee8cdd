// Anchor refinement (refinement.h) on exact data: a flat grid, whose geodesics are its Euclidean
// distances (sc_test::EuclideanSolver), matched to an isometric copy with its vertices permuted,
// so the true image of source vertex v is target vertex inverse(v), not v.
#include <spectral_corr/exceptions.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/refinement.h>

#include <catch2/catch.hpp>

#include "test_helpers.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <random>
#include <vector>

using namespace spectral_corr;
using sc_test::EuclideanSolver;

namespace {

constexpr int kN = 21;         // kN by kN grid vertices
constexpr double kH = 0.1;     // grid spacing: the grid spans [0, 2] x [0, 2]

/// The source grid, its target (rotated, moved, vertices permuted) and the ground truth.
struct Fixture {
  Mesh src, dst;
  Eigen::VectorXi truth;  ///< #V: target vertex of each source vertex
  std::vector<int> anchors_src;
  Fixture() {
    src = procedural::grid(kN, kN, (kN - 1) * kH, (kN - 1) * kH);
    Eigen::VectorXi perm(src.num_vertices());
    std::iota(perm.data(), perm.data() + perm.size(), 0);
    std::mt19937 rng(5);
    std::shuffle(perm.data(), perm.data() + perm.size(), rng);
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
    dst = procedural::permuted(procedural::rigidly_moved(src, R, Eigen::Vector3d(1, -2, 0.5)), perm);
    truth.resize(perm.size());
    for (Eigen::Index i = 0; i < perm.size(); ++i) truth(perm(i)) = static_cast<int>(i);  // dst i is src perm(i)
    for (int j = 0; j < kN; j += 3)
      for (int i = 0; i < kN; i += 3) anchors_src.push_back(j * kN + i);  // 7 x 7 anchors, 0.3 apart
  }
  /// Target vertex of source grid cell (i + di, j + dj) for the anchor at source vertex v (clamped).
  int displaced_image(int v, int di, int dj) const {
    const int i = std::clamp(v % kN + di, 0, kN - 1), j = std::clamp(v / kN + dj, 0, kN - 1);
    return truth(j * kN + i);
  }
  /// Distance (in the source's metric) between the images of two target vertices.
  double target_distance(int w1, int w2) const { return (dst.V.row(w1) - dst.V.row(w2)).norm(); }
};

Eigen::MatrixXd rows_of(const EuclideanSolver& solver, const std::vector<int>& sources) {
  Eigen::MatrixXd rows(static_cast<Eigen::Index>(sources.size()), solver.num_vertices());
  for (size_t k = 0; k < sources.size(); ++k)
    rows.row(static_cast<Eigen::Index>(k)) = solver.distances_from(sources[k]).transpose();
  return rows;
}

/// Rounds of refinement as the pipeline runs them: each round recomputes the target rows of the
/// anchors that moved. Returns the anchor images after every round (index 0: the input).
std::vector<std::vector<int>> refine_rounds(const Fixture& f, std::vector<int> images, double radius, int rounds,
                                            const RefinementOptions& opt = {}) {
  const EuclideanSolver src_solver(f.src.V), dst_solver(f.dst.V);
  const Eigen::MatrixXd src_rows = rows_of(src_solver, f.anchors_src);
  std::vector<std::vector<int>> history = {images};
  for (int r = 0; r < rounds; ++r) {
    images = refine_anchor_images(src_rows, f.anchors_src, rows_of(dst_solver, images), images, radius, opt);
    history.push_back(images);
  }
  return history;
}

}  // namespace

TEST_CASE("refinement: exact anchors are a fixed point", "[refinement]") {
  const Fixture f;
  std::vector<int> exact;
  for (int v : f.anchors_src) exact.push_back(f.truth(v));
  const auto history = refine_rounds(f, exact, 0.3, 1);
  CHECK(history[1] == exact);
}

TEST_CASE("refinement: anchors displaced by one or two vertices move back to the truth", "[refinement]") {
  const Fixture f;
  std::vector<int> images;
  for (int v : f.anchors_src) images.push_back(f.truth(v));
  // 8 of the 49 anchors off by up to two grid steps (0.1 to 0.28; the search radius is 1.5 * 0.3)
  const std::vector<std::array<int, 3>> offsets = {{0, 2, 0},  {5, 0, 1}, {9, 1, 1},   {16, -2, 1},
                                                   {24, 1, -2}, {30, -1, 0}, {38, 2, 2}, {45, 0, 2}};
  for (const auto& o : offsets) {
    const size_t k = static_cast<size_t>(o[0]);
    images[k] = f.displaced_image(f.anchors_src[k], o[1], o[2]);
  }
  const auto history = refine_rounds(f, images, 0.3, 3);
  for (const auto& o : offsets) {
    const size_t k = static_cast<size_t>(o[0]);
    const int truth = f.truth(f.anchors_src[k]);
    INFO("anchor " << k << " displaced by (" << o[1] << ", " << o[2] << ")");
    const double before = f.target_distance(history[0][k], truth), after = f.target_distance(history[1][k], truth);
    CHECK(before > 0.05);
    CHECK(after < before);  // the first round already moves every displaced anchor towards its image
  }
  std::vector<int> exact;
  for (int v : f.anchors_src) exact.push_back(f.truth(v));
  // after three rounds every anchor is exact (the first round may pull a correct neighbour of a
  // displaced anchor off by a step; the next rounds, with better voters, put it back)
  CHECK(history[3] == exact);
}

TEST_CASE("refinement: a far displacement comes back step by step, each step within the search radius",
          "[refinement]") {
  const Fixture f;
  std::vector<int> images;
  for (int v : f.anchors_src) images.push_back(f.truth(v));
  const size_t k = 24;  // the centre anchor, 4 grid steps (0.4) off
  images[k] = f.displaced_image(f.anchors_src[k], 4, 0);
  RefinementOptions opt;
  opt.search_factor = 1.5;
  const double radius = 0.1, search = opt.search_factor * radius;
  const auto history = refine_rounds(f, images, radius, 6, opt);
  const int truth = f.truth(f.anchors_src[k]);
  for (size_t r = 1; r < history.size(); ++r) {
    INFO("round " << r);
    CHECK(f.target_distance(history[r][k], history[r - 1][k]) <= search + 1e-12);
    if (history[r - 1][k] != truth)
      CHECK(f.target_distance(history[r][k], truth) < f.target_distance(history[r - 1][k], truth));
  }
  CHECK(history.back()[k] == truth);
}

TEST_CASE("refinement: anchor lists of different lengths are rejected", "[refinement]") {
  const Fixture f;
  const EuclideanSolver src_solver(f.src.V), dst_solver(f.dst.V);
  std::vector<int> images;
  for (int v : f.anchors_src) images.push_back(f.truth(v));
  const Eigen::MatrixXd src_rows = rows_of(src_solver, f.anchors_src), dst_rows = rows_of(dst_solver, images);
  const std::vector<int> short_src(f.anchors_src.begin(), f.anchors_src.end() - 1);
  const std::vector<int> short_dst(images.begin(), images.end() - 1);
  const Eigen::MatrixXd short_rows = dst_rows.topRows(dst_rows.rows() - 1);
  CHECK_THROWS_AS(refine_anchor_images(src_rows, short_src, dst_rows, images, 0.3), InvalidInputError);
  CHECK_THROWS_WITH(refine_anchor_images(src_rows, short_src, dst_rows, images, 0.3),
                    Catch::Matchers::Contains("anchor lists differ in length"));
  CHECK_THROWS_AS(refine_anchor_images(src_rows, f.anchors_src, short_rows, images, 0.3), InvalidInputError);
  CHECK_THROWS_AS(refine_anchor_images(src_rows, f.anchors_src, dst_rows, short_dst, 0.3), InvalidInputError);
  CHECK_NOTHROW(refine_anchor_images(src_rows, f.anchors_src, dst_rows, images, 0.3));
}

TEST_CASE("refinement: fewer than 4 anchors are returned as they are", "[refinement]") {
  const Fixture f;
  const EuclideanSolver src_solver(f.src.V), dst_solver(f.dst.V);
  const std::vector<int> src = {0, 10, 200};
  const std::vector<int> wrong = {f.truth(1), f.truth(11), f.truth(201)};  // each one vertex off
  const std::vector<int> out =
      refine_anchor_images(rows_of(src_solver, src), src, rows_of(dst_solver, wrong), wrong, 0.3);
  CHECK(out == wrong);  // too few voters to multilaterate
}

TEST_CASE("refine_anchors: the driver runs rounds until no anchor moves, with fresh scaled rows", "[refinement]") {
  const Fixture f;
  const EuclideanSolver src_solver(f.src.V), dst_solver(f.dst.V);
  std::vector<int> exact, images;
  for (int v : f.anchors_src) exact.push_back(f.truth(v));
  images = exact;
  images[5] = f.displaced_image(f.anchors_src[5], 0, 1);
  images[30] = f.displaced_image(f.anchors_src[30], -1, 0);
  const double scale = 1.0;  // isometric copy
  MatchedAnchors start;
  start.src_vertex = f.anchors_src;
  start.dst_vertex = images;
  start.src_rows = rows_of(src_solver, f.anchors_src);
  start.dst_rows = rows_of(dst_solver, images) * scale;
  RefinementOptions opt;
  opt.iterations = 10;
  std::vector<std::string> lines;
  const MatchedAnchors out = refine_anchors(start, dst_solver, scale, 0.3, opt, 2,
                                            [&](const std::string& s) { lines.push_back(s); });
  CHECK(out.dst_vertex == exact);
  CHECK(out.src_vertex == f.anchors_src);
  // the rows belong to the final images (recomputed for every anchor that moved)
  CHECK((out.dst_rows - rows_of(dst_solver, exact)).cwiseAbs().maxCoeff() < 1e-12);
  // it stopped early: the round after the last move found nothing to move
  CHECK(out.refinement_rounds >= 1);
  CHECK(out.refinement_rounds < opt.iterations);
  CHECK(static_cast<int>(lines.size()) == out.refinement_rounds + 1);
  CHECK(lines.front() == "refining anchors, round 1/10");

  opt.iterations = 0;  // off: nothing moves
  const MatchedAnchors off = refine_anchors(start, dst_solver, scale, 0.3, opt, 1, nullptr);
  CHECK(off.dst_vertex == images);
  CHECK(off.refinement_rounds == 0);
}

TEST_CASE("matched_anchors gathers vertices and rows of base pairs, distance_rows equals single queries",
          "[refinement]") {
  const Fixture f;
  const EuclideanSolver src_solver(f.src.V), dst_solver(f.dst.V);
  const std::vector<int> src_base = {0, 7, 100, 440}, dst_base = {3, 50, 60, 70};
  const Eigen::MatrixXd src_rows = distance_rows(src_solver, src_base, 2), dst_rows = distance_rows(dst_solver, dst_base, 0);
  CHECK((src_rows - rows_of(src_solver, src_base)).cwiseAbs().maxCoeff() == 0.0);
  CHECK((dst_rows - rows_of(dst_solver, dst_base)).cwiseAbs().maxCoeff() == 0.0);
  // base pairs (2 -> 1) and (0 -> 3), target rows scaled by 0.5
  const MatchedAnchors a = matched_anchors({2, 0}, {1, 3}, src_base, src_rows, dst_base, dst_rows, 0.5);
  CHECK(a.src_vertex == std::vector<int>{100, 0});
  CHECK(a.dst_vertex == std::vector<int>{50, 70});
  CHECK((a.src_rows.row(0) - src_rows.row(2)).cwiseAbs().maxCoeff() == 0.0);
  CHECK((a.dst_rows.row(1) - 0.5 * dst_rows.row(3)).cwiseAbs().maxCoeff() == 0.0);
  CHECK_THROWS_AS(matched_anchors({0, 1}, {0}, src_base, src_rows, dst_base, dst_rows, 1.0), InvalidInputError);
}
