#pragma once
/// \file mesh_io.h
/// \brief Reading and writing triangle meshes (OpenMesh parsers, zlib for `.gz`).

#include <spectral_corr/types.h>

#include <string>
#include <vector>

namespace spectral_corr {

/// What the reader found and did, beyond the mesh itself.
struct MeshReadReport {
  Eigen::Index vertices_in_file = 0;        ///< vertex count the file holds
  Eigen::Index polygons_in_file = 0;        ///< polygon count the file holds (before triangulation)
  Eigen::Index triangulated_polygons = 0;   ///< polygons with more than 3 corners, fan-triangulated
  Eigen::Index unreferenced_vertices = 0;   ///< vertices used by no face (kept, they keep their index)
  Eigen::Index reoriented_faces = 0;        ///< faces whose winding was flipped to agree with neighbours
  Eigen::Index ignored_lines = 0;           ///< OFF: non-empty lines after the faces the header announces, not read
  std::vector<std::string> warnings;        ///< human-readable notes on all of the above
};

/// \brief Read a triangle mesh, keeping the file's vertex order and count exactly.
///
/// Formats by extension (case-insensitive): .off .obj .ply .stl, each optionally followed by .gz.
/// Polygons are fan-triangulated. Face winding is made consistent per connected component
/// (indices unchanged) and outward (positive signed volume) so that normals can be trusted.
///
/// The bytes (inflated with zlib for .gz) are parsed twice: by a validating scan that checks header
/// counts against the file size before allocating anything, every token, finite coordinates and
/// index ranges, and by OpenMesh's reader through an importer that records raw vertices and index
/// lists without building topology (so nothing is duplicated or dropped). Both must agree.
/// Coordinates are kept in double precision for OFF/OBJ/PLY (OpenMesh only delivers floats, it
/// serves as the cross-check); values beyond the float range are rejected. STL corners are merged
/// into shared vertices by OpenMesh (vertices_in_file then counts the merged vertices).
/// Supported: ascii OFF (OFF/COFF/NOFF/CNOFF/STOFF headers, not "OFF BINARY"), OBJ (v/vt/vn/f;
/// materials ignored), PLY ascii and binary (either endianness), STL ascii and binary.
/// Unreferenced vertices are kept; faces of zero area are kept with a warning, but a mesh whose
/// faces all have zero area is rejected. Not thread-safe with other OpenMesh I/O (guarded by a
/// mutex inside the library).
/// \param[in]  path    file to read
/// \param[out] report  optional: counts and warnings about what was read and repaired
/// \return mesh with V #V by 3 and F #F by 3 (0-based)
/// \throw IoError           missing/unreadable file, unknown extension, truncated or garbled content
/// \throw InvalidInputError non-finite coordinates, indices out of range, repeated indices in a face,
///                          no faces, non-manifold edges, non-orientable surface (see validate_mesh)
Mesh read_mesh(const std::string& path, MeshReadReport* report = nullptr);

/// \brief read_mesh on bytes already in memory (e.g. from an archive, or a fuzzer).
/// \param[in] bytes  the file's content (still compressed when \p name ends in .gz)
/// \param[in] name   a file name: its extension selects the format; it names the source in errors
/// \throw same as read_mesh (except the file-system errors)
Mesh read_mesh_from_memory(std::string bytes, const std::string& name, MeshReadReport* report = nullptr);

/// \brief Write a mesh as .off, .obj or .ply (by extension), optionally with per-vertex colors.
/// \param[in] colors  empty, or #V by 3 RGB in [0,1] (written only for .ply and .off): PLY ascii with
///                    uchar red/green/blue, OFF as COFF with an alpha of 255; ignored for .obj
///
/// Coordinates are written in the shortest form that reads back to the same double. The file is
/// written to a temporary file in the same directory and renamed over \p path, so a failure never
/// leaves a half-written file.
/// \throw IoError           unknown extension, missing or unwritable directory, write failure
/// \throw InvalidInputError V or F not 3 columns, indices out of range, colors not #V by 3
void write_mesh(const std::string& path, const Mesh& mesh,
                const Eigen::MatrixXd& colors = Eigen::MatrixXd());

}  // namespace spectral_corr
