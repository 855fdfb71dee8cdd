# libFuzzer targets (configure with -DSPECTRAL_CORR_FUZZ=ON and CC=clang CXX=clang++; see README.md).
# The mesh I/O sources are compiled again here with coverage and sanitizer instrumentation, so the
# fuzz build does not depend on (or slow down) the rest of the library.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "SPECTRAL_CORR_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()

set(_sc_fuzz_san -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g)

add_library(sc_fuzz_mesh_io STATIC
  ${SPECTRAL_CORR_IO_SOURCES}
  ${PROJECT_SOURCE_DIR}/src/mesh_checks.cpp)
target_link_libraries(sc_fuzz_mesh_io PUBLIC spectral_corr_headers PRIVATE OpenMeshCore ZLIB::ZLIB)
target_compile_options(sc_fuzz_mesh_io PRIVATE -fsanitize=fuzzer-no-link ${_sc_fuzz_san})

add_executable(fuzz_read_mesh fuzz_read_mesh.cpp)
target_link_libraries(fuzz_read_mesh PRIVATE sc_fuzz_mesh_io)
target_compile_options(fuzz_read_mesh PRIVATE -fsanitize=fuzzer ${_sc_fuzz_san})
target_link_options(fuzz_read_mesh PRIVATE -fsanitize=fuzzer ${_sc_fuzz_san})
