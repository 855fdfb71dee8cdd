// The spectral_corr CLI against bad and unusual input (issue 4): every input file is generated
// here, in a temporary directory, and the built tool is run as a child process (fork/exec) with
// its stderr captured. See docs/robustness.md for the table these tests pin down.
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/pipeline.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "cli_run.h"
#include "test_files.h"
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace sc = spectral_corr;
namespace fs = std::filesystem;

namespace {

using sc_test::kNobody;
using sc_test::RunOptions;
using sc_test::RunResult;
using sc_test::run_cli;
using sc_test::gzip;
using sc_test::read_file;
using sc_test::write_file;
/// A fresh, world-accessible directory (a child running as 'nobody' uses it), removed at the end.
struct TempDir : sc_test::TempDir {
  TempDir() : sc_test::TempDir("sc_cli_bad_input", true) {}
};

bool exists(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line)) out.push_back(line);
  return out;
}

// ---- mesh text ---------------------------------------------------------------------------------

/// OFF text from coordinate strings (so that "nan" can be written) and index rows.
std::string off_text(const std::vector<std::vector<std::string>>& V, const std::vector<std::vector<long long>>& F) {
  std::ostringstream s;
  s << "OFF\n" << V.size() << " " << F.size() << " 0\n";
  for (const auto& v : V) s << v[0] << " " << v[1] << " " << v[2] << "\n";
  for (const auto& f : F) {
    s << f.size();
    for (long long i : f) s << " " << i;
    s << "\n";
  }
  return s.str();
}

std::vector<std::vector<std::string>> coords(const Eigen::MatrixXd& V) {
  std::vector<std::vector<std::string>> out;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    std::vector<std::string> row;
    for (int c = 0; c < 3; ++c) {
      std::ostringstream s;
      s.precision(17);
      s << V(i, c);
      row.push_back(s.str());
    }
    out.push_back(row);
  }
  return out;
}

std::vector<std::vector<long long>> faces(const Eigen::MatrixXi& F) {
  std::vector<std::vector<long long>> out;
  for (Eigen::Index f = 0; f < F.rows(); ++f) out.push_back({F(f, 0), F(f, 1), F(f, 2)});
  return out;
}

template <class T>
void append_le(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // little-endian host (x86-64, aarch64)
  s.append(b, sizeof(T));
}

std::string binary_ply(const sc::Mesh& m, long long header_vertices = -1, long long header_faces = -1) {
  std::ostringstream h;
  h << "ply\nformat binary_little_endian 1.0\nelement vertex "
    << (header_vertices >= 0 ? header_vertices : m.V.rows())
    << "\nproperty float x\nproperty float y\nproperty float z\nelement face "
    << (header_faces >= 0 ? header_faces : m.F.rows()) << "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string s = h.str();
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    for (int c = 0; c < 3; ++c) append_le(s, static_cast<float>(m.V(v, c)));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    s.push_back(3);
    for (int c = 0; c < 3; ++c) append_le(s, m.F(f, c));
  }
  return s;
}

std::string random_bytes(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (char& c : s) c = static_cast<char>(rng() & 0xff);
  return s;
}

/// Two tetrahedra sharing vertex 0 (a non-manifold "bowtie" vertex; every edge is manifold).
std::string bowtie_off() {
  return off_text({{"0", "0", "0"}, {"1", "0", "0"}, {"0", "1", "0"}, {"0", "0", "1"},
                   {"-1", "0", "0"}, {"0", "-1", "0"}, {"0", "0", "-1"}},
                  {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, {0, 5, 4}, {0, 4, 6}, {0, 6, 5}, {4, 5, 6}});
}

/// Moebius strip: a closed band with a half twist (non-orientable).
std::string moebius_off(int n = 12) {
  std::vector<std::vector<std::string>> V;
  std::vector<std::vector<long long>> F;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n;
    for (double w : {-0.3, 0.3}) {
      const double r = 1 + w * std::cos(t / 2);
      V.push_back({std::to_string(r * std::cos(t)), std::to_string(r * std::sin(t)), std::to_string(w * std::sin(t / 2))});
    }
  }
  for (int i = 0; i < n; ++i) {
    const long long a = 2 * i, b = 2 * i + 1;
    long long c = 2 * ((i + 1) % n), d = c + 1;
    if (i == n - 1) std::swap(c, d);  // the half twist
    F.push_back({a, c, b});
    F.push_back({b, c, d});
  }
  return off_text(V, F);
}

