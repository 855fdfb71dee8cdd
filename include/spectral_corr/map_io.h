#pragma once
/// \file map_io.h
/// \brief Map files: reading, and writing atomically (a temporary file renamed into place, so a
/// failed run never leaves a half-written map and never touches an existing one).
///
/// Dense map format: optional comment lines starting with '#', then exactly #V(src) lines,
/// line i = the 0-based target vertex matched to source vertex i (-1 = unmatched).
/// Base map format: comment lines, then one "src_vertex dst_vertex score" per line.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/types.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace spectral_corr {

/// Directory part of a path ("." for a bare file name).
inline std::string parent_directory(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

/// \brief Throw IoError unless \p path can be created or replaced: its directory exists and is
/// writable, and the path is not a directory. Meant to run before expensive work.
inline void check_writable(const std::string& path) {
  if (path.empty()) throw IoError("output path is empty");
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw IoError(path + ": output path is a directory");
  const std::string dir = parent_directory(path);
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw IoError(path + ": output directory '" + dir + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw IoError(path + ": output directory '" + dir + "' is not writable");
}

/// \brief Write \p content to \p path atomically: write a temporary file beside it, flush, rename.
/// \throw IoError naming the path and the system error
inline void write_file_atomically(const std::string& path, const std::string& content) {
  check_writable(path);
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw IoError(path + ": cannot create a temporary file: " + std::strerror(errno));
  const std::string tmp(name.data());
  size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw IoError(path + ": write failed: " + std::strerror(e));
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw IoError(path + ": write failed: " + std::strerror(e));
  }
  ::chmod(tmp.c_str(), 0644);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw IoError(path + ": cannot rename the temporary file into place: " + std::strerror(e));
  }
}

/// \brief Write a dense map (one target index per line) with optional '#' comment lines first.
inline void write_vertex_map(const std::string& path, const VertexMap& map,
                             const std::vector<std::string>& comments = {}) {
  std::string s;
  s.reserve(static_cast<size_t>(map.size()) * 7 + 256);
  for (const auto& c : comments) s += "# " + c + "\n";
  for (Eigen::Index i = 0; i < map.size(); ++i) {
    s += std::to_string(map(i));
    s += '\n';
  }
  write_file_atomically(path, s);
}

/// \brief Read a dense map file.
/// \param expected_size  required number of entries (#V of the source), or -1 for any
/// \throw IoError for a missing file, a malformed line, or the wrong number of entries
inline VertexMap read_vertex_map(const std::string& path, Eigen::Index expected_size = -1) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open map file");
  std::vector<int> values;
  std::string line;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    long long v;
    std::string rest;
    if (!(ls >> v) || (ls >> rest) || v < -1 || v > 2147483647LL)
      throw IoError(path + ":" + std::to_string(line_no) + ": expected one vertex index, got '" + line + "'");
    values.push_back(static_cast<int>(v));
  }
  if (expected_size >= 0 && static_cast<Eigen::Index>(values.size()) != expected_size)
    throw IoError(path + ": map has " + std::to_string(values.size()) + " entries, the source mesh has " +
                  std::to_string(expected_size) + " vertices");
  return Eigen::Map<VertexMap>(values.data(), static_cast<Eigen::Index>(values.size()));
}

/// \brief Read a list of vertex indices: whitespace-separated numbers, '#' comments allowed.
/// Numbers may be written as floats ("1.234e+03", as in KIDS symmetry files) but must be whole.
/// \param one_based  subtract 1 from every value (.vts files and TOSCA .sym files are 1-based)
/// \throw IoError for a missing file, a non-integer or negative value
inline std::vector<int> read_index_list(const std::string& path, bool one_based) {
  std::ifstream in(path);
  if (!in) throw IoError(path + ": cannot open index file");
  std::vector<int> out;
  std::string line, token;
  size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ls(line);
    while (ls >> token) {
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0' || !(std::abs(v - std::round(v)) < 1e-6) || v > 2147483647.0)
        throw IoError(path + ":" + std::to_string(line_no) + ": not a vertex index: '" + token + "'");
      const long long i = std::llround(v) - (one_based ? 1 : 0);
      if (i < 0)
        throw IoError(path + ":" + std::to_string(line_no) + ": index " + token + " below " + (one_based ? "1" : "0") +
                      (one_based ? " (file read as 1-based)" : ""));
      out.push_back(static_cast<int>(i));
    }
  }
  return out;
}

/// \brief Write base correspondences, one "src_vertex dst_vertex score" per line.
inline void write_base_map(const std::string& path, const std::vector<int>& src, const std::vector<int>& dst,
                           const std::vector<double>& score, const std::vector<std::string>& comments = {}) {
  std::string s;
  for (const auto& c : comments) s += "# " + c + "\n";
  char buf[96];
  for (size_t k = 0; k < src.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%d %d %.9g\n", src[k], dst[k], score[k]);
    s += buf;
  }
  write_file_atomically(path, s);
}

}  // namespace spectral_corr
