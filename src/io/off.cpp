/// \file io/off.cpp
/// \brief Validating scan of ascii OFF (OFF/COFF/NOFF/CNOFF/STOFF headers, not "OFF BINARY").
///
/// OpenMesh is handed a canonical plain OFF built from the file's own tokens: its OFF reader
/// misparses comment lines, and extra values on a face line made it grow a face without bound
/// (found by the fuzzer).

#include "formats.h"
#include "tokens.h"

#include <cstdint>
#include <limits>

namespace spectral_corr::io {
namespace {

struct OffCounts {
  std::int64_t vertices = 0, faces = 0;
};

/// The magic line and the counts line (which may be the rest of the magic line), checked against
/// the bytes that remain after them.
OffCounts read_off_header(const Ctx& ctx, Lines& lines, std::vector<std::string_view>& tok) {
  std::string_view line;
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
  return {nv, nf};
}

/// Face line \p f: "k i_1 ... i_k [extra values]", its k + 1 tokens copied to \p for_openmesh.
void read_off_face(const Ctx& ctx, const Lines& lines, const std::vector<std::string_view>& tok, std::int64_t f,
                   RawMesh& raw, std::string& for_openmesh) {
  std::int64_t k = 0;
  if (!parse_int(tok[0], k) || k < 0)
    ctx.io(cat("face ", f, ": bad corner count ", shown(tok[0]), " (line ", lines.number(), ")"));
  if (static_cast<std::uint64_t>(k) + 1 > tok.size())
    ctx.io(cat("face ", f, " announces ", k, " corners but lists ", tok.size() - 1, " (line ", lines.number(), ")"));
  for (std::int64_t c = 1; c <= k; ++c) {
    std::int64_t idx = 0;
    if (!parse_int(tok[static_cast<std::size_t>(c)], idx))
      ctx.io(cat("face ", f, ": vertex index ", shown(tok[static_cast<std::size_t>(c)]), " is not an integer (line ",
                 lines.number(), ")"));
    raw.corners.push_back(idx);
  }
  append_tokens(for_openmesh, tok, 0, static_cast<std::size_t>(k) + 1);
  raw.end_polygon();
  check_polygon(ctx, raw, static_cast<std::size_t>(f));
}

}  // namespace

OffScan scan_off(const Ctx& ctx, std::string_view data, std::string& for_openmesh) {
  OffScan out;
  Lines lines(data, true);
  std::string_view line;
  std::vector<std::string_view> tok;
  const OffCounts counts = read_off_header(ctx, lines, tok);
  const std::int64_t nv = counts.vertices, nf = counts.faces;
  out.header_vertices = static_cast<std::size_t>(nv);
  out.header_faces = static_cast<std::size_t>(nf);
  out.raw.xyz.reserve(static_cast<std::size_t>(nv) * 3);
  for_openmesh.clear();
  for_openmesh.reserve(data.size());
  for_openmesh += cat("OFF\n", nv, ' ', nf, " 0\n");
  for (std::int64_t v = 0; v < nv; ++v) {
    if (!lines.next(line)) ctx.io(cat("truncated: header says ", nv, " vertices but the file ends after ", v));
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
    if (!lines.next(line)) ctx.io(cat("truncated: header says ", nf, " faces but the file ends after ", f));
    split(line, tok);
    read_off_face(ctx, lines, tok, f, out.raw, for_openmesh);
  }
  // What follows the announced faces is not read (OFF has no end marker), but a header that
  // announces too few faces, or a second mesh appended, must not go unnoticed: read_mesh warns.
  while (lines.next(line)) {
    if (out.raw.ignored_lines++ == 0) out.raw.first_ignored_line = lines.number();
  }
  check_index_range(ctx, out.raw);
  return out;
}

}  // namespace spectral_corr::io