/// Count the data lines of a map file and check each is an index in [-1, num_dst).
void require_full_map(const std::string& path, Eigen::Index num_src, Eigen::Index num_dst) {
  REQUIRE(exists(path));
  Eigen::Index data_lines = 0, matched = 0;
  for (const auto& line : lines_of(read_file(path))) {
    if (line.empty() || line[0] == '#') continue;
    ++data_lines;
    char* end = nullptr;
    const long v = std::strtol(line.c_str(), &end, 10);
    INFO("map line '" << line << "'");
    REQUIRE(*end == '\0');
    REQUIRE(v >= -1);
    REQUIRE(v < num_dst);
    matched += v >= 0;
  }
  REQUIRE(data_lines == num_src);
  REQUIRE(matched > 0);
}

/// Exactly one line on stderr (run with -q) that names \p file and matches one of \p keywords.
void require_one_clear_line(const RunResult& r, const std::string& file, const std::vector<std::string>& keywords) {
  INFO(r.describe());
  const auto lines = lines_of(r.err);
  REQUIRE(lines.size() == 1);
  REQUIRE(lines[0].rfind("spectral_corr: ", 0) == 0);
  REQUIRE(lines[0].find(file) != std::string::npos);
  const std::string l = lower(lines[0]);
  bool named = false;
  for (const auto& k : keywords) named = named || l.find(lower(k)) != std::string::npos;
  INFO("expected one of the keywords in the message");
  REQUIRE(named);
}

/// With SC_ROBUSTNESS_LOG=<file> set, every run appends "case | exit | last stderr line" to it
/// (the source of the table in docs/robustness.md).
void log_outcome(const std::string& name, const RunResult& r, const std::string& tmp_dir,
                 const std::string& note = "") {
  const char* path = std::getenv("SC_ROBUSTNESS_LOG");
  if (!path) return;
  std::string last;
  for (const auto& line : lines_of(r.err))  // warnings and the final line
    if (line.find("warning") != std::string::npos || line.rfind("spectral_corr: ", 0) == 0 ||
        line.find("wrote ") != std::string::npos || line.find("terminate") != std::string::npos)
      last += (last.empty() ? "" : " / ") + line;
  last += note;
  for (size_t p; (p = last.find(tmp_dir + "/")) != std::string::npos;) last.erase(p, tmp_dir.size() + 1);
  std::ofstream out(path, std::ios::app);
  out << name << " | " << (r.exited ? "exit " + std::to_string(r.code) : "signal " + std::to_string(r.signal))
      << " | " << last << "\n";
}

struct BadCase {
  std::string name;                   ///< also the file name
  std::string content;                ///< bytes of the file (unless special)
  std::vector<std::string> keywords;  ///< one of them must appear in the message
  enum Kind { File, Missing, Directory, Unreadable } kind = File;
  int exit_code = 3;
};

