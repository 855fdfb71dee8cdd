// Same inputs, options and seed: a byte-identical MAP, across runs and across thread counts
// (issue 4). Runs the built CLI (SC_BIN_DIR) as a child process on a generated pair.
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "cli_run.h"
#include "test_files.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace sc = spectral_corr;
namespace fs = std::filesystem;

namespace {

using sc_test::read_file;
struct TempDir : sc_test::TempDir {
  TempDir() : sc_test::TempDir("sc_determinism") {}
};

/// Run the CLI (quiet runs: -q is in the arguments) and require exit 0, showing stderr otherwise.
void require_success(const std::vector<std::string>& args) {
  const sc_test::RunResult r = sc_test::run_cli(args);
  INFO(r.describe());
  REQUIRE(r.ok());
}

/// The generated pair every test here matches: a bent tube in two poses, written into \p dir.
struct TubePair {
  std::string src, dst;
};
TubePair write_tube_pair(const TempDir& dir, int rings, int segments) {
  TubePair p{dir / "tube_a.off", dir / "tube_b.off"};
  sc::write_mesh(p.src, sc::procedural::articulated_tube(rings, segments, 0.3, -0.4));
  sc::write_mesh(p.dst, sc::procedural::articulated_tube(rings, segments, -0.5, 0.6));
  return p;
}

}  // namespace

TEST_CASE("same inputs and seed give a byte-identical map across runs and thread counts", "[cli][determinism]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const TubePair tubes = write_tube_pair(dir, 30, 20);
  const std::string &src = tubes.src, &dst = tubes.dst;
  const std::vector<std::string> common = {src, dst, "-q", "-n", "120"};

  auto run = [&](const std::string& name, const std::vector<std::string>& extra) {
    std::vector<std::string> args = common;
    args.insert(args.end(), {"-o", dir / (name + ".map"), "--base-map", dir / (name + ".base")});
    args.insert(args.end(), extra.begin(), extra.end());
    require_success(args);
    return std::make_pair(read_file(dir / (name + ".map")), read_file(dir / (name + ".base")));
  };
  const auto t1a = run("t1a", {"-s", "7", "-t", "1"});
  const auto t1b = run("t1b", {"-s", "7", "-t", "1"});
  const auto t2 = run("t2", {"-s", "7", "-t", "2"});
  const auto t2b = run("t2b", {"-s", "7", "-t", "2"});

  REQUIRE(t1a.first.size() > 1000);  // 602 lines
  CHECK(t1a.first == t1b.first);
  CHECK(t1a.second == t1b.second);
  CHECK(t1a.first == t2.first);
  CHECK(t1a.second == t2.second);
  CHECK(t2.first == t2b.first);

  // the seed matters (it picks the first base vertex): another seed still gives a full map
  const auto s8 = run("s8", {"-s", "8", "-t", "2"});
  CHECK(s8.first.size() > 1000);
  CHECK(s8.first.find("seed=8") != std::string::npos);
}

TEST_CASE("determinism also holds for the exact geodesics and the paper mode", "[cli][determinism]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const TubePair tubes = write_tube_pair(dir, 16, 10);
  const std::string &src = tubes.src, &dst = tubes.dst;
  for (const std::vector<std::string>& variant :
       {std::vector<std::string>{"-g", "exact"}, std::vector<std::string>{"--paper"},
        std::vector<std::string>{"-g", "heat-direct", "--neighbourhood", "3"}}) {
    std::string maps[2];
    for (int t = 0; t < 2; ++t) {
      std::vector<std::string> args = {src, dst, "-q", "-n", "50", "-o", dir / "m.map", "-t", std::to_string(t + 1)};
      args.insert(args.end(), variant.begin(), variant.end());
      require_success(args);
      maps[t] = read_file(dir / "m.map");
    }
    INFO(variant[0]);
    CHECK(maps[0].size() > 200);
    CHECK(maps[0] == maps[1]);
  }
}

TEST_CASE("the CLI's --hypothesis-maps writes one map per hypothesis and leaves the map byte-identical", "[cli][determinism]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const TubePair tubes = write_tube_pair(dir, 30, 20);
  const std::string &src = tubes.src, &dst = tubes.dst;
  require_success({src, dst, "-q", "-n", "120", "-o", dir / "plain.map"});
  const std::string hyp = dir / "hyp/nested";  // created, parents too
  require_success({src, dst, "-q", "-n", "120", "-o", dir / "kept.map", "--hypothesis-maps", hyp});
  CHECK(read_file(dir / "plain.map") == read_file(dir / "kept.map"));
  int written = 0;
  for (int n = 1; fs::exists(fs::path(hyp) / ("hypothesis_" + std::to_string(n) + ".txt")); ++n) ++written;
  INFO(written << " hypothesis maps");
  CHECK(written >= 8);  // the alignment hypotheses at least
  const std::string first = read_file(fs::path(hyp) / "hypothesis_1.txt");
  CHECK(first.find("# hypothesis 1") != std::string::npos);
  CHECK(first.find("screened: dense residual") != std::string::npos);
  // as many map lines as the source has vertices, after the comment lines
  size_t lines = 0;
  std::istringstream in(first);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') ++lines;
  CHECK(static_cast<Eigen::Index>(lines) == sc::read_mesh(src).num_vertices());
}
