#pragma once
/// \file io/raw_mesh.h
/// \brief Internal to read_mesh (not installed): the raw polygons a file lists, the error context
/// that names the file, and the checks every format's scan shares.

#include <spectral_corr/exceptions.h>

#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace spectral_corr::io {

/// Vertex positions and polygons exactly as the file lists them.
struct RawMesh {
  std::vector<double> xyz;            ///< 3 per vertex
  std::vector<std::int64_t> corners;  ///< polygon corners, concatenated
  std::vector<std::size_t> start;     ///< polygon p is corners[start[p] .. start[p+1]); size #P+1
  /// OFF: non-empty, non-comment lines after the faces the header announces (ignored), and the
  /// line number of the first of them
  std::size_t ignored_lines = 0, first_ignored_line = 0;
  RawMesh() { start.push_back(0); }
  std::size_t num_vertices() const { return xyz.size() / 3; }
  std::size_t num_polygons() const { return start.size() - 1; }
  void add_vertex(double x, double y, double z) {
    xyz.push_back(x);
    xyz.push_back(y);
    xyz.push_back(z);
  }
  void end_polygon() { start.push_back(corners.size()); }
};

/// Prefixes every error with the file name and picks the exception type.
struct Ctx {
  std::string path;
  [[noreturn]] void io(const std::string& what) const { throw IoError("read_mesh: " + path + ": " + what); }
  [[noreturn]] void invalid(const std::string& what) const {
    throw InvalidInputError("read_mesh: " + path + ": " + what);
  }
};

/// The arguments streamed into one string (error messages).
template <class... Args>
std::string cat(const Args&... args) {
  std::ostringstream s;
  (s << ... << args);
  return s.str();
}

/// Check the polygon just parsed for repeated corners (index range is checked once at the end).
/// \throw IoError fewer than 3 corners; InvalidInputError a repeated vertex index
void check_polygon(const Ctx& ctx, const RawMesh& raw, std::size_t polygon);

/// \throw InvalidInputError a corner outside [0, #V)
void check_index_range(const Ctx& ctx, const RawMesh& raw);

}  // namespace spectral_corr::io
