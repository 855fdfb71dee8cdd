/// \file io/writer.cpp
/// \brief write_mesh: OFF, OBJ or ascii PLY with the shortest round-trip form of every coordinate
/// (std::to_chars, locale-free), written atomically (map_io's write_file_atomically).

#include "formats.h"

#include <spectral_corr/exceptions.h>
#include <spectral_corr/map_io.h>
#include <spectral_corr/mesh_io.h>

#include <algorithm>
#include <charconv>
#include <cmath>

namespace spectral_corr {
namespace {

void put_double(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form, locale-free
  out.append(buf, r.ptr);
}

void put_int(std::string& out, long long v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

int color_byte(double c) {
  if (!std::isfinite(c)) return 0;
  return static_cast<int>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

std::string serialize(const std::string& ext, const Mesh& mesh, const Eigen::MatrixXd& colors) {
  const bool with_colors = colors.size() > 0;
  std::string s;
  s.reserve(static_cast<std::size_t>(mesh.V.rows()) * 40 + static_cast<std::size_t>(mesh.F.rows()) * 24 + 256);
  auto vertex = [&](Eigen::Index v) {
    put_double(s, mesh.V(v, 0));
    s += ' ';
    put_double(s, mesh.V(v, 1));
    s += ' ';
    put_double(s, mesh.V(v, 2));
  };
  auto rgb = [&](Eigen::Index v) {
    for (int c = 0; c < 3; ++c) {
      s += ' ';
      put_int(s, color_byte(colors(v, c)));
    }
  };
  auto faces = [&] {  // "3 i j k" per face: the same in OFF and ASCII PLY
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      s += '3';
      for (int c = 0; c < 3; ++c) {
        s += ' ';
        put_int(s, mesh.F(f, c));
      }
      s += '\n';
    }
  };
  if (ext == "off") {
    s += with_colors ? "COFF\n" : "OFF\n";
    put_int(s, mesh.V.rows());
    s += ' ';
    put_int(s, mesh.F.rows());
    s += " 0\n";
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      vertex(v);
      if (with_colors) {
        rgb(v);
        s += " 255";
      }
      s += '\n';
    }
    faces();
  } else if (ext == "ply") {
    s += "ply\nformat ascii 1.0\ncomment written by spectral_corr\nelement vertex ";
    put_int(s, mesh.V.rows());
    s += "\nproperty double x\nproperty double y\nproperty double z\n";
    if (with_colors) s += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    s += "element face ";
    put_int(s, mesh.F.rows());
    s += "\nproperty list uchar int vertex_indices\nend_header\n";
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      vertex(v);
      if (with_colors) rgb(v);
      s += '\n';
    }
    faces();
  } else {  // obj
    s += "# written by spectral_corr\n";
    for (Eigen::Index v = 0; v < mesh.V.rows(); ++v) {
      s += "v ";
      vertex(v);
      s += '\n';
    }
    for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
      s += 'f';
      for (int c = 0; c < 3; ++c) {
        s += ' ';
        put_int(s, static_cast<long long>(mesh.F(f, c)) + 1);
      }
      s += '\n';
    }
  }
  return s;
}

}  // namespace

void write_mesh(const std::string& path, const Mesh& mesh, const Eigen::MatrixXd& colors) {
  using io::cat;
  const std::string who = "write_mesh: " + path + ": ";
  bool gz = false;
  const std::string ext = io::format_of(path, gz, "");
  if (ext.empty() || ext == "stl" || gz) throw IoError(who + "unsupported extension (expected .off, .obj or .ply)");
  if (mesh.V.cols() != 3 || (mesh.F.size() > 0 && mesh.F.cols() != 3))
    throw InvalidInputError(who + cat("expected V #V by 3 and F #F by 3, got ", mesh.V.cols(), " and ", mesh.F.cols(),
                                      " columns"));
  if (colors.size() > 0 && (colors.rows() != mesh.V.rows() || colors.cols() != 3))
    throw InvalidInputError(who + cat("colors must be #V by 3 (", mesh.V.rows(), " by 3), got ", colors.rows(), " by ",
                                      colors.cols()));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      if (mesh.F(f, c) < 0 || mesh.F(f, c) >= mesh.V.rows())
        throw InvalidInputError(who + cat("face ", f, " has vertex index ", mesh.F(f, c), " outside [0, ",
                                          mesh.V.rows(), ")"));
  const std::string text = serialize(ext, mesh, colors);

  // temporary file beside the target, then rename: no half-written mesh after a failure
  write_file_atomically(path, text);
}

}  // namespace spectral_corr
