/// \file fuzz_read_mesh.cpp
/// \brief libFuzzer target: every input is parsed as each supported format (and as .gz when it
/// starts with the gzip magic), then validated. Only the library's exceptions may escape read_mesh;
/// anything else (crash, sanitizer report, std::bad_alloc, timeout) is a bug.

#include <spectral_corr/exceptions.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const bool gz = size >= 2 && data[0] == 0x1f && data[1] == 0x8b;
  for (const char* ext : {"off", "obj", "ply", "stl"}) {
    for (int packed = 0; packed <= (gz ? 1 : 0); ++packed) {
      const std::string name = std::string("fuzz.") + ext + (packed ? ".gz" : "");
      try {
        const spectral_corr::Mesh m = spectral_corr::read_mesh_from_memory(bytes, name);
        spectral_corr::validate_mesh(m, name, /*allow_degenerate=*/true);
        (void)spectral_corr::surface_area(m);
        (void)spectral_corr::vertex_normals(m);
      } catch (const spectral_corr::IoError&) {
      } catch (const spectral_corr::InvalidInputError&) {
      }
    }
  }
  return 0;
}
