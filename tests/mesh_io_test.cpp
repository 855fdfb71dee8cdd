#include <spectral_corr/exceptions.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/procedural_meshes.h>

#include <catch2/catch.hpp>

#include "test_files.h"
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

using namespace spectral_corr;
namespace fs = std::filesystem;

namespace {

using sc_test::gzip;
using sc_test::read_file;
using sc_test::same_winding;
using sc_test::write_file;
struct TempDir : sc_test::TempDir {
  TempDir() : sc_test::TempDir("sc_mesh_io") {}
};

template <class T>
void append_le(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // the test machine is little-endian (checked below)
  s.append(b, sizeof(T));
}

template <class T>
void append_be(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (size_t i = sizeof(T); i-- > 0;) s.push_back(b[i]);
}

std::string binary_ply(const Mesh& m, bool big_endian) {
  std::ostringstream h;
  h << "ply\nformat " << (big_endian ? "binary_big_endian" : "binary_little_endian") << " 1.0\n"
    << "element vertex " << m.V.rows() << "\nproperty float x\nproperty float y\nproperty float z\n"
    << "element face " << m.F.rows() << "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string s = h.str();
  for (Eigen::Index v = 0; v < m.V.rows(); ++v)
    for (int c = 0; c < 3; ++c)
      big_endian ? append_be(s, static_cast<float>(m.V(v, c))) : append_le(s, static_cast<float>(m.V(v, c)));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    s.push_back(3);
    for (int c = 0; c < 3; ++c) big_endian ? append_be(s, m.F(f, c)) : append_le(s, m.F(f, c));
  }
  return s;
}

std::string binary_stl(const Mesh& m) {
  std::string s(80, ' ');
  append_le(s, static_cast<std::uint32_t>(m.F.rows()));
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) append_le(s, 0.0f);
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) append_le(s, static_cast<float>(m.V(m.F(f, k), c)));
    append_le(s, std::uint16_t(0));
  }
  return s;
}

std::string ascii_stl(const Mesh& m) {
  std::ostringstream s;
  s.precision(9);
  s << "solid test\n";
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    s << "  facet normal 0 0 0\n    outer loop\n";
    for (int k = 0; k < 3; ++k)
      s << "      vertex " << m.V(m.F(f, k), 0) << " " << m.V(m.F(f, k), 1) << " " << m.V(m.F(f, k), 2) << "\n";
    s << "    endloop\n  endfacet\n";
  }
  s << "endsolid test\n";
  return s.str();
}

/// True when every row of A is a cyclic rotation of the same row of B (same indices, same winding).
const char* cube_off =
    "OFF\n# a unit cube made of quads\n8 6 0\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n"
    "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";

/// Minimal valid OFF: one triangle.
const char* triangle_off = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

}  // namespace

TEST_CASE("round trip of OFF, OBJ and PLY keeps vertex order, count and exact coordinates", "[mesh_io]") {
  TempDir dir;
  // a permuted, moved sphere: the vertex order is not the generator's
  Mesh ref = procedural::icosphere(2);
  Eigen::VectorXi perm(ref.V.rows());
  for (Eigen::Index i = 0; i < perm.size(); ++i) perm(i) = static_cast<int>((i * 37) % perm.size());
  ref = procedural::permuted(ref, perm);
  ref.V.col(0).array() += 0.123456789012345678;
  for (const std::string ext : {"off", "obj", "ply"}) {
    DYNAMIC_SECTION("format " << ext) {
      const std::string path = dir / ("sphere." + ext);
      write_mesh(path, ref);
      MeshReadReport rep;
      const Mesh m = read_mesh(path, &rep);
      REQUIRE(m.V.rows() == ref.V.rows());
      REQUIRE(m.V == ref.V);  // shortest round-trip printing: bit-exact doubles
      REQUIRE(m.F == ref.F);  // outward already: no flips
      REQUIRE(rep.vertices_in_file == ref.V.rows());
      REQUIRE(rep.polygons_in_file == ref.F.rows());
      REQUIRE(rep.reoriented_faces == 0);
      REQUIRE(rep.unreferenced_vertices == 0);
      REQUIRE(rep.triangulated_polygons == 0);

      // the same bytes gzipped with zlib
      write_file(path + ".gz", gzip(read_file(path)));
      const Mesh g = read_mesh(path + ".gz");
      REQUIRE(g.V == ref.V);
      REQUIRE(g.F == ref.F);
      // upper-case extension
      write_file(dir / ("SPHERE." + ext + ".GZ"), gzip(read_file(path)));
      REQUIRE(read_mesh(dir / ("SPHERE." + ext + ".GZ")).V == ref.V);
    }
  }
}