std::vector<BadCase> bad_cases() {
  const sc::Mesh sphere = sc::procedural::icosphere(1);  // 42 vertices, 80 faces
  const auto sv = coords(sphere.V);
  const auto sf = faces(sphere.F);
  const std::string sphere_off = off_text(sv, sf);
  std::vector<BadCase> c;
  c.push_back({"missing.off", "", {"no such file", "does not exist", "cannot open", "not found"}, BadCase::Missing});
  c.push_back({"a_directory.off", "", {"directory"}, BadCase::Directory});
  c.push_back({"unreadable.off", sphere_off, {"permission", "cannot open", "unreadable", "cannot read"},
               BadCase::Unreadable});
  c.push_back({"sphere.xyz", sphere_off, {"extension"}});
  c.push_back({"no_extension", sphere_off, {"extension"}});
  c.push_back({"empty.off", "", {"empty"}});
  c.push_back({"empty.ply", "", {"empty"}});
  c.push_back({"text_garbage.off", "hello, this is not a mesh\nat all\n", {"header", "expected", "not an off", "garbled"}});
  c.push_back({"text_garbage.obj", "hello, this is not a mesh\nat all\n", {"unknown", "expected", "no vertices", "no faces", "garbled", "line"}});
  c.push_back({"binary_garbage.ply", random_bytes(4096, 1), {"header", "ply", "garbled"}});
  c.push_back({"garbage_after_header.ply",
               "ply\nformat binary_little_endian 1.0\nelement vertex 40\nproperty float x\nproperty float y\n"
               "property float z\nelement face 80\nproperty list uchar int vertex_indices\nend_header\n" +
                   random_bytes(1400, 2),
               {"truncated", "index", "corner", "out of range", "outside", "list", "garbled", "size", "short", "bytes", "not finite"}});
  c.push_back({"binary_garbage.off.gz", random_bytes(2048, 3), {"gzip", "gz", "compressed", "inflate", "zlib"}});
  c.push_back({"truncated.off", sphere_off.substr(0, sphere_off.size() / 2), {"truncated", "end of file", "expected", "short"}});
  {
    const std::string ply = binary_ply(sphere);
    c.push_back({"truncated_binary.ply", ply.substr(0, ply.size() - 100), {"truncated", "end of file", "short", "bytes"}});
    const std::string gz = gzip(sphere_off);
    c.push_back({"truncated.off.gz", gz.substr(0, gz.size() / 2), {"truncated", "gzip", "compressed", "inflate", "end"}});
  }
  c.push_back({"huge_counts.off", "OFF\n2000000000 2000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
               {"truncated", "larger", "counts", "declares", "cannot hold", "exceeds", "too many", "bytes"}});
  c.push_back({"huge_counts_100M.off", "OFF\n100000000 200000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
               {"truncated", "larger", "counts", "declares", "cannot hold", "exceeds", "too many", "bytes"}});
  c.push_back({"huge_counts.ply", binary_ply(sphere, 3000000000LL, 3000000000LL),
               {"truncated", "larger", "counts", "declares", "cannot hold", "exceeds", "too many", "bytes"}});
  {
    auto v = sv;
    v[5][1] = "nan";
    c.push_back({"nan_coordinate.off", off_text(v, sf), {"finite", "nan"}});
    v = sv;
    v[7][2] = "inf";
    c.push_back({"inf_coordinate.off", off_text(v, sf), {"finite", "inf"}});
    v = sv;
    v[7][0] = "1e400";
    c.push_back({"overflowing_coordinate.off", off_text(v, sf), {"finite", "inf", "range", "float"}});
  }
  {
    auto f = sf;
    f[3][1] = static_cast<long long>(sphere.V.rows());
    c.push_back({"index_out_of_range.off", off_text(sv, f), {"range", "outside", "index"}});
    f = sf;
    f[3][1] = -1;
    c.push_back({"negative_index.off", off_text(sv, f), {"range", "outside", "negative", "index"}});
    f = sf;
    f[3][2] = f[3][0];
    c.push_back({"repeated_vertex.off", off_text(sv, f), {"repeat"}});
  }
  c.push_back({"no_faces.off", off_text(sv, {}), {"no faces"}});
  c.push_back({"single_triangle.off", off_text({{"0", "0", "0"}, {"1", "0", "0"}, {"0", "1", "0"}}, {{0, 1, 2}}),
               {"too small", "fewer than 4", "base vertices", "vertices"}});
  c.push_back({"all_zero_area.off",
               off_text({{"0", "0", "0"}, {"1", "0", "0"}, {"2", "0", "0"}, {"3", "0", "0"}}, {{0, 1, 2}, {1, 2, 3}, {0, 1, 3}}),
               {"zero area", "degenerate"}});
  {
    auto v = sv;
    auto f = sf;
    v.push_back({"3", "3", "3"});
    f.push_back({sf[0][0], sf[0][1], static_cast<long long>(sv.size())});  // a third face on edge (f0[0], f0[1])
    c.push_back({"non_manifold_edge.off", off_text(v, f), {"non-manifold", "manifold", "more than two"}});
  }
  c.push_back({"non_manifold_vertex.off", bowtie_off(), {"non-manifold", "manifold"}});
  c.push_back({"moebius.off", moebius_off(), {"orientable"}});
  return c;
}

/// Create the file of a case in \p dir; false (with a WARN) when the case cannot be staged here.
std::string stage(const TempDir& dir, const BadCase& bc) {
  const std::string path = dir / bc.name;
  switch (bc.kind) {
    case BadCase::Missing: break;
    case BadCase::Directory: fs::create_directories(path); break;
    case BadCase::File: write_file(path, bc.content); break;
    case BadCase::Unreadable:
      write_file(path, bc.content);
      ::chmod(path.c_str(), 0);
      break;
  }
  return path;
}

std::vector<std::string> dir_entries(const TempDir& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir.path)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

/// One bad-input case, as SRC or as DST: the exit status, one clear line naming the file, no MAP
/// and no temporary file afterwards, and (second run) an existing MAP left byte for byte.
void check_bad_input(const TempDir& dir, const std::string& good, const BadCase& bc, bool as_src,
                     const RunOptions& base_opt) {
  const std::string bad = stage(dir, bc);
  RunOptions opt = base_opt;
  opt.vmem_kb = 2000000;  // ulimit -v 2000000: a reader that allocates by header counts fails
  const std::string map = dir / "out.map";
  const std::vector<std::string> before = dir_entries(dir);
  const std::vector<std::string> args = {as_src ? bad : good, as_src ? good : bad, "-o", map, "-q", "-t", "2"};

  // 1. no MAP before: none after
  const RunResult r = run_cli(args, opt);
  log_outcome(bc.name + (as_src ? " (SRC)" : " (DST)"), r, dir.path.string());
  INFO(r.describe());
  REQUIRE(r.exited);  // not a signal (abort, segfault, SIGXCPU on a hang)
  REQUIRE(r.code == bc.exit_code);
  require_one_clear_line(r, bad, bc.keywords);
  REQUIRE_FALSE(exists(map));
  REQUIRE(dir_entries(dir) == before);  // no temporary file left behind either

  // 2. an existing MAP is left byte for byte
  const std::string previous = "# a map from an earlier run\n0\n1\n2\n";
  write_file(map, previous);
  ::chmod(map.c_str(), 0666);
  const RunResult r2 = run_cli(args, opt);
  INFO(r2.describe());
  REQUIRE(r2.exited);
  REQUIRE(r2.code == bc.exit_code);
  REQUIRE(read_file(map) == previous);
  ::unlink(map.c_str());
}

