// Map files (map_io.h): round trips of dense and base maps, the atomic write (an existing file is
// untouched when a write fails, no temporary file is left), and clear errors for malformed files.
#include <spectral_corr/exceptions.h>
#include <spectral_corr/map_io.h>

#include <catch2/catch.hpp>

#include "test_files.h"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <fcntl.h>
#include <filesystem>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

using namespace spectral_corr;
using Catch::Matchers::Contains;
using sc_test::read_file;
using sc_test::write_file;

namespace {

struct TempDir : sc_test::TempDir {
  TempDir() : sc_test::TempDir("sc_map_io") {}
};

std::vector<std::string> entries(const TempDir& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(dir.path)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

/// The message of the IoError that \p f throws ("" and a failed check if it throws none).
template <class F>
std::string io_error_of(F&& f) {
  try {
    f();
  } catch (const IoError& e) {
    return e.what();
  }
  FAIL_CHECK("no IoError thrown");
  return "";
}

}  // namespace

TEST_CASE("map_io: a dense map survives a write and a read, comments first, -1 kept", "[map_io]") {
  TempDir dir;
  const std::string path = dir / "a.map";
  VertexMap map(7);
  map << 3, 0, -1, 6, 2147483647, 1, 0;
  write_vertex_map(path, map, {"spectral_corr dense map", "src a.off (7 vertices)"});
  const std::string text = read_file(path);
  CHECK(text == "# spectral_corr dense map\n# src a.off (7 vertices)\n3\n0\n-1\n6\n2147483647\n1\n0\n");
  CHECK(read_vertex_map(path) == map);
  CHECK(read_vertex_map(path, 7) == map);
  struct stat st {};
  REQUIRE(::stat(path.c_str(), &st) == 0);
  CHECK((st.st_mode & 0777) == 0644);
  CHECK(entries(dir) == std::vector<std::string>{"a.map"});  // no temporary file left

  // an empty map is a valid file too
  write_vertex_map(path, VertexMap(), {"empty"});
  CHECK(read_vertex_map(path, 0).size() == 0);
}

TEST_CASE("map_io: the reader accepts blank lines, indented comments and CRLF line ends", "[map_io]") {
  TempDir dir;
  const std::string path = dir / "crlf.map";
  write_file(path, "# header\r\n\r\n  # indented comment\n 4\r\n\t5 \n\n-1\r\n");
  VertexMap expected(3);
  expected << 4, 5, -1;
  CHECK(read_vertex_map(path, 3) == expected);
}

TEST_CASE("map_io: malformed dense maps are rejected naming the file, the line and the text", "[map_io]") {
  TempDir dir;
  const std::string path = dir / "bad.map";
  struct Bad {
    std::string text, line;  ///< file content, "path:line" suffix expected in the message
    std::string shows;       ///< the offending text, quoted in the message
  };
  for (const Bad& b : std::vector<Bad>{{"# c\n0\n1 2\n", ":3:", "'1 2'"},
                                       {"0\nabc\n", ":2:", "'abc'"},
                                       {"0\n1.5\n", ":2:", "'1.5'"},
                                       {"-2\n", ":1:", "'-2'"},
                                       {"0\n2147483648\n", ":2:", "'2147483648'"},
                                       {"0\n7 # a comment after the value\n", ":2:", "comment"}}) {
    INFO("file:\n" << b.text);
    write_file(path, b.text);
    const std::string msg = io_error_of([&] { read_vertex_map(path); });
    CHECK_THAT(msg, Contains(path + b.line));
    CHECK_THAT(msg, Contains("expected one vertex index"));
    CHECK_THAT(msg, Contains(b.shows));
  }
  write_file(path, "# three entries\n0\n1\n2\n");
  CHECK_THAT(io_error_of([&] { read_vertex_map(path, 4); }),
             Contains("map has 3 entries, the source mesh has 4 vertices"));
  CHECK_THAT(io_error_of([&] { read_vertex_map(dir / "missing.map"); }), Contains("missing.map: cannot open map file"));
}

TEST_CASE("map_io: a base map is written as 'src dst score' lines that read back to the same values",
          "[map_io]") {
  TempDir dir;
  const std::string path = dir / "a.base";
  const std::vector<int> src = {0, 17, 4, 123456};
  const std::vector<int> dst = {5, 0, 99, 7};
  const std::vector<double> score = {0.123456789012, 1e-7, 0.5, 1.0 / 3.0};
  write_base_map(path, src, dst, score, {"spectral_corr base map: src_vertex dst_vertex score"});
  std::istringstream in(read_file(path));
  std::string line;
  REQUIRE(std::getline(in, line));
  CHECK(line == "# spectral_corr base map: src_vertex dst_vertex score");
  for (size_t k = 0; k < src.size(); ++k) {
    REQUIRE(std::getline(in, line));
    std::istringstream ls(line);
    int s = -1, d = -1;
    double w = -1;
    std::string rest;
    REQUIRE(static_cast<bool>(ls >> s >> d >> w));
    CHECK_FALSE(static_cast<bool>(ls >> rest));
    CHECK(s == src[k]);
    CHECK(d == dst[k]);
    CHECK(w == Approx(score[k]).epsilon(1e-8));  // %.9g: nine significant digits
  }
  CHECK_FALSE(static_cast<bool>(std::getline(in, line)));
  CHECK(entries(dir) == std::vector<std::string>{"a.base"});
}

TEST_CASE("map_io: a successful write replaces an existing map completely", "[map_io]") {
  TempDir dir;
  const std::string path = dir / "a.map";
  write_file(path, "# an old, longer map\n0\n1\n2\n3\n4\n5\n6\n7\n8\n9\n");
  VertexMap map(2);
  map << 1, 0;
  write_vertex_map(path, map);
  CHECK(read_file(path) == "1\n0\n");
  CHECK(entries(dir) == std::vector<std::string>{"a.map"});
}

TEST_CASE("map_io: a write that fails midway leaves the existing map byte for byte and no temporary file",
          "[map_io]") {
  TempDir dir;
  const std::string path = dir / "a.map";
  const std::string previous = "# a map from an earlier run\n0\n1\n2\n";
  write_file(path, previous);
  // A child process with RLIMIT_FSIZE = 4 KiB writes a 100 KiB map: write() fails with EFBIG
  // after the temporary file exists (a limit that applies to root too). The child reports the
  // IoError's message through a pipe.
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::close(fds[0]);
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit lim{4096, RLIM_INFINITY};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    std::string msg = "no exception";
    try {
      write_vertex_map(path, VertexMap::Constant(20000, 12345));
    } catch (const IoError& e) {
      msg = std::string("IoError: ") + e.what();
    } catch (...) {
      msg = "another exception";
    }
    const ssize_t n = ::write(fds[1], msg.data(), msg.size());
    ::_exit(n == static_cast<ssize_t>(msg.size()) ? 0 : 1);
  }
  ::close(fds[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) msg.append(buf, static_cast<size_t>(n));
  ::close(fds[0]);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  INFO(msg);
  CHECK_THAT(msg, Contains("IoError: " + path + ": write failed"));
  CHECK(read_file(path) == previous);
  CHECK(entries(dir) == std::vector<std::string>{"a.map"});
}

TEST_CASE("map_io: outputs that cannot be written are refused before anything is created", "[map_io]") {
  TempDir dir;
  std::filesystem::create_directories(dir / "sub.map");
  write_file(dir / "file", "x");
  CHECK_THAT(io_error_of([&] { write_vertex_map(dir / "no/such/dir/a.map", VertexMap::Zero(3)); }),
             Contains("a.map: output directory '" + dir / "no/such/dir" + "' does not exist"));
  CHECK_THAT(io_error_of([&] { write_vertex_map(dir / "file/a.map", VertexMap::Zero(3)); }),
             Contains("output directory '" + dir / "file" + "' does not exist"));
  CHECK_THAT(io_error_of([&] { write_vertex_map(dir / "sub.map", VertexMap::Zero(3)); }),
             Contains("sub.map: output path is a directory"));
  CHECK_THAT(io_error_of([] { check_writable(""); }), Contains("output path is empty"));
  CHECK(entries(dir) == (std::vector<std::string>{"file", "sub.map"}));
  CHECK(std::filesystem::is_empty(dir.path / "sub.map"));
}

TEST_CASE("map_io: a write through a symbolic link, into a FIFO, and over a file of another mode",
          "[map_io]") {
  // Found by a robustness sweep (2026-12-21): the temporary file was renamed over whatever the
  // path named. As root, `-o /dev/full` replaced the device node with a regular file and reported
  // success; a FIFO's reader got nothing; a symbolic link was replaced by a file; a mode-600 map
  // came back 644.
  TempDir dir;
  VertexMap map(3);
  map << 2, 0, 1;
  SECTION("a symbolic link keeps pointing at its target, which gets the map") {
    write_file(dir / "target.map", "old\n");
    std::filesystem::create_symlink("target.map", dir / "link.map");
    write_vertex_map(dir / "link.map", map);
    CHECK(std::filesystem::is_symlink(dir.path / "link.map"));
    CHECK(read_file(dir / "target.map") == "2\n0\n1\n");
    CHECK(entries(dir) == (std::vector<std::string>{"link.map", "target.map"}));
  }
  SECTION("a link to a missing file is an error naming it") {
    std::filesystem::create_symlink("nowhere.map", dir / "dangling.map");
    CHECK_THAT(io_error_of([&] { write_vertex_map(dir / "dangling.map", map); }),
               Contains("dangling.map: output path is a symbolic link to a missing file"));
  }
  SECTION("an existing file keeps its permission bits") {
    write_file(dir / "private.map", "old\n");
    ::chmod((dir / "private.map").c_str(), 0600);
    write_vertex_map(dir / "private.map", map);
    struct stat st {};
    REQUIRE(::stat((dir / "private.map").c_str(), &st) == 0);
    CHECK((st.st_mode & 07777) == 0600);
    write_vertex_map(dir / "new.map", map);
    REQUIRE(::stat((dir / "new.map").c_str(), &st) == 0);
    CHECK((st.st_mode & 07777) == 0644);
  }
  SECTION("a FIFO is written in place: it stays a FIFO, and its reader gets the map") {
    const std::string fifo = dir / "pipe.map";
    REQUIRE(::mkfifo(fifo.c_str(), 0644) == 0);
    // opened for reading first, without blocking, so the write's open finds a reader; had the
    // write replaced the FIFO, this descriptor would read nothing, and no test would hang
    const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
    REQUIRE(reader >= 0);
    write_vertex_map(fifo, map);
    std::string got;
    char buf[256];
    for (ssize_t n; (n = ::read(reader, buf, sizeof buf)) > 0;) got.append(buf, static_cast<size_t>(n));
    ::close(reader);
    CHECK(got == "2\n0\n1\n");
    struct stat st {};
    REQUIRE(::lstat(fifo.c_str(), &st) == 0);
    CHECK(S_ISFIFO(st.st_mode));
    CHECK(entries(dir) == std::vector<std::string>{"pipe.map"});
  }
}

TEST_CASE("map_io: parent_directory", "[map_io]") {
  CHECK(parent_directory("a.map") == ".");
  CHECK(parent_directory("out/a.map") == "out");
  CHECK(parent_directory("/a.map") == "/");
  CHECK(parent_directory("/x/y/a.map") == "/x/y");
}

TEST_CASE("map_io: index lists, 0- or 1-based, floats that are whole numbers, comments", "[map_io]") {
  TempDir dir;
  const std::string path = dir / "a.vts";
  write_file(path, "1 2\n# a comment\n3   1.234e+03 # trailing comment\n\n10\n");
  CHECK(read_index_list(path, false) == std::vector<int>{1, 2, 3, 1234, 10});
  CHECK(read_index_list(path, true) == std::vector<int>{0, 1, 2, 1233, 9});

  write_file(path, "1\n2.5\n");
  CHECK_THAT(io_error_of([&] { read_index_list(path, false); }), Contains(path + ":2: not a vertex index: '2.5'"));
  write_file(path, "1 x2\n");
  CHECK_THAT(io_error_of([&] { read_index_list(path, false); }), Contains(":1: not a vertex index: 'x2'"));
  write_file(path, "3\n0\n");
  CHECK_THAT(io_error_of([&] { read_index_list(path, true); }), Contains(":2: index 0 below 1 (file read as 1-based)"));
  write_file(path, "-1\n");
  CHECK_THAT(io_error_of([&] { read_index_list(path, false); }), Contains(":1: index -1 below 0"));
  CHECK_THAT(io_error_of([&] { read_index_list(dir / "missing.vts", true); }), Contains("cannot open index file"));
}
