// src/decimation_mesh.h: its two connectivity queries answer as OpenMesh's own do, so the
// decimater makes the same collapses with either. src/quadric_first_decimater.h: it makes
// OpenMesh's decimater's collapses.
#include "decimation_mesh.h"
#include "quadric_first_decimater.h"

#include <spectral_corr/procedural_meshes.h>

#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModAspectRatioT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

#include <catch2/catch.hpp>

#include <stdexcept>
#include <type_traits>
#include <vector>

using namespace spectral_corr;
using detail::DecimationMesh;
using detail::OpenMeshTriMesh;

namespace {
template <class OMesh>
OMesh to_openmesh(const Mesh& mesh) {
  OMesh om;
  std::vector<typename OMesh::VertexHandle> handles;
  for (Eigen::Index v = 0; v < mesh.V.rows(); ++v)
    handles.push_back(om.add_vertex(typename OMesh::Point(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2))));
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f)
    REQUIRE(om.add_face(handles[mesh.F(f, 0)], handles[mesh.F(f, 1)], handles[mesh.F(f, 2)]).is_valid());
  om.update_face_normals();
  return om;
}

// decimate_to_proxy's decimater on mesh type OMesh
template <class OMesh>
void decimate(OMesh& om, size_t vertices) {
  OpenMesh::Decimater::DecimaterT<OMesh> decimater(om);
  typename OpenMesh::Decimater::ModQuadricT<OMesh>::Handle quadric;
  typename OpenMesh::Decimater::ModNormalFlippingT<OMesh>::Handle normal_flipping;
  decimater.add(quadric);
  decimater.module(quadric).unset_max_err();
  decimater.add(normal_flipping);
  REQUIRE(decimater.initialize());
  decimater.decimate_to(vertices);
}

// Every halfedge's is_collapse_ok, ours against the library's; counts of each answer.
void compare_collapse_checks(DecimationMesh& om, int& ok, int& refused) {
  for (const auto h : om.all_halfedges()) {  // the deleted ones too
    const bool ours = om.is_collapse_ok(h);
    const bool library = om.OpenMeshTriMesh::is_collapse_ok(h);
    INFO("halfedge " << h.idx());
    REQUIRE(ours == library);
    (ours ? ok : refused) += 1;
  }
}

// find_halfedge for every vertex against every vertex of its two-ring and a few far ones.
void compare_find_halfedge(const DecimationMesh& om, int& found, int& not_found) {
  const int n = static_cast<int>(om.n_vertices());
  for (const auto v : om.vertices()) {
    std::vector<OpenMesh::VertexHandle> others;
    for (const auto w : v.vertices()) {
      others.push_back(w);
      for (const auto x : w.vertices()) others.push_back(x);
    }
    for (int k = 1; k <= 3; ++k) others.push_back(OpenMesh::VertexHandle((v.idx() + k * n / 4) % n));
    for (const auto w : others) {
      if (om.status(w).deleted()) continue;
      const auto ours = om.find_halfedge(v, w);
      const auto library = om.OpenMeshTriMesh::find_halfedge(v, w);
      REQUIRE(ours.idx() == library.idx());
      (ours.is_valid() ? found : not_found) += 1;
    }
  }
}
}  // namespace

TEST_CASE("DecimationMesh: is_collapse_ok and find_halfedge answer as OpenMesh's, with and without boundary",
          "[proxy]") {
  struct Case {
    const char* name;
    Mesh mesh;
  };
  // the strip: every vertex is a boundary vertex, so its interior edges test the last rule
  const std::vector<Case> cases = {{"icosphere", procedural::icosphere(3)},
                                   {"grid", procedural::grid(12, 9)},
                                   {"strip", procedural::grid(2, 10)},
                                   {"creature", procedural::creature(3, 0.3, -0.2, 0.2)}};
  for (const auto& c : cases) {
    INFO(c.name);
    DecimationMesh om = to_openmesh<DecimationMesh>(c.mesh);
    int ok = 0, refused = 0, found = 0, not_found = 0;
    compare_collapse_checks(om, ok, refused);
    compare_find_halfedge(om, found, not_found);
    // and on the mesh half decimated: irregular valences, deleted vertices, edges and faces
    decimate(om, om.n_vertices() / 2);
    compare_collapse_checks(om, ok, refused);
    compare_find_halfedge(om, found, not_found);
    CHECK(ok > 0);
    CHECK(refused > 0);
    CHECK(found > 0);
    CHECK(not_found > 0);
  }
}