/// A good icosphere(2) OFF in \p dir, readable by every user.
std::string good_off(const TempDir& dir) {
  const std::string good = dir / "good.off";
  sc::write_mesh(good, sc::procedural::icosphere(2));
  ::chmod(good.c_str(), 0644);
  return good;
}

}  // namespace

TEST_CASE("the CLI binary exists", "[cli]") {
  SC_REQUIRE_CLI();
  REQUIRE(::access(sc_test::cli_path().c_str(), X_OK) == 0);
}

TEST_CASE("bad input: exit 3, one clear line naming the file, no MAP written, an existing MAP untouched",
          "[cli][bad_input]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const std::string good = good_off(dir);
  for (const BadCase& bc : bad_cases()) {
    if (bc.kind == BadCase::Unreadable) continue;  // its own test case below (another user when root)
    for (const bool as_src : {true, false}) {
      DYNAMIC_SECTION(bc.name << (as_src ? " as SRC" : " as DST")) { check_bad_input(dir, good, bc, as_src, {}); }
    }
  }
}

TEST_CASE("bad input: an unreadable file (mode 000, as uid nobody when the test runs as root)",
          "[cli][bad_input]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  RunOptions opt;
  if (::geteuid() == 0) {  // root reads mode-000 files: run a copy of the CLI as nobody
    const std::string problem = sc_test::cannot_run_unprivileged(dir.path);
    if (!problem.empty()) SC_SKIP("cannot run the CLI unprivileged: " << problem);
    opt.as_user = kNobody;
  }
  const std::string good = good_off(dir);
  for (const BadCase& bc : bad_cases()) {
    if (bc.kind != BadCase::Unreadable) continue;
    for (const bool as_src : {true, false}) {
      DYNAMIC_SECTION(bc.name << (as_src ? " as SRC" : " as DST")) { check_bad_input(dir, good, bc, as_src, opt); }
    }
  }
}

namespace {

struct OutCase {
  std::string name, output, keyword;
  std::string named;       ///< the path the message must name ("" = output)
  std::vector<std::string> extra_args;
};

/// Exit 5 naming the path, before any mesh is read; no MAP afterwards.
void check_unwritable(const TempDir& dir, const std::string& good, const OutCase& oc, const RunOptions& opt) {
  std::vector<std::string> args = {good, good, "-o", oc.output.empty() ? dir / "out.map" : oc.output};
  args.insert(args.end(), oc.extra_args.begin(), oc.extra_args.end());
  const std::string named = oc.named.empty() ? oc.output : oc.named;
  const RunResult r = run_cli(args, opt);  // not quiet: the progress lines show how far it got
  log_outcome("output: " + oc.name, r, dir.path.string());
  INFO(r.describe());
  REQUIRE(r.exited);
  REQUIRE(r.code == 5);
  REQUIRE(r.err.find(named) != std::string::npos);
  REQUIRE(lower(r.err).find(oc.keyword) != std::string::npos);
  // fails before the expensive work: nothing was read, no solver built, no sampling started
  REQUIRE(r.err.find("reading ") == std::string::npos);
  REQUIRE(r.err.find("sampling") == std::string::npos);
  REQUIRE_FALSE(exists(dir / "out.map"));
}

}  // namespace

TEST_CASE("unwritable output fails fast (exit 5, before any mesh is read) and leaves nothing",
          "[cli][bad_output]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const std::string good = good_off(dir);
  fs::create_directories(dir / "existing_dir.map");
  const std::vector<OutCase> cases = {
      {"missing directory", dir / "no/such/dir/out.map", "does not exist", "", {}},
      {"parent is a file", good + "/out.map", "does not exist", "", {}},
      {"output is a directory", dir / "existing_dir.map", "directory", "", {}},
      {"--base-map in a missing directory", "", "does not exist", dir / "nope/out.base",
       {"--base-map", dir / "nope/out.base"}},
      {"--viz prefix in a missing directory", "", "does not exist", dir / "nope/viz", {"--viz", dir / "nope/viz"}},
  };
  for (const auto& oc : cases) {
    DYNAMIC_SECTION(oc.name) { check_unwritable(dir, good, oc, {}); }
  }
}

