// The SDF-only baseline: analytic exactness, backend agreement, blending.
#include "gpu_test_util.h"

#include "frame/cpu_reference.h"
#include "render/renderer.h"
#include "shared/shading.h"

#include <catch2/generators/catch_generators.hpp>

#include <cmath>

using namespace meldrt;
using namespace meldrt::test;

namespace {

AovImage render(BackendKind backend, const Scene& scene, PipelineKind pipeline, float timeS = 0.0f) {
    Context ctx({backend, true});
    Renderer renderer(ctx, scene);
    AovImage image = renderer.render({scene.render.width, scene.render.height, timeS, pipeline});
    CHECK(ctx.validationMessageCount() == 0);
    return image;
}

Scene loadTestScene(const char* name) {
    return loadScene(sourceDir() / "tests/image/scenes" / (std::string(name) + ".json"));
}

bool hit(const gpu::PixelAov& p) { return std::isfinite(p.depth); }

} // namespace

// Stated tolerances: where both the exact sphere and the render hit, |Z - t| <= 1e-3 / c and
// |N - n| <= 2e-3 / c, with c = max(|cos|, 0.05) of the angle between ray and normal (sphere
// tracing stops within a distance tolerance of the surface, which along a grazing ray is a
// longer stretch of t); a pixel where only one of them hits must be a grazing ray
// whose distance to the sphere's surface is below 2e-3 (the sphere tracer's hit tolerance
// lets rays that pass that close count as hits, and grazing rays may run out of steps).
TEST_CASE("sdf-only render of a sphere primitive has the exact ray-sphere distance", "[gpu][sdf]") {
    Scene scene = loadTestScene("sdf_sphere");
    FrameDesc desc{scene.render.width, scene.render.height, 0.0f, PipelineKind::SdfOnly};
    gpu::FrameConstants fc = makeFrameConstants(scene, desc);
    glm::vec3 centre = scene.instances[0].position;
    float radius = 0.4f * scene.instances[0].scale;
    for (BackendKind backend : testBackends()) {
        AovImage image = render(backend, scene, PipelineKind::SdfOnly);
        uint32_t hits = 0, grazing = 0;
        float maxDz = 0.0f, maxDn = 0.0f;
        for (uint32_t y = 0; y < desc.height; ++y)
            for (uint32_t x = 0; x < desc.width; ++x) {
                gpu::Ray ray = gpu::primaryRay(fc, glm::uvec2(x, y));
                glm::vec3 oc = ray.origin - centre;
                float b = glm::dot(oc, ray.direction);
                float closest = std::sqrt(std::max(0.0f, glm::dot(oc, oc) - b * b)); // centre-to-ray distance
                float disc = b * b - (glm::dot(oc, oc) - radius * radius);
                bool exact = disc >= 0.0f;
                const gpu::PixelAov& px = image.at(x, y);
                if (exact && hit(px)) {
                    float t = -b - std::sqrt(disc);
                    glm::vec3 n = (ray.origin + t * ray.direction - centre) / radius;
                    float c = std::max(std::abs(glm::dot(n, ray.direction)), 0.05f);
                    maxDz = std::max(maxDz, std::abs(px.depth - t) * c);
                    maxDn = std::max(maxDn, glm::length(px.normal - n) * c);
                    CHECK(px.source == 1.0f);
                    ++hits;
                } else if (exact != hit(px)) {
                    ++grazing;
                    INFO("pixel " << x << "," << y << " ray passes " << closest - radius << " from the surface");
                    CHECK(std::abs(closest - radius) < 2e-3f);
                }
            }
        INFO(toString(backend) << ": " << hits << " hit pixels, " << grazing << " grazing, max |dZ|*c " << maxDz
             << ", max |dN|*c " << maxDn);
        CHECK(hits > 1000);
        CHECK(maxDz <= 1e-3f);
        CHECK(maxDn <= 2e-3f);
        WARN(toString(backend) << ": max |dZ|*c = " << maxDz << ", max |dN|*c = " << maxDn);
    }
}

TEST_CASE("sdf-only renders agree between the backends and with the C++ reference", "[gpu][sdf]") {
    const char* name = GENERATE("bridge_quadratic", "bridge_lse", "sdf_default");
    Scene scene = loadTestScene(name);
    CompareTolerance tol;
    tol.maxFailingFraction = 2e-3;
    AovImage reference = renderReference(scene, {scene.render.width, scene.render.height, 0.0f, PipelineKind::SdfOnly});
    for (BackendKind backend : testBackends()) {
        AovImage image = render(backend, scene, PipelineKind::SdfOnly);
        requireSimilar(image, reference, std::string(name) + "-sdf-" + toString(backend) + "-vs-cpu", tol);
    }
}

// Between the two objects the blended surface bridges a gap that the triangles leave open: some
// pixels there show the SDF where the triangle pipeline sees through to the floor or sky.
TEST_CASE("close instances blend into a bridge, with both operators", "[gpu][sdf]") {
    const char* name = GENERATE("bridge_quadratic", "bridge_lse");
    Scene scene = loadTestScene(name);
    AovImage sdf = render(BackendKind::Compute, scene, PipelineKind::SdfOnly);
    AovImage tri = render(BackendKind::Compute, scene, PipelineKind::Triangle);
    uint32_t bridged = 0, outside = 0;
    uint32_t mid = scene.render.width / 2;
    for (uint32_t y = 0; y < scene.render.height; ++y)
        for (uint32_t x = mid - 3; x <= mid + 3; ++x) {
            bool triObject = hit(tri.at(x, y)) && tri.at(x, y).depth < sdf.at(x, y).depth - 0.05f;
            if (sdf.at(x, y).source == 1.0f && !triObject && tri.at(x, y).depth > sdf.at(x, y).depth + 0.01f) ++bridged;
        }
    // Far from the gap (image corners: floor or background) both pipelines agree.
    for (uint32_t y = 0; y < 4; ++y)
        for (uint32_t x = 0; x < 4; ++x) outside += sdf.at(x, y).source == 0.0f ? 1 : 0;
    writePng(outputDir() / (std::string(name) + "-sdf.png"), sdf);
    INFO(name << ": " << bridged << " bridge pixels");
    CHECK(bridged >= 10);
    CHECK(outside == 16);
}
