#pragma once
/// \file types.h
/// \brief Plain data types shared by every stage.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace spectral_corr {

/// Row-major-free plain triangle mesh: the library's own type, independent of OpenMesh/CGAL.
/// Vertex i of the mesh is vertex i of the file it was read from (indices are never reordered).
struct Mesh {
  Eigen::MatrixXd V;  ///< #V by 3 vertex positions
  Eigen::MatrixXi F;  ///< #F by 3 triangle vertex indices, 0-based

  Eigen::Index num_vertices() const { return V.rows(); }
  Eigen::Index num_faces() const { return F.rows(); }
};

/// A dense point-to-point map: entry i is the target vertex of source vertex i (-1 = unmatched).
using VertexMap = Eigen::VectorXi;

/// Called with a short line at the start of each stage of long work (progress); may be empty.
using ProgressFn = std::function<void(const std::string&)>;

}  // namespace spectral_corr
