/// \file mesh_io.cpp
/// \brief Mesh reading (OpenMesh parsers behind a validating scan, zlib for `.gz`) and atomic writing.
///
/// Reading is done in two independent passes over the same bytes held in memory:
///  1. a validating scan written here (header counts against the file size, every token numeric,
///     finite coordinates, indices in range, structure complete). It never allocates more than the
///     file's content justifies and reads coordinates in double precision;
///  2. OpenMesh's reader (IOManager, explicit extension) into RawImporter, a BaseImporter that only
///     records raw vertex positions and face index lists: no topology is built, so nothing is
///     duplicated or dropped.
/// The two results must agree (counts, every face, coordinates to float precision: OpenMesh's
/// readers only deliver Vec3f), otherwise the file is rejected. For OFF, OBJ and PLY the mesh
/// returned uses the scan's double coordinates; for STL (float by format) OpenMesh's merged vertices.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/map_io.h>
#include <spectral_corr/mesh_io.h>

#include <OpenMesh/Core/IO/IOManager.hh>
#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/IO/importer/BaseImporter.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <string_view>
#include <system_error>
#include <unistd.h>

namespace spectral_corr {
namespace {

namespace fs = std::filesystem;

// ---- raw data and error context -------------------------------------------------------------

/// Vertex positions and polygons exactly as the file lists them.
struct RawMesh {
  std::vector<double> xyz;            ///< 3 per vertex
  std::vector<std::int64_t> corners;  ///< polygon corners, concatenated
  std::vector<std::size_t> start;     ///< polygon p is corners[start[p] .. start[p+1]); size #P+1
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

template <class... Args>
std::string cat(const Args&... args) {
  std::ostringstream s;
  (s << ... << args);
  return s.str();
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
}

std::string shown(std::string_view token) {
  std::string s(token.substr(0, 40));
  for (char& c : s)
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  return "'" + s + (token.size() > 40 ? "...'" : "'");
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

enum class NumberParse { ok, not_a_number, non_finite, out_of_float_range };

/// Strict decimal number: [sign] digits [. digits] [e [sign] digits]; nan/inf are reported as non-finite.
NumberParse parse_double(std::string_view t, double& value) {
  std::string_view body = t;
  if (!body.empty() && (body.front() == '+' || body.front() == '-')) body.remove_prefix(1);
  if (body.empty() || body.size() > 400) return NumberParse::not_a_number;
  if (body.front() == 'n' || body.front() == 'N' || body.front() == 'i' || body.front() == 'I') {
    const std::string low = lower(std::string(body.substr(0, 16)));
    if (low == "nan" || low == "inf" || low == "infinity" || low.rfind("nan(", 0) == 0) return NumberParse::non_finite;
    return NumberParse::not_a_number;
  }
  bool digit = false;
  for (const char c : body) {
    if (std::isdigit(static_cast<unsigned char>(c))) digit = true;
    else if (c != '.' && c != 'e' && c != 'E' && c != '+' && c != '-') return NumberParse::not_a_number;
  }
  if (!digit) return NumberParse::not_a_number;
  // from_chars: locale-independent (strtod would follow LC_NUMERIC)
  const char* first = t.data();
  const char* last = t.data() + t.size();
  if (*first == '+') ++first;
  if (first == last || *first == '+' || (*first == '-' && t.front() == '+')) return NumberParse::not_a_number;
  const auto r = std::from_chars(first, last, value, std::chars_format::general);
  if (r.ptr != last) return NumberParse::not_a_number;
  if (r.ec == std::errc::result_out_of_range) {  // overflow is non-finite, underflow is (close to) zero
    std::int64_t exponent = 0;
    const char* e = std::find_if(first, last, [](char c) { return c == 'e' || c == 'E'; });
    if (e != last) std::from_chars(e + 1 + (e + 1 < last && e[1] == '+'), last, exponent);
    if (exponent > 0) return NumberParse::non_finite;
    value = 0.0;
  } else if (r.ec != std::errc()) {
    return NumberParse::not_a_number;
  }
  if (!std::isfinite(value)) return NumberParse::non_finite;
  if (std::abs(value) > static_cast<double>(std::numeric_limits<float>::max()))
    return NumberParse::out_of_float_range;
  return NumberParse::ok;
}

bool parse_int(std::string_view t, std::int64_t& value) {
  if (t.empty() || t.size() > 20) return false;
  if (t.front() == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), value);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

/// Parse a coordinate or throw the right error.
double coordinate(const Ctx& ctx, std::string_view token, std::size_t vertex, std::size_t line) {
  double v = 0.0;
  switch (parse_double(token, v)) {
    case NumberParse::ok: return v;
    case NumberParse::non_finite:
      ctx.invalid(cat("vertex ", vertex, " has a non-finite coordinate ", shown(token), " (line ", line, ")"));
    case NumberParse::out_of_float_range:
      ctx.invalid(cat("vertex ", vertex, " coordinate ", shown(token), " is outside the float range (line ", line,
                      ")"));
    case NumberParse::not_a_number: break;
  }
  ctx.io(cat("vertex ", vertex, ": ", shown(token), " is not a number (line ", line, ")"));
}

/// Line reader with '#' comments stripped and empty lines skipped.
class Lines {
 public:
  /// \param copy  when given, every line returned is appended to it (with a newline)
  Lines(std::string_view data, bool comments, std::string* copy = nullptr)
      : data_(data), comments_(comments), copy_(copy) {
    if (copy_) {
      copy_->clear();
      copy_->reserve(data.size());
    }
  }
  /// Next non-empty line; false at end of data.
  bool next(std::string_view& line) {
    while (pos_ < data_.size()) {
      std::size_t e = data_.find('\n', pos_);
      if (e == std::string_view::npos) e = data_.size();
      std::string_view l = data_.substr(pos_, e - pos_);
      pos_ = e + 1;
      ++number_;
      if (comments_) {
        const std::size_t h = l.find('#');
        if (h != std::string_view::npos) l = l.substr(0, h);
      }
      l = trim(l);
      if (!l.empty()) {
        line = l;
        if (copy_) copy_->append(l.data(), l.size()).push_back('\n');
        return true;
      }
    }
    return false;
  }
  std::size_t number() const { return number_; }
  std::size_t remaining() const { return pos_ < data_.size() ? data_.size() - pos_ : 0; }

 private:
  std::string_view data_;
  bool comments_;
  std::string* copy_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

/// Check the polygon just parsed for repeated corners (index range is checked once at the end).
void check_polygon(const Ctx& ctx, const RawMesh& raw, std::size_t polygon) {
  const std::size_t b = raw.start[polygon], e = raw.start[polygon + 1];
  if (e - b < 3) ctx.io(cat("face ", polygon, " has ", e - b, " corners; at least 3 are needed"));
  std::vector<std::int64_t> sorted(raw.corners.begin() + static_cast<std::ptrdiff_t>(b),
                                   raw.corners.begin() + static_cast<std::ptrdiff_t>(e));
  std::sort(sorted.begin(), sorted.end());
  const auto dup = std::adjacent_find(sorted.begin(), sorted.end());
  if (dup != sorted.end()) ctx.invalid(cat("face ", polygon, " repeats vertex index ", *dup));
}

void check_index_range(const Ctx& ctx, const RawMesh& raw) {
  const auto nv = static_cast<std::int64_t>(raw.num_vertices());
  for (std::size_t p = 0; p < raw.num_polygons(); ++p)
    for (std::size_t k = raw.start[p]; k < raw.start[p + 1]; ++k)
      if (raw.corners[k] < 0 || raw.corners[k] >= nv)
        ctx.invalid(cat("face ", p, " has vertex index ", raw.corners[k], " outside [0, ", nv, ")"));
}

// ---- OFF ------------------------------------------------------------------------------------

struct OffScan {
  RawMesh raw;
  std::size_t header_vertices = 0, header_faces = 0;
};

/// Append tokens [b, e) of \p tok joined by spaces, then a newline.
void append_tokens(std::string& out, const std::vector<std::string_view>& tok, std::size_t b, std::size_t e) {
  for (std::size_t i = b; i < e; ++i) {
    if (i > b) out.push_back(' ');
    out.append(tok[i].data(), tok[i].size());
  }
  out.push_back('\n');
}

/// Scan an ascii OFF file; also returns the text handed to OpenMesh: a canonical plain OFF with
/// the file's own tokens (3 per vertex line, k + 1 per face line), no comments, colors or extra
/// values. OpenMesh's OFF reader misparses comment lines, and extra values on a face line made it
/// grow a face without bound (found by the fuzzer).
OffScan scan_off(const Ctx& ctx, std::string_view data, std::string& for_openmesh) {
  OffScan out;
  Lines lines(data, true);
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!lines.next(line)) ctx.io("no OFF header (file holds only blanks or comments)");
  split(line, tok);
  const std::string magic(tok[0]);
  if (magic.size() < 3 || magic.compare(magic.size() - 3, 3, "OFF") != 0 ||
      magic.find_first_not_of("STCN4nOF") != std::string::npos)
    ctx.io(cat("not an OFF file: first token is ", shown(tok[0])));
  if (magic.find('4') != std::string::npos || magic.find('n') != std::string::npos)
    ctx.io(cat("OFF variant ", shown(tok[0]), " (not 3D) is not supported"));
  std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
  if (!counts.empty() && counts[0] == "BINARY") ctx.io("binary OFF is not supported");
  if (counts.empty()) {
    if (!lines.next(line)) ctx.io("truncated: OFF header has no vertex/face counts");
    split(line, tok);
    counts.assign(tok.begin(), tok.end());
  }
  std::int64_t nv = 0, nf = 0, ne = 0;
  if (counts.size() < 2 || !parse_int(counts[0], nv) || !parse_int(counts[1], nf) ||
      (counts.size() > 2 && !parse_int(counts[2], ne)))
    ctx.io(cat("bad OFF counts line (expected '#vertices #faces #edges') at line ", lines.number()));
  if (nv < 0 || nf < 0) ctx.io(cat("negative count in OFF header: ", nv, " vertices, ", nf, " faces"));
  // the smallest vertex line is "0 0 0\n" (6 bytes), the smallest face line "0\n" (2 bytes; an
  // empty face is rejected later, with its own message)
  const std::size_t room = lines.remaining() + 1;
  if (static_cast<std::uint64_t>(nv) > room / 6 || static_cast<std::uint64_t>(nf) > room / 2 ||
      static_cast<std::uint64_t>(nv) * 6 + static_cast<std::uint64_t>(nf) * 2 > room)
    ctx.io(cat("OFF header claims ", nv, " vertices and ", nf, " faces, which cannot fit in the remaining ",
               room - 1, " bytes (truncated file or corrupt header)"));
  if (nv > std::numeric_limits<int>::max()) ctx.io(cat("too many vertices: ", nv));
  out.header_vertices = static_cast<std::size_t>(nv);
  out.header_faces = static_cast<std::size_t>(nf);
  out.raw.xyz.reserve(static_cast<std::size_t>(nv) * 3);
  for_openmesh.clear();
  for_openmesh.reserve(data.size());
  for_openmesh += cat("OFF\n", nv, ' ', nf, " 0\n");
  for (std::int64_t v = 0; v < nv; ++v) {
    if (!lines.next(line))
      ctx.io(cat("truncated: header says ", nv, " vertices but the file ends after ", v));
    split(line, tok);
    if (tok.size() < 3)
      ctx.io(cat("vertex ", v, " has ", tok.size(), " values, 3 expected (line ", lines.number(), ")"));
    const auto vi = static_cast<std::size_t>(v);
    out.raw.add_vertex(coordinate(ctx, tok[0], vi, lines.number()), coordinate(ctx, tok[1], vi, lines.number()),
                       coordinate(ctx, tok[2], vi, lines.number()));
    append_tokens(for_openmesh, tok, 0, 3);
  }
  out.raw.start.reserve(static_cast<std::size_t>(nf) + 1);
  for (std::int64_t f = 0; f < nf; ++f) {
    if (!lines.next(line))
      ctx.io(cat("truncated: header says ", nf, " faces but the file ends after ", f));
    split(line, tok);
    std::int64_t k = 0;
    if (!parse_int(tok[0], k) || k < 0)
      ctx.io(cat("face ", f, ": bad corner count ", shown(tok[0]), " (line ", lines.number(), ")"));
    if (static_cast<std::uint64_t>(k) + 1 > tok.size())
      ctx.io(cat("face ", f, " announces ", k, " corners but lists ", tok.size() - 1, " (line ", lines.number(),
                 ")"));
    for (std::int64_t c = 1; c <= k; ++c) {
      std::int64_t idx = 0;
      if (!parse_int(tok[static_cast<std::size_t>(c)], idx))
        ctx.io(cat("face ", f, ": vertex index ", shown(tok[static_cast<std::size_t>(c)]),
                   " is not an integer (line ", lines.number(), ")"));
      out.raw.corners.push_back(idx);
    }
    append_tokens(for_openmesh, tok, 0, static_cast<std::size_t>(k) + 1);
    out.raw.end_polygon();
    check_polygon(ctx, out.raw, static_cast<std::size_t>(f));
  }
  check_index_range(ctx, out.raw);
  return out;
}

// ---- OBJ ------------------------------------------------------------------------------------

/// Scan an OBJ file; also returns the text handed to OpenMesh: canonical "v x y z" and "f i j k ..."
/// lines with the file's own tokens (vertex part of each corner only, relative indices kept), so that
/// OpenMesh never opens material files relative to the working directory nor sees odd statements.
RawMesh scan_obj(const Ctx& ctx, std::string_view data, std::string& for_openmesh) {
  RawMesh raw;
  Lines lines(data, true);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::int64_t nvt = 0, nvn = 0;
  for_openmesh.clear();
  for_openmesh.reserve(data.size());
  auto resolve = [&](std::string_view t, std::int64_t count, const char* what, std::size_t face) {
    std::int64_t i = 0;
    if (!parse_int(t, i))
      ctx.io(cat("face ", face, ": ", what, " index ", shown(t), " is not an integer (line ", lines.number(), ")"));
    const std::int64_t abs = i > 0 ? i - 1 : count + i;  // OBJ: 1-based, negative = relative to the end
    if (i == 0 || abs < 0 || abs >= count)
      ctx.invalid(cat("face ", face, " refers to ", what, " ", i, " but only ", count, " are defined before it (line ",
                      lines.number(), ")"));
    return abs;
  };
  while (lines.next(line)) {
    split(line, tok);
    const std::string_view kind = tok[0];
    if (kind == "mtllib" || kind == "usemtl") continue;
    if (kind == "v") {
      if (tok.size() < 4)
        ctx.io(cat("vertex ", raw.num_vertices(), " has ", tok.size() - 1, " values, 3 expected (line ",
                   lines.number(), ")"));
      const std::size_t v = raw.num_vertices();
      raw.add_vertex(coordinate(ctx, tok[1], v, lines.number()), coordinate(ctx, tok[2], v, lines.number()),
                     coordinate(ctx, tok[3], v, lines.number()));
      append_tokens(for_openmesh, tok, 0, 4);
      for (std::size_t k = 4; k < tok.size(); ++k) {  // optional w or colors: numeric too
        double dummy;
        if (parse_double(tok[k], dummy) != NumberParse::ok)
          ctx.io(cat("vertex ", v, ": bad value ", shown(tok[k]), " (line ", lines.number(), ")"));
      }
    } else if (kind == "vt" || kind == "vn") {
      for (std::size_t k = 1; k < tok.size(); ++k) {
        double dummy;
        if (parse_double(tok[k], dummy) != NumberParse::ok)
          ctx.io(cat("bad ", kind, " value ", shown(tok[k]), " (line ", lines.number(), ")"));
      }
      if (tok.size() < (kind == "vn" ? 4u : 2u)) ctx.io(cat("short ", kind, " line ", lines.number()));
      ++(kind == "vt" ? nvt : nvn);
    } else if (kind == "f") {
      const std::size_t face = raw.num_polygons();
      const auto nv = static_cast<std::int64_t>(raw.num_vertices());
      for_openmesh += 'f';
      for (std::size_t k = 1; k < tok.size(); ++k) {
        const std::string_view t = tok[k];
        const std::size_t s1 = t.find('/');
        for_openmesh += ' ';
        for_openmesh += t.substr(0, s1);
        raw.corners.push_back(resolve(t.substr(0, s1), nv, "vertex", face));
        if (s1 != std::string_view::npos) {
          const std::string_view rest = t.substr(s1 + 1);
          const std::size_t s2 = rest.find('/');
          const std::string_view vt = rest.substr(0, s2);
          if (!vt.empty()) resolve(vt, nvt, "texture coordinate", face);
          if (s2 != std::string_view::npos) {
            const std::string_view vn = rest.substr(s2 + 1);
            if (vn.find('/') != std::string_view::npos) ctx.io(cat("bad face corner ", shown(t)));
            if (!vn.empty()) resolve(vn, nvn, "normal", face);
          }
        }
      }
      for_openmesh += '\n';
      raw.end_polygon();
      check_polygon(ctx, raw, face);
    } else if (kind == "o" || kind == "g" || kind == "s" || kind == "l" || kind == "p" || kind == "vp") {
      // groups, smoothing, lines, points: no effect on the triangle mesh
    } else {
      ctx.io(cat("unexpected OBJ statement ", shown(kind), " (line ", lines.number(), ")"));
    }
  }
  if (raw.num_vertices() > static_cast<std::size_t>(std::numeric_limits<int>::max())) ctx.io("too many vertices");
  return raw;
}

// ---- PLY ------------------------------------------------------------------------------------

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };

bool ply_type(std::string_view name, PlyType& t) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::i8},   {"int8", PlyType::i8},     {"uchar", PlyType::u8},   {"uint8", PlyType::u8},
      {"short", PlyType::i16}, {"int16", PlyType::i16},   {"ushort", PlyType::u16}, {"uint16", PlyType::u16},
      {"int", PlyType::i32},   {"int32", PlyType::i32},   {"uint", PlyType::u32},   {"uint32", PlyType::u32},
      {"float", PlyType::f32}, {"float32", PlyType::f32}, {"double", PlyType::f64}, {"float64", PlyType::f64}};
  for (const auto& n : names)
    if (name == n.first) {
      t = n.second;
      return true;
    }
  return false;
}

