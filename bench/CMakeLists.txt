# Benchmarks: speed and memory are measured here, never in unit tests.

get_filename_component(SC_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

# Geodesics: factorization and per-source time, heat (ID, direct) and exact. See README.md.
add_executable(bench_geodesics bench_geodesics.cpp)
target_link_libraries(bench_geodesics PRIVATE spectral_corr::spectral_corr ZLIB::ZLIB)
target_compile_definitions(bench_geodesics PRIVATE SC_SHARED_DATA="${SC_SHARED_DATA}")
target_compile_options(bench_geodesics PRIVATE -Wall -Wextra)

# Our heat method (heat_geodesics.h) against CGAL's heat and exact methods: time and error.
add_executable(bench_heat_geodesics bench_heat_geodesics.cpp)
target_link_libraries(bench_heat_geodesics PRIVATE spectral_corr::spectral_corr)
target_compile_definitions(bench_heat_geodesics PRIVATE SC_SHARED_DATA="${SC_SHARED_DATA}")
target_compile_options(bench_heat_geodesics PRIVATE -Wall -Wextra)

# Experiment: criteria that tell a map from its half-turned twin (bench/README.md, flip-free choice).
add_executable(probe_map_choice probe_map_choice.cpp)
target_link_libraries(probe_map_choice PRIVATE spectral_corr::spectral_corr)
target_compile_options(probe_map_choice PRIVATE -Wall -Wextra)

# Experiment: why a human pair comes out flipped (the truth's consistency, the source's self-maps).
add_executable(probe_flip_anatomy probe_flip_anatomy.cpp)
target_link_libraries(probe_flip_anatomy PRIVATE spectral_corr::spectral_corr)
target_compile_options(probe_flip_anatomy PRIVATE -Wall -Wextra)
