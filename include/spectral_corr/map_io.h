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
#include <fcntl.h>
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

/// \brief The file an output path names: a symbolic link is followed (writing through it updates
/// its target and keeps the link, as a shell's `>` does); any other path is returned as given.
/// \throw IoError for a link whose target does not exist
inline std::string resolve_output_path(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return path;
  // a link to a device or a pipe (/dev/stdout -> /proc/self/fd/1 -> "pipe:[...]", which is no
  // path) is opened through the link itself
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode)) return path;
  char* real = ::realpath(path.c_str(), nullptr);
  if (!real) throw IoError(path + ": output path is a symbolic link to a missing file (" + std::strerror(errno) + ")");
  std::string out(real);
  std::free(real);
  return out;
}

/// \brief Throw IoError unless \p path can be created or replaced: its directory exists and is
/// writable, and the path is not a directory; or it is an existing special file (a device, a
/// FIFO) this process may write to. Meant to run before expensive work.
inline void check_writable(const std::string& path) {
  if (path.empty()) throw IoError("output path is empty");
  const std::string target = resolve_output_path(path);
  struct stat st {};
  if (::stat(target.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) throw IoError(path + ": output path is a directory");
    if (S_ISSOCK(st.st_mode)) throw IoError(path + ": output path is a socket");
    if (!S_ISREG(st.st_mode)) {  // a device or a FIFO: written in place (write_file_atomically)
      if (::access(target.c_str(), W_OK) != 0) throw IoError(path + ": output file is not writable");
      return;
    }
  }
  const std::string dir = parent_directory(target);
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw IoError(path + ": output directory '" + dir + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0) throw IoError(path + ": output directory '" + dir + "' is not writable");
}

namespace detail {
/// Write all of \p content to \p fd; false (errno set) on a failed or empty write.
inline bool write_all(int fd, const std::string& content) {
  size_t written = 0;
  while (written < content.size()) {
    const ssize_t n = ::write(fd, content.data() + written, content.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = EIO;
      return false;
    }
    written += static_cast<size_t>(n);
  }
  return true;
}
}  // namespace detail

/// \brief Write \p content to \p path atomically: write a temporary file beside it, flush, rename.
///
/// - A symbolic link is followed: its target is replaced, the link kept (resolve_output_path).
/// - An existing file keeps its permission bits (and, where this process may set them, its owner).
///   A new file gets mode 0644.
/// - An existing special file (a device such as /dev/null, a FIFO) is written in place, not
///   replaced: renaming over it would destroy the node. Such a write cannot be atomic, and its
///   errors (ENOSPC from /dev/full) are reported.
/// \throw IoError naming the path and the system error
inline void write_file_atomically(const std::string& path, const std::string& content) {
  check_writable(path);
  const std::string target = resolve_output_path(path);
  struct stat existing {};
  const bool exists = ::stat(target.c_str(), &existing) == 0;
  if (exists && !S_ISREG(existing.st_mode)) {
    const int fd = ::open(target.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) throw IoError(path + ": cannot open for writing: " + std::strerror(errno));
    if (!detail::write_all(fd, content)) {
      const int e = errno;
      ::close(fd);
      throw IoError(path + ": write failed: " + std::strerror(e));
    }
    if (::close(fd) != 0) throw IoError(path + ": write failed: " + std::strerror(errno));
    return;
  }
  std::string tmpl = target + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  const int fd = ::mkstemp(name.data());
  if (fd < 0) throw IoError(path + ": cannot create a temporary file: " + std::strerror(errno));
  const std::string tmp(name.data());
  if (!detail::write_all(fd, content)) {
    const int e = errno;
    ::close(fd);
    ::unlink(tmp.c_str());
    throw IoError(path + ": write failed: " + std::strerror(e));
  }
  if (exists) {
    ::fchmod(fd, existing.st_mode & 07777);
    if (::fchown(fd, existing.st_uid, existing.st_gid) != 0) {
      // not permitted for another user's file: the new file is this process's, as any rewrite is
    }
  } else {
    ::fchmod(fd, 0644);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw IoError(path + ": write failed: " + std::strerror(e));
  }
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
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