std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::i8: case PlyType::u8: return 1;
    case PlyType::i16: case PlyType::u16: return 2;
    case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
    case PlyType::f64: return 8;
  }
  return 8;
}

bool ply_integer(PlyType t) { return t != PlyType::f32 && t != PlyType::f64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::f32;
  bool list = false;
  PlyType count_type = PlyType::u8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
};

struct PlyScan {
  RawMesh raw;
  std::size_t header_vertices = 0, header_faces = 0;
  bool binary = false;
};

/// Reads binary values with bounds checks.
struct BinaryCursor {
  const unsigned char* p;
  const unsigned char* end;
  bool swap;
  bool read(PlyType t, double& value, std::int64_t& ivalue) {
    const std::size_t n = ply_size(t);
    if (static_cast<std::size_t>(end - p) < n) return false;
    unsigned char b[8];
    std::memcpy(b, p, n);
    p += n;
    if (swap) std::reverse(b, b + n);
    switch (t) {
      case PlyType::i8: { std::int8_t v; std::memcpy(&v, b, 1); ivalue = v; break; }
      case PlyType::u8: { std::uint8_t v; std::memcpy(&v, b, 1); ivalue = v; break; }
      case PlyType::i16: { std::int16_t v; std::memcpy(&v, b, 2); ivalue = v; break; }
      case PlyType::u16: { std::uint16_t v; std::memcpy(&v, b, 2); ivalue = v; break; }
      case PlyType::i32: { std::int32_t v; std::memcpy(&v, b, 4); ivalue = v; break; }
      case PlyType::u32: { std::uint32_t v; std::memcpy(&v, b, 4); ivalue = v; break; }
      case PlyType::f32: { float v; std::memcpy(&v, b, 4); value = v; return true; }
      case PlyType::f64: { double v; std::memcpy(&v, b, 8); value = v; return true; }
    }
    value = static_cast<double>(ivalue);
    return true;
  }
};

bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

PlyScan scan_ply(const Ctx& ctx, std::string_view data) {
  PlyScan out;
  // header: lines up to "end_header"
  std::size_t pos = 0;
  auto header_line = [&](std::string_view& line) {
    if (pos >= data.size()) return false;
    std::size_t e = data.find('\n', pos);
    if (e == std::string_view::npos) e = data.size();
    line = trim(data.substr(pos, e - pos));
    pos = e + 1;
    return true;
  };
  std::string_view line;
  std::vector<std::string_view> tok;
  if (!header_line(line) || line != "ply") ctx.io("not a PLY file: first line is not 'ply'");
  {  // OpenMesh's PLY header parser can loop forever on odd bytes: accept plain text only
    const std::size_t end = data.find("end_header");
    const std::string_view header = data.substr(0, end == std::string_view::npos ? data.size() : end);
    for (std::size_t i = 0; i < header.size(); ++i) {
      const auto c = static_cast<unsigned char>(header[i]);
      if (!(std::isprint(c) || c == '\n' || c == '\r' || c == '\t'))
        ctx.io(cat("PLY header holds a non-text byte (0x", std::hex, static_cast<int>(c), std::dec, ") at offset ", i));
    }
  }
  std::vector<PlyElement> elements;
  bool have_format = false, ended = false, little = true;
  while (header_line(line)) {
    split(line, tok);
    if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "end_header") {
      ended = true;
      break;
    }
    if (tok[0] == "format") {
      if (tok.size() != 3 || tok[2] != "1.0") ctx.io(cat("bad PLY format line: ", shown(line)));
      if (tok[1] == "ascii") out.binary = false;
      else if (tok[1] == "binary_little_endian") out.binary = true, little = true;
      else if (tok[1] == "binary_big_endian") out.binary = true, little = false;
      else ctx.io(cat("unknown PLY format ", shown(tok[1])));
      have_format = true;
    } else if (tok[0] == "element") {
      PlyElement e;
      std::int64_t n = 0;
      if (tok.size() != 3 || !parse_int(tok[2], n) || n < 0) ctx.io(cat("bad PLY element line: ", shown(line)));
      e.name = std::string(tok[1]);
      e.count = static_cast<std::uint64_t>(n);
      elements.push_back(e);
    } else if (tok[0] == "property") {
      if (elements.empty()) ctx.io("PLY property before any element");
      PlyProperty p;
      if (tok.size() == 5 && tok[1] == "list") {
        p.list = true;
        if (!ply_type(tok[2], p.count_type) || !ply_integer(p.count_type) || !ply_type(tok[3], p.type))
          ctx.io(cat("bad PLY list property: ", shown(line)));
        p.name = std::string(tok[4]);
      } else if (tok.size() == 3) {
        if (!ply_type(tok[1], p.type)) ctx.io(cat("unknown PLY property type ", shown(tok[1])));
        p.name = std::string(tok[2]);
      } else {
        ctx.io(cat("bad PLY property line: ", shown(line)));
      }
      elements.back().properties.push_back(p);
    } else {
      ctx.io(cat("unexpected PLY header line: ", shown(line)));
    }
  }
  if (!ended) ctx.io("truncated PLY header (no end_header)");
  if (!have_format) ctx.io("PLY header has no format line");
  const std::size_t body = std::min(pos, data.size());
  const std::size_t room = data.size() - body;

  // which element/property carries what we need
  int vertex_element = -1, face_element = -1;
  int xyz[3] = {-1, -1, -1}, face_list = -1;
  for (std::size_t e = 0; e < elements.size(); ++e) {
    const auto& el = elements[e];
    if (el.name == "vertex" && vertex_element < 0) {
      vertex_element = static_cast<int>(e);
      for (std::size_t k = 0; k < el.properties.size(); ++k)
        for (int c = 0; c < 3; ++c)
          if (el.properties[k].name == std::string(1, static_cast<char>('x' + c)) && !el.properties[k].list)
            xyz[c] = static_cast<int>(k);
      if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) ctx.io("PLY vertex element lacks x, y or z");
    } else if (el.name == "face" && face_element < 0) {
      face_element = static_cast<int>(e);
      for (std::size_t k = 0; k < el.properties.size(); ++k)
        if (el.properties[k].list &&
            (el.properties[k].name == "vertex_indices" || el.properties[k].name == "vertex_index"))
          face_list = static_cast<int>(k);
      if (face_list < 0) ctx.io("PLY face element has no vertex_indices list");
      if (!ply_integer(el.properties[static_cast<std::size_t>(face_list)].type))
        ctx.io("PLY vertex_indices are not integers");
    }
  }
  if (vertex_element < 0) ctx.io("PLY file has no vertex element");
  // header counts against the file size before anything is allocated
  std::uint64_t need = 0;
  for (const auto& el : elements) {
    std::uint64_t min_bytes = 0;
    for (const auto& p : el.properties) min_bytes += out.binary ? ply_size(p.list ? p.count_type : p.type) : 2;
    const std::uint64_t limit = min_bytes == 0 ? room : room / min_bytes;
    if (el.count > limit || (need += el.count * min_bytes) > room)
      ctx.io(cat("PLY header claims ", el.count, " '", el.name, "' elements, which cannot fit in the remaining ", room,
                 " bytes (truncated file or corrupt header)"));
  }
  const auto& vel = elements[static_cast<std::size_t>(vertex_element)];
  if (vel.count > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) ctx.io("too many vertices");
  out.header_vertices = static_cast<std::size_t>(vel.count);
  out.header_faces = face_element >= 0 ? static_cast<std::size_t>(elements[face_element].count) : 0;
  out.raw.xyz.reserve(out.header_vertices * 3);

  // walk the body
  BinaryCursor bin{reinterpret_cast<const unsigned char*>(data.data()) + body,
                   reinterpret_cast<const unsigned char*>(data.data()) + data.size(),
                   little != host_is_little_endian()};
  std::size_t tpos = body;
  auto next_token = [&](std::string_view& t) {
    while (tpos < data.size() && is_space(data[tpos])) ++tpos;
    const std::size_t b = tpos;
    while (tpos < data.size() && !is_space(data[tpos])) ++tpos;
    t = data.substr(b, tpos - b);
    return tpos > b;
  };
  auto value = [&](PlyType t, const std::string& what, double& d, std::int64_t& i) {
    if (out.binary) {
      if (!bin.read(t, d, i)) ctx.io(cat("truncated PLY body while reading ", what));
      if (!std::isfinite(d)) ctx.invalid(cat(what, " is not finite"));
      if (std::abs(d) > static_cast<double>(std::numeric_limits<float>::max()))
        ctx.invalid(cat(what, " is outside the float range"));
      return;
    }
    std::string_view token;
    if (!next_token(token)) ctx.io(cat("truncated PLY body while reading ", what));
    if (ply_integer(t)) {
      if (!parse_int(token, i)) ctx.io(cat(what, ": ", shown(token), " is not an integer"));
      d = static_cast<double>(i);
      return;
    }
    switch (parse_double(token, d)) {
      case NumberParse::ok: return;
      case NumberParse::non_finite: ctx.invalid(cat(what, " is not finite: ", shown(token)));
      case NumberParse::out_of_float_range: ctx.invalid(cat(what, " is outside the float range: ", shown(token)));
      case NumberParse::not_a_number: ctx.io(cat(what, ": ", shown(token), " is not a number"));
    }
  };
  auto in_range = [&](PlyType t, std::int64_t i) {
    switch (t) {
      case PlyType::i8: return i >= INT8_MIN && i <= INT8_MAX;
      case PlyType::u8: return i >= 0 && i <= UINT8_MAX;
      case PlyType::i16: return i >= INT16_MIN && i <= INT16_MAX;
      case PlyType::u16: return i >= 0 && i <= UINT16_MAX;
      case PlyType::i32: return i >= INT32_MIN && i <= INT32_MAX;
      case PlyType::u32: return i >= 0 && i <= static_cast<std::int64_t>(UINT32_MAX);
      default: return true;
    }
  };
  for (std::size_t e = 0; e < elements.size(); ++e) {
    const auto& el = elements[e];
    for (std::uint64_t n = 0; n < el.count; ++n) {
      double pt[3] = {0, 0, 0};
      for (std::size_t k = 0; k < el.properties.size(); ++k) {
        const auto& p = el.properties[k];
        const std::string what = cat(el.name, " ", n, " property ", p.name);
        double d = 0;
        std::int64_t i = 0;
        if (!p.list) {
          value(p.type, what, d, i);
          if (ply_integer(p.type) && !in_range(p.type, i)) ctx.io(cat(what, ": ", i, " does not fit its type"));
          if (static_cast<int>(e) == vertex_element)
            for (int c = 0; c < 3; ++c)
              if (xyz[c] == static_cast<int>(k)) pt[c] = d;
          continue;
        }
        value(p.count_type, what + " (list length)", d, i);
        if (i < 0 || !in_range(p.count_type, i)) ctx.io(cat(what, ": bad list length ", i));
        if (out.binary && static_cast<std::uint64_t>(i) * ply_size(p.type) > static_cast<std::uint64_t>(bin.end - bin.p))
          ctx.io(cat("truncated PLY body: ", what, " announces ", i, " entries"));
        const bool corners = static_cast<int>(e) == face_element && static_cast<int>(k) == face_list;
        for (std::int64_t j = 0; j < i; ++j) {
          std::int64_t item = 0;
          value(p.type, what, d, item);
          if (ply_integer(p.type) && !in_range(p.type, item)) ctx.io(cat(what, ": ", item, " does not fit its type"));
          if (corners) out.raw.corners.push_back(item);
        }
        if (corners) {
          out.raw.end_polygon();
          check_polygon(ctx, out.raw, out.raw.num_polygons() - 1);
        }
      }
      if (static_cast<int>(e) == vertex_element) out.raw.add_vertex(pt[0], pt[1], pt[2]);
    }
  }
  check_index_range(ctx, out.raw);
  return out;
}

