#pragma once
/// \file shape_cache.h
/// \brief Prepared shapes (prepared_shape.h) kept on disk, so that a later batch reuses each
/// shape's own work instead of sampling it again.
///
/// File format (native byte order, checked by a marker), version shape_cache_format:
///   "SCSHAPE\n"                      8 bytes of magic
///   u32 0x01020304                   byte-order marker
///   u32 format version               shape_cache_format
///   str library version              SPECTRAL_CORR_VERSION of the writer
///   u64 mesh content hash            content_hash() of the mesh file's bytes
///   str per-shape options            describe_shape_options() of the writer
///   u64 payload size, u64 payload hash (content_hash of the payload bytes)
///   payload: the mesh, unit, component mask, sampling (base vertices, #N by #V rows, radius),
///            embedding, normals, Laplace–Beltrami basis (#n by k functions, k values, #n masses,
///            #n vertices, #n + 1 edge-graph offsets, 2 #E neighbours), the proxy lift (#V
///            original vertices, #Vg by 3 positions, #Vg owners, #Vg by 3 corners and weights of
///            the given mesh's #Vg vertices; all empty without a proxy), timings, notes (str = u64 length + bytes; matrices = i64 rows, i64 cols,
///            column-major values)
/// Everything is checked on load: any difference in the header, a truncated file or a payload
/// whose hash differs is an IoError, so that a corrupt or stale entry is recomputed, never
/// trusted. Files are written atomically (temporary file + rename). An entry of a #V-vertex shape
/// with #N base vertices and a k-function basis takes about 8 (#N + k) #V bytes (21 MB at
/// 400 + 120 x 5000).
///
/// Bump shape_cache_format whenever a per-shape stage changes what it computes or stores: the
/// library version alone does not change between commits.

#include <spectral_corr/pipeline.h>
#include <spectral_corr/prepared_shape.h>

#include <cstdint>
#include <string>
#include <vector>

namespace spectral_corr {

/// Version of the cache file format (and of the per-shape computations it stores).
/// 2: the Laplace–Beltrami basis. 3: its edge graph (ZoomOut's local search); the default
/// geodesics became our heat method (a different per-shape options line anyway). 4: the proxy
/// lift (proxy.h). 5: the basis scaled to unit area (laplace_basis.h).
inline constexpr std::uint32_t shape_cache_format = 5;

/// \brief A 64-bit hash of \p bytes (word-wise FNV-style multiply and xor-shift: not
/// cryptographic; every change confined to one 8-byte word changes it).
std::uint64_t content_hash(const std::string& bytes);

/// \brief The options that change a prepared shape, and only those, as one line
/// (e.g. "geodesics=heat samples=400 radius=0 seed=0 basis=120"): same line, same prepared shape.
std::string describe_shape_options(const PipelineOptions& options);

/// What a cache entry must match to be used.
struct ShapeCacheKey {
  std::uint64_t mesh_hash = 0;  ///< content_hash() of the mesh file's bytes (as stored, e.g. still gzipped)
  std::string options;          ///< describe_shape_options()
};

/// \brief The entry's file name inside a cache directory: "<mesh hash>-<options hash>.scshape"
/// (16 hex digits each): the same mesh contents and options find the same file wherever the
/// mesh lives.
std::string shape_cache_file_name(const ShapeCacheKey& key);

/// A prepared shape read back from the cache, with the notes stored beside it.
struct CachedShape {
  PreparedShape shape;  ///< solver is null: build it when the shape is a target (refinement)
  std::vector<std::string> notes;  ///< e.g. the reader's warnings when the entry was made
};

/// \brief The bytes of a cache entry of \p shape without its solver (what save_prepared_shape
/// writes): e.g. to send a prepared shape to another process.
/// \param notes  short lines stored with it
std::string prepared_shape_to_bytes(const PreparedShape& shape, const ShapeCacheKey& key,
                                    const std::vector<std::string>& notes = {});

/// \brief A prepared shape from the bytes of an entry, checked as load_prepared_shape checks a file.
/// \param where  names the bytes in error messages (a path, "pickled prepared shape")
/// \throw IoError as load_prepared_shape
CachedShape prepared_shape_from_bytes(const std::string& bytes, const ShapeCacheKey& key, const std::string& where);

/// \brief Write \p shape (without its solver) to \p path, atomically.
/// \param notes  short lines stored with it (returned by load_prepared_shape)
/// \throw IoError naming the path and the system error
void save_prepared_shape(const std::string& path, const PreparedShape& shape, const ShapeCacheKey& key,
                         const std::vector<std::string>& notes = {});

/// \brief Read an entry written by save_prepared_shape and check it against \p key.
/// \throw IoError saying why the entry cannot be used: missing or unreadable file, not a cache
///        file, another format or library version, another mesh or other options (stale),
///        truncated, or a payload hash mismatch (corrupt)
CachedShape load_prepared_shape(const std::string& path, const ShapeCacheKey& key);

}  // namespace spectral_corr
