// Generates the bundled default pair: one articulated lobed blob in two poses, same connectivity,
// so the ground truth is the identity on vertex indices.
//   make_default_pair OUT_DIR   -> OUT_DIR/blob_pose_a.off, OUT_DIR/blob_pose_b.off
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/procedural_meshes.h>

#include <iostream>
#include <string>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_default_pair OUT_DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  namespace p = spectral_corr::procedural;
  try {
    // 2562 vertices: matched in about a second.
    const auto a = p::articulated_blob(4, 0.2, -0.1);
    const auto b = p::articulated_blob(4, -0.9, 0.8);
    spectral_corr::write_mesh(dir + "/blob_pose_a.off", a);
    spectral_corr::write_mesh(dir + "/blob_pose_b.off", b);
    std::cout << "wrote " << dir << "/blob_pose_a.off and blob_pose_b.off (" << a.num_vertices() << " vertices)\n";
  } catch (const std::exception& e) {
    std::cerr << "make_default_pair: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