TEST_CASE("unwritable output: a read-only directory (mode 555, as uid nobody when the test runs as root)",
          "[cli][bad_output]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  RunOptions opt;
  if (::geteuid() == 0) {  // root may write anywhere: run a copy of the CLI as nobody
    const std::string problem = sc_test::cannot_run_unprivileged(dir.path);
    if (!problem.empty()) SC_SKIP("cannot run the CLI unprivileged: " << problem);
    opt.as_user = kNobody;
  }
  const std::string good = good_off(dir);
  fs::create_directories(dir / "readonly");
  ::chmod((dir / "readonly").c_str(), 0555);
  check_unwritable(dir, good, {"read-only directory", dir / "readonly/out.map", "not writable", "", {}}, opt);
}

TEST_CASE("usage errors exit 2", "[cli][usage]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const std::string good = dir / "good.off";
  sc::write_mesh(good, sc::procedural::icosphere(1));
  for (const auto& args : std::vector<std::vector<std::string>>{
           {},
           {good},
           {good, good},                                   // no -o
           {good, good, "-o", dir / "m.map", "-n", "2"},   // out of range
           {good, good, "-o", dir / "m.map", "-g", "fast"},
           {good, good, "-o", dir / "m.map", "--bogus"}}) {
    const RunResult r = run_cli(args);
    INFO(r.describe());
    REQUIRE(r.exited);
    REQUIRE(r.code == 2);
    REQUIRE_FALSE(exists(dir / "m.map"));
  }
}

TEST_CASE("an output that is an input or another output: exit 2 before any work, every file untouched",
          "[cli][usage]") {
  // Found by a robustness sweep (2026-12-21): `-o SRC` replaced the source mesh with the map,
  // `--base-map` equal to `-o` left MAP holding the base map, and `--viz` could write over MAP,
  // all with exit 0.
  SC_REQUIRE_CLI();
  TempDir dir;
  const std::string good = good_off(dir), other = dir / "other.off";
  sc::write_mesh(other, sc::procedural::icosphere(2));
  const std::string mesh_bytes = sc_test::read_file(good);
  sc_test::write_file(dir / "m.map", "# an earlier map\n");
  fs::create_directories(dir / "hyp");
  struct Collision {
    std::string name;
    std::vector<std::string> args;
    std::string message;
  };
  const std::string dot_good = (dir.path / "." / "good.off").string();
  const std::vector<Collision> cases = {
      {"-o is SRC", {good, other, "-o", good}, "is the input SRC"},
      {"-o is DST (another spelling of it)", {other, good, "-o", dot_good}, "is the input DST"},
      {"--base-map is SRC", {good, other, "-o", dir / "new.map", "--base-map", good}, "is the input SRC"},
      {"--base-map is -o", {good, other, "-o", dir / "m.map", "--base-map", dir / "m.map"}, "is also MAP (-o)"},
      {"a --viz file is -o", {good, other, "-o", dir / "m.map_src.ply", "--viz", dir / "m.map"}, "is also MAP (-o)"},
      {"-o is a --hypothesis-maps file",
       {good, other, "-o", dir / "hyp/hypothesis_2.txt", "--hypothesis-maps", dir / "hyp"}, "is also MAP (-o)"},
  };
  for (const Collision& c : cases) {
    DYNAMIC_SECTION(c.name) {
      const RunResult r = run_cli(c.args);
      INFO(r.describe());
      REQUIRE(r.exited);
      CHECK(r.code == 2);
      CHECK_THAT(r.err, Catch::Contains(c.message));
      CHECK(r.err.find("reading ") == std::string::npos);  // before any mesh is read
      CHECK(sc_test::read_file(good) == mesh_bytes);
      CHECK(sc_test::read_file(dir / "m.map") == "# an earlier map\n");
      CHECK_FALSE(exists(dir / "new.map"));
      CHECK(fs::is_empty(dir.path / "hyp"));
    }
  }
}

namespace {

/// The asymmetric test shape (articulated_tube, no intrinsic symmetry) as OFF text with quads
/// between rings, a triangle fan at pole 0 and one \p segments-gon closing the last ring (the
/// last pole is left unreferenced): quads, triangles and a polygon in one file.
std::string polygon_tube_off(int rings, int segments) {
  const sc::Mesh t = sc::procedural::articulated_tube(rings, segments, 0.3, -0.4);
  const long long nv = t.V.rows();
  std::vector<std::vector<long long>> F;
  for (int k = 0; k < segments; ++k) {
    const int k1 = (k + 1) % segments;
    F.push_back({0, 1 + k1, 1 + k});
    for (int r = 0; r + 1 < rings; ++r) {
      const long long a = 1 + r * segments + k, b = 1 + r * segments + k1;
      F.push_back({a, b, b + segments, a + segments});
    }
  }
  std::vector<long long> cap;
  for (int k = 0; k < segments; ++k) cap.push_back(1 + (rings - 1) * segments + k);
  F.push_back(cap);
  (void)nv;
  return off_text(coords(t.V), F);
}

sc::Mesh moved(const sc::Mesh& m) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  return sc::procedural::rigidly_moved(m, R, Eigen::Vector3d(0.5, -1, 2));
}

