#pragma once
// File helpers shared by the tests that write meshes and maps: a temporary directory, whole-file
// read/write, gzip, and a winding comparison. Needs Catch2 (REQUIRE) and zlib.
#include <catch2/catch.hpp>
#include <zlib.h>

#include <Eigen/Core>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>

namespace sc_test {

/// A fresh directory under the system temp dir, removed (with everything in it) at the end.
/// `world_accessible`: mode 0777, so that a child process running as another user can use it.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "sc_test", bool world_accessible = false) {
    std::string templ = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
    REQUIRE(::mkdtemp(templ.data()) != nullptr);
    path = templ;
    if (world_accessible) ::chmod(templ.c_str(), 0777);
  }
  ~TempDir() {
    namespace fs = std::filesystem;
    std::error_code ec;
    // a test may have made entries unreadable or read-only: open them up before removing
    for (auto it = fs::recursive_directory_iterator(path, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
      ::chmod(it->path().c_str(), 0777);
    fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

/// Write \p bytes to \p path (mode 0644), failing the test if the write fails.
inline void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  REQUIRE(out.good());
  out.close();
  ::chmod(path.c_str(), 0644);
}

/// The whole file as bytes ("" when it cannot be opened).
inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// gzip with zlib (windowBits 15 + 16 selects the gzip container).
inline std::string gzip(const std::string& data) {
  z_stream zs{};
  REQUIRE(deflateInit2(&zs, Z_BEST_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK);
  std::string out(deflateBound(&zs, static_cast<uLong>(data.size())), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = static_cast<uInt>(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(&out[0]);
  zs.avail_out = static_cast<uInt>(out.size());
  REQUIRE(deflate(&zs, Z_FINISH) == Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

/// Same triangles with the same winding, row by row (each row up to a cyclic rotation).
inline bool same_winding(const Eigen::MatrixXi& A, const Eigen::MatrixXi& B) {
  if (A.rows() != B.rows()) return false;
  for (Eigen::Index f = 0; f < A.rows(); ++f) {
    bool match = false;
    for (int r = 0; r < 3; ++r)
      match = match || (A(f, 0) == B(f, r) && A(f, 1) == B(f, (r + 1) % 3) && A(f, 2) == B(f, (r + 2) % 3));
    if (!match) return false;
  }
  return true;
}

}  // namespace sc_test
