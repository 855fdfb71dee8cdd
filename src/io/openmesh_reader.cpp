/// \file io/openmesh_reader.cpp
/// \brief OpenMesh's readers (IOManager, explicit extension) into RawImporter, a BaseImporter that
/// only records raw vertex positions and face index lists: no topology is built, so nothing is
/// duplicated or dropped. The only translation unit of the reader that includes OpenMesh.

#include "formats.h"

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <sstream>

namespace spectral_corr::io {
namespace {

struct ImportLimit {};  // thrown from RawImporter when the reader produces more than the scan found

/// BaseImporter that records raw positions and index lists, building no topology.
class RawImporter : public OpenMesh::IO::BaseImporter {
 public:
  using VH = OpenMesh::VertexHandle;
  using FH = OpenMesh::FaceHandle;
  using HH = OpenMesh::HalfedgeHandle;
  using EH = OpenMesh::EdgeHandle;
  using Status = OpenMesh::Attributes::StatusInfo;
  RawImporter(std::size_t max_vertices, std::size_t max_faces) : max_v_(max_vertices), max_f_(max_faces) {}
  RawMesh raw;

  VH add_vertex(const OpenMesh::Vec3f& p) override { return add_vertex(OpenMesh::Vec3d(p[0], p[1], p[2])); }
  VH add_vertex(const OpenMesh::Vec3d& p) override {
    if (raw.num_vertices() >= max_v_) throw ImportLimit();
    raw.add_vertex(p[0], p[1], p[2]);
    return VH(static_cast<int>(raw.num_vertices() - 1));
  }
  VH add_vertex() override {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return add_vertex(OpenMesh::Vec3d(nan, nan, nan));
  }
  void set_point(VH v, const OpenMesh::Vec3f& p) override {
    if (v.idx() < 0 || static_cast<std::size_t>(v.idx()) >= raw.num_vertices()) return;
    for (int c = 0; c < 3; ++c) raw.xyz[3 * static_cast<std::size_t>(v.idx()) + c] = p[c];
  }
  FH add_face(const VHandles& vh) override {
    if (raw.num_polygons() >= max_f_) throw ImportLimit();
    for (const auto& h : vh) raw.corners.push_back(h.idx());
    raw.end_polygon();
    return FH(static_cast<int>(raw.num_polygons() - 1));
  }
  size_t n_vertices() const override { return raw.num_vertices(); }
  size_t n_faces() const override { return raw.num_polygons(); }
  size_t n_edges() const override { return 0; }

  // everything else is ignored
  HH add_edge(VH, VH) override { return HH(); }
  FH add_face(HH) override { return FH(); }
  void add_face_texcoords(FH, VH, const std::vector<OpenMesh::Vec2f>&) override {}
  void add_face_texcoords(FH, VH, const std::vector<OpenMesh::Vec3f>&) override {}
  void set_face_texindex(FH, int) override {}
  void set_halfedge(VH, HH) override {}
  void set_normal(VH, const OpenMesh::Vec3f&) override {}
  void set_normal(VH, const OpenMesh::Vec3d&) override {}
  void set_color(VH, const OpenMesh::Vec3uc&) override {}
  void set_color(VH, const OpenMesh::Vec4uc&) override {}
  void set_color(VH, const OpenMesh::Vec3f&) override {}
  void set_color(VH, const OpenMesh::Vec4f&) override {}
  void set_texcoord(VH, const OpenMesh::Vec2f&) override {}
  void set_status(VH, const Status&) override {}
  void set_next(HH, HH) override {}
  void set_face(HH, FH) override {}
  void request_face_texcoords2D() override {}
  void set_texcoord(HH, const OpenMesh::Vec2f&) override {}
  void set_texcoord(VH, const OpenMesh::Vec3f&) override {}
  void set_texcoord(HH, const OpenMesh::Vec3f&) override {}
  void set_status(HH, const Status&) override {}
  void set_color(EH, const OpenMesh::Vec3uc&) override {}
  void set_color(EH, const OpenMesh::Vec4uc&) override {}
  void set_color(EH, const OpenMesh::Vec3f&) override {}
  void set_color(EH, const OpenMesh::Vec4f&) override {}
  void set_status(EH, const Status&) override {}
  void set_normal(FH, const OpenMesh::Vec3f&) override {}
  void set_normal(FH, const OpenMesh::Vec3d&) override {}
  void set_color(FH, const OpenMesh::Vec3uc&) override {}
  void set_color(FH, const OpenMesh::Vec4uc&) override {}
  void set_color(FH, const OpenMesh::Vec3f&) override {}
  void set_color(FH, const OpenMesh::Vec4f&) override {}
  void set_status(FH, const Status&) override {}
  void add_texture_information(int, std::string) override {}
  void reserve(unsigned int, unsigned int, unsigned int) override {}  // never trust header counts

