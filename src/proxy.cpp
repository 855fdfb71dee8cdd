// decimate_to_proxy (proxy.h): OpenMesh's decimater, in this file only.
#include <spectral_corr/proxy.h>
#include <spectral_corr/mesh_checks.h>

#include "decimation_mesh.h"
#include "quadric_first_decimater.h"

#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <string>

namespace spectral_corr {

ProxyMesh decimate_to_proxy(const Mesh& mesh, int vertices) {
  if (vertices < 4) throw InvalidInputError("decimate_to_proxy: a proxy needs at least 4 vertices, not " + std::to_string(vertices));
  using OMesh = detail::DecimationMesh;
  OMesh om;
  std::vector<OMesh::VertexHandle> handles(static_cast<size_t>(mesh.V.rows()));
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    handles[v] = om.add_vertex(OMesh::Point(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const auto face = om.add_face(handles[mesh.F(f, 0)], handles[mesh.F(f, 1)], handles[mesh.F(f, 2)]);
    if (!face.is_valid())
      throw InvalidInputError("decimate_to_proxy: face " + std::to_string(f) +
                              " makes the mesh non-manifold for OpenMesh's decimater (a vertex joining two fans of faces); "
                              "match it at full resolution (proxy.max_vertices 0, the CLI's --proxy-above 0)");
  }
  om.update_face_normals();

  // The priority-queue decimater: OpenMesh's multiple-choice one is 3x faster but draws from the
  // process-wide rand() (two shapes decimated side by side would not be reproducible), and its
  // random choices cost accuracy: 0.0202 against 0.0165 mean error on 15 full-resolution TOSCA
  // pairs, michael0 -> michael1 0.042 against 0.009. Ours makes the priority-queue decimater's
  // collapses, only faster (quadric_first_decimater.h).
  detail::QuadricFirstDecimater<OMesh> decimater(om);
  OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle normal_flipping;
  decimater.add(quadric);
  decimater.module(quadric).unset_max_err();  // priority only: collapse to the count
  decimater.add(normal_flipping);
  // No collapse may leave a face thinner than aspect ratio 1e5 (longest edge squared over twice
  // the area) unless it improves on the faces it replaces. Without it a midpoint-subdivided mesh
  // (collinear vertices along every old edge) got proxies with faces of zero area, which the
  // pipeline rejects: michael0 subdivided to 210k vertices failed. 1e5 changes no proxy of the 56
  // shared meshes above 12000 vertices; 1e3 changed 10 of them. It costs ~0.2 s at 52k vertices.
  OpenMesh::Decimater::ModAspectRatioT<OMesh>::Handle aspect_ratio;
  decimater.add(aspect_ratio);
  decimater.module(aspect_ratio).set_aspect_ratio(1e5f);
  if (!decimater.initialize()) throw InvalidInputError("decimate_to_proxy: OpenMesh's decimater did not initialize");
  // decimate_to counts every vertex, and unreferenced ones cannot be collapsed: they are added
  // to the target, so the surface keeps \p vertices
  const Eigen::Index unreferenced = mesh.V.rows() - referenced_vertex_count(mesh);
  decimater.decimate_to(static_cast<size_t>(vertices + unreferenced), decimater.module(quadric));

  // the surviving vertices, in their original order, at their original positions
  ProxyMesh out;
  std::vector<int> proxy_index(static_cast<size_t>(mesh.V.rows()), -1);
  std::vector<int> original;
  for (const auto v : om.vertices()) {  // skips deleted vertices; no garbage collection, so idx() is the input's
    proxy_index[v.idx()] = static_cast<int>(original.size());
    original.push_back(v.idx());
  }
  out.mesh.V.resize(static_cast<Eigen::Index>(original.size()), 3);
  for (size_t i = 0; i < original.size(); ++i) out.mesh.V.row(static_cast<Eigen::Index>(i)) = mesh.V.row(original[i]);
  std::vector<Eigen::Vector3i> faces;
  for (const auto f : om.faces()) {
    Eigen::Vector3i t;
    int c = 0;
    for (const auto v : f.vertices()) t(c++) = proxy_index[v.idx()];
    faces.push_back(t);
  }
  out.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) out.mesh.F.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  out.lift = proxy_lift(mesh, out.mesh,
                        Eigen::Map<const Eigen::VectorXi>(original.data(), static_cast<Eigen::Index>(original.size())));
  return out;
}

}  // namespace spectral_corr