sc::Mesh small_tube() { return sc::procedural::articulated_tube(16, 10, 0.3, -0.4); }

/// The tube plus a small sphere beside it: two connected components.
sc::Mesh tube_and_sphere() {
  const sc::Mesh a = small_tube(), b = sc::procedural::icosphere(1);
  sc::Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, (b.V * 0.3).rowwise() + Eigen::RowVector3d(2, 3, 0);
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, b.F.array() + static_cast<int>(a.V.rows());
  return m;
}

sc::Mesh with_unreferenced(const sc::Mesh& m, int extra) {
  sc::Mesh out = m;
  out.V.conservativeResize(m.V.rows() + extra, 3);
  for (int i = 0; i < extra; ++i) out.V.row(m.V.rows() + i) = Eigen::RowVector3d(5 + i, 5, 5);
  return out;
}

/// The tube without its two pole vertices and their fans: open at both ends (two boundary loops).
/// Its bumps break the symmetry, but the cross-section is a near-round ellipse: at coarse sampling
/// it is close to rotationally symmetric about its axis (the open-tube case of bug 4). Vertex
/// (ring r, segment k) has index r * 10 + k.
sc::Mesh open_tube() {
  const sc::Mesh t = small_tube();
  const int nv = static_cast<int>(t.V.rows());
  sc::Mesh m;
  m.V = t.V.middleRows(1, nv - 2);
  std::vector<Eigen::RowVector3i> keep;
  for (Eigen::Index f = 0; f < t.F.rows(); ++f) {
    const Eigen::RowVector3i row = t.F.row(f);
    if ((row.array() == 0).any() || (row.array() == nv - 1).any()) continue;
    keep.push_back(row.array() - 1);
  }
  m.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = keep[i];
  return m;
}

/// A lobed blob (no intrinsic symmetry, so the identity is the only right self-map) with a hole:
/// vertex 0 and its fan of faces removed.
sc::Mesh open_blob() {
  const sc::Mesh t = sc::procedural::lobed_blob(3);
  const int nv = static_cast<int>(t.V.rows());
  sc::Mesh m;
  m.V = t.V.bottomRows(nv - 1);
  std::vector<Eigen::RowVector3i> keep;
  for (Eigen::Index f = 0; f < t.F.rows(); ++f) {
    const Eigen::RowVector3i row = t.F.row(f);
    if ((row.array() == 0).any()) continue;
    keep.push_back(row.array() - 1);
  }
  m.F.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = keep[i];
  return m;
}

/// The data lines of a map file, as integers.
std::vector<long> map_entries(const std::string& path) {
  std::vector<long> out;
  for (const auto& line : lines_of(read_file(path)))
    if (!line.empty() && line[0] != '#') out.push_back(std::stol(line));
  return out;
}

/// Fixed points of a map (DST a rigidly moved copy with the same vertex order: the right answer
/// is the identity), matched and unmatched vertices.
struct IdentityCount {
  Eigen::Index same = 0, matched = 0, unmatched = 0, total = 0;
};
IdentityCount identity_count(const std::string& path) {
  IdentityCount c;
  for (const long v : map_entries(path)) {
    c.same += v == c.total++;
    c.matched += v >= 0;
    c.unmatched += v < 0;
  }
  return c;
}

struct ValidCase {
  std::string name;
  std::string src_text, dst_text;  ///< OFF text, or empty to use the meshes below
  sc::Mesh src, dst;
  std::vector<std::string> extra_args;
  std::string expected_warning;  ///< must appear on stderr ("" = none required)
};

