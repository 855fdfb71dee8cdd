/// \file io/raw_mesh.cpp
/// \brief The polygon checks shared by every format's scan.

#include "raw_mesh.h"

#include <algorithm>
#include <cstddef>

namespace spectral_corr::io {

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

}  // namespace spectral_corr::io