TEST_CASE("binary PLY (both endiannesses) and STL (ascii and binary) read back", "[mesh_io]") {
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  REQUIRE(first == 1);  // the test writers assume a little-endian host
  TempDir dir;
  const Mesh ref = procedural::icosphere(2);
  for (const bool big : {false, true}) {
    const std::string path = dir / (big ? "be.ply" : "le.ply");
    write_file(path, binary_ply(ref, big));
    const Mesh m = read_mesh(path);
    REQUIRE(m.V.rows() == ref.V.rows());
    REQUIRE(m.F == ref.F);
    REQUIRE((m.V - ref.V).cwiseAbs().maxCoeff() < 1e-7);  // stored as float
    write_file(path + ".gz", gzip(read_file(path)));
    REQUIRE(read_mesh(path + ".gz").F == ref.F);
  }
  for (const bool binary : {false, true}) {
    const std::string path = dir / (binary ? "b.stl" : "a.stl");
    write_file(path, binary ? binary_stl(ref) : ascii_stl(ref));
    MeshReadReport rep;
    const Mesh m = read_mesh(path, &rep);
    // STL stores 3 corners per facet: merged back into the sphere's vertices, in first-use order
    REQUIRE(m.V.rows() == ref.V.rows());
    REQUIRE(m.F.rows() == ref.F.rows());
    REQUIRE(rep.polygons_in_file == ref.F.rows());
    for (Eigen::Index f = 0; f < m.F.rows(); ++f)
      for (int k = 0; k < 3; ++k)
        REQUIRE((m.V.row(m.F(f, k)) - ref.V.row(ref.F(f, k))).norm() < 1e-6);
    REQUIRE(surface_area(m) == Approx(surface_area(ref)).epsilon(1e-6));
    write_file(path + ".gz", gzip(read_file(path)));
    REQUIRE(read_mesh(path + ".gz").F.rows() == ref.F.rows());
  }
}

TEST_CASE("quads and polygons are fan-triangulated and counted", "[mesh_io]") {
  TempDir dir;
  write_file(dir / "cube.off", cube_off);
  MeshReadReport rep;
  const Mesh m = read_mesh(dir / "cube.off", &rep);
  REQUIRE(m.V.rows() == 8);
  REQUIRE(m.F.rows() == 12);
  REQUIRE(rep.polygons_in_file == 6);
  REQUIRE(rep.triangulated_polygons == 6);
  REQUIRE(surface_area(m) == Approx(6.0).epsilon(1e-12));
  REQUIRE(m.F.row(0) == Eigen::RowVector3i(0, 3, 2));  // fan from the first corner
  REQUIRE(m.F.row(1) == Eigen::RowVector3i(0, 2, 1));
  const Eigen::MatrixXd N = vertex_normals(m);
  for (Eigen::Index v = 0; v < 8; ++v)
    REQUIRE(N.row(v).dot(m.V.row(v) - Eigen::RowVector3d(0.5, 0.5, 0.5)) > 0);  // outward

  write_file(dir / "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nvt 0 0\nvn 0 0 1\n"
                               "f 1/1/1 2/1/1 3/1/1 4/1/1\nf -4 -1 -3\n");
  const Mesh q = read_mesh(dir / "quad.obj", &rep);
  REQUIRE(q.F.rows() == 3);
  REQUIRE(rep.triangulated_polygons == 1);
  REQUIRE(q.F.row(2) == Eigen::RowVector3i(1, 4, 2));  // negative indices are relative to the end
}

TEST_CASE("inconsistent winding is repaired without changing indices", "[mesh_io]") {
  TempDir dir;
  const Mesh ref = procedural::icosphere(2);
  Mesh bad = ref;
  const int patch[] = {10, 11, 12, 40, 41, 42, 43, 200};
  for (int f : patch) std::swap(bad.F(f, 1), bad.F(f, 2));
  write_mesh(dir / "patch.off", bad);
  MeshReadReport rep;
  const Mesh m = read_mesh(dir / "patch.off", &rep);
  REQUIRE(rep.reoriented_faces == 8);
  REQUIRE(m.V == ref.V);
  REQUIRE(same_winding(m.F, ref.F));
  REQUIRE(m.F.row(0) == ref.F.row(0));
  REQUIRE_FALSE(rep.warnings.empty());

  // the whole sphere inside out: turned outward by signed volume
  Mesh inv = ref;
  inv.F.col(1).swap(inv.F.col(2));
  write_mesh(dir / "inv.ply", inv);
  REQUIRE(same_winding(read_mesh(dir / "inv.ply", &rep).F, ref.F));
  REQUIRE(rep.reoriented_faces == ref.F.rows());
}