/// Run a valid case (DST a rigidly moved copy of SRC, same vertex order): exit 0, the warning,
/// a full-length map, and at least 80% of the matched vertices mapped to themselves.
void check_valid_case(const TempDir& dir, const ValidCase& vc) {
  const std::string src = dir / (vc.name + "_src.off"), dst = dir / (vc.name + "_dst.off");
  const std::string map = dir / (vc.name + ".map");
  if (!vc.src_text.empty())
    write_file(src, vc.src_text);
  else
    sc::write_mesh(src, vc.src);
  if (!vc.dst_text.empty())
    write_file(dst, vc.dst_text);
  else
    sc::write_mesh(dst, vc.dst);
  const sc::Mesh src_mesh = sc::read_mesh(src), dst_mesh = sc::read_mesh(dst);
  std::vector<std::string> args = {src, dst, "-o", map, "-t", "2"};
  args.insert(args.end(), vc.extra_args.begin(), vc.extra_args.end());
  const RunResult r = run_cli(args);
  std::ostringstream note;
  if (exists(map)) {
    const IdentityCount c = identity_count(map);
    note << " [identity " << c.same << "/" << c.total << ", unmatched " << c.unmatched << "]";
  }
  log_outcome("valid: " + vc.name, r, dir.path.string(), note.str());
  INFO(r.describe());
  REQUIRE(r.exited);
  REQUIRE(r.code == 0);
  if (!vc.expected_warning.empty()) REQUIRE(r.err.find(vc.expected_warning) != std::string::npos);
  require_full_map(map, src_mesh.num_vertices(), dst_mesh.num_vertices());
  // the shapes have no exact symmetry: most vertices that are matched at all map to themselves
  const IdentityCount c = identity_count(map);
  INFO("identity " << c.same << " of " << c.matched << " matched vertices");
  CHECK(c.same >= 0.8 * c.matched);
}

}  // namespace

TEST_CASE("unusual but valid meshes get a full-length map", "[cli][valid]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  std::vector<ValidCase> cases;
  {
    const std::string text = polygon_tube_off(16, 10);
    const sc::Mesh m = sc::read_mesh_from_memory(text, "tube.off");
    cases.push_back({"quads_and_polygons", text, "", {}, moved(m), {"-n", "40"}, "fan-triangulated"});
  }
  {
    const sc::Mesh m = with_unreferenced(small_tube(), 3);
    cases.push_back({"unreferenced_vertices", "", "", m, moved(m), {"-n", "40"}, "used by no face"});
  }
  {
    const sc::Mesh m = tube_and_sphere();
    cases.push_back({"two_components", "", "", m, moved(m), {"-n", "40"}, "connected components"});
  }
  {
    // a flat rectangle has a half-turn that is as right a map as the identity: a bump off its
    // centre leaves the identity the only one
    sc::Mesh g = sc::procedural::grid(14, 11, 1.3, 1.0);
    for (Eigen::Index v = 0; v < g.V.rows(); ++v)
      g.V(v, 2) = 0.3 * std::exp(-((g.V(v, 0) - 0.4) * (g.V(v, 0) - 0.4) + (g.V(v, 1) - 0.3) * (g.V(v, 1) - 0.3)) / 0.04);
    cases.push_back({"open_grid_boundary", "", "", g, moved(g), {"-n", "40"}, ""});
    cases.push_back({"open_grid_boundary_cgal_heat", "", "", g, moved(g), {"-n", "40", "-g", "heat"}, ""});
    const sc::Mesh b = open_blob();
    cases.push_back({"open_blob_boundary", "", "", b, moved(b), {"-n", "100"}, ""});
    // the bug-4 tube with exact geodesics (CGAL's heat method: the known failure below)
    const sc::Mesh t = open_tube();
    cases.push_back({"open_tube_boundary_exact_geodesics", "", "", t, moved(t), {"-n", "40", "-g", "exact"}, ""});
    // our heat method (the default) keeps the diagonal of a nearly cocircular quad on both copies
    // (flip tolerance)
    cases.push_back({"open_tube_boundary", "", "", t, moved(t), {"-n", "40"}, ""});
  }
  {
    const sc::Mesh t = sc::procedural::articulated_tube(6, 6, 0.3, -0.4);  // 38 vertices < the default samples
    cases.push_back({"fewer_vertices_than_samples", "", "", t, moved(t), {},
                     "requested " + std::to_string(sc::PipelineOptions{}.num_samples) + " samples"});
  }
  for (const auto& vc : cases) {
    DYNAMIC_SECTION(vc.name) { check_valid_case(dir, vc); }
  }
}

// Bug 4 in docs/robustness.md ("Rigid copy of an open tube mapped with a twist"), with CGAL's
// heat geodesics (`-g heat`, the default until 2026-12-15): the map slips about the tube's axis
// (51 of 160 vertices on themselves at b9c6554). Exact geodesics and our heat method give 160/160
// (the cases above), and since the flip-free choice (map_choice.h) CGAL's geodesics do too: the
// descriptor functional map's candidate replaces the slipped map.
TEST_CASE("bug 4: an open tube matched to its rigid copy gives the identity (CGAL heat geodesics)",
          "[cli][valid][bug4]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const sc::Mesh t = open_tube();
  check_valid_case(dir, {"open_tube_boundary", "", "", t, moved(t), {"-n", "40", "-g", "heat"}, ""});
}