// ---- STL ------------------------------------------------------------------------------------

struct StlScan {
  bool binary = false;
  std::size_t facets = 0;
};

StlScan scan_stl(const Ctx& ctx, std::string_view data) {
  StlScan out;
  if (data.size() >= 84) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    if (!host_is_little_endian()) n = __builtin_bswap32(n);
    if (84 + 50 * static_cast<std::uint64_t>(n) == data.size()) {
      out.binary = true;
      out.facets = n;
      for (std::uint32_t f = 0; f < n; ++f)
        for (int k = 3; k < 12; ++k) {  // skip the normal, check the corners
          float v;
          std::memcpy(&v, data.data() + 84 + 50 * static_cast<std::size_t>(f) + 4 * k, 4);
          if (!std::isfinite(v)) ctx.invalid(cat("facet ", f, " has a non-finite coordinate"));
        }
      return out;
    }
  }
  const std::string_view head = trim(data.substr(0, 512));
  if (lower(std::string(head.substr(0, 5))) != "solid") {
    if (data.size() >= 84) {
      std::uint32_t n = 0;
      std::memcpy(&n, data.data() + 80, 4);
      ctx.io(cat("binary STL header says ", n, " triangles (", 84 + 50 * static_cast<std::uint64_t>(n),
                 " bytes) but the file has ", data.size(), " bytes"));
    }
    ctx.io("not an STL file (neither 'solid' nor a binary STL header)");
  }
  // ascii: facet normal n n n / outer loop / vertex x y z (3x) / endloop / endfacet
  Lines lines(data, false);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::size_t vertices = 0;
  int in_facet = 0;  // corners seen in the current facet, -1 outside
  in_facet = -1;
  while (lines.next(line)) {
    split(line, tok);
    const std::string kind = lower(std::string(tok[0]));
    if (kind == "solid" || kind == "endsolid" || kind == "outer" || kind == "endloop") continue;
    if (kind == "facet") {
      if (in_facet >= 0) ctx.io(cat("STL facet not closed before line ", lines.number()));
      in_facet = 0;
    } else if (kind == "vertex") {
      if (in_facet < 0 || in_facet >= 3) ctx.io(cat("STL vertex outside a facet or 4th corner at line ", lines.number()));
      if (tok.size() != 4) ctx.io(cat("STL vertex line needs 3 values (line ", lines.number(), ")"));
      for (int c = 1; c <= 3; ++c) coordinate(ctx, tok[static_cast<std::size_t>(c)], vertices, lines.number());
      ++vertices;
      ++in_facet;
    } else if (kind == "endfacet") {
      if (in_facet != 3) ctx.io(cat("STL facet with ", std::max(in_facet, 0), " corners ends at line ", lines.number()));
      ++out.facets;
      in_facet = -1;
    } else {
      ctx.io(cat("unexpected STL keyword ", shown(tok[0]), " (line ", lines.number(), ")"));
    }
  }
  if (in_facet >= 0) ctx.io("truncated STL: last facet not closed");
  return out;
}

