// match_many.h: every pair equals match() on its meshes whatever the number of jobs; each
// shape is prepared once; a bad shape fails only the pairs that use it.
#include <spectral_corr/match_many.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include <atomic>
#include <limits>
#include <mutex>
#include <vector>

using namespace spectral_corr;

namespace {
PipelineOptions small_options() {
  PipelineOptions o;
  o.num_samples = 40;
  o.threads = 2;
  return o;
}
std::vector<Mesh> three_shapes() {
  return {procedural::articulated_blob(3, 0.3, -0.2), procedural::articulated_blob(3, -0.5, 0.4),
          procedural::articulated_blob(3, 0.1, 0.6)};
}
Eigen::MatrixXi all_ordered_pairs(int n) {
  Eigen::MatrixXi p(n * (n - 1), 2);
  int row = 0;
  for (int s = 0; s < n; ++s)
    for (int d = 0; d < n; ++d)
      if (s != d) p.row(row++) << s, d;
  return p;
}
}  // namespace

TEST_CASE("match_many: every pair equals match(), with 1 or 2 jobs", "[match_many]") {
  const std::vector<Mesh> shapes = three_shapes();
  const PipelineOptions o = small_options();
  const Eigen::MatrixXi pairs = all_ordered_pairs(3);
  for (int jobs : {1, 2}) {
    ManyPairsOptions many;
    many.jobs = jobs;
    const std::vector<PairOutcome> out = match_many(shapes, pairs, o, many);
    REQUIRE(out.size() == 6);
    for (int p = 0; p < 6; ++p) {
      INFO("jobs " << jobs << ", pair " << p << ": " << out[p].message);
      REQUIRE(out[p].ok());
      CHECK(out[p].pair == p);
      const MatchResult single = match(shapes[pairs(p, 0)], shapes[pairs(p, 1)], o);
      CHECK((out[p].result.map.array() == single.map.array()).all());
      CHECK(out[p].result.base_dst == single.base_dst);
    }
  }
}

TEST_CASE("match_many prepares each shape once and drops it after its last pair", "[match_many]") {
  const std::vector<Mesh> shapes = three_shapes();
  const PipelineOptions o = small_options();
  std::vector<std::pair<int, int>> pairs = {{0, 1}, {0, 2}, {1, 2}, {2, 1}, {0, 0}};
  std::mutex m;
  std::vector<int> prepared(3, 0);
  std::vector<std::weak_ptr<const PreparedShape>> made(3);
  auto prepare = [&](int i) {
    auto s = std::make_shared<const PreparedShape>(prepare_shape(shapes[i], o));
    std::lock_guard<std::mutex> lock(m);
    ++prepared[i];
    made[i] = s;
    return s;
  };
  std::vector<int> finished;
  ManyPairsOptions many;
  many.jobs = 1;  // in list order: shape 0 is no longer needed after the last pair that uses it
  match_many(3, pairs, prepare, o, [&](PairOutcome&& out) {
    REQUIRE(out.ok());
    finished.push_back(out.pair);
    if (out.pair == 2) CHECK_FALSE(made[0].expired());  // pair 4 still needs shape 0
    if (out.pair == 3) CHECK(made[1].expired());        // shape 1's last pair was this one
  }, many);
  CHECK(prepared == std::vector<int>{1, 1, 1});
  CHECK(finished == std::vector<int>{0, 1, 2, 3, 4});
  for (const auto& w : made) CHECK(w.expired());
}

TEST_CASE("match_many: a bad shape fails only the pairs that use it", "[match_many]") {
  std::vector<Mesh> shapes = three_shapes();
  shapes.push_back(shapes[0]);
  shapes[3].V(5, 1) = std::numeric_limits<double>::infinity();
  const PipelineOptions o = small_options();
  Eigen::MatrixXi pairs(4, 2);
  pairs << 0, 1, 3, 1, 1, 3, 2, 0;
  const std::vector<PairOutcome> out = match_many(shapes, pairs, o);
  CHECK(out[0].ok());
  CHECK(out[3].ok());
  for (int p : {1, 2}) {
    CHECK(out[p].error == PairError::InvalidInput);
    CHECK_THAT(out[p].message, Catch::Contains("shape 3"));
  }
  Eigen::MatrixXi out_of_range(1, 2);
  out_of_range << 0, 4;
  CHECK_THROWS_AS(match_many(shapes, out_of_range, o), InvalidInputError);
}

TEST_CASE("match_many: once cancelled, no further pair starts", "[match_many]") {
  const std::vector<Mesh> shapes = three_shapes();
  std::atomic<bool> cancel{false};
  ManyPairsOptions many;
  many.jobs = 1;
  many.cancel = &cancel;
  std::vector<PairError> errors;
  auto prepare = [&](int i) { return std::make_shared<const PreparedShape>(prepare_shape(shapes[i], small_options())); };
  match_many(3, {{0, 1}, {1, 2}, {2, 0}}, prepare, small_options(), [&](PairOutcome&& out) {
    errors.push_back(out.error);
    cancel = true;
  }, many);
  CHECK(errors == std::vector<PairError>{PairError::None, PairError::Cancelled, PairError::Cancelled});
}

TEST_CASE("match_many: with cancel_running a running pair stops at its next stage", "[match_many]") {
  const std::vector<Mesh> shapes = three_shapes();
  std::atomic<bool> cancel{false};
  ManyPairsOptions many;
  many.jobs = 1;
  many.cancel = &cancel;
  many.cancel_running = true;
  PipelineOptions o = small_options();
  std::vector<std::string> stages;
  o.progress = [&](const std::string& line) {
    stages.push_back(line);
    if (line.find("dense map") != std::string::npos) cancel = true;  // from inside the first pair
  };
  std::vector<PairError> errors;
  auto prepare = [&](int i) { return std::make_shared<const PreparedShape>(prepare_shape(shapes[i], o)); };
  match_many(3, {{0, 1}, {1, 2}}, prepare, o, [&](PairOutcome&& out) { errors.push_back(out.error); }, many);
  CHECK(errors == std::vector<PairError>{PairError::Cancelled, PairError::Cancelled});
  REQUIRE_FALSE(stages.empty());
  CHECK(stages.back().find("dense map") != std::string::npos);  // no stage after it started
}
