find_package(Catch2 3 REQUIRED)
include(Catch)

# Open (non-watertight) meshes from Debian's assimp-testmodels, converted to GLB in the build
# tree for the SDF sign tests (the package's files are not copied into the repository).
set(MELDRT_OPEN_MESH_DIR "${CMAKE_CURRENT_BINARY_DIR}/open-meshes")
set(MELDRT_OPEN_MESH_FILES teapots spider jeep1 wuson duck)
list(TRANSFORM MELDRT_OPEN_MESH_FILES PREPEND "${MELDRT_OPEN_MESH_DIR}/")
list(TRANSFORM MELDRT_OPEN_MESH_FILES APPEND ".glb")
add_custom_command(OUTPUT ${MELDRT_OPEN_MESH_FILES}
  COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/open_meshes/convert.sh" "${MELDRT_OPEN_MESH_DIR}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/open_meshes/convert.sh" COMMENT "Converting open test meshes to GLB")
add_custom_target(meldrt_open_meshes DEPENDS ${MELDRT_OPEN_MESH_FILES})
# Times one SDF build per run, for the sign methods' cost in docs/sdf-sign.md (not a test).
add_executable(meldrt_sign_timing open_meshes/sign_timing.cpp)
target_link_libraries(meldrt_sign_timing PRIVATE meldrt_cpu)

# CPU unit tests: no Vulkan, so they also run under the sanitizer preset.
file(GLOB MELDRT_UNIT_TESTS CONFIGURE_DEPENDS unit/*.cpp)
add_executable(meldrt_unit_tests ${MELDRT_UNIT_TESTS})
target_link_libraries(meldrt_unit_tests PRIVATE meldrt_cpu Catch2::Catch2WithMain)
add_dependencies(meldrt_unit_tests meldrt_open_meshes)
target_compile_definitions(meldrt_unit_tests PRIVATE MELDRT_OPEN_MESH_DIR="${MELDRT_OPEN_MESH_DIR}"
  MELDRT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MELDRT_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
# Tests keep their SDF grid cache inside the build tree, not in the user's cache.
set(MELDRT_TEST_CACHE "MELDRT_CACHE_DIR=${CMAKE_BINARY_DIR}/sdf-cache")
catch_discover_tests(meldrt_unit_tests TEST_PREFIX "unit: " PROPERTIES TIMEOUT 300 ENVIRONMENT "${MELDRT_TEST_CACHE}")

if(NOT MELDRT_CPU_ONLY)
  file(GLOB MELDRT_GPU_TESTS CONFIGURE_DEPENDS gpu/*.cpp image/*.cpp)
  add_executable(meldrt_gpu_tests ${MELDRT_GPU_TESTS})
  target_link_libraries(meldrt_gpu_tests PRIVATE meldrt_gpu Catch2::Catch2WithMain)
  # Kernel-test shaders: each evaluates shared functions on GPU for comparison with C++.
  file(GLOB MELDRT_KERNEL_SHADERS CONFIGURE_DEPENDS gpu/kernels/*.comp)
  if(MELDRT_KERNEL_SHADERS)
    meldrt_embed_shaders(meldrt_kernel_shaders "${MELDRT_KERNEL_SHADERS}" "${MELDRT_SHADER_HEADERS}")
    target_link_libraries(meldrt_gpu_tests PRIVATE meldrt_kernel_shaders)
  endif()
  add_dependencies(meldrt_gpu_tests meldrt_open_meshes)
  target_compile_definitions(meldrt_gpu_tests PRIVATE MELDRT_OPEN_MESH_DIR="${MELDRT_OPEN_MESH_DIR}"
    MELDRT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MELDRT_TEST_OUTPUT="${CMAKE_CURRENT_BINARY_DIR}/image-output")
  catch_discover_tests(meldrt_gpu_tests TEST_PREFIX "gpu: " PROPERTIES TIMEOUT 600
    ENVIRONMENT "MELDRT_VALIDATION=1;${MELDRT_TEST_CACHE}")

  add_test(NAME "cli: bad input and outputs" COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/cli/run_cli_tests.sh"
    "$<TARGET_FILE:meldrt>" "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/cli-tmp")
  set_tests_properties("cli: bad input and outputs" PROPERTIES TIMEOUT 600 ENVIRONMENT "MELDRT_VALIDATION=1;${MELDRT_TEST_CACHE}")

  add_subdirectory(demo)
  # meldrt bench --quick: checks the report's structure (never its timings) and bad options.
  add_test(NAME "bench: quick report" COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/bench/check_bench_report.py"
    "$<TARGET_FILE:meldrt>" "${CMAKE_CURRENT_BINARY_DIR}/bench-tmp")
  # About a minute with lavapipe's shader cache warm; with the cache empty it compiles every
  # pipeline, with the validation layer on: 1473 s on a 2-core EPYC (fresh clone, 2026-12-23),
  # and that host's speed varies up to 2x from day to day.
  set_tests_properties("bench: quick report" PROPERTIES TIMEOUT 3000 ENVIRONMENT "MELDRT_VALIDATION=1;${MELDRT_TEST_CACHE}")
endif()

if(NOT MELDRT_CPU_ONLY)
  # Hostile inputs: memory and time caps per case, exit codes, messages, no partial outputs.
  add_test(NAME "hostile: inputs, budgets, interrupts" COMMAND python3 "${CMAKE_CURRENT_SOURCE_DIR}/hostile/run_hostile.py"
    "$<TARGET_FILE:meldrt>" "${PROJECT_SOURCE_DIR}" "${CMAKE_CURRENT_BINARY_DIR}/hostile-tmp")
  set_tests_properties("hostile: inputs, budgets, interrupts" PROPERTIES TIMEOUT 900 ENVIRONMENT "${MELDRT_TEST_CACHE}")
endif()
