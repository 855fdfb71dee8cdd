#pragma once
/// \file io/formats.h
/// \brief Internal to read_mesh (not installed): the steps read_mesh_from_memory wires, one file
/// each: gzip.cpp (inflate), off.cpp, obj.cpp, ply.cpp, stl.cpp (the validating scans),
/// openmesh_reader.cpp (OpenMesh's reader into raw polygons, and the cross-check of both).
///
/// Each scan checks header counts against the file size before allocating anything, every token,
/// finite coordinates and index ranges, and throws IoError (garbled or truncated content) or
/// InvalidInputError (well-formed but invalid mesh data) with the file name, line and value.

#include "raw_mesh.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

namespace spectral_corr::io {

// ---- file names and bytes -----------------------------------------------------------------------

/// Lower-cased format extension ("off", "obj", "ply", "stl") of \p path and whether ".gz" follows
/// it; \p who when the extension is none of these.
std::string format_of(const std::string& path, bool& gz, const char* who);

/// Inflate gzip (or zlib) data, concatenated members included.
/// \throw IoError invalid or truncated data, or more than 4 GiB once inflated
std::string gunzip(const Ctx& ctx, const std::string& packed);

// ---- validating scans -------------------------------------------------------------------------

struct OffScan {
  RawMesh raw;
  std::size_t header_vertices = 0, header_faces = 0;
};

/// Scan an ascii OFF file; also returns in \p for_openmesh the text handed to OpenMesh: a
/// canonical plain OFF with the file's own tokens (3 per vertex line, k + 1 per face line), no
/// comments, colors or extra values.
OffScan scan_off(const Ctx& ctx, std::string_view data, std::string& for_openmesh);

/// Scan an OBJ file; also returns in \p for_openmesh the text handed to OpenMesh: canonical
/// "v x y z" and "f i j k ..." lines with the file's own tokens (vertex part of each corner only).
RawMesh scan_obj(const Ctx& ctx, std::string_view data, std::string& for_openmesh);

struct PlyScan {
  RawMesh raw;
  std::size_t header_vertices = 0, header_faces = 0;
  bool binary = false;
};

/// Scan a PLY file, ascii or binary of either endianness (OpenMesh reads the original bytes).
PlyScan scan_ply(const Ctx& ctx, std::string_view data);

struct StlScan {
  bool binary = false;
  std::size_t facets = 0;
};

/// Scan an STL file, ascii or binary: structure and finite corners only (OpenMesh merges the
/// corners into shared vertices, so the scan keeps no geometry).
StlScan scan_stl(const Ctx& ctx, std::string_view data);

inline bool host_is_little_endian() {
  const std::uint16_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// ---- OpenMesh -----------------------------------------------------------------------------------

/// OpenMesh's reader for extension \p ext ("off", "obj", "ply", "stl") on \p bytes, into raw
/// positions and index lists (no topology built). Serialized by a mutex (OpenMesh's readers and
/// stream toggles are global), with OpenMesh's log streams silenced.
/// \param max_vertices, max_faces  what the scan found: a reader producing more is rejected
/// \throw IoError the reader failed, or produced more than the limits
RawMesh openmesh_read(const Ctx& ctx, const std::string& bytes, const std::string& ext, bool binary,
                      std::size_t max_vertices, std::size_t max_faces);

/// The scan and OpenMesh must agree: counts, every face, coordinates to float precision.
/// \throw IoError naming the first disagreement
void cross_check(const Ctx& ctx, const RawMesh& scan, const RawMesh& om, const std::string& ext);

}  // namespace spectral_corr::io
