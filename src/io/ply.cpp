/// \file io/ply.cpp
/// \brief Validating scan of PLY 1.0, ascii and binary (either endianness), in named steps: the
/// header as text, its elements and properties, where x/y/z and the face list are, the element
/// counts against the file size, then the body.

#include "formats.h"
#include "tokens.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace spectral_corr::io {
namespace {

// ---- types --------------------------------------------------------------------------------------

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

/// Whether integer \p i fits PLY type \p t (always true for the float types).
bool fits(PlyType t, std::int64_t i) {
  switch (t) {
    case PlyType::i8: return i >= INT8_MIN && i <= INT8_MAX;
    case PlyType::u8: return i >= 0 && i <= UINT8_MAX;
    case PlyType::i16: return i >= INT16_MIN && i <= INT16_MAX;
    case PlyType::u16: return i >= 0 && i <= UINT16_MAX;
    case PlyType::i32: return i >= INT32_MIN && i <= INT32_MAX;
    case PlyType::u32: return i >= 0 && i <= static_cast<std::int64_t>(UINT32_MAX);
    default: return true;
  }
}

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

struct PlyHeader {
  std::vector<PlyElement> elements;
  bool binary = false;
  bool little = true;     ///< byte order of a binary body
  std::size_t body = 0;   ///< offset of the first body byte
};

/// Where the mesh is: indices into PlyHeader::elements and their properties, -1 when absent.
struct PlyLayout {
  int vertex_element = -1, face_element = -1;
  int xyz[3] = {-1, -1, -1};
  int face_list = -1;
};

// ---- header -------------------------------------------------------------------------------------

/// OpenMesh's PLY header parser can loop forever on odd bytes: accept plain text only.
void check_header_is_text(const Ctx& ctx, std::string_view data) {
  const std::size_t end = data.find("end_header");
  const std::string_view header = data.substr(0, end == std::string_view::npos ? data.size() : end);
  for (std::size_t i = 0; i < header.size(); ++i) {
    const auto c = static_cast<unsigned char>(header[i]);
    if (!(std::isprint(c) || c == '\n' || c == '\r' || c == '\t'))
      ctx.io(cat("PLY header holds a non-text byte (0x", std::hex, static_cast<int>(c), std::dec, ") at offset ", i));
  }
}

/// "property <type> <name>" or "property list <count type> <type> <name>"
PlyProperty parse_property(const Ctx& ctx, const std::vector<std::string_view>& tok, std::string_view line) {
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
  return p;
}

/// The header lines up to "end_header": format, elements and their properties.
PlyHeader parse_header(const Ctx& ctx, std::string_view data) {
  PlyHeader h;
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
  check_header_is_text(ctx, data);
  bool have_format = false, ended = false;
  while (header_line(line)) {
    split(line, tok);
    if (tok.empty() || tok[0] == "comment" || tok[0] == "obj_info") continue;
    if (tok[0] == "end_header") {
      ended = true;
      break;
    }
    if (tok[0] == "format") {
      if (tok.size() != 3 || tok[2] != "1.0") ctx.io(cat("bad PLY format line: ", shown(line)));
      if (tok[1] == "ascii") h.binary = false;
      else if (tok[1] == "binary_little_endian") h.binary = true, h.little = true;
      else if (tok[1] == "binary_big_endian") h.binary = true, h.little = false;
      else ctx.io(cat("unknown PLY format ", shown(tok[1])));
      have_format = true;
    } else if (tok[0] == "element") {
      PlyElement e;
      std::int64_t n = 0;
      if (tok.size() != 3 || !parse_int(tok[2], n) || n < 0) ctx.io(cat("bad PLY element line: ", shown(line)));
      e.name = std::string(tok[1]);
      e.count = static_cast<std::uint64_t>(n);
      h.elements.push_back(e);
    } else if (tok[0] == "property") {
      if (h.elements.empty()) ctx.io("PLY property before any element");
      h.elements.back().properties.push_back(parse_property(ctx, tok, line));
    } else {
      ctx.io(cat("unexpected PLY header line: ", shown(line)));
    }
  }
  if (!ended) ctx.io("truncated PLY header (no end_header)");
  if (!have_format) ctx.io("PLY header has no format line");
  h.body = std::min(pos, data.size());
  return h;
}

/// The first "vertex" element with its x, y, z and the first "face" element with its
/// vertex_indices (or vertex_index) list.
PlyLayout locate_mesh(const Ctx& ctx, const std::vector<PlyElement>& elements) {
  PlyLayout l;
  for (std::size_t e = 0; e < elements.size(); ++e) {
    const auto& el = elements[e];
    if (el.name == "vertex" && l.vertex_element < 0) {
      l.vertex_element = static_cast<int>(e);
      for (std::size_t k = 0; k < el.properties.size(); ++k)
        for (int c = 0; c < 3; ++c)
          if (el.properties[k].name == std::string(1, static_cast<char>('x' + c)) && !el.properties[k].list)
            l.xyz[c] = static_cast<int>(k);
      if (l.xyz[0] < 0 || l.xyz[1] < 0 || l.xyz[2] < 0) ctx.io("PLY vertex element lacks x, y or z");
    } else if (el.name == "face" && l.face_element < 0) {
      l.face_element = static_cast<int>(e);
      for (std::size_t k = 0; k < el.properties.size(); ++k)
        if (el.properties[k].list &&
            (el.properties[k].name == "vertex_indices" || el.properties[k].name == "vertex_index"))
          l.face_list = static_cast<int>(k);
      if (l.face_list < 0) ctx.io("PLY face element has no vertex_indices list");
      if (!ply_integer(el.properties[static_cast<std::size_t>(l.face_list)].type))
        ctx.io("PLY vertex_indices are not integers");
    }
  }
  if (l.vertex_element < 0) ctx.io("PLY file has no vertex element");
  return l;
}

/// Header counts against the file size, before anything is allocated: every property takes at
/// least its size in binary, two bytes ("0 ") in ascii.
void check_counts_fit(const Ctx& ctx, const PlyHeader& h, std::size_t room) {
  std::uint64_t need = 0;
  for (const auto& el : h.elements) {
    std::uint64_t min_bytes = 0;
    for (const auto& p : el.properties) min_bytes += h.binary ? ply_size(p.list ? p.count_type : p.type) : 2;
    const std::uint64_t limit = min_bytes == 0 ? room : room / min_bytes;
    if (el.count > limit || (need += el.count * min_bytes) > room)
      ctx.io(cat("PLY header claims ", el.count, " '", el.name, "' elements, which cannot fit in the remaining ", room,
                 " bytes (truncated file or corrupt header)"));
  }
}

// ---- body ---------------------------------------------------------------------------------------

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

/// Walks the body, ascii tokens or binary values, element by element.
class PlyBody {
 public:
  PlyBody(const Ctx& ctx, std::string_view data, const PlyHeader& h, const PlyLayout& layout, RawMesh& raw)
      : ctx_(ctx),
        data_(data),
        header_(h),
        layout_(layout),
        raw_(raw),
        bin_{reinterpret_cast<const unsigned char*>(data.data()) + h.body,
             reinterpret_cast<const unsigned char*>(data.data()) + data.size(), h.little != host_is_little_endian()},
        tpos_(h.body) {}

