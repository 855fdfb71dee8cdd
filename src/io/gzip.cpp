/// \file io/gzip.cpp
/// \brief Inflating .gz inputs with zlib, capped at 4 GiB. The only translation unit using zlib.

#include "formats.h"

#include <zlib.h>

#include <limits>

namespace spectral_corr::io {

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

}  // namespace spectral_corr::io
