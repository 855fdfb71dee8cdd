// Generates the bundled default pair: one asymmetric four-legged creature in two poses (tail and
// two legs bent), same connectivity, so the ground truth is the identity on vertex indices.
//   make_default_pair OUT_DIR   -> OUT_DIR/creature_a.off, OUT_DIR/creature_b.off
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
    // 2562 vertices: matched in about two seconds.
    const auto a = p::creature(4, 0.3, -0.2, 0.2);
    const auto b = p::creature(4, -0.7, 0.6, -0.5);
    spectral_corr::write_mesh(dir + "/creature_a.off", a);
    spectral_corr::write_mesh(dir + "/creature_b.off", b);
    std::cout << "wrote " << dir << "/creature_a.off and creature_b.off (" << a.num_vertices() << " vertices)\n";
  } catch (const std::exception& e) {
    std::cerr << "make_default_pair: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
