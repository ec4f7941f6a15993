// Both hybrid pipelines (Hybrid-A sphere tracing, Hybrid-B bricks): isolation (exactly the
// triangle pass), blending (the source channel), and the backends against each other and the
// C++ reference.
#include "gpu_test_util.h"

#include "frame/cpu_reference.h"
#include "render/renderer.h"
#include "shared/shading.h"

#include <catch2/generators/catch_generators.hpp>

#include <cmath>

using namespace meldrt;
using namespace meldrt::test;

namespace {

Scene loadTestScene(const std::string& name) {
    return loadScene(sourceDir() / "tests/image/scenes" / (name + ".json"));
}

AovImage render(BackendKind backend, const Scene& scene, PipelineKind pipeline) {
    Context ctx({backend, true});
    Renderer renderer(ctx, scene);
    AovImage image = renderer.render({scene.render.width, scene.render.height, 0.0f, pipeline});
    CHECK(ctx.validationMessageCount() == 0);
    return image;
}

bool same(float a, float b) { return a == b || (std::isnan(a) && std::isnan(b)); }

} // namespace

// No instance is within blend reach of another: the composite must be the triangle pass on
// every pixel and channel (compared exactly), silhouettes included.
TEST_CASE("hybrid pipelines render isolated instances exactly like the triangle pass", "[gpu][hybrid]") {
    std::string name = GENERATE("isolated", "isolated_closeup");
    PipelineKind pipeline = GENERATE(PipelineKind::HybridA, PipelineKind::HybridB);
    Scene scene = loadTestScene(name);
    for (BackendKind backend : testBackends()) {
        AovImage hybrid = render(backend, scene, pipeline);
        AovImage tri = render(backend, scene, PipelineKind::Triangle);
        uint64_t differing = 0, hits = 0, sdf = 0;
        for (size_t i = 0; i < hybrid.pixels.size(); ++i) {
            const gpu::PixelAov &a = hybrid.pixels[i], &b = tri.pixels[i];
            bool eq = same(a.depth, b.depth) && a.color == b.color && a.normal == b.normal && a.source == b.source;
            differing += eq ? 0 : 1;
            hits += std::isfinite(a.depth) ? 1 : 0;
            sdf += a.source != 0.0f ? 1 : 0;
        }
        INFO(name << " " << toString(pipeline) << " on " << toString(backend) << ": " << differing << " differing pixels, "
                  << hits << " hits");
        if (differing)
            writeDiffPng(outputDir() / (name + "-" + toString(pipeline) + "-" + toString(backend) + "-isolation-diff.png"),
                         hybrid, tri);
        CHECK(differing == 0);
        CHECK(sdf == 0);
        CHECK(hits > hybrid.pixels.size() / 2);
    }
}

// Where the ball and the crate nearly touch, the composite shows the blended bridge
// (source 1 or interpolating); on their far sides it shows the triangles (source 0).
TEST_CASE("hybrid pipelines show the SDF on the bridge and triangles on the far sides", "[gpu][hybrid]") {
    PipelineKind pipeline = GENERATE(PipelineKind::HybridA, PipelineKind::HybridB);
    Scene scene = loadTestScene("hybrid_bridge");
    FrameDesc desc{scene.render.width, scene.render.height, 0.0f, pipeline};
    gpu::FrameConstants fc = makeFrameConstants(scene, desc);
    for (BackendKind backend : testBackends()) {
        AovImage image = render(backend, scene, pipeline);
        uint32_t bridge = 0, bridgeSdf = 0, far = 0, farSdf = 0;
        for (uint32_t y = 0; y < desc.height; ++y)
            for (uint32_t x = 0; x < desc.width; ++x) {
                const gpu::PixelAov& px = image.at(x, y);
                if (!std::isfinite(px.depth)) continue;
                gpu::Ray ray = gpu::primaryRay(fc, glm::uvec2(x, y));
                glm::vec3 p = ray.origin + px.depth * ray.direction;
                if (p.y < -0.4f) continue; // the floor
                if (std::abs(p.x + 0.03f) < 0.04f) bridge++, bridgeSdf += px.source > 0.0f ? 1 : 0;
                if (p.x < -0.55f || p.x > 0.5f) far++, farSdf += px.source > 0.0f ? 1 : 0;
            }
        writePng(outputDir() / (std::string("hybrid_bridge-") + toString(pipeline) + "-" + toString(backend) + ".png"), image);
        INFO(toString(pipeline) << " " << toString(backend) << ": bridge " << bridgeSdf << "/" << bridge << " SDF, far sides " << farSdf << "/" << far);
        CHECK(bridge > 20);
        CHECK(bridgeSdf > bridge / 2);
        CHECK(far > 200);
        CHECK(farSdf == 0);
    }
}

