# libFuzzer targets (MELDRT_FUZZ=ON, clang, CPU-only): see docs/fuzzing.md and scripts/fuzz.sh.
#
# The targets only need the loaders, so they link a library of their own built from engine/core,
# engine/scene and the EXR/PNG readers of engine/io (the parts of meldrt_cpu they exercise)
# instead of all of meldrt_cpu: that skips compiling the OpenVDB-heavy SDF code with the
# sanitizers, which keeps the CI build short. The library gets coverage instrumentation without
# libFuzzer's main (-fsanitize=fuzzer-no-link), the targets link libFuzzer (-fsanitize=fuzzer);
# both use ASan and UBSan, and UB aborts (no recovery) so libFuzzer sees it as a crash.
set(MELDRT_FUZZ_SANITIZERS address,undefined)
set(MELDRT_FUZZ_COMMON_FLAGS -g -O1 -fno-omit-frame-pointer -fno-sanitize-recover=undefined)

file(GLOB MELDRT_FUZZ_LIB_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/engine/core/*.cpp ${PROJECT_SOURCE_DIR}/engine/scene/*.cpp)
list(APPEND MELDRT_FUZZ_LIB_SOURCES ${PROJECT_SOURCE_DIR}/engine/io/exr_io.cpp ${PROJECT_SOURCE_DIR}/engine/io/png_io.cpp)
# tinygltf is compiled here from its header (tinygltf_impl.cpp) instead of linking Debian's
# uninstrumented libtinygltf.so; its stb_image comes from libstb as in Debian's build.
find_path(MELDRT_STB_INCLUDE stb_image.h PATH_SUFFIXES stb REQUIRED)
find_library(MELDRT_STB_LIBRARY stb REQUIRED)
add_library(meldrt_fuzz_loaders STATIC ${MELDRT_FUZZ_LIB_SOURCES} tinygltf_impl.cpp)
set_source_files_properties(tinygltf_impl.cpp PROPERTIES INCLUDE_DIRECTORIES "${MELDRT_STB_INCLUDE}")
target_include_directories(meldrt_fuzz_loaders PUBLIC ${PROJECT_SOURCE_DIR}/engine ${PROJECT_SOURCE_DIR}/shaders_glsl)
target_compile_definitions(meldrt_fuzz_loaders PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
target_compile_options(meldrt_fuzz_loaders PRIVATE ${MELDRT_FUZZ_COMMON_FLAGS}
  -fsanitize=fuzzer-no-link,${MELDRT_FUZZ_SANITIZERS})
target_link_libraries(meldrt_fuzz_loaders PUBLIC glm::glm nlohmann_json::nlohmann_json
  OpenEXR::OpenEXR PNG::PNG Threads::Threads ${MELDRT_STB_LIBRARY})
get_target_property(MELDRT_TINYGLTF_INCLUDE TinyGLTF::TinyGLTF INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(meldrt_fuzz_loaders PUBLIC ${MELDRT_TINYGLTF_INCLUDE})

set(MELDRT_FUZZ_TARGETS scene gltf exr png)
foreach(target IN LISTS MELDRT_FUZZ_TARGETS)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE meldrt_fuzz_loaders)
  target_compile_options(fuzz_${target} PRIVATE ${MELDRT_FUZZ_COMMON_FLAGS} -fsanitize=fuzzer,${MELDRT_FUZZ_SANITIZERS})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer,${MELDRT_FUZZ_SANITIZERS})
  set_target_properties(fuzz_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
  list(APPEND MELDRT_FUZZ_EXECUTABLES fuzz_${target})
endforeach()
add_custom_target(fuzz_all DEPENDS ${MELDRT_FUZZ_EXECUTABLES})
