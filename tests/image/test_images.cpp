// Image regression: every test scene rendered on both backends against a reference EXR
// (regenerate with scripts/update_references.sh), and the two backends against each other.
#include "../gpu/gpu_test_util.h"
#include "io/image_checks.h"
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

// The scene's frame with each of `pipelines`, from one renderer.
std::vector<AovImage> renderPipelines(BackendKind backend, const Scene& scene, const std::vector<PipelineKind>& pipelines,
                                     float timeS = 0.0f) {
    Context ctx({backend, true});
    Renderer renderer(ctx, scene);
    std::vector<AovImage> images;
    for (PipelineKind p : pipelines) images.push_back(renderer.render(FrameDesc{scene.render.width, scene.render.height, timeS, p}));
    CHECK(ctx.validationMessageCount() == 0);
    return images;
}

// No dark specks that the frame's passes (baselines: its triangle pass, and for composites its
// SDF-only pass) lack; writes LABEL-specks.png if any.
void checkNoNewSpecks(const AovImage& image, const std::vector<const AovImage*>& baselines, const std::string& label) {
    SpeckReport specks = findSpecks(image, baselines);
    INFO(label << ": " << specks.specks << " specks on " << specks.surfacePixels << " continuous-surface pixels");
    if (specks.specks != 0) writeSpeckPng(outputDir() / (label + "-specks.png"), image, specks);
    CHECK(specks.specks == 0);
}

} // namespace

TEST_CASE("every test scene matches its reference image on both backends", "[image]") {
    Case c = GENERATE(Case{"closeup", 0.0f}, Case{"shadows", 0.0f}, Case{"tumble", 0.0f}, Case{"sdf_sphere", 0.0f},
                      Case{"bridge_quadratic", 0.0f}, Case{"bridge_lse", 0.0f}, Case{"sdf_default", 0.0f},
                      Case{"hybrid_bridge", 0.0f}, Case{"isolated", 0.0f}, Case{"isolated_closeup", 0.0f},
                      Case{"bridge_shadow", 0.0f}, Case{"bridge_shadow_b", 0.0f}, Case{"lse_arc", 0.0f});
    std::filesystem::path dir = sourceDir() / "tests/image";
    Scene scene = loadScene(dir / "scenes" / (std::string(c.scene) + ".json"));
    AovImage reference = readExr(dir / "references" / (std::string(c.scene) + ".exr"));
    std::vector<AovImage> images;
    for (BackendKind backend : testBackends()) {
        std::string label = std::string(c.scene) + "-" + toString(backend);
        AovImage image = renderScene(backend, scene, c.timeS);
        writePng(outputDir() / (label + ".png"), image);
        requireSimilar(image, reference, label + "-vs-reference", imageTolerance());
        if (scene.pipeline != PipelineKind::Triangle) {
            std::vector<PipelineKind> passes{PipelineKind::Triangle};
            if (scene.pipeline != PipelineKind::SdfOnly) passes.push_back(PipelineKind::SdfOnly);
            std::vector<AovImage> base = renderPipelines(backend, scene, passes, c.timeS);
            std::vector<const AovImage*> baselines;
            for (const AovImage& b : base) baselines.push_back(&b);
            checkNoNewSpecks(image, baselines, label);
        }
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

// A sphere and a box blend into a bridge above a floor, lit from above: the bridge's shadow on
// the floor joins the two objects' shadows. Shadow rays of the composites must see the blended
// surface there (triangles alone leave that floor lit), on both backends.
TEST_CASE("blend bridges cast their shadow in the hybrid composites, on both backends", "[image]") {
    Scene scene = loadScene(sourceDir() / "tests/image/scenes/bridge_shadow.json");
    std::vector<PipelineKind> pipelines{PipelineKind::Triangle, PipelineKind::SdfOnly, PipelineKind::HybridA,
                                        PipelineKind::HybridB};
    std::vector<std::vector<AovImage>> perBackend;
    for (BackendKind backend : testBackends()) perBackend.push_back(renderPipelines(backend, scene, pipelines));
    const std::vector<AovImage>& first = perBackend.front();
    const AovImage& tri = first[0];
    const AovImage& sdf = first[1];
    // SDF-only without blending (the plain union of the fields): its shadows differ from the
    // triangle pass's only by tessellation, which is not what this test is about.
    Scene unblended = scene;
    unblended.blend.radius = 1e-4f;
    AovImage unionSdf = renderPipelines(BackendKind::Compute, unblended, {PipelineKind::SdfOnly}).front();
    // The floor where every image sees it (its normal is +Y, its Z the same in all), lit in the
    // triangle pass and by the union, shadowed by SDF-only: the bridge's shadow.
    std::vector<size_t> bridgeShadow;
    for (size_t i = 0; i < tri.pixels.size(); ++i) {
        bool floor = tri.pixels[i].normal.y > 0.999f;
        for (const auto& images : perBackend)
            for (const AovImage& img : images)
                floor = floor && std::abs(img.pixels[i].depth - tri.pixels[i].depth) <= 1e-3f * tri.pixels[i].depth;
        if (floor && !shadowedRelativeTo(tri.pixels[i], tri.pixels[i]) && shadowedRelativeTo(sdf.pixels[i], tri.pixels[i]) &&
            !shadowedRelativeTo(unionSdf.pixels[i], tri.pixels[i]))
            bridgeShadow.push_back(i);
    }
    INFO(bridgeShadow.size() << " floor pixels in the bridge's shadow");
    REQUIRE(bridgeShadow.size() >= 30); // the scene must show a bridge shadow at all
    for (size_t b = 0; b < perBackend.size(); ++b) {
        for (size_t m : {size_t(2), size_t(3)}) {
            size_t shadowed = 0;
            for (size_t i : bridgeShadow)
                shadowed += shadowedRelativeTo(perBackend[b][m].pixels[i], tri.pixels[i]) ? 1 : 0;
            INFO(toString(testBackends()[b]) << " " << toString(pipelines[m]) << ": " << shadowed << " of "
                                             << bridgeShadow.size() << " shadowed");
            CHECK(double(shadowed) >= 0.95 * double(bridgeShadow.size()));
            // The same pixels in shadow on both backends.
            if (b > 0) {
                size_t disagree = 0;
                for (size_t i : bridgeShadow)
                    disagree += shadowedRelativeTo(perBackend[b][m].pixels[i], tri.pixels[i]) !=
                                        shadowedRelativeTo(perBackend[0][m].pixels[i], tri.pixels[i])
                                    ? 1
                                    : 0;
                CHECK(disagree == 0);
            }
            std::string label = std::string("bridge_shadow-") + toString(pipelines[m]) + "-" + toString(testBackends()[b]);
            writePng(outputDir() / (label + ".png"), perBackend[b][m]);
            checkNoNewSpecks(perBackend[b][m], {&perBackend[b][0], &perBackend[b][1]}, label);
        }
    }
}