// ---- OpenMesh side --------------------------------------------------------------------------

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

/// The scan and OpenMesh must agree; coordinates to float precision.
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

// ---- bytes ----------------------------------------------------------------------------------

std::string read_bytes(const Ctx& ctx) {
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

std::string gunzip(const Ctx& ctx, const std::string& packed) {
  constexpr std::size_t max_size = std::size_t(1) << 32;  // refuse to inflate beyond 4 GiB
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK) ctx.io("zlib initialisation failed");
  std::string out;
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(packed.data()));
  zs.avail_in = static_cast<uInt>(packed.size());
  if (packed.size() > std::numeric_limits<uInt>::max()) {
    inflateEnd(&zs);
    ctx.io("compressed file too large");
  }
  char buf[1 << 16];
  int rc = Z_OK;
  while (true) {
    zs.next_out = reinterpret_cast<Bytef*>(buf);
    zs.avail_out = sizeof buf;
    rc = inflate(&zs, Z_NO_FLUSH);
    out.append(buf, sizeof buf - zs.avail_out);
    if (out.size() > max_size) {
      inflateEnd(&zs);
      ctx.io("decompressed size exceeds 4 GiB");
    }
    if (rc == Z_STREAM_END) {
      if (zs.avail_in == 0) break;
      if (inflateReset(&zs) != Z_OK) break;  // concatenated gzip members
      continue;
    }
    if (rc != Z_OK) {
      const std::string why = zs.msg ? zs.msg : "unknown error";
      inflateEnd(&zs);
      ctx.io(cat("not valid gzip data (zlib: ", why, ")"));
    }
    if (zs.avail_in == 0 && zs.avail_out != 0) {
      inflateEnd(&zs);
      ctx.io("truncated gzip data");
    }
  }
  inflateEnd(&zs);
  return out;
}