  void run() {
    for (std::size_t e = 0; e < header_.elements.size(); ++e) {
      const auto& el = header_.elements[e];
      for (std::uint64_t n = 0; n < el.count; ++n) element(static_cast<int>(e), el, n);
    }
  }

 private:
  /// Element \p n of \p el (index \p e): its properties in order; a vertex's x, y, z are kept.
  void element(int e, const PlyElement& el, std::uint64_t n) {
    double pt[3] = {0, 0, 0};
    for (std::size_t k = 0; k < el.properties.size(); ++k) {
      const auto& p = el.properties[k];
      const std::string what = cat(el.name, " ", n, " property ", p.name);
      double d = 0;
      std::int64_t i = 0;
      if (!p.list) {
        value(p.type, what, d, i);
        if (ply_integer(p.type) && !fits(p.type, i)) ctx_.io(cat(what, ": ", i, " does not fit its type"));
        if (e == layout_.vertex_element)
          for (int c = 0; c < 3; ++c)
            if (layout_.xyz[c] == static_cast<int>(k)) pt[c] = d;
        continue;
      }
      list(p, what, e == layout_.face_element && static_cast<int>(k) == layout_.face_list);
    }
    if (e == layout_.vertex_element) raw_.add_vertex(pt[0], pt[1], pt[2]);
  }