TEST_CASE("DecimationMesh: the decimater keeps the same vertices as on OpenMesh's own mesh type", "[proxy]") {
  for (const Mesh& mesh : {procedural::creature(4, 0.3, -0.2, 0.2), procedural::grid(30, 20)}) {
    DecimationMesh ours = to_openmesh<DecimationMesh>(mesh);
    OpenMeshTriMesh library = to_openmesh<OpenMeshTriMesh>(mesh);
    const size_t target = mesh.V.rows() / 5;
    decimate(ours, target);
    decimate(library, target);
    std::vector<int> kept_ours, kept_library;
    for (const auto v : ours.vertices()) kept_ours.push_back(v.idx());
    for (const auto v : library.vertices()) kept_library.push_back(v.idx());
    CHECK(kept_ours.size() <= target + target / 20);
    CHECK(kept_ours == kept_library);
  }
}

namespace {
// The surviving vertices and the faces (their vertices, in face order) after decimating \p mesh
// to \p target vertices with decimate_to_proxy's modules, by OpenMesh's DecimaterT or by the
// QuadricFirstDecimater.
template <class Decimater>
std::vector<int> decimated(const Mesh& mesh, size_t target, float aspect_ratio) {
  DecimationMesh om = to_openmesh<DecimationMesh>(mesh);
  Decimater decimater(om);
  OpenMesh::Decimater::ModQuadricT<DecimationMesh>::Handle quadric;
  OpenMesh::Decimater::ModNormalFlippingT<DecimationMesh>::Handle normal_flipping;
  OpenMesh::Decimater::ModAspectRatioT<DecimationMesh>::Handle aspect;
  decimater.add(quadric);
  decimater.module(quadric).unset_max_err();
  decimater.add(normal_flipping);
  decimater.add(aspect);
  decimater.module(aspect).set_aspect_ratio(aspect_ratio);
  REQUIRE(decimater.initialize());
  if constexpr (std::is_same_v<Decimater, OpenMesh::Decimater::DecimaterT<DecimationMesh>>)
    decimater.decimate_to(target);
  else
    decimater.decimate_to(target, decimater.module(quadric));
  std::vector<int> out;
  for (const auto v : om.vertices()) out.push_back(v.idx());
  out.push_back(-1);
  for (const auto f : om.faces())
    for (const auto v : f.vertices()) out.push_back(v.idx());
  return out;
}
}  // namespace

TEST_CASE("QuadricFirstDecimater: the same collapses as OpenMesh's DecimaterT", "[proxy]") {
  using Library = OpenMesh::Decimater::DecimaterT<DecimationMesh>;
  using Ours = detail::QuadricFirstDecimater<DecimationMesh>;
  struct Case {
    const char* name;
    Mesh mesh;
  };
  // the subdivided creature has collinear vertices along its old edges (the aspect-ratio
  // module's case); the grid has a boundary; the strong aspect bound refuses many collapses
  const std::vector<Case> cases = {{"creature", procedural::creature(4, 0.3, -0.2, 0.2)},
                                   {"subdivided creature", procedural::midpoint_subdivided(procedural::creature(3, 0.5, 0.1, -0.3))},
                                   {"grid", procedural::grid(40, 25)},
                                   {"articulated tube", procedural::articulated_tube(30, 16, 0.8, -0.6)}};
  for (const auto& c : cases)
    for (const float aspect_ratio : {1e5f, 3.0f})
      for (const size_t target : {static_cast<size_t>(c.mesh.V.rows() / 2), static_cast<size_t>(c.mesh.V.rows() / 8),
                                  size_t(4)}) {
        INFO(c.name << ", " << c.mesh.V.rows() << " vertices to " << target << ", aspect ratio " << aspect_ratio);
        const std::vector<int> library = decimated<Library>(c.mesh, target, aspect_ratio);
        const std::vector<int> ours = decimated<Ours>(c.mesh, target, aspect_ratio);
        CHECK(library.size() < static_cast<size_t>(c.mesh.V.rows() + 3 * c.mesh.F.rows()));  // it decimated
        CHECK(ours == library);
      }
}

TEST_CASE("QuadricFirstDecimater: refuses a quadric that may refuse collapses, and an uninitialized run", "[proxy]") {
  DecimationMesh om = to_openmesh<DecimationMesh>(procedural::icosphere(2));
  detail::QuadricFirstDecimater<DecimationMesh> decimater(om);
  OpenMesh::Decimater::ModQuadricT<DecimationMesh>::Handle quadric;
  decimater.add(quadric);
  CHECK_THROWS_AS(decimater.decimate_to(10, decimater.module(quadric)), std::logic_error);  // not initialized
  decimater.module(quadric).set_max_err(1e-3);  // binary: refuses collapses above it
  REQUIRE(decimater.initialize());
  CHECK_THROWS_AS(decimater.decimate_to(10, decimater.module(quadric)), std::logic_error);
  decimater.module(quadric).unset_max_err();
  REQUIRE(decimater.initialize());
  CHECK(decimater.decimate_to(10, decimater.module(quadric)) == om.n_vertices() - 10);
}