TEST_CASE("hybrid composites agree between the backends and with the C++ reference", "[gpu][hybrid]") {
    std::string name = GENERATE("hybrid_bridge", "sdf_default");
    PipelineKind pipeline = GENERATE(PipelineKind::HybridA, PipelineKind::HybridB);
    Scene scene = loadTestScene(name);
    CompareTolerance tol;
    tol.maxFailingFraction = 2e-3;
    AovImage reference = renderReference(scene, {scene.render.width, scene.render.height, 0.0f, pipeline});
    for (BackendKind backend : testBackends())
        requireSimilar(render(backend, scene, pipeline), reference,
                       name + "-" + toString(pipeline) + "-" + toString(backend) + "-vs-cpu", tol);
}

// The two hybrid pipelines differ only in how they find the SDF hit (sphere tracing vs the
// trilinear brick field): on the default scene their composites agree except along the edges
// of blend zones. Tolerance: 0.05 per channel, on at most 1 % of pixels (measured: 0.5 %
// over 0.02 at 512x288).
TEST_CASE("Hybrid-B and Hybrid-A composites agree on the default scene", "[gpu][hybrid]") {
    Scene scene = loadScene(sourceDir() / "scenes/default.json");
    scene.render.width = 256;
    scene.render.height = 144;
    CompareTolerance tol;
    tol.color = 0.05f;
    tol.depth = 0.05f;
    tol.normal = 0.5f;
    tol.source = 1.0f;
    tol.maxFailingFraction = 0.01;
    for (BackendKind backend : testBackends())
        requireSimilar(render(backend, scene, PipelineKind::HybridB), render(backend, scene, PipelineKind::HybridA),
                       std::string("default-hybrid-b-vs-a-") + toString(backend), tol);
}

// The selective scheme (blend regions, the triangle floor; Hybrid-B: bricks only in the regions)
// against the thesis's (the whole padded box per instance; every brick): the same composite within 1e-3 per colour channel on >= 99.8 % of
// pixels, hit for hit, on both backends (issue 11; the region finder's own guarantee is tested in
// test_blend_regions.cpp).
TEST_CASE("the selective composites equal the thesis scheme's", "[gpu][hybrid][regions]") {
    std::string name = GENERATE("default", "hybrid_bridge", "bridge_shadow");
    PipelineKind pipeline = GENERATE(PipelineKind::HybridA, PipelineKind::HybridB);
    Scene scene = name == "default" ? loadScene(sourceDir() / "scenes/default.json") : loadTestScene(name);
    if (name == "default") {
        scene.render.width = 256;
        scene.render.height = 144;
    }
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        Renderer renderer(ctx, scene);
        FrameDesc desc{scene.render.width, scene.render.height, 0.0f, pipeline};
        desc.scheme = HybridScheme::Thesis;
        AovImage thesis = renderer.render(desc);
        desc.scheme = HybridScheme::Selective;
        AovImage selective = renderer.render(desc);
        const FrameStats& stats = renderer.lastStats();
        CHECK(ctx.validationMessageCount() == 0);
        size_t within = 0, hitMismatch = 0;
        for (size_t i = 0; i < thesis.pixels.size(); ++i) {
            const gpu::PixelAov &a = thesis.pixels[i], &b = selective.pixels[i];
            glm::vec3 d = glm::abs(glm::vec3(a.color) - glm::vec3(b.color));
            bool hit = std::isfinite(a.depth) == std::isfinite(b.depth);
            hitMismatch += hit ? 0 : 1;
            within += hit && std::max(d.x, std::max(d.y, d.z)) <= 1e-3f ? 1 : 0;
        }
        double fraction = double(within) / double(thesis.pixels.size());
        INFO(name << " " << toString(pipeline) << " on " << toString(backend) << ": " << within << " of " << thesis.pixels.size() << " within 1e-3 ("
                  << fraction * 100.0 << " %), " << hitMismatch << " hit/miss mismatches; " << stats.regions.regions
                  << " regions, " << stats.regions.cellsKept << " cells for " << stats.regions.entriesBlending
                  << " blending entries; bricks slotted " << stats.bricksSlotted << " of " << stats.bricksTotal);
        if (fraction < 1.0)
            writeDiffPng(outputDir() / (name + "-" + toString(pipeline) + "-selective-vs-thesis-" + toString(backend) + "-diff.png"),
                         selective, thesis);
        CHECK(stats.regions.entriesBlending >= 2);
        if (pipeline == PipelineKind::HybridA) CHECK(stats.regions.regions >= 2); // boxes (Hybrid-B: cells)
        else CHECK(stats.bricksSlotted < stats.bricksTotal);                    // only region bricks
        CHECK(fraction >= 0.998);
        CHECK(hitMismatch <= thesis.pixels.size() / 1000);
    }
}