 private:
  std::size_t max_v_, max_f_;
};

/// Silences OpenMesh's omerr/omout/omlog for its lifetime and restores their previous state.
class QuietOpenMesh {
 public:
  QuietOpenMesh()
      : err_(::omerr().is_enabled()), out_(::omout().is_enabled()), log_(::omlog().is_enabled()) {
    ::omerr().disable();
    ::omout().disable();
    ::omlog().disable();
  }
  ~QuietOpenMesh() {
    if (err_) ::omerr().enable();
    if (out_) ::omout().enable();
    if (log_) ::omlog().enable();
  }
  QuietOpenMesh(const QuietOpenMesh&) = delete;
  QuietOpenMesh& operator=(const QuietOpenMesh&) = delete;

 private:
  bool err_, out_, log_;
};

/// OpenMesh's readers are singletons with state, and the stream toggles are global.
std::mutex& openmesh_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

RawMesh openmesh_read(const Ctx& ctx, const std::string& bytes, const std::string& ext, bool binary,
                      std::size_t max_vertices, std::size_t max_faces) {
  std::lock_guard<std::mutex> lock(openmesh_mutex());
  QuietOpenMesh quiet;
  RawImporter importer(max_vertices, max_faces);
  std::istringstream is(bytes, std::ios::in | std::ios::binary);
  OpenMesh::IO::Options opt;
  if (binary) opt += OpenMesh::IO::Options::Binary;
  bool ok = false;
  try {
    ok = OpenMesh::IO::IOManager().read(is, ext, importer, opt);
  } catch (const ImportLimit&) {
    ctx.io(cat("OpenMesh's ", ext, " reader produced more elements than the file holds (",
               importer.raw.num_vertices(), " vertices, ", importer.raw.num_polygons(), " faces)"));
  } catch (const std::exception& e) {
    ctx.io(cat("OpenMesh's ", ext, " reader failed: ", e.what()));
  }
  if (!ok) ctx.io(cat("OpenMesh's ", ext, " reader could not parse the file"));
  return std::move(importer.raw);
}

void cross_check(const Ctx& ctx, const RawMesh& scan, const RawMesh& om, const std::string& ext) {
  const std::string who = "OpenMesh's " + ext + " reader";
  if (om.num_vertices() != scan.num_vertices())
    ctx.io(cat(who, " read ", om.num_vertices(), " vertices, the file holds ", scan.num_vertices()));
  if (om.num_polygons() != scan.num_polygons())
    ctx.io(cat(who, " read ", om.num_polygons(), " faces, the file holds ", scan.num_polygons()));
  if (om.corners != scan.corners || om.start != scan.start) {
    std::size_t p = 0;
    while (p < scan.num_polygons() && om.start[p + 1] == scan.start[p + 1] &&
           std::equal(scan.corners.begin() + static_cast<std::ptrdiff_t>(scan.start[p]),
                      scan.corners.begin() + static_cast<std::ptrdiff_t>(scan.start[p + 1]),
                      om.corners.begin() + static_cast<std::ptrdiff_t>(om.start[p])))
      ++p;
    ctx.io(cat(who, " read face ", p, " differently from the file"));
  }
  for (std::size_t i = 0; i < scan.xyz.size(); ++i) {
    const double a = scan.xyz[i], b = om.xyz[i];
    if (!(std::abs(a - b) <= 1e-6 * (1.0 + std::abs(a))))
      ctx.io(cat(who, " read vertex ", i / 3, " as ", b, " where the file holds ", a));
  }
}

}  // namespace spectral_corr::io
