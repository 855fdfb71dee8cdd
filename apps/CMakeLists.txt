find_package(CLI11 REQUIRED)

add_executable(spectral_corr_cli spectral_corr.cpp batch.cpp)
set_target_properties(spectral_corr_cli PROPERTIES OUTPUT_NAME spectral_corr)
target_link_libraries(spectral_corr_cli PRIVATE spectral_corr::spectral_corr CLI11::CLI11)
target_compile_definitions(spectral_corr_cli PRIVATE SPECTRAL_CORR_VERSION="${PROJECT_VERSION}")
target_compile_options(spectral_corr_cli PRIVATE -Wall -Wextra)

# Generates the bundled default pair in data/ (see data/README.md).
add_executable(make_default_pair make_default_pair.cpp)
target_link_libraries(make_default_pair PRIVATE spectral_corr::spectral_corr)

install(TARGETS spectral_corr_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

add_executable(spectral_eval spectral_eval.cpp)
target_link_libraries(spectral_eval PRIVATE spectral_corr::spectral_corr CLI11::CLI11)
target_compile_definitions(spectral_eval PRIVATE SPECTRAL_CORR_VERSION="${PROJECT_VERSION}")  # cli_common.h
target_compile_options(spectral_eval PRIVATE -Wall -Wextra)
install(TARGETS spectral_eval RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
