// The OpenMesh mesh type decimate_to_proxy (proxy.cpp) decimates. A private header: it is
// included by proxy.cpp and by tests/decimation_mesh_test.cpp only, so OpenMesh stays out of
// the installed headers.
#pragma once

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

namespace spectral_corr {
namespace detail {

struct DecimationTraits : OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::Normal);
};

using OpenMeshTriMesh = OpenMesh::TriMesh_ArrayKernelT<DecimationTraits>;

/// \brief OpenMesh's triangle mesh with the two connectivity queries its decimater makes for
/// every candidate collapse compiled here instead of called in libOpenMeshCore.
///
/// Why: Debian builds that library with assertions on, and each of its property accesses then
/// compares type-name strings. 60% of decimating a 52k-vertex TOSCA mesh went into
/// TriConnectivity::is_collapse_ok alone (2.85 s against 0.98 s with these). The decimater
/// calls both through its mesh type, so these hide the library's. They make the same checks,
/// so the decimater makes the same collapses and the proxy is the same:
/// tests/decimation_mesh_test.cpp compares both with the library's on meshes with and without
/// boundary, before and after a decimation.
struct DecimationMesh : OpenMeshTriMesh {
  /// TriConnectivity::is_collapse_ok: whether collapsing \p v0v1 (v0 into v1) keeps the mesh a
  /// manifold. Changes the tagged bits of the one-rings, as the library's does.
  bool is_collapse_ok(HalfedgeHandle v0v1) {
    if (status(edge_handle(v0v1)).deleted()) return false;
    const HalfedgeHandle v1v0 = opposite_halfedge_handle(v0v1);
    const VertexHandle v0 = to_vertex_handle(v1v0), v1 = to_vertex_handle(v0v1);
    if (status(v0).deleted() || status(v1).deleted()) return false;
    // the two other edges of each side triangle must not both be boundary edges
    VertexHandle vl, vr;
    if (!is_boundary(v0v1)) {
      const HalfedgeHandle h1 = next_halfedge_handle(v0v1), h2 = next_halfedge_handle(h1);
      vl = to_vertex_handle(h1);
      if (is_boundary(opposite_halfedge_handle(h1)) && is_boundary(opposite_halfedge_handle(h2))) return false;
    }
    if (!is_boundary(v1v0)) {
      const HalfedgeHandle h1 = next_halfedge_handle(v1v0), h2 = next_halfedge_handle(h1);
      vr = to_vertex_handle(h1);
      if (is_boundary(opposite_halfedge_handle(h1)) && is_boundary(opposite_halfedge_handle(h2))) return false;
    }
    if (vl == vr) return false;  // equal, or both invalid
    // the link condition: the one-rings of v0 and v1 share vl and vr only
    for (auto it = vv_iter(v0); it.is_valid(); ++it) status(*it).set_tagged(false);
    for (auto it = vv_iter(v1); it.is_valid(); ++it) status(*it).set_tagged(true);
    for (auto it = vv_iter(v0); it.is_valid(); ++it)
      if (status(*it).tagged() && *it != vl && *it != vr) return false;
    // an edge between two boundary vertices must be a boundary edge
    if (is_boundary(v0) && is_boundary(v1) && !is_boundary(v0v1) && !is_boundary(v1v0)) return false;
    return true;
  }

  /// PolyConnectivity::find_halfedge: the halfedge from \p start to \p end, or an invalid one.
  HalfedgeHandle find_halfedge(VertexHandle start, VertexHandle end) const {
    for (auto it = cvoh_iter(start); it.is_valid(); ++it)
      if (to_vertex_handle(*it) == end) return *it;
    return HalfedgeHandle();
  }
};

}  // namespace detail
}  // namespace spectral_corr
