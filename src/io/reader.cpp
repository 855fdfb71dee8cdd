/// \file io/reader.cpp
/// \brief read_mesh: the bytes (inflated for .gz) go through two independent passes,
///  1. the validating scan of their format (off.cpp, obj.cpp, ply.cpp, stl.cpp: header counts
///     against the file size, every token numeric, finite coordinates, indices in range, structure
///     complete), which never allocates more than the file's content justifies and reads
///     coordinates in double precision;
///  2. OpenMesh's reader into raw polygons (openmesh_reader.cpp).
/// The two results must agree (counts, every face, coordinates to float precision: OpenMesh's
/// readers only deliver Vec3f), otherwise the file is rejected. For OFF, OBJ and PLY the mesh
/// returned uses the scan's double coordinates; for STL (float by format) OpenMesh's merged vertices.
/// The polygons are then fan-triangulated, validated and oriented.

#include "formats.h"
#include "tokens.h"

#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <system_error>

namespace spectral_corr {
namespace io {

std::string format_of(const std::string& path, bool& gz, const char* who) {
  std::string name = lower(std::filesystem::path(path).filename().string());
  gz = name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0;
  if (gz) name.resize(name.size() - 3);
  const std::size_t dot = name.rfind('.');
  const std::string ext = dot == std::string::npos ? std::string() : name.substr(dot + 1);
  return (ext == "off" || ext == "obj" || ext == "ply" || ext == "stl") ? ext : std::string(who);
}

namespace {

std::string read_bytes(const Ctx& ctx) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(ctx.path, ec);
  if (ec || !fs::exists(st)) ctx.io("file does not exist");
  if (fs::is_directory(st)) ctx.io("is a directory, not a file");
  std::ifstream in(ctx.path, std::ios::binary);
  if (!in) ctx.io(cat("cannot open file for reading (", std::strerror(errno), ")"));
  std::string bytes;
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) bytes.append(buf, static_cast<std::size_t>(in.gcount()));
  if (in.bad()) ctx.io("read error");
  return bytes;
}

/// STL: OpenMesh merges the 3 corners of each facet into shared vertices, so its result is the
/// mesh; the scan only vouches for the structure and the facet count.
RawMesh read_stl(const Ctx& ctx, const std::string& bytes) {
  const StlScan s = scan_stl(ctx, bytes);
  if (s.facets == 0) ctx.invalid("mesh has no faces");
  RawMesh raw = openmesh_read(ctx, bytes, "stl", s.binary, 3 * s.facets, s.facets);
  if (raw.num_polygons() != s.facets)
    ctx.io(cat("OpenMesh's stl reader read ", raw.num_polygons(), " facets, the file holds ", s.facets));
  for (std::size_t p = 0; p < raw.num_polygons(); ++p) check_polygon(ctx, raw, p);
  check_index_range(ctx, raw);
  for (std::size_t i = 0; i < raw.xyz.size(); ++i)
    if (!std::isfinite(raw.xyz[i])) ctx.io(cat("OpenMesh's stl reader produced a non-finite vertex ", i / 3));
  return raw;
}

/// The polygons of the (inflated) bytes: the format's scan, cross-checked against OpenMesh.
RawMesh read_raw(const Ctx& ctx, const std::string& ext, const std::string& bytes) {
  if (ext == "off") {
    std::string text;
    OffScan s = scan_off(ctx, bytes, text);
    const RawMesh om = openmesh_read(ctx, text, ext, false, s.raw.num_vertices(), s.raw.num_polygons());
    cross_check(ctx, s.raw, om, ext);
    return std::move(s.raw);
  }
  if (ext == "obj") {
    std::string text;
    RawMesh raw = scan_obj(ctx, bytes, text);
    const RawMesh om = openmesh_read(ctx, text, ext, false, raw.num_vertices(), raw.num_polygons());
    cross_check(ctx, raw, om, ext);
    return raw;
  }
  if (ext == "ply") {
    PlyScan s = scan_ply(ctx, bytes);
    const RawMesh om = openmesh_read(ctx, bytes, ext, s.binary, s.raw.num_vertices(), s.raw.num_polygons());
    cross_check(ctx, s.raw, om, ext);
    return std::move(s.raw);
  }
  return read_stl(ctx, bytes);
}

/// The library's mesh: the file's vertices in order, polygons fan-triangulated.
Mesh triangulate(const Ctx& ctx, const RawMesh& raw, MeshReadReport& rep) {
  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(raw.num_vertices()), 3);
  for (std::size_t v = 0; v < raw.num_vertices(); ++v)
    for (int c = 0; c < 3; ++c) mesh.V(static_cast<Eigen::Index>(v), c) = raw.xyz[3 * v + c];
  std::size_t triangles = 0;
  for (std::size_t p = 0; p < raw.num_polygons(); ++p) triangles += raw.start[p + 1] - raw.start[p] - 2;
  if (triangles > static_cast<std::size_t>(std::numeric_limits<int>::max())) ctx.io("too many faces");
  mesh.F.resize(static_cast<Eigen::Index>(triangles), 3);
  Eigen::Index row = 0;
  for (std::size_t p = 0; p < raw.num_polygons(); ++p) {
    const std::size_t b = raw.start[p], e = raw.start[p + 1];
    if (e - b > 3) ++rep.triangulated_polygons;
    for (std::size_t k = b + 1; k + 1 < e; ++k, ++row)
      mesh.F.row(row) << static_cast<int>(raw.corners[b]), static_cast<int>(raw.corners[k]),
          static_cast<int>(raw.corners[k + 1]);
  }
  return mesh;
}

