// The decimater decimate_to_proxy (proxy.cpp) runs. A private header, like decimation_mesh.h:
// included by proxy.cpp and by tests/decimation_mesh_test.cpp only.
#pragma once

#include <OpenMesh/Tools/Decimater/BaseDecimaterT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <OpenMesh/Tools/Utils/HeapT.hh>

#include <algorithm>
#include <cfloat>
#include <memory>
#include <stdexcept>
#include <vector>

namespace spectral_corr {
namespace detail {

/// \brief OpenMesh's priority-queue decimater (DecimaterT) with its quadric asked first.
///
/// DecimaterT keeps each vertex on a heap by its best legal collapse: for every outgoing
/// halfedge it runs the legality tests (the link condition, then every binary module: here
/// normal flipping and aspect ratio), and only then the priority module, the quadric. The
/// smallest priority wins, so a collapse whose quadric error is not below the best found so far
/// cannot win, legal or not. This decimater asks the quadric first and tests a vertex's
/// collapses in ascending order of error, stopping at the first legal one: most of the
/// decimation of a 52k-vertex TOSCA mesh went into tests whose answer could not matter
/// (michael0 to 5000 vertices: 1.37-1.54 s with DecimaterT's order, 0.77-0.96 s skipping the
/// collapses that cannot beat the best so far, then 1.09 -> 0.86 s in ascending order; the
/// full-resolution TOSCA and KIDS meshes all get the same proxy as with DecimaterT).
///
/// Everything else is DecimaterT's decimate(): the same heap (its HeapInterface and
/// OpenMesh's HeapT), the same visiting order, the same comparisons in float, the same re-check
/// after the pop and the same face-normal updates. So it makes the same collapses in the same
/// order: tests/decimation_mesh_test.cpp compares its meshes with DecimaterT's.
///
/// \pre the priority module is \p quadric's (its max error unset: it never refuses a collapse,
/// else a refused collapse would be skipped by its error instead of tested); the caller adds
/// the modules, initializes, then calls decimate_to().
template <class Mesh>
class QuadricFirstDecimater : public OpenMesh::Decimater::BaseDecimaterT<Mesh> {
 public:
  using Base = OpenMesh::Decimater::BaseDecimaterT<Mesh>;
  using CollapseInfo = OpenMesh::Decimater::CollapseInfoT<Mesh>;
  using Quadric = OpenMesh::Decimater::ModQuadricT<Mesh>;
  using HeapInterface = typename OpenMesh::Decimater::DecimaterT<Mesh>::HeapInterface;
  using Heap = OpenMesh::Utils::HeapT<OpenMesh::VertexHandle, HeapInterface>;

  explicit QuadricFirstDecimater(Mesh& mesh) : Base(mesh), mesh_(mesh) {
    mesh_.add_property(collapse_target_);
    mesh_.add_property(priority_);
    mesh_.add_property(heap_position_);
  }
  ~QuadricFirstDecimater() {
    mesh_.remove_property(collapse_target_);
    mesh_.remove_property(priority_);
    mesh_.remove_property(heap_position_);
  }

  /// Collapses until \p vertices remain or no legal collapse is left; returns the number of
  /// collapses. \p quadric: the added priority module (decimater.module(handle)).
  size_t decimate_to(size_t vertices, Quadric& quadric) {
    if (!this->is_initialized()) throw std::logic_error("QuadricFirstDecimater: initialize() first");
    if (quadric.is_binary()) throw std::logic_error("QuadricFirstDecimater: the quadric's max error must be unset");
    if (vertices >= mesh_.n_vertices()) return 0;
    quadric_ = &quadric;
    const size_t wanted = mesh_.n_vertices() - vertices;
    heap_ = std::make_unique<Heap>(HeapInterface(mesh_, priority_, heap_position_));
    heap_->reserve(mesh_.n_vertices());
    for (const auto v : mesh_.vertices()) {
      heap_->reset_heap_position(v);
      if (!mesh_.status(v).deleted()) heap_vertex(v);
    }
    const bool update_normals = mesh_.has_face_normals();
    std::vector<OpenMesh::VertexHandle> support;  // the one-ring of the removed vertex
    support.reserve(15);
    size_t collapses = 0;
    while (!heap_->empty() && collapses < wanted) {
      const OpenMesh::VertexHandle vp = heap_->front();
      const typename Mesh::HalfedgeHandle v0v1 = mesh_.property(collapse_target_, vp);
      heap_->pop_front();
      CollapseInfo ci(mesh_, v0v1);
      if (!this->is_collapse_legal(ci)) continue;  // the ring changed since it was heaped
      support.clear();
      for (auto it = mesh_.vv_iter(ci.v0); it.is_valid(); ++it) support.push_back(*it);
      this->preprocess_collapse(ci);
      mesh_.collapse(v0v1);
      ++collapses;
      if (update_normals)
        for (auto it = mesh_.vf_iter(ci.v1); it.is_valid(); ++it)
          if (!mesh_.status(*it).deleted()) mesh_.set_normal(*it, mesh_.calc_face_normal(*it));
      this->postprocess_collapse(ci);
      for (const auto v : support) heap_vertex(v);
    }
    heap_.reset();
    quadric_ = nullptr;
    return collapses;  // no garbage collection: the survivors keep their indices
  }

 private:
  /// DecimaterT::heap_vertex with the quadric's error asked first. DecimaterT keeps the legal
  /// collapse of least error, the first in circulation order among equal errors. So the
  /// collapses are tested in that order, ascending error and circulation order among equal
  /// ones, and the first legal one is kept. Decimating michael0, a vertex's visit tests 1.05
  /// halfedges on average instead of 2.6 (every one whose error beat the best so far).
  void heap_vertex(OpenMesh::VertexHandle vh) {
    by_error_.clear();
    for (auto it = mesh_.voh_iter(vh); it.is_valid(); ++it) {
      const float error = quadric_->collapse_priority(CollapseInfo(mesh_, *it));
      if (error >= 0.0f && error < FLT_MAX) by_error_.push_back({error, *it});  // else never chosen
    }
    std::stable_sort(by_error_.begin(), by_error_.end(),
                     [](const Candidate& a, const Candidate& b) { return a.error < b.error; });
    float best_priority = FLT_MAX;
    typename Mesh::HalfedgeHandle target;
    for (const Candidate& c : by_error_) {
      const CollapseInfo ci(mesh_, c.halfedge);
      if (!this->is_collapse_legal(ci)) continue;
      const float priority = this->collapse_priority(ci);  // the binary modules, then the quadric again
      if (priority >= 0.0f && priority < FLT_MAX) {
        best_priority = priority;
        target = c.halfedge;
        break;
      }
    }
    mesh_.property(collapse_target_, vh) = target;
    if (target.is_valid()) {
      mesh_.property(priority_, vh) = best_priority;
      if (heap_->is_stored(vh))
        heap_->update(vh);
      else
        heap_->insert(vh);
    } else {
      if (heap_->is_stored(vh)) heap_->remove(vh);
      mesh_.property(priority_, vh) = -1;
    }
  }

  struct Candidate {
    float error;
    typename Mesh::HalfedgeHandle halfedge;
  };
  std::vector<Candidate> by_error_;  // heap_vertex's collapses, reused
  Mesh& mesh_;
  Quadric* quadric_ = nullptr;
  std::unique_ptr<Heap> heap_;
  OpenMesh::VPropHandleT<typename Mesh::HalfedgeHandle> collapse_target_;
  OpenMesh::VPropHandleT<float> priority_;
  OpenMesh::VPropHandleT<int> heap_position_;
};

}  // namespace detail
}  // namespace spectral_corr
