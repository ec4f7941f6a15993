// Image regression: every test scene rendered on both backends against a reference EXR
// (regenerate with scripts/update_references.sh), and the two backends against each other.
#include "../gpu/gpu_test_util.h"
#include "render/renderer.h"

#include <catch2/generators/catch_generators.hpp>

using namespace meldrt;
using namespace meldrt::test;

namespace {

// Stated tolerances. Colour, Z and N may differ by 1e-3 on at most 0.5% of the pixels: the
// backends' ray/triangle tests round differently on silhouettes and shadow terminators, which
// flips a few whole pixels; everywhere else they agree to float precision.
CompareTolerance imageTolerance() {
    CompareTolerance tol;
    tol.color = 1e-3f;
    tol.depth = 1e-3f;
    tol.normal = 1e-3f;
    tol.source = 1e-3f;
    tol.maxFailingFraction = 5e-3;
    return tol;
}

struct Case {
    const char* scene;
    float timeS;
};

// Renders with the scene's own pipeline, as scripts/update_references.sh does.
AovImage renderScene(BackendKind backend, const Scene& scene, float timeS) {
    Context ctx({backend, true});
    Renderer renderer(ctx, scene);
    FrameDesc desc{scene.render.width, scene.render.height, timeS, scene.pipeline};
    AovImage image = renderer.render(desc);
    CHECK(ctx.validationMessageCount() == 0);
    return image;
}

} // namespace

TEST_CASE("every test scene matches its reference image on both backends", "[image]") {
    Case c = GENERATE(Case{"closeup", 0.0f}, Case{"shadows", 0.0f}, Case{"tumble", 0.0f}, Case{"sdf_sphere", 0.0f},
                      Case{"bridge_quadratic", 0.0f}, Case{"bridge_lse", 0.0f}, Case{"sdf_default", 0.0f},
                      Case{"hybrid_bridge", 0.0f}, Case{"isolated", 0.0f}, Case{"isolated_closeup", 0.0f});
    std::filesystem::path dir = sourceDir() / "tests/image";
    Scene scene = loadScene(dir / "scenes" / (std::string(c.scene) + ".json"));
    AovImage reference = readExr(dir / "references" / (std::string(c.scene) + ".exr"));
    std::vector<AovImage> images;
    for (BackendKind backend : testBackends()) {
        std::string label = std::string(c.scene) + "-" + toString(backend);
        AovImage image = renderScene(backend, scene, c.timeS);
        writePng(outputDir() / (label + ".png"), image);
        requireSimilar(image, reference, label + "-vs-reference", imageTolerance());
        images.push_back(std::move(image));
    }
    if (images.size() == 2) requireSimilar(images[0], images[1], std::string(c.scene) + "-rt-vs-compute", imageTolerance());
}

TEST_CASE("animation time moves instances identically on both backends", "[image]") {
    Scene scene = loadScene(sourceDir() / "tests/image/scenes/tumble.json");
    std::vector<AovImage> images;
    for (BackendKind backend : testBackends()) images.push_back(renderScene(backend, scene, 0.7f));
    if (images.size() == 2) requireSimilar(images[0], images[1], "tumble-t0.7-rt-vs-compute", imageTolerance());
    // The animated instance really moved: the frame differs from t = 0 somewhere.
    AovImage still = renderScene(BackendKind::Compute, scene, 0.0f);
    CHECK_FALSE(passes(compareAov(images.back(), still, imageTolerance()), imageTolerance()));
}
