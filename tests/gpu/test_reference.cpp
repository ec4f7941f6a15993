// Both GPU backends against the C++ build of the same shared shader code.
#include "gpu_test_util.h"

#include "frame/cpu_reference.h"
#include "render/renderer.h"

#include <catch2/generators/catch_generators.hpp>

using namespace meldrt;
using namespace meldrt::test;

TEST_CASE("GPU triangle pipeline matches the C++ reference of the shared shaders", "[gpu][reference]") {
    const char* name = GENERATE("closeup", "shadows", "tumble");
    Scene scene = loadScene(sourceDir() / "tests/image/scenes" / (std::string(name) + ".json"));
    FrameDesc desc{scene.render.width, scene.render.height, 0.4f, PipelineKind::Triangle};
    AovImage reference = renderReference(scene, desc);
    // Same algorithm, same data: only float rounding (FMA contraction, division ulps) differs.
    CompareTolerance tol;
    tol.maxFailingFraction = 1e-3;
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        Renderer renderer(ctx, scene);
        AovImage image = renderer.render(desc);
        CHECK(ctx.validationMessageCount() == 0);
        requireSimilar(image, reference, std::string(name) + "-" + toString(backend) + "-vs-cpu", tol);
    }
}
