find_package(Catch2 2 REQUIRED)
include(Catch)

# Tests that read ../shared/data find it through this definition; they SKIP (with a message)
# when the folder is absent.
get_filename_component(SC_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

function(sc_add_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE spectral_corr::spectral_corr Catch2::Catch2WithMain)
  target_compile_definitions(${name} PRIVATE SC_SHARED_DATA="${SC_SHARED_DATA}"
                                             SC_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
                                             SC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  # --warn NoTests: a test whose name ctest mangled (a ';' splits it) matches nothing and must
  # fail instead of passing with "No tests ran"
  catch_discover_tests(${name} EXTRA_ARGS --warn NoTests PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:")
endfunction()

# one test file per header
sc_add_test(core_test)
sc_add_test(geodesics_test)
sc_add_test(heat_geodesics_test)
sc_add_test(mds_test)
sc_add_test(alignment_test)
sc_add_test(knn_test)
sc_add_test(affinity_test)
sc_add_test(consistent_candidates_test)
sc_add_test(eigensolver_test)
sc_add_test(assignment_test)
sc_add_test(sampling_test)
sc_add_test(dense_map_test)
sc_add_test(orientation_test)
# the CLI tests run SC_BIN_DIR/spectral_corr (tests/cli_run.h); without the apps
# (SPECTRAL_CORR_BUILD_APPS=OFF) they report "SKIPPED:" and ctest counts them as skipped
sc_add_test(cli_bad_input_test)
sc_add_test(determinism_test)
sc_add_test(batch_cli_test)
if(TARGET spectral_corr_cli)
  add_dependencies(cli_bad_input_test spectral_corr_cli)
  add_dependencies(determinism_test spectral_corr_cli)
  add_dependencies(batch_cli_test spectral_corr_cli)
endif()
sc_add_test(mesh_io_test)
sc_add_test(mesh_checks_test)
sc_add_test(pipeline_test)
sc_add_test(pipeline_options_test)
sc_add_test(evaluation_test)
sc_add_test(refinement_test)
sc_add_test(map_io_test)
sc_add_test(visualization_test)
sc_add_test(spectral_solve_test)
sc_add_test(selection_test)
sc_add_test(embedding_test)
sc_add_test(reassignment_test)
sc_add_test(symmetry_test)
sc_add_test(laplace_basis_test)
sc_add_test(zoomout_test)
sc_add_test(descriptor_fmap_test)
sc_add_test(map_choice_test)
sc_add_test(verification_test)
sc_add_test(mean_curvature_test)
sc_add_test(proxy_test)
# the private mesh type of proxy.cpp against OpenMesh's own (src/decimation_mesh.h)
sc_add_test(decimation_mesh_test)
target_include_directories(decimation_mesh_test PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(decimation_mesh_test PRIVATE OpenMeshCore OpenMeshTools)
sc_add_test(shape_cache_test)
sc_add_test(match_many_test)

# find_package(spectral_corr) from an outside project against the installed tree
add_test(NAME consumer_find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(consumer_find_package PROPERTIES PASS_REGULAR_EXPRESSION "consumer: mapped 162 vertices")
