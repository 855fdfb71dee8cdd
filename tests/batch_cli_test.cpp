// `spectral_corr batch PAIRS -o OUTDIR` (apps/batch.cpp), run as a child process: the same maps
// as single-pair runs, resume after a partial run, the shape cache (reused; corrupt or stale
// entries recomputed), a bad shape failing only its pairs, exit codes.
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "cli_run.h"
#include "test_files.h"

#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <sys/wait.h>
#include <unistd.h>
#include <string>
#include <vector>

namespace sc = spectral_corr;
namespace fs = std::filesystem;
using sc_test::read_file;
using sc_test::write_file;

namespace {

const std::vector<std::string> kMethod = {"-n", "40", "-t", "2"};

/// Three small shapes in DIR/meshes and a PAIRS file of all 6 ordered pairs (relative paths).
struct Batch {
  sc_test::TempDir dir{"sc_batch"};
  std::vector<std::string> names = {"blob_a", "blob_b", "blob_c"};
  Batch() {
    fs::create_directories(dir.path / "meshes");
    const double angles[3][2] = {{0.3, -0.2}, {-0.5, 0.4}, {0.1, 0.6}};
    for (int i = 0; i < 3; ++i)
      sc::write_mesh(mesh(i), sc::procedural::articulated_blob(3, angles[i][0], angles[i][1]));
    std::string pairs = "# all ordered pairs\n\n";
    for (int s = 0; s < 3; ++s)
      for (int d = 0; d < 3; ++d)
        if (s != d) pairs += "meshes/" + names[s] + ".off meshes/" + names[d] + ".off\n";
    write_file(dir / "pairs.txt", pairs);
  }
  std::string mesh(int i) const { return (dir.path / "meshes" / (names[i] + ".off")).string(); }
  std::string map(const std::string& out, int s, int d) const {
    return (dir.path / out / (names[s] + "-" + names[d] + ".map.txt")).string();
  }
  sc_test::RunResult run(const std::string& out, std::vector<std::string> extra = {}) const {
    std::vector<std::string> args = {"batch", dir / "pairs.txt", "-o", dir / out};
    args.insert(args.end(), kMethod.begin(), kMethod.end());
    args.insert(args.end(), extra.begin(), extra.end());
    return sc_test::run_cli(args);
  }
  /// Every map of OUTDIR, in pair order.
  std::vector<std::string> maps(const std::string& out) const {
    std::vector<std::string> m;
    for (int s = 0; s < 3; ++s)
      for (int d = 0; d < 3; ++d)
        if (s != d) m.push_back(read_file(map(out, s, d)));
    return m;
  }
};

int count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("batch: all ordered pairs of 3 shapes give the single-pair maps, byte for byte", "[cli][batch]") {
  SC_REQUIRE_CLI();
  Batch b;
  const sc_test::RunResult r = b.run("out");
  INFO(r.describe());
  REQUIRE(r.ok());
  CHECK_THAT(r.err, Catch::Contains("6 pairs matched, 0 skipped, 0 failed; shapes: 3 prepared"));
  for (int s = 0; s < 3; ++s)
    for (int d = 0; d < 3; ++d) {
      if (s == d) continue;
      std::vector<std::string> args = {b.mesh(s), b.mesh(d), "-o", b.dir / "single.map", "-q"};
      args.insert(args.end(), kMethod.begin(), kMethod.end());
      const sc_test::RunResult single = sc_test::run_cli(args);
      REQUIRE(single.ok());
      const std::string batch_map = read_file(b.map("out", s, d));
      INFO(b.map("out", s, d));
      CHECK(batch_map.size() > 1000);
      CHECK(batch_map == read_file(b.dir / "single.map"));  // same header too: same paths and options
    }
  const std::string summary = read_file(b.dir / "out/summary.csv");
  CHECK(summary.rfind("pair,src,dst,map,status,seconds,base_pairs,warnings,error\n", 0) == 0);
  CHECK(count(summary, ",ok,") == 6);
  CHECK_THAT(summary, Catch::Contains("blob_a-blob_b,"));
  // one job or two, the same maps
  const sc_test::RunResult one_job = b.run("out_j1", {"-j", "1"});
  REQUIRE(one_job.ok());
  CHECK(b.maps("out_j1") == b.maps("out"));
}

TEST_CASE("batch resume: only a missing and a damaged map are recomputed, to the same bytes", "[cli][batch]") {
  SC_REQUIRE_CLI();
  Batch b;
  REQUIRE(b.run("out").ok());
  const std::vector<std::string> before = b.maps("out");
  fs::remove(b.map("out", 0, 1));
  const std::string damaged = b.map("out", 2, 0);
  write_file(damaged, before[4].substr(0, before[4].size() - 7));  // its tail cut off
  const std::string other = b.map("out", 1, 2);
  write_file(other, before[3]);  // unchanged content, to see that it is not rewritten
  const auto untouched_time = fs::last_write_time(other);
  const sc_test::RunResult r = b.run("out");
  INFO(r.describe());
  REQUIRE(r.ok());
  CHECK_THAT(r.err, Catch::Contains("2 pairs matched, 4 skipped, 0 failed"));
  CHECK(b.maps("out") == before);
  CHECK(fs::last_write_time(other) == untouched_time);
  const std::string summary = read_file(b.dir / "out/summary.csv");
  CHECK(count(summary, ",skipped,") == 4);
  CHECK(count(summary, ",ok,") == 2);
  // other options: every map is redone (the header names the options)
  const sc_test::RunResult k = b.run("out", {"-k", "4"});
  REQUIRE(k.ok());
  CHECK_THAT(k.err, Catch::Contains("6 pairs matched, 0 skipped"));
  // a complete map with other options in its header is not "done" either: back to the first options
  REQUIRE(b.run("out").ok());
  CHECK(b.maps("out") == before);
}

TEST_CASE("batch killed (SIGKILL) after its first map, then run again: the uninterrupted run's maps",
          "[cli][batch]") {
  SC_REQUIRE_CLI();
  Batch b;
  REQUIRE(b.run("whole").ok());
  // start a batch of one pair at a time, kill it as soon as a map is there
  std::vector<std::string> argv_s = {sc_test::cli_path(), "batch", b.dir / "pairs.txt", "-o", b.dir / "out", "-q", "-j", "1"};
  argv_s.insert(argv_s.end(), kMethod.begin(), kMethod.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int null_fd = ::open("/dev/null", O_WRONLY);
    ::dup2(null_fd, 1);
    ::dup2(null_fd, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  auto maps_written = [&] {
    int n = 0;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(b.dir.path / "out", ec))
      n += e.path().string().size() > 8 && e.path().string().substr(e.path().string().size() - 8) == ".map.txt";
    return n;
  };
  for (int tick = 0; tick < 6000 && maps_written() == 0; ++tick) ::usleep(10000);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const int done_before = maps_written();
  INFO("maps complete when killed: " << done_before);
  CHECK(done_before >= 1);
  const sc_test::RunResult r = b.run("out");
  INFO(r.describe());
  REQUIRE(r.ok());
  CHECK_THAT(r.err, Catch::Contains(std::to_string(6 - done_before) + " pairs matched, " +
                                    std::to_string(done_before) + " skipped"));
  CHECK(b.maps("out") == b.maps("whole"));
}

TEST_CASE("batch --cache: a later batch loads each shape, and corrupt or stale entries are recomputed",
          "[cli][batch][cache]") {
  SC_REQUIRE_CLI();
  Batch b;
  const std::string cache = b.dir / "cache";
  const sc_test::RunResult first = b.run("out1", {"--cache", cache});
  INFO(first.describe());
  REQUIRE(first.ok());
  CHECK_THAT(first.err, Catch::Contains("shapes: 3 prepared, 0 loaded from cache"));
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(cache)) entries.push_back(e.path());
  REQUIRE(entries.size() == 3);
  for (const auto& e : entries) CHECK(e.extension() == ".scshape");

  const sc_test::RunResult second = b.run("out2", {"--cache", cache});
  INFO(second.describe());
  REQUIRE(second.ok());
  CHECK_THAT(second.err, Catch::Contains("shapes: 0 prepared, 3 loaded from cache"));
  CHECK(b.maps("out2") == b.maps("out1"));

  // one entry corrupted (a flipped byte in its rows), one stale (another shape's entry under its name)
  std::string bytes = read_file(entries[0].string());
  bytes[bytes.size() / 2] ^= 0x40;
  write_file(entries[0].string(), bytes);
  write_file(entries[1].string(), read_file(entries[2].string()));
  const sc_test::RunResult third = b.run("out3", {"--cache", cache});
  INFO(third.describe());
  REQUIRE(third.ok());
  CHECK_THAT(third.err, Catch::Contains("shapes: 2 prepared, 1 loaded from cache (2 cache entries rejected)"));
  CHECK(count(third.err, "cache entry rejected") == 2);
  CHECK_THAT(third.err, Catch::Contains("corrupt"));
  CHECK_THAT(third.err, Catch::Contains("another mesh"));
  CHECK(b.maps("out3") == b.maps("out1"));
  // recomputed entries were written again: a fourth run loads all three
  const sc_test::RunResult fourth = b.run("out4", {"--cache", cache});
  CHECK_THAT(fourth.err, Catch::Contains("shapes: 0 prepared, 3 loaded from cache"));
  // other per-shape options: other entries (the old ones are not used)
  const sc_test::RunResult other = b.run("out5", {"--cache", cache, "-s", "3"});
  CHECK_THAT(other.err, Catch::Contains("shapes: 3 prepared, 0 loaded from cache"));
}

TEST_CASE("batch: a bad shape fails only its pairs, one line each, exit 6", "[cli][batch]") {
  SC_REQUIRE_CLI();
  Batch b;
  write_file(b.dir / "meshes/broken.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");  // truncated
  write_file(b.dir / "pairs.txt",
             "meshes/blob_a.off meshes/blob_b.off\n"
             "meshes/broken.off meshes/blob_a.off\n"
             "meshes/blob_b.off meshes/broken.off\n"
             "meshes/blob_b.off meshes/missing.off\n"
             "meshes/blob_b.off meshes/blob_a.off\n");
  const sc_test::RunResult r = b.run("out");
  INFO(r.describe());
  CHECK(r.exited);
  CHECK(r.code == 6);
  CHECK(count(r.err, "failed (SRC") == 3);
  CHECK(count(r.err, "broken.off") >= 2);
  CHECK_THAT(r.err, Catch::Contains("missing.off"));
  CHECK_THAT(r.err, Catch::Contains("2 pairs matched, 0 skipped, 3 failed"));
  CHECK(fs::exists(b.map("out", 0, 1)));
  CHECK(fs::exists(b.map("out", 1, 0)));
  CHECK_FALSE(fs::exists(b.dir / "out/broken-blob_a.map.txt"));
  const std::string summary = read_file(b.dir / "out/summary.csv");
  CHECK(count(summary, ",failed,") == 3);
  CHECK(count(summary, ",ok,") == 2);
  // run again: the good pairs are done, the bad ones fail again (and still exit 6)
  const sc_test::RunResult again = b.run("out");
  CHECK(again.code == 6);
  CHECK_THAT(again.err, Catch::Contains("0 pairs matched, 2 skipped, 3 failed"));
}

TEST_CASE("batch: map names from shape names, also for one basename in two directories", "[cli][batch]") {
  SC_REQUIRE_CLI();
  Batch b;
  fs::create_directories(b.dir.path / "x" / "pose");
  fs::create_directories(b.dir.path / "y" / "pose");
  fs::copy_file(b.mesh(0), b.dir / "x/pose/blob.off");
  fs::copy_file(b.mesh(1), b.dir / "y/pose/blob.off");
  write_file(b.dir / "pairs.txt", "x/pose/blob.off y/pose/blob.off\n" + b.dir / "x/pose/blob.off" +
                                      " meshes/blob_c.off # absolute and relative paths\n"
                                      "x/pose/blob.off y/pose/blob.off\n");  // repeated: matched once
  const sc_test::RunResult r = b.run("out");
  INFO(r.describe());
  REQUIRE(r.ok());
  CHECK_THAT(r.err, Catch::Contains("repeats the pair of line 1"));
  CHECK(fs::exists(b.dir / "out/x_pose_blob-y_pose_blob.map.txt"));
  CHECK(fs::exists(b.dir / "out/x_pose_blob-blob_c.map.txt"));
}

TEST_CASE("batch: usage and input errors", "[cli][batch][usage]") {
  SC_REQUIRE_CLI();
  Batch b;
  CHECK(sc_test::run_cli({"batch", b.dir / "pairs.txt"}).code == 2);                   // no -o
  CHECK(sc_test::run_cli({"batch", b.dir / "pairs.txt", "-o", b.dir / "o", "-j", "-1"}).code == 2);
  const sc_test::RunResult help = sc_test::run_cli({"batch", "--help"});
  CHECK(help.code == 0);
  const sc_test::RunResult missing = sc_test::run_cli({"batch", b.dir / "nope.txt", "-o", b.dir / "o"});
  CHECK(missing.code == 3);
  CHECK_THAT(missing.err, Catch::Contains("nope.txt"));
  write_file(b.dir / "bad_pairs.txt", "meshes/blob_a.off\n");
  const sc_test::RunResult malformed = sc_test::run_cli({"batch", b.dir / "bad_pairs.txt", "-o", b.dir / "o"});
  CHECK(malformed.code == 3);
  CHECK_THAT(malformed.err, Catch::Contains("bad_pairs.txt:1"));
  write_file(b.dir / "a_file", "x");
  const sc_test::RunResult out_is_file = sc_test::run_cli({"batch", b.dir / "pairs.txt", "-o", b.dir / "a_file"});
  CHECK(out_is_file.code == 5);
}