TEST_CASE("numbers: sign, exponent and underflow are accepted", "[mesh_io]") {
  TempDir dir;
  write_file(dir / "num.off", "OFF\n3 1 0\n+0.5 -2E+1 1e-400\n1 0 0\n0 1 0\n3 0 1 2\n");
  const Mesh m = read_mesh(dir / "num.off");
  REQUIRE(m.V.row(0) == Eigen::RowVector3d(0.5, -20.0, 0.0));
}

TEST_CASE("unreferenced vertices are kept and reported", "[mesh_io]") {
  TempDir dir;
  write_file(dir / "extra.off", "OFF\n6 1 0\n9 9 9\n0 0 0\n8 8 8\n1 0 0\n0 1 0\n7 7 7\n3 1 3 4\n");
  MeshReadReport rep;
  const Mesh m = read_mesh(dir / "extra.off", &rep);
  REQUIRE(m.V.rows() == 6);
  REQUIRE(m.V.row(2) == Eigen::RowVector3d(8, 8, 8));
  REQUIRE(m.F.row(0) == Eigen::RowVector3i(1, 3, 4));
  REQUIRE(rep.unreferenced_vertices == 3);
  REQUIRE(rep.vertices_in_file == 6);
}

TEST_CASE("OFF: lines after the faces the header announces are not read, with a warning", "[mesh_io]") {
  // Found by a robustness sweep (2026-12-21): a header announcing 10 faces too few, or text
  // appended to a complete file, was read without a word.
  TempDir dir;
  const std::string tetra = "0 0 0\n1 0 0\n0 1 0\n0 0 1\n";
  const std::string faces = "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  auto ignored = [&](const std::string& name, const std::string& text, Eigen::Index faces_read) {
    write_file(dir / name, text);
    MeshReadReport rep;
    const Mesh m = read_mesh(dir / name, &rep);
    CHECK(m.F.rows() == faces_read);
    std::string warning;
    for (const auto& w : rep.warnings)
      if (w.find("the OFF header announces were not read") != std::string::npos) warning = w;
    INFO(name << ": " << warning);
    CHECK(!warning.empty());
    return std::make_pair(rep.ignored_lines, warning);
  };
  // two faces announced of four (the reader then warns about an unreferenced vertex, too)
  const auto [short_count, short_warning] = ignored("short.off", "OFF\n4 2 0\n" + tetra + faces, 2);
  CHECK(short_count == 2);
  CHECK_THAT(short_warning, Catch::Contains("2 lines after the 2 faces") && Catch::Contains("from line 9"));
  const auto [text_count, text_warning] =
      ignored("trailing.off", "OFF\n4 4 0\n" + tetra + faces + "\n# a comment\nhello world\n", 4);
  CHECK(text_count == 1);  // blank lines and comments do not count
  CHECK_THAT(text_warning, Catch::Contains("1 line after the 4 faces") && Catch::Contains("from line 13"));
  MeshReadReport clean;
  write_file(dir / "clean.off", "OFF\n4 4 0\n" + tetra + faces + "\n\n# the end\n");
  read_mesh(dir / "clean.off", &clean);
  CHECK(clean.ignored_lines == 0);
  CHECK(clean.warnings.empty());
}

