cmake_minimum_required(VERSION 3.16)
project(spectral_corr VERSION 0.1.0 LANGUAGES CXX)

# Tests, apps and benchmarks are on by default only when this is the top-level project,
# so that add_subdirectory() users get just the library.
# Built by scikit-build-core (pip install ., see pyproject.toml): the library and the Python
# module only.
set(_sc_top OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR AND NOT SKBUILD)
  set(_sc_top ON)
endif()
set(_sc_python OFF)
if(SKBUILD)
  set(_sc_python ON)
endif()
option(SPECTRAL_CORR_BUILD_TESTS "Build the Catch2 test suite" ${_sc_top})
option(SPECTRAL_CORR_BUILD_APPS "Build the command-line tools" ${_sc_top})
option(SPECTRAL_CORR_BUILD_BENCH "Build the benchmarks" ${_sc_top})
option(SPECTRAL_CORR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SPECTRAL_CORR_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(SPECTRAL_CORR_BUILD_PYTHON "Build the Python module spectral_corr._core (nanobind; python/)" ${_sc_python})
# A built tree whose library the Python module links instead of compiling it again (scripts/test.sh
# passes its own build directory): only the module is configured and built here then.
set(SPECTRAL_CORR_PREBUILT_DIR "" CACHE PATH "build tree of spectral_corr to link the Python module against")

# Release by default, only when top-level: a parent project's (possibly empty) build type is its own.
if(_sc_top AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# pip builds compile through ccache when it is installed (a new build tree is then quick)
if(SKBUILD AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(SPECTRAL_CORR_CCACHE ccache)
  if(SPECTRAL_CORR_CCACHE)
    set(CMAKE_CXX_COMPILER_LAUNCHER "${SPECTRAL_CORR_CCACHE}")
  endif()
endif()

if(SPECTRAL_CORR_BUILD_PYTHON AND SPECTRAL_CORR_PREBUILT_DIR)
  find_package(spectral_corr CONFIG REQUIRED PATHS "${SPECTRAL_CORR_PREBUILT_DIR}" NO_DEFAULT_PATH)
  add_subdirectory(python)
  return()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spectra REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(flann REQUIRED)
find_package(CGAL REQUIRED)
include(CGAL_Eigen3_support)  # defines CGAL::Eigen3_support (CGAL_EIGEN3_ENABLED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

include(GNUInstallDirs)

# ---- header part: Eigen-only stages ----------------------------------------------------------
# spectral_corr::headers (the same name in the build tree and, through EXPORT_NAME, in the
# installed package) carries the usage requirements of the header-only stages: the include path,
# C++17, Eigen, Spectra and threads. It is enough on its own for the headers that declare nothing
# compiled: types.h exceptions.h core/*.h mds.h eigensolver.h orientation.h sampling.h
# refinement.h dense_map.h evaluation.h map_io.h procedural_meshes.h. Every other header uses a
# class or function implemented in src/, so it needs spectral_corr::spectral_corr (which links
# this target publicly): knn.h (KnnIndex, FLANN) and so alignment.h candidates.h affinity.h
# assignment.h consistent_candidates.h visualization.h; geodesics.h (CGAL) and heat_geodesics.h; mesh_io.h
# mesh_checks.h; pipeline.h, prepared_shape.h, match_many.h, shape_cache.h, zoomout.h and the
# umbrella spectral_corr.h. (Both kinds share one include/ tree, so
# this list is the contract; moving KnnIndex behind the INTERFACE target would drag FLANN into it.)
add_library(spectral_corr_headers INTERFACE)
add_library(spectral_corr::headers ALIAS spectral_corr_headers)
set_target_properties(spectral_corr_headers PROPERTIES EXPORT_NAME headers)
target_include_directories(spectral_corr_headers INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(spectral_corr_headers INTERFACE cxx_std_17)
target_link_libraries(spectral_corr_headers INTERFACE Eigen3::Eigen Spectra::Spectra Threads::Threads)

# The build machine's vector instructions (AVX2 and FMA on ours): Eigen's dense products, the
# ZoomOuts' share of a 5k pair, run on 4 doubles per instruction instead of the x86-64 baseline's
# 2 (SSE2). Measured 2026-12-18: TOSCA 5k cat0 -> cat1 4.2 s -> 3.2 s, the same map. On by default
# (the tool is built where it runs, by scripts/setup.sh or pip); turn it off for binaries or wheels
# that must run on other machines. It is a usage requirement, not a private flag: code that links
# the library and passes it Eigen objects must be compiled for the same instruction set, or the
# two disagree on Eigen's alignment of heap storage.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native SPECTRAL_CORR_HAS_MARCH_NATIVE)
option(SPECTRAL_CORR_NATIVE "Compile for the build machine's instruction set (-march=native)"
       ${SPECTRAL_CORR_HAS_MARCH_NATIVE})
if(SPECTRAL_CORR_NATIVE)
  target_compile_options(spectral_corr_headers INTERFACE -march=native)
endif()

# ---- compiled part: the stages behind OpenMesh, CGAL and FLANN -------------------------------
# CGAL is instantiated in geodesics_cgal.cpp only: it dominates compile time (heat_geodesics.cpp,
# our own heat method, is Eigen only).
# The mesh reader and writer, one file per format (OpenMesh in openmesh_reader.cpp only, zlib in
# gzip.cpp only); fuzz/CMakeLists.txt compiles the same list again with instrumentation.
set(SPECTRAL_CORR_IO_SOURCES
  ${PROJECT_SOURCE_DIR}/src/io/reader.cpp
  ${PROJECT_SOURCE_DIR}/src/io/writer.cpp
  ${PROJECT_SOURCE_DIR}/src/io/raw_mesh.cpp
  ${PROJECT_SOURCE_DIR}/src/io/tokens.cpp
  ${PROJECT_SOURCE_DIR}/src/io/gzip.cpp
  ${PROJECT_SOURCE_DIR}/src/io/off.cpp
  ${PROJECT_SOURCE_DIR}/src/io/obj.cpp
  ${PROJECT_SOURCE_DIR}/src/io/ply.cpp
  ${PROJECT_SOURCE_DIR}/src/io/stl.cpp
  ${PROJECT_SOURCE_DIR}/src/io/openmesh_reader.cpp)
add_library(spectral_corr
  ${SPECTRAL_CORR_IO_SOURCES}
  src/mesh_checks.cpp
  src/geodesics_cgal.cpp
  src/heat_geodesics.cpp
  src/knn_flann.cpp
  src/pipeline.cpp
  src/proxy.cpp
  src/match_many.cpp
  src/shape_cache.cpp)
add_library(spectral_corr::spectral_corr ALIAS spectral_corr)
target_link_libraries(spectral_corr
  PUBLIC spectral_corr_headers
  PRIVATE OpenMeshCore OpenMeshTools flann::flann_cpp CGAL::CGAL ZLIB::ZLIB Threads::Threads)
if(TARGET CGAL::Eigen3_support)
  target_link_libraries(spectral_corr PRIVATE CGAL::Eigen3_support)
endif()
target_compile_options(spectral_corr PRIVATE -Wall -Wextra)
# the shape cache records the library version of its writer (shape_cache.h)
set_source_files_properties(src/shape_cache.cpp PROPERTIES COMPILE_DEFINITIONS SPECTRAL_CORR_VERSION="${PROJECT_VERSION}")
set_target_properties(spectral_corr PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(SPECTRAL_CORR_SANITIZE)
  set(_sc_san -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_compile_options(spectral_corr_headers INTERFACE ${_sc_san})
  target_link_options(spectral_corr_headers INTERFACE ${_sc_san})
  # CGAL 5.5's Eigen_sparse_matrix leaves a bool member uninitialized and reads it in swap();
  # a header bug outside our code that would stop every heat-method test under UBSan.
  set_source_files_properties(src/geodesics_cgal.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize=bool)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

if(SPECTRAL_CORR_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(SPECTRAL_CORR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SPECTRAL_CORR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- install and export: find_package(spectral_corr) for users -------------------------------
include(CMakePackageConfigHelpers)
install(TARGETS spectral_corr spectral_corr_headers EXPORT spectral_corrTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/spectral_corr DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT spectral_corrTargets NAMESPACE spectral_corr::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spectral_corr)
configure_package_config_file(cmake/spectral_corrConfig.cmake.in
  ${PROJECT_BINARY_DIR}/spectral_corrConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spectral_corr)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/spectral_corrConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/spectral_corrConfig.cmake
  ${PROJECT_BINARY_DIR}/spectral_corrConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/spectral_corr)

# The same targets from the build tree: find_package(spectral_corr PATHS build) (SPECTRAL_CORR_PREBUILT_DIR).
export(EXPORT spectral_corrTargets NAMESPACE spectral_corr:: FILE ${PROJECT_BINARY_DIR}/spectral_corrTargets.cmake)

if(SPECTRAL_CORR_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# ---- libFuzzer targets (clang only; see fuzz/README.md) ------------------------------------
if(SPECTRAL_CORR_FUZZ)
  add_subdirectory(fuzz)
endif()
