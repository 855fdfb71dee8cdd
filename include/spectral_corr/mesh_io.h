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
  std::vector<std::string> warnings;        ///< human-readable notes on all of the above
};

/// \brief Read a triangle mesh, keeping the file's vertex order and count exactly.
///
/// Formats by extension (case-insensitive): .off .obj .ply .stl, each optionally followed by .gz.
/// Polygons are fan-triangulated. Face winding is made consistent per connected component
/// (indices unchanged) and outward (positive signed volume) so that normals can be trusted.
/// \param[in]  path    file to read
/// \param[out] report  optional: counts and warnings about what was read and repaired
/// \return mesh with V #V by 3 and F #F by 3 (0-based)
/// \throw IoError           missing/unreadable file, unknown extension, truncated or garbled content
/// \throw InvalidInputError non-finite coordinates, indices out of range, repeated indices in a face,
///                          no faces, non-manifold edges, non-orientable surface (see validate_mesh)
Mesh read_mesh(const std::string& path, MeshReadReport* report = nullptr);

/// \brief Write a mesh as .off, .obj or .ply (by extension), optionally with per-vertex colors.
/// \param[in] colors  empty, or #V by 3 RGB in [0,1] (written only for .ply and .off)
/// \throw IoError when the file cannot be written
void write_mesh(const std::string& path, const Mesh& mesh,
                const Eigen::MatrixXd& colors = Eigen::MatrixXd());

}  // namespace spectral_corr
