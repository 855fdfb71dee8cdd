#pragma once
/// \file core/face_components.h
/// \brief Connected components of a triangle mesh's face graph, the split both geodesic solvers
/// (geodesics_cgal.cpp, heat_geodesics.cpp) factor per component.

#include <spectral_corr/core/union_find.h>
#include <spectral_corr/types.h>

#include <vector>

namespace spectral_corr {

/// Components numbered in order of their first (smallest) referenced vertex.
struct FaceComponents {
  std::vector<int> component_of;  ///< #V component of each vertex (-1: in no face)
  std::vector<int> local_index;   ///< #V index of each vertex inside its component's list (-1: in no face)
  std::vector<std::vector<int>> vertices;         ///< per component: its mesh vertices, ascending
  std::vector<std::vector<Eigen::Index>> faces;   ///< per component: its mesh faces, ascending
};

/// \brief Union-find over face corners. \pre F's indices are in [0, #V)
inline FaceComponents face_components(const Mesh& mesh) {
  const Eigen::Index nv = mesh.V.rows();
  UnionFind sets(static_cast<int>(nv));
  std::vector<char> referenced(static_cast<size_t>(nv), 0);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      referenced[static_cast<size_t>(mesh.F(f, k))] = 1;
      if (k > 0) sets.unite(mesh.F(f, 0), mesh.F(f, k));
    }
  FaceComponents out;
  out.component_of.assign(static_cast<size_t>(nv), -1);
  out.local_index.assign(static_cast<size_t>(nv), -1);
  std::vector<int> root_component(static_cast<size_t>(nv), -1);
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (!referenced[static_cast<size_t>(v)]) continue;
    int& c = root_component[static_cast<size_t>(sets.find(static_cast<int>(v)))];
    if (c < 0) {
      c = static_cast<int>(out.vertices.size());
      out.vertices.emplace_back();
      out.faces.emplace_back();
    }
    out.component_of[static_cast<size_t>(v)] = c;
    out.local_index[static_cast<size_t>(v)] = static_cast<int>(out.vertices[static_cast<size_t>(c)].size());
    out.vertices[static_cast<size_t>(c)].push_back(static_cast<int>(v));
  }
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    out.faces[static_cast<size_t>(out.component_of[static_cast<size_t>(mesh.F(f, 0))])].push_back(f);
  return out;
}

}  // namespace spectral_corr
