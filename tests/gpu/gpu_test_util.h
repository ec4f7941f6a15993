// Helpers shared by the GPU and image tests: backends to run, output locations, comparisons
// that write PNG and diff images to look at.
#pragma once

#include "core/error.h"
#include "gpu/context.h"
#include "io/exr_io.h"
#include "io/image_compare.h"
#include "io/png_io.h"

#include <catch2/catch_test_macros.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace meldrt::test {

inline std::filesystem::path sourceDir() { return MELDRT_SOURCE_DIR; }

inline std::filesystem::path outputDir() {
    std::filesystem::path p = MELDRT_TEST_OUTPUT;
    std::filesystem::create_directories(p);
    return p;
}

// Both backends. The ray-tracing one is required (setup.sh installs a lavapipe that has it)
// unless MELDRT_ALLOW_NO_RT=1 says this machine's driver lacks it.
inline std::vector<BackendKind> testBackends() {
    Context probe({BackendKind::Auto, false});
    bool rt = probe.report().rayTracingPipeline && probe.report().rayQuery;
    const char* allow = std::getenv("MELDRT_ALLOW_NO_RT");
    if (!rt && !(allow && std::string(allow) == "1"))
        FAIL("device '" << probe.report().deviceName << "' has no ray tracing pipeline + ray query; "
             "run scripts/setup.sh (Mesa 25 lavapipe) or set MELDRT_ALLOW_NO_RT=1");
    if (!rt) return {BackendKind::Compute};
    return {BackendKind::RayTracing, BackendKind::Compute};
}

// Compares two frames; on failure writes both and a diff image under the test output folder.
inline void requireSimilar(const AovImage& actual, const AovImage& expected, const std::string& label,
                           const CompareTolerance& tol) {
    ImageDiff diff = compareAov(actual, expected, tol);
    bool ok = passes(diff, tol);
    if (!ok) {
        std::filesystem::path dir = outputDir();
        writePng(dir / (label + "-actual.png"), actual);
        writePng(dir / (label + "-expected.png"), expected);
        writeDiffPng(dir / (label + "-diff.png"), actual, expected, tol);
    }
    INFO(label << "\n" << describe(diff) << "\n(images in " << outputDir().string() << ")");
    CHECK(ok);
}

} // namespace meldrt::test