/// Lower-cased format extension ("off", "obj", "ply", "stl") and whether ".gz" follows it.
std::string format_of(const std::string& path, bool& gz, const char* who) {
  std::string name = lower(fs::path(path).filename().string());
  gz = name.size() > 3 && name.compare(name.size() - 3, 3, ".gz") == 0;
  if (gz) name.resize(name.size() - 3);
  const std::size_t dot = name.rfind('.');
  const std::string ext = dot == std::string::npos ? std::string() : name.substr(dot + 1);
  return (ext == "off" || ext == "obj" || ext == "ply" || ext == "stl") ? ext : std::string(who);
}

}  // namespace

Mesh read_mesh(const std::string& path, MeshReadReport* report) {
  const Ctx ctx{path};
  bool gz = false;
  if (format_of(path, gz, "").empty())
    ctx.io("unknown extension (expected .off .obj .ply .stl, optionally followed by .gz)");
  return read_mesh_from_memory(read_bytes(ctx), path, report);
}

Mesh read_mesh_from_memory(std::string bytes, const std::string& path, MeshReadReport* report) {
  const Ctx ctx{path};
  bool gz = false;
  const std::string ext = format_of(path, gz, "");
  if (ext.empty()) ctx.io("unknown extension (expected .off .obj .ply .stl, optionally followed by .gz)");
  if (bytes.empty()) ctx.io("empty file");
  if (gz) {
    bytes = gunzip(ctx, bytes);
    if (bytes.empty()) ctx.io("empty file (after gzip decompression)");
  }

  MeshReadReport rep;
  RawMesh raw;
  if (ext == "off") {
    std::string text;
    OffScan s = scan_off(ctx, bytes, text);
    const RawMesh om = openmesh_read(ctx, text, ext, false, s.raw.num_vertices(), s.raw.num_polygons());
    cross_check(ctx, s.raw, om, ext);
    raw = std::move(s.raw);
  } else if (ext == "obj") {
    std::string text;
    raw = scan_obj(ctx, bytes, text);
    const RawMesh om = openmesh_read(ctx, text, ext, false, raw.num_vertices(), raw.num_polygons());
    cross_check(ctx, raw, om, ext);
  } else if (ext == "ply") {
    PlyScan s = scan_ply(ctx, bytes);
    const RawMesh om = openmesh_read(ctx, bytes, ext, s.binary, s.raw.num_vertices(), s.raw.num_polygons());
    cross_check(ctx, s.raw, om, ext);
    raw = std::move(s.raw);
  } else {  // stl: OpenMesh merges the 3 corners of each facet into shared vertices
    const StlScan s = scan_stl(ctx, bytes);
    if (s.facets == 0) ctx.invalid("mesh has no faces");
    raw = openmesh_read(ctx, bytes, ext, s.binary, 3 * s.facets, s.facets);
    if (raw.num_polygons() != s.facets)
      ctx.io(cat("OpenMesh's stl reader read ", raw.num_polygons(), " facets, the file holds ", s.facets));
    for (std::size_t p = 0; p < raw.num_polygons(); ++p) check_polygon(ctx, raw, p);
    check_index_range(ctx, raw);
    for (std::size_t i = 0; i < raw.xyz.size(); ++i)
      if (!std::isfinite(raw.xyz[i])) ctx.io(cat("OpenMesh's stl reader produced a non-finite vertex ", i / 3));
  }
  rep.vertices_in_file = static_cast<Eigen::Index>(raw.num_vertices());
  rep.polygons_in_file = static_cast<Eigen::Index>(raw.num_polygons());
  if (raw.num_polygons() == 0) ctx.invalid("mesh has no faces");

  // to the library's type: fan-triangulate polygons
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
  raw = RawMesh();

  // preconditions, then orientation
  const std::string where = "read_mesh: " + path;
  validate_mesh(mesh, where, /*allow_degenerate=*/true);
  rep.reoriented_faces = orient_faces_consistently(mesh, where);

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
  if (report) *report = std::move(rep);
  return mesh;
}

// ---- writing --------------------------------------------------------------------------------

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
  const std::string who = "write_mesh: " + path + ": ";
  bool gz = false;
  const std::string ext = format_of(path, gz, "");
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
