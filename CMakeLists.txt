cmake_minimum_required(VERSION 3.24)
project(MeldRT VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# CPU-only builds (the sanitizer preset) skip everything that needs Vulkan or shaders.
option(MELDRT_CPU_ONLY "Build only the CPU library and its unit tests" OFF)
option(MELDRT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MELDRT_BUILD_TESTS "Build the test suite" ON)

if(MELDRT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/third_party/cmake")

find_package(glm REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(Threads REQUIRED)
# OpenVDB ships a find module (not a config file) on Debian; let CMake look for it under the
# usual prefixes instead of hard-coding a path.
find_path(MELDRT_OPENVDB_MODULE_DIR FindOpenVDB.cmake
  PATH_SUFFIXES lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB lib/cmake/OpenVDB share/cmake/OpenVDB)
if(MELDRT_OPENVDB_MODULE_DIR)
  list(APPEND CMAKE_MODULE_PATH "${MELDRT_OPENVDB_MODULE_DIR}")
endif()
find_package(OpenVDB REQUIRED)

# ---- CPU library: scene, glTF, BVH, SDF, image I/O (no Vulkan) ----
file(GLOB_RECURSE MELDRT_CPU_SOURCES CONFIGURE_DEPENDS
  engine/core/*.cpp engine/scene/*.cpp engine/accel/*.cpp engine/io/*.cpp engine/sdf/*.cpp
  engine/frame/*.cpp)
add_library(meldrt_cpu STATIC ${MELDRT_CPU_SOURCES})
target_include_directories(meldrt_cpu PUBLIC engine shaders_glsl)
target_compile_definitions(meldrt_cpu PUBLIC GLM_FORCE_XYZW_ONLY GLM_ENABLE_EXPERIMENTAL)
target_link_libraries(meldrt_cpu PUBLIC glm::glm nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF
  OpenEXR::OpenEXR PNG::PNG Threads::Threads OpenVDB::openvdb)

if(NOT MELDRT_CPU_ONLY)
  find_package(Vulkan REQUIRED COMPONENTS glslangValidator)
  include(third_party/cmake/Shaders.cmake)
  file(GLOB_RECURSE MELDRT_SHADER_SOURCES CONFIGURE_DEPENDS
    shaders_glsl/rt/*.rgen shaders_glsl/rt/*.rchit shaders_glsl/rt/*.rmiss shaders_glsl/rt/*.rint
    shaders_glsl/rt/*.rahit shaders_glsl/compute/*.comp)
  file(GLOB_RECURSE MELDRT_SHADER_HEADERS CONFIGURE_DEPENDS shaders_glsl/shared/*.h shaders_glsl/shared/*.glsl)
  meldrt_embed_shaders(meldrt_shaders "${MELDRT_SHADER_SOURCES}" "${MELDRT_SHADER_HEADERS}")

  file(GLOB_RECURSE MELDRT_GPU_SOURCES CONFIGURE_DEPENDS engine/gpu/*.cpp engine/render/*.cpp)
  add_library(meldrt_gpu STATIC ${MELDRT_GPU_SOURCES})
  target_link_libraries(meldrt_gpu PUBLIC meldrt_cpu Vulkan::Vulkan meldrt_shaders)

  file(GLOB MELDRT_CLI_SOURCES CONFIGURE_DEPENDS engine/cli/*.cpp bench/*.cpp engine/demo/*.cpp)
  add_executable(meldrt ${MELDRT_CLI_SOURCES})
  target_link_libraries(meldrt PRIVATE meldrt_gpu)
  # `meldrt demo`: GLFW window + Dear ImGui overlay. Debian's libimgui.a carries the GLFW and
  # Vulkan backends; its pkg-config file adds the stb libraries the font code needs.
  find_package(glfw3 3.3 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(MELDRT_IMGUI REQUIRED IMPORTED_TARGET imgui)
  find_path(MELDRT_IMGUI_BACKENDS imgui_impl_vulkan.h PATHS ${MELDRT_IMGUI_INCLUDE_DIRS} PATH_SUFFIXES backends REQUIRED)
  target_include_directories(meldrt PRIVATE ${MELDRT_IMGUI_BACKENDS})
  target_link_libraries(meldrt PRIVATE PkgConfig::MELDRT_IMGUI glfw)
  # bench: the default --model is the source tree's Suzanne, so a fresh clone finds it.
  set_source_files_properties(bench/bench_options.cpp PROPERTIES COMPILE_DEFINITIONS "MELDRT_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\"")
  set_target_properties(meldrt PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
endif()

if(MELDRT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# ---- libFuzzer targets (docs/fuzzing.md): clang, CPU-only, e.g. via scripts/fuzz.sh ----
option(MELDRT_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang and MELDRT_CPU_ONLY=ON)" OFF)
if(MELDRT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MELDRT_FUZZ=ON needs clang (configure with CC=clang CXX=clang++)")
  endif()
  if(NOT MELDRT_CPU_ONLY)
    message(FATAL_ERROR "MELDRT_FUZZ=ON needs MELDRT_CPU_ONLY=ON")
  endif()
  add_subdirectory(tests/fuzz)
endif()
