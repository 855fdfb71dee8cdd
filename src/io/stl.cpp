/// \file io/stl.cpp
/// \brief Validating scan of STL, binary (the size must match the facet count) or ascii.

#include "formats.h"
#include "tokens.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

namespace spectral_corr::io {
namespace {

/// Binary STL: 80-byte header, uint32 facet count (little endian), 50 bytes per facet.
/// \return false when the size does not match a binary STL (the file may be ascii)
bool scan_binary_stl(const Ctx& ctx, std::string_view data, StlScan& out) {
  if (data.size() < 84) return false;
  std::uint32_t n = 0;
  std::memcpy(&n, data.data() + 80, 4);
  if (!host_is_little_endian()) n = __builtin_bswap32(n);
  if (84 + 50 * static_cast<std::uint64_t>(n) != data.size()) return false;
  out.binary = true;
  out.facets = n;
  for (std::uint32_t f = 0; f < n; ++f)
    for (int k = 3; k < 12; ++k) {  // skip the normal, check the corners
      float v;
      std::memcpy(&v, data.data() + 84 + 50 * static_cast<std::size_t>(f) + 4 * k, 4);
      if (!std::isfinite(v)) ctx.invalid(cat("facet ", f, " has a non-finite coordinate"));
    }
  return true;
}

/// Ascii STL: facet normal n n n / outer loop / vertex x y z (3x) / endloop / endfacet
void scan_ascii_stl(const Ctx& ctx, std::string_view data, StlScan& out) {
  Lines lines(data, false);
  std::string_view line;
  std::vector<std::string_view> tok;
  std::size_t vertices = 0;
  int in_facet = -1;  // corners seen in the current facet, -1 outside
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
}

}  // namespace

StlScan scan_stl(const Ctx& ctx, std::string_view data) {
  StlScan out;
  if (scan_binary_stl(ctx, data, out)) return out;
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
  scan_ascii_stl(ctx, data, out);
  return out;
}

}  // namespace spectral_corr::io
