# The Python module spectral_corr._core: a nanobind binding of spectral_corr::spectral_corr.
# Built by pip (scikit-build-core, pyproject.toml) or with -DSPECTRAL_CORR_BUILD_PYTHON=ON and a
# Python that has nanobind installed (-DPython_EXECUTABLE=...).
find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
if(NOT SKBUILD)
  # outside scikit-build-core, ask the interpreter where nanobind's CMake files are
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_VARIABLE _sc_nanobind_dir OUTPUT_STRIP_TRAILING_WHITESPACE)
  list(APPEND CMAKE_PREFIX_PATH "${_sc_nanobind_dir}")
endif()
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_core NB_STATIC spectral_corr_py.cpp)
target_link_libraries(_core PRIVATE spectral_corr::spectral_corr)
target_compile_options(_core PRIVATE -Wall -Wextra)
target_compile_definitions(_core PRIVATE SPECTRAL_CORR_VERSION="${PROJECT_VERSION}")
install(TARGETS _core LIBRARY DESTINATION spectral_corr COMPONENT python)