TEST_CASE("bad input throws one clear exception naming the file", "[mesh_io]") {
  TempDir dir;
  auto io_error = [&](const std::string& name, const std::string& bytes, const std::string& what) {
    INFO(name);
    const std::string path = dir / name;
    write_file(path, bytes);
    REQUIRE_THROWS_AS(read_mesh(path), IoError);
    REQUIRE_THROWS_WITH(read_mesh(path), Catch::Contains(path) && Catch::Contains(what, Catch::CaseSensitive::No));
  };
  auto invalid = [&](const std::string& name, const std::string& bytes, const std::string& what) {
    INFO(name);
    const std::string path = dir / name;
    write_file(path, bytes);
    REQUIRE_THROWS_AS(read_mesh(path), InvalidInputError);
    REQUIRE_THROWS_WITH(read_mesh(path), Catch::Contains(path) && Catch::Contains(what, Catch::CaseSensitive::No));
  };

  SECTION("file system") {
    REQUIRE_THROWS_AS(read_mesh(dir / "missing.off"), IoError);
    REQUIRE_THROWS_WITH(read_mesh(dir / "missing.off"), Catch::Contains("missing.off") && Catch::Contains("not exist"));
    fs::create_directory(dir / "folder.off");
    REQUIRE_THROWS_WITH(read_mesh(dir / "folder.off"), Catch::Contains("folder.off") && Catch::Contains("directory"));
    REQUIRE_THROWS_AS(read_mesh(dir / "folder.off"), IoError);
    io_error("mesh.xyz", triangle_off, "unknown extension");
    io_error("noext", triangle_off, "unknown extension");
    io_error("empty.off", "", "empty");
    io_error("empty.ply.gz", gzip(""), "empty");
  }
  SECTION("truncated and garbled text") {
    io_error("trunc_v.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n", "4 vertices");
    io_error("trunc_f.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "truncated");
    io_error("trunc_face.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1    \n", "announces 3 corners");
    io_error("garbage.off", "this is not a mesh at all\n", "not an OFF file");
    io_error("garbage_num.off", "OFF\n3 1 0\n0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n", "not a number");
    io_error("garbage.obj", "hello world\n", "unexpected OBJ statement");
    io_error("garbage.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                            "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                            "0 0 0\n1 0 0\n0 1 0\n3 0 1 two\n", "not an integer");
    io_error("garbage.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nbanana\n", "unexpected STL");
    io_error("comma.off", "OFF\n3 1 0\n0 0 1,5\n1 0 0\n0 1 0\n3 0 1 2\n", "'1,5' is not a number");
    io_error("hex.off", "OFF\n3 1 0\n0 0 0x1p3\n1 0 0\n0 1 0\n3 0 1 2\n", "not a number");
    io_error("two_corners.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "at least 3");
  }
  SECTION("binary garbage and truncation") {
    std::string noise;
    for (int i = 0; i < 300; ++i) noise.push_back(static_cast<char>((i * 7919 + 13) & 0xff));
    io_error("noise.ply", noise, "not a PLY file");
    io_error("noise.stl", noise, "binary STL header");
    io_error("noise.off", noise, "OFF");
    std::string ply = binary_ply(procedural::icosphere(1), false);
    io_error("trunc.ply", ply.substr(0, ply.size() - 7), "truncated");
    std::string hdr_only = ply.substr(0, ply.find("end_header") + 11) + noise.substr(0, 40);
    io_error("hdr_noise.ply", hdr_only, "cannot fit");
    std::string stl = binary_stl(procedural::icosphere(1));
    io_error("trunc.stl", stl.substr(0, stl.size() - 10), "binary STL header");
    io_error("noise.off.gz", noise, "gzip");
    const std::string gz = gzip(read_file(dir / "noise.ply"));
    io_error("trunc.off.gz", gz.substr(0, gz.size() / 2), "gzip");
  }
  SECTION("header counts that do not fit the file fail before allocating") {
    io_error("huge.off", "OFF\n1000000000000 1 0\n0 0 0\n", "cannot fit");
    io_error("huge_f.off", "OFF\n3 999999999999 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", "cannot fit");
    io_error("huge.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
                         "property float y\nproperty float z\nend_header\n0000", "cannot fit");
    io_error("huge_list.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty uchar x\n"
                              "property uchar y\nproperty uchar z\nelement face 1\n"
                              "property list int int vertex_indices\nend_header\n"
                              "\x01\x02\x03\x04\x05\x06\x07\x08\x09\xff\xff\xff\x7f\x01\x02",
             "announces");
    io_error("negative.off", "OFF\n-3 1 0\n", "negative count");
  }
  SECTION("non-finite coordinates") {
    invalid("nan.off", "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "vertex 1 has a non-finite");
    invalid("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n", "non-finite");
    invalid("overflow.off", "OFF\n3 1 0\n0 0 0\n1 1e999 0\n0 1 0\n3 0 1 2\n", "non-finite");
    invalid("float_range.off", "OFF\n3 1 0\n0 0 0\n1 1e300 0\n0 1 0\n3 0 1 2\n", "float range");
    Mesh m = procedural::icosphere(0);
    m.V(3, 2) = std::numeric_limits<double>::quiet_NaN();
    invalid("nan.ply", binary_ply(m, false), "not finite");
    invalid("nan.stl", binary_stl(m), "non-finite");
  }
  SECTION("bad indices") {
    invalid("range.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "outside [0, 3)");
    invalid("negative_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "-1");
    invalid("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "only 3 are defined");
    invalid("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "vertex 0");
    invalid("bad_vt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2/5 3/5\n", "texture coordinate 5");
    invalid("repeat.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1\n", "repeats vertex index 1");
    invalid("repeat.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                          "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
                          "0 0 0\n1 0 0\n0 1 0\n3 2 1 2\n", "repeats");
  }
  SECTION("no faces, zero area, non-manifold, non-orientable") {
    invalid("nofaces.off", "OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "no faces");
    invalid("nofaces.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces");
    invalid("flat.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n2 0 0\n3 0 0\n3 0 1 2\n3 1 2 3\n", "zero area");
    invalid("nonmanifold.off", "OFF\n5 3 0\n0 0 0\n1 0 0\n0 1 0\n0 -1 0\n0 0 1\n3 0 1 2\n3 1 0 3\n3 0 1 4\n",
            "non-manifold edge (0, 1)");
    // Moebius strip: 8 quads, the last one glued with a half twist
    std::ostringstream s;
    s << "OFF\n16 8 0\n";
    for (int i = 0; i < 8; ++i) {
      const double t = 2 * 3.14159265358979 * i / 8, w = 0.3 * std::cos(t / 2), h = 0.3 * std::sin(t / 2);
      s << (1 + w) * std::cos(t) << " " << (1 + w) * std::sin(t) << " " << h << "\n";
      s << (1 - w) * std::cos(t) << " " << (1 - w) * std::sin(t) << " " << -h << "\n";
    }
    for (int i = 0; i < 8; ++i) {
      int c = 2 * ((i + 1) % 8), d = c + 1;
      if (i == 7) std::swap(c, d);
      s << "4 " << 2 * i << " " << 2 * i + 1 << " " << d << " " << c << "\n";
    }
    invalid("moebius.off", s.str(), "non-orientable");
  }
}

TEST_CASE("a single zero-area face among good ones is kept with a warning", "[mesh_io]") {
  TempDir dir;
  write_file(dir / "sliver.off", "OFF\n5 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n2 2 0\n3 0 1 2\n3 2 1 3\n");
  // face (2,1,3) is fine; add a collinear face (1,3,4)? it would share edge (1,3): keep it simple
  write_file(dir / "sliver.off", "OFF\n6 2 0\n0 0 0\n1 0 0\n0 1 0\n5 5 5\n6 6 6\n7 7 7\n3 0 1 2\n3 3 4 5\n");
  MeshReadReport rep;
  const Mesh m = read_mesh(dir / "sliver.off", &rep);
  REQUIRE(m.F.rows() == 2);
  REQUIRE(count_degenerate_faces(m) == 1);
  bool warned = false;
  for (const auto& w : rep.warnings) warned = warned || w.find("zero area") != std::string::npos;
  REQUIRE(warned);
  REQUIRE_THROWS_AS(validate_mesh(m, "strict"), InvalidInputError);
}

TEST_CASE("unreadable file", "[mesh_io]") {
  if (::geteuid() == 0) {
    WARN("SKIPPED: running as root, file permissions are not enforced");
    return;
  }
  TempDir dir;
  write_file(dir / "locked.off", triangle_off);
  fs::permissions(dir / "locked.off", fs::perms::none);
  REQUIRE_THROWS_AS(read_mesh(dir / "locked.off"), IoError);
  REQUIRE_THROWS_WITH(read_mesh(dir / "locked.off"), Catch::Contains("locked.off"));
}

TEST_CASE("write_mesh: colors, atomic replace, errors name the path", "[mesh_io]") {
  TempDir dir;
  const Mesh m = procedural::icosphere(1);
  Eigen::MatrixXd colors = Eigen::MatrixXd::Zero(m.V.rows(), 3);
  colors.col(0).setOnes();
  colors(1, 2) = 0.5;
  write_mesh(dir / "c.ply", m, colors);
  const std::string ply = read_file(dir / "c.ply");
  REQUIRE(ply.find("property uchar red\nproperty uchar green\nproperty uchar blue") != std::string::npos);
  REQUIRE(ply.find(" 255 0 128\n") != std::string::npos);  // vertex 1
  REQUIRE(read_mesh(dir / "c.ply").V == m.V);
  write_mesh(dir / "c.off", m, colors);
  REQUIRE(read_file(dir / "c.off").rfind("COFF\n", 0) == 0);
  REQUIRE(read_mesh(dir / "c.off").V == m.V);

  // replacing an existing file leaves exactly the new content and no temporary files
  write_mesh(dir / "c.off", procedural::icosphere(0));
  REQUIRE(read_mesh(dir / "c.off").V.rows() == 12);
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir.path)) {
    ++files;
    REQUIRE(e.path().filename().string().find(".tmp") == std::string::npos);
  }
  REQUIRE(files == 2);

  const std::string missing = dir / "no/such/dir/x.off";
  REQUIRE_THROWS_AS(write_mesh(missing, m), IoError);
  REQUIRE_THROWS_WITH(write_mesh(missing, m), Catch::Contains(missing) && Catch::Contains("does not exist"));
  REQUIRE_THROWS_AS(write_mesh(dir / "x.stl", m), IoError);
  REQUIRE_THROWS_AS(write_mesh(dir / "x.ply", m, Eigen::MatrixXd::Zero(3, 3)), InvalidInputError);
  if (::geteuid() != 0) {
    fs::create_directory(dir / "ro");
    fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    REQUIRE_THROWS_AS(write_mesh(dir / "ro/x.off", m), IoError);
    fs::permissions(dir / "ro", fs::perms::owner_all);
  }
}

TEST_CASE("read_mesh_from_memory parses bytes with the format of the given name", "[mesh_io]") {
  const Mesh m = read_mesh_from_memory(cube_off, "cube.off");
  REQUIRE(m.F.rows() == 12);
  REQUIRE_THROWS_WITH(read_mesh_from_memory("OFF\n", "memory.off"), Catch::Contains("memory.off"));
}

TEST_CASE("TOSCA meshes: exact counts despite OpenMesh's duplicating importer", "[mesh_io][data]") {
  const fs::path data(SC_SHARED_DATA);
  if (!fs::is_directory(data / "tosca")) {
    WARN("SKIPPED: ../shared/data not found");
    return;
  }
  MeshReadReport rep;
  const Mesh david = read_mesh((data / "tosca/meshes/david0.off.gz").string(), &rep);
  REQUIRE(david.V.rows() == 52565);  // a plain OpenMesh::IO::read_mesh gives 53009
  REQUIRE(david.F.rows() == 105032);
  REQUIRE(rep.vertices_in_file == 52565);
  REQUIRE(rep.polygons_in_file == 105032);
  REQUIRE(rep.unreferenced_vertices == 0);
  REQUIRE(david.V.row(0).isApprox(Eigen::RowVector3d(-7.34758, -6.32541, 98.60040)));
  REQUIRE_NOTHROW(validate_mesh(david, "david0", true));
  // outward: the area-weighted mean of normals . (x - centroid) is positive
  const Eigen::MatrixXd N = vertex_normals(david);
  const Eigen::RowVector3d c = david.V.colwise().mean();
  const Eigen::VectorXd A = vertex_areas(david);
  double outward = 0;
  for (Eigen::Index v = 0; v < david.V.rows(); ++v) outward += A(v) * N.row(v).dot(david.V.row(v) - c);
  REQUIRE(outward > 0);

  const Mesh gorilla = read_mesh((data / "tosca/extra/gorilla1.off.gz").string(), &rep);
  REQUIRE(gorilla.V.rows() == 41395);
  REQUIRE(gorilla.F.rows() == 79378);
  REQUIRE(rep.unreferenced_vertices == 1328);
}

TEST_CASE("fuzz regression corpus: every file loads or throws a library exception", "[mesh_io][fuzz]") {
  const fs::path corpus = fs::path(SC_SOURCE_DIR) / "fuzz" / "corpus";
  if (!fs::is_directory(corpus)) {
    WARN("SKIPPED: fuzz/corpus not found");
    return;
  }
  int files = 0, loaded = 0;
  for (const auto& e : fs::directory_iterator(corpus)) {
    if (!e.is_regular_file()) continue;
    ++files;
    const std::string bytes = read_file(e.path().string());
    for (const char* ext : {".off", ".obj", ".ply", ".stl", ".off.gz", ".ply.gz"}) {
      INFO(e.path().string() << " as " << ext);
      try {
        const Mesh m = read_mesh_from_memory(bytes, e.path().filename().string() + ext);
        validate_mesh(m, "corpus", true);
        ++loaded;
      } catch (const IoError&) {
      } catch (const InvalidInputError&) {
      }
    }
  }
  REQUIRE(files > 0);
  REQUIRE(loaded > 0);  // the seeds include valid meshes
}