  /// A list property; when it holds a face's \p corners they become a polygon.
  void list(const PlyProperty& p, const std::string& what, bool corners) {
    double d = 0;
    std::int64_t i = 0;
    value(p.count_type, what + " (list length)", d, i);
    if (i < 0 || !fits(p.count_type, i)) ctx_.io(cat(what, ": bad list length ", i));
    if (header_.binary &&
        static_cast<std::uint64_t>(i) * ply_size(p.type) > static_cast<std::uint64_t>(bin_.end - bin_.p))
      ctx_.io(cat("truncated PLY body: ", what, " announces ", i, " entries"));
    for (std::int64_t j = 0; j < i; ++j) {
      std::int64_t item = 0;
      value(p.type, what, d, item);
      if (ply_integer(p.type) && !fits(p.type, item)) ctx_.io(cat(what, ": ", item, " does not fit its type"));
      if (corners) raw_.corners.push_back(item);
    }
    if (corners) {
      raw_.end_polygon();
      check_polygon(ctx_, raw_, raw_.num_polygons() - 1);
    }
  }

  /// The next value of type \p t: \p d always, \p i too for the integer types.
  void value(PlyType t, const std::string& what, double& d, std::int64_t& i) {
    if (header_.binary) {
      if (!bin_.read(t, d, i)) ctx_.io(cat("truncated PLY body while reading ", what));
      if (!std::isfinite(d)) ctx_.invalid(cat(what, " is not finite"));
      if (std::abs(d) > static_cast<double>(std::numeric_limits<float>::max()))
        ctx_.invalid(cat(what, " is outside the float range"));
      return;
    }
    std::string_view token;
    if (!next_token(token)) ctx_.io(cat("truncated PLY body while reading ", what));
    if (ply_integer(t)) {
      if (!parse_int(token, i)) ctx_.io(cat(what, ": ", shown(token), " is not an integer"));
      d = static_cast<double>(i);
      return;
    }
    switch (parse_double(token, d)) {
      case NumberParse::ok: return;
      case NumberParse::non_finite: ctx_.invalid(cat(what, " is not finite: ", shown(token)));
      case NumberParse::out_of_float_range: ctx_.invalid(cat(what, " is outside the float range: ", shown(token)));
      case NumberParse::not_a_number: ctx_.io(cat(what, ": ", shown(token), " is not a number"));
    }
  }

  /// The next whitespace-separated token of an ascii body; false at its end.
  bool next_token(std::string_view& t) {
    while (tpos_ < data_.size() && is_space(data_[tpos_])) ++tpos_;
    const std::size_t b = tpos_;
    while (tpos_ < data_.size() && !is_space(data_[tpos_])) ++tpos_;
    t = data_.substr(b, tpos_ - b);
    return tpos_ > b;
  }

  const Ctx& ctx_;
  std::string_view data_;
  const PlyHeader& header_;
  const PlyLayout& layout_;
  RawMesh& raw_;
  BinaryCursor bin_;
  std::size_t tpos_;  ///< ascii position
};

}  // namespace

PlyScan scan_ply(const Ctx& ctx, std::string_view data) {
  PlyScan out;
  const PlyHeader header = parse_header(ctx, data);
  out.binary = header.binary;
  const PlyLayout layout = locate_mesh(ctx, header.elements);
  check_counts_fit(ctx, header, data.size() - header.body);
  const auto& vel = header.elements[static_cast<std::size_t>(layout.vertex_element)];
  if (vel.count > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) ctx.io("too many vertices");
  out.header_vertices = static_cast<std::size_t>(vel.count);
  out.header_faces =
      layout.face_element >= 0 ? static_cast<std::size_t>(header.elements[layout.face_element].count) : 0;
  out.raw.xyz.reserve(out.header_vertices * 3);
  PlyBody(ctx, data, header, layout, out.raw).run();
  check_index_range(ctx, out.raw);
  return out;
}

}  // namespace spectral_corr::io
