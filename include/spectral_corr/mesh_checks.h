#pragma once
/// \file mesh_checks.h
/// \brief Mesh validation and small topology utilities that do not depend on any heavy library.

#include <spectral_corr/types.h>

#include <algorithm>
#include <string>
#include <vector>

namespace spectral_corr {

/// \brief Check the preconditions every stage relies on; throws on the first violation.
///
/// Checks: at least one face; finite coordinates; indices in [0, #V); no face repeating a vertex;
/// no edge shared by more than two faces; no vertex where separate fans of faces touch; no face of (numerically) zero area unless
/// \p allow_degenerate (see is_degenerate_face). Even with \p allow_degenerate, a mesh whose
/// faces *all* have zero area is rejected. `where` (a file name, "source mesh") prefixes every message.
/// Unreferenced vertices are allowed. Orientability is checked by orient_faces_consistently.
/// \throw InvalidInputError naming \p where, the offending face/vertex index and value
void validate_mesh(const Mesh& mesh, const std::string& where, bool allow_degenerate = false);

/// \brief The check validate_mesh() adds without \p allow_degenerate, alone: throws on the first
/// face of (numerically) zero area (is_degenerate_face), with validate_mesh()'s message. For a
/// mesh that already passed validate_mesh(mesh, where, true), e.g. one read_mesh() returned: it
/// costs a tenth of a second validation again at 52k vertices.
/// \pre indices are valid
/// \throw InvalidInputError naming \p where and the face
void require_nondegenerate_faces(const Mesh& mesh, const std::string& where);

/// \brief How many vertices at least one face uses (the others are never matched).
/// \pre indices are in [0, #V)
inline Eigen::Index referenced_vertex_count(const Mesh& mesh) {
  std::vector<char> used(static_cast<size_t>(mesh.V.rows()), 0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) used[static_cast<size_t>(mesh.F(f, c))] = 1;
  return static_cast<Eigen::Index>(std::count(used.begin(), used.end(), 1));
}

/// \brief Connected components of the face graph (vertices joined by an edge).
/// \param[out] vertex_component  #V component id per vertex; unreferenced vertices get their own id
/// \return number of components
int connected_components(const Mesh& mesh, Eigen::VectorXi& vertex_component);

/// \brief Make the winding consistent across each component (BFS over edge-adjacent faces),
/// then outward by signed volume. Vertex indices are unchanged; only the order within rows of F.
///
/// Components are edge-connected face sets; each keeps the orientation of its lowest-numbered face
/// unless its signed volume (about its centroid) is negative, then the whole component is flipped.
/// Open components (with boundary) use the same rule; flat ones (|volume| ~ 0) keep their seed face.
/// \return number of faces whose winding differs from the input
/// \throw InvalidInputError when a component is non-orientable (e.g. a Möbius strip), an index is out
///        of range or an edge is shared by more than two faces
Eigen::Index orient_faces_consistently(Mesh& mesh, const std::string& where);

/// \brief True when face \p f has zero area up to rounding:
/// |(b - a) x (c - a)| <= degenerate_face_tolerance() * (longest edge)^2 (coincident or collinear corners).
/// \pre indices of face \p f are valid
bool is_degenerate_face(const Mesh& mesh, Eigen::Index f);

/// Relative tolerance used by is_degenerate_face (1e-12).
double degenerate_face_tolerance();

/// Number of faces for which is_degenerate_face holds.
Eigen::Index count_degenerate_faces(const Mesh& mesh);

/// Total surface area (sum of triangle areas).
double surface_area(const Mesh& mesh);

/// \brief Per-vertex area-weighted normals, unit length (zero for unreferenced vertices).
/// \return #V by 3
Eigen::MatrixXd vertex_normals(const Mesh& mesh);

/// \brief Lumped (barycentric) vertex areas: a third of the area of each incident triangle.
/// \return #V
Eigen::VectorXd vertex_areas(const Mesh& mesh);

}  // namespace spectral_corr
