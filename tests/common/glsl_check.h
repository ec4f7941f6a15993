// Compiles a test shader that includes shared headers, so a header that builds as C++ is also
// held to building as GLSL. setup.sh installs glslangValidator: its absence fails the test.
#pragma once

#include <catch2/catch_test_macros.hpp>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace meldrt::test {

inline void requireCompilesAsGlsl(const std::string& name, const std::string& source) {
    REQUIRE(std::system("command -v glslangValidator > /dev/null 2>&1") == 0);
    std::filesystem::path dir = std::filesystem::path(MELDRT_TEST_TMP) / (name + "_glsl");
    std::filesystem::create_directories(dir);
    std::ofstream(dir / (name + ".comp")) << source;
    std::string cmd = "glslangValidator --target-env vulkan1.2 -V -I\"" MELDRT_SOURCE_DIR "/shaders_glsl/shared\" \"" +
                      (dir / (name + ".comp")).string() + "\" -o \"" + (dir / (name + ".spv")).string() + "\" > \"" +
                      (dir / "log.txt").string() + "\" 2>&1";
    int rc = std::system(cmd.c_str());
    std::ifstream log(dir / "log.txt");
    INFO(std::string((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>()));
    REQUIRE(rc == 0);
}

} // namespace meldrt::test
