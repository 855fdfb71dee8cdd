/// \file io/obj.cpp
/// \brief Validating scan of OBJ (v/vt/vn/f; materials, groups, smoothing, lines and points ignored).
///
/// OpenMesh is handed canonical "v x y z" and "f i j k ..." lines with the file's own tokens
/// (vertex part of each corner only, relative indices kept), so that it never opens material files
/// relative to the working directory nor sees odd statements.

#include "formats.h"
#include "tokens.h"

#include <cstdint>
#include <limits>

namespace spectral_corr::io {
namespace {

/// The scan's state while it walks the statements.
class ObjScanner {
 public:
  ObjScanner(const Ctx& ctx, std::string_view data, std::string& for_openmesh)
      : ctx_(ctx), lines_(data, true), for_openmesh_(for_openmesh) {
    for_openmesh_.clear();
    for_openmesh_.reserve(data.size());
  }

  RawMesh run() {
    std::string_view line;
    while (lines_.next(line)) {
      split(line, tok_);
      const std::string_view kind = tok_[0];
      if (kind == "mtllib" || kind == "usemtl") continue;
      if (kind == "v") {
        vertex();
      } else if (kind == "vt" || kind == "vn") {
        attribute(kind);
      } else if (kind == "f") {
        face();
      } else if (kind == "o" || kind == "g" || kind == "s" || kind == "l" || kind == "p" || kind == "vp") {
        // groups, smoothing, lines, points: no effect on the triangle mesh
      } else {
        ctx_.io(cat("unexpected OBJ statement ", shown(kind), " (line ", lines_.number(), ")"));
      }
    }
    if (raw_.num_vertices() > static_cast<std::size_t>(std::numeric_limits<int>::max())) ctx_.io("too many vertices");
    return std::move(raw_);
  }

 private:
  /// "v x y z [w or colors]"
  void vertex() {
    if (tok_.size() < 4)
      ctx_.io(cat("vertex ", raw_.num_vertices(), " has ", tok_.size() - 1, " values, 3 expected (line ",
                  lines_.number(), ")"));
    const std::size_t v = raw_.num_vertices();
    raw_.add_vertex(coordinate(ctx_, tok_[1], v, lines_.number()), coordinate(ctx_, tok_[2], v, lines_.number()),
                    coordinate(ctx_, tok_[3], v, lines_.number()));
    append_tokens(for_openmesh_, tok_, 0, 4);
    for (std::size_t k = 4; k < tok_.size(); ++k) {  // optional w or colors: numeric too
      double dummy;
      if (parse_double(tok_[k], dummy) != NumberParse::ok)
        ctx_.io(cat("vertex ", v, ": bad value ", shown(tok_[k]), " (line ", lines_.number(), ")"));
    }
  }

  /// "vt u [v [w]]" or "vn x y z": numeric, counted for the face corners that refer to them
  void attribute(std::string_view kind) {
    for (std::size_t k = 1; k < tok_.size(); ++k) {
      double dummy;
      if (parse_double(tok_[k], dummy) != NumberParse::ok)
        ctx_.io(cat("bad ", kind, " value ", shown(tok_[k]), " (line ", lines_.number(), ")"));
    }
    if (tok_.size() < (kind == "vn" ? 4u : 2u)) ctx_.io(cat("short ", kind, " line ", lines_.number()));
    ++(kind == "vt" ? nvt_ : nvn_);
  }

  /// "f v[/vt[/vn]] ...": the vertex parts become the polygon, the others must be defined
  void face() {
    const std::size_t face = raw_.num_polygons();
    const auto nv = static_cast<std::int64_t>(raw_.num_vertices());
    for_openmesh_ += 'f';
    for (std::size_t k = 1; k < tok_.size(); ++k) {
      const std::string_view t = tok_[k];
      const std::size_t s1 = t.find('/');
      for_openmesh_ += ' ';
      for_openmesh_ += t.substr(0, s1);
      raw_.corners.push_back(resolve(t.substr(0, s1), nv, "vertex", face));
      if (s1 != std::string_view::npos) {
        const std::string_view rest = t.substr(s1 + 1);
        const std::size_t s2 = rest.find('/');
        const std::string_view vt = rest.substr(0, s2);
        if (!vt.empty()) resolve(vt, nvt_, "texture coordinate", face);
        if (s2 != std::string_view::npos) {
          const std::string_view vn = rest.substr(s2 + 1);
          if (vn.find('/') != std::string_view::npos) ctx_.io(cat("bad face corner ", shown(t)));
          if (!vn.empty()) resolve(vn, nvn_, "normal", face);
        }
      }
    }
    for_openmesh_ += '\n';
    raw_.end_polygon();
    check_polygon(ctx_, raw_, face);
  }

  /// 0-based index of a corner's reference (1-based, negative = relative to the end)
  std::int64_t resolve(std::string_view t, std::int64_t count, const char* what, std::size_t face) const {
    std::int64_t i = 0;
    if (!parse_int(t, i))
      ctx_.io(cat("face ", face, ": ", what, " index ", shown(t), " is not an integer (line ", lines_.number(), ")"));
    const std::int64_t abs = i > 0 ? i - 1 : count + i;
    if (i == 0 || abs < 0 || abs >= count)
      ctx_.invalid(cat("face ", face, " refers to ", what, " ", i, " but only ", count,
                       " are defined before it (line ", lines_.number(), ")"));
    return abs;
  }

  const Ctx& ctx_;
  Lines lines_;
  std::string& for_openmesh_;
  std::vector<std::string_view> tok_;
  RawMesh raw_;
  std::int64_t nvt_ = 0, nvn_ = 0;
};

}  // namespace

RawMesh scan_obj(const Ctx& ctx, std::string_view data, std::string& for_openmesh) {
  return ObjScanner(ctx, data, for_openmesh).run();
}

}  // namespace spectral_corr::io