// Known failure: the slip of bug 4 itself, in the assignment (no ZoomOut, no flip-free choice),
// with CGAL's heat geodesics. [!shouldfail] keeps ctest green while the bug is open and turns red
// once it is fixed: then drop the tag. The slip depends on the last bits of the input: the pair
// is read from tests/data, as open_tube() and moved() computed it for the x86-64 baseline (SSE2,
// no FMA). Compiled with FMA (-march=native) the same code rounds the rigid copy differently and
// that copy does not slip; nor, in such a build, does this pair once ZoomOut has run (measured
// 2026-12-18: 160/160, 0/160 without ZoomOut; the x86-64 baseline build 51/160 either way).
TEST_CASE("bug 4: the open tube with CGAL heat geodesics slips in the assignment",
          "[cli][valid][bug4][!shouldfail]") {
  if (!sc_test::cli_built()) {
    // SC_REQUIRE_CLI() would pass, which [!shouldfail] reports as a failure
    WARN("SKIPPED: the CLI " << sc_test::cli_path() << " was not built (SPECTRAL_CORR_BUILD_APPS=OFF?)");
    FAIL("not run");
  }
  TempDir dir;
  const std::string data = std::string(SC_SOURCE_DIR) + "/tests/data/";
  const sc::Mesh t = sc::read_mesh(data + "bug4_open_tube_src.off");
  const sc::Mesh t_moved = sc::read_mesh(data + "bug4_open_tube_dst.off");
  REQUIRE(t.V.rows() == 160);
  check_valid_case(dir, {"open_tube_boundary", "", "", t, t_moved,
                         {"-n", "40", "-g", "heat", "--flip-free", "0", "--zoomout", "0"}, ""});
  // what the map does instead: the mean segment offset k' - k of each ring (0 = right)
  const std::vector<long> map = map_entries(dir / "open_tube_boundary.map");
  std::ostringstream slip;
  for (int ring = 0; ring < 16 && map.size() == 160; ++ring) {
    int sum = 0, other_ring = 0;
    for (int k = 0; k < 10; ++k) {
      const long v = map[static_cast<size_t>(ring * 10 + k)];
      sum += static_cast<int>((v % 10 - k + 15) % 10) - 5;
      other_ring += v / 10 != ring;
    }
    slip << " " << std::showpos << static_cast<double>(sum) / 10 << std::noshowpos << (other_ring ? "*" : "");
  }
  WARN("bug 4, mean segment offset per ring (one segment = 36 degrees about the axis; * = some vertices on "
       "another ring):"
       << slip.str());
}

TEST_CASE("badly scaled meshes: the identity map on a rigid copy from 1e-150 to 1e30, beyond the float range "
          "exit 3",
          "[cli][numerics]") {
  SC_REQUIRE_CLI();
  TempDir dir;
  const sc::Mesh base = sc::procedural::articulated_tube(16, 10, 0.3, -0.4);
  // 1e-85 and 1e-150: squared coordinates underflow (bug 5, fixed: scale-free zero-area test,
  // areas and normals without underflow)
  for (const double scale : {1e-8, 1e8, 1e-30, 1e30, 1e-85, 1e-150, 1e40}) {
    DYNAMIC_SECTION("scale " << scale) {
      sc::Mesh a = base, b = moved(base);
      a.V *= scale;
      b.V *= scale;
      const std::string src = dir / "scaled_src.off", dst = dir / "scaled_dst.off", map = dir / "scaled.map";
      sc::write_mesh(src, a);
      sc::write_mesh(dst, b);
      const RunResult r = run_cli({src, dst, "-o", map, "-n", "40", "-t", "2", "-q"});
      std::ostringstream name, note;
      name << "scaled by " << scale;
      if (exists(map)) {
        const IdentityCount c = identity_count(map);
        note << " [identity " << c.same << "/" << c.total << "]";
      }
      log_outcome(name.str(), r, dir.path.string(), note.str());
      INFO(r.describe());
      REQUIRE(r.exited);
      if (scale < 1e38) {
        // geodesics are normalized per component (geodesics.h): the scale changes nothing
        REQUIRE(r.code == 0);
        require_full_map(map, a.num_vertices(), b.num_vertices());
        const IdentityCount c = identity_count(map);
        CHECK(c.same == a.num_vertices());  // every vertex on itself, as at scale 1
      } else {
        // coordinates beyond the float range are refused by the reader (mesh_io.h): one line
        // naming the file, no map
        REQUIRE(r.code == 3);
        require_one_clear_line(r, src, {"outside the float range"});
        REQUIRE_FALSE(exists(map));
      }
      ::unlink(map.c_str());
    }
  }
}