/// Unreferenced vertices counted, and a warning for each kind of repair or oddity.
void add_warnings(const Mesh& mesh, const std::string& ext, MeshReadReport& rep) {
  std::vector<char> used(static_cast<std::size_t>(mesh.V.rows()), 0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) used[static_cast<std::size_t>(mesh.F(f, c))] = 1;
  rep.unreferenced_vertices = static_cast<Eigen::Index>(std::count(used.begin(), used.end(), 0));

  if (rep.triangulated_polygons > 0)
    rep.warnings.push_back(cat(rep.triangulated_polygons, " polygons with more than 3 corners were fan-triangulated into ",
                               mesh.F.rows(), " triangles"));
  if (rep.unreferenced_vertices > 0)
    rep.warnings.push_back(cat(rep.unreferenced_vertices, " vertices are used by no face (kept, with their index)"));
  if (rep.reoriented_faces > 0)
    rep.warnings.push_back(cat(rep.reoriented_faces, " faces were flipped to a consistent, outward winding"));
  const Eigen::Index degenerate = count_degenerate_faces(mesh);
  if (degenerate > 0) rep.warnings.push_back(cat(degenerate, " faces have zero area (kept)"));
  if (ext == "stl")
    rep.warnings.push_back(cat("STL corners merged by position into ", mesh.V.rows(), " vertices"));
}

}  // namespace
}  // namespace io

Mesh read_mesh(const std::string& path, MeshReadReport* report) {
  const io::Ctx ctx{path};
  bool gz = false;
  if (io::format_of(path, gz, "").empty())
    ctx.io("unknown extension (expected .off .obj .ply .stl, optionally followed by .gz)");
  return read_mesh_from_memory(io::read_bytes(ctx), path, report);
}

Mesh read_mesh_from_memory(std::string bytes, const std::string& path, MeshReadReport* report) {
  const io::Ctx ctx{path};
  bool gz = false;
  const std::string ext = io::format_of(path, gz, "");
  if (ext.empty()) ctx.io("unknown extension (expected .off .obj .ply .stl, optionally followed by .gz)");
  if (bytes.empty()) ctx.io("empty file");
  if (gz) {
    bytes = io::gunzip(ctx, bytes);
    if (bytes.empty()) ctx.io("empty file (after gzip decompression)");
  }

  MeshReadReport rep;
  io::RawMesh raw = io::read_raw(ctx, ext, bytes);
  rep.vertices_in_file = static_cast<Eigen::Index>(raw.num_vertices());
  rep.polygons_in_file = static_cast<Eigen::Index>(raw.num_polygons());
  rep.ignored_lines = static_cast<Eigen::Index>(raw.ignored_lines);
  const std::size_t first_ignored_line = raw.first_ignored_line;
  if (raw.num_polygons() == 0) ctx.invalid("mesh has no faces");
  Mesh mesh = io::triangulate(ctx, raw, rep);
  raw = io::RawMesh();

  // preconditions, then orientation
  const std::string where = "read_mesh: " + path;
  validate_mesh(mesh, where, /*allow_degenerate=*/true);
  rep.reoriented_faces = orient_faces_consistently(mesh, where);
  io::add_warnings(mesh, ext, rep);
  if (rep.ignored_lines > 0)
    rep.warnings.push_back(io::cat(rep.ignored_lines, rep.ignored_lines == 1 ? " line" : " lines", " after the ",
                                   rep.polygons_in_file,
                                   " faces the OFF header announces were not read (from line ", first_ignored_line,
                                   "): is the header's face count right?"));
  if (report) *report = std::move(rep);
  return mesh;
}

}  // namespace spectral_corr
