// Exact mesh distances (closest point on the BVH, winding-number sign) and the exact-distance
// blend reference: against analytic boxes and spheres, and the blend of two spheres against its
// closed form on the axis between them.
#include "frame/cpu_reference.h"
#include "frame/exact_blend.h"
#include "scene/builtin_meshes.h"
#include "sdf/mesh_distance.h"
#include "shared/sdf_blend.h"
#include "shared/shading.h"

#include <catch2/catch_test_macros.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

using namespace meldrt;
namespace fs = std::filesystem;

namespace {

double boxSdf(const glm::dvec3& p, double h) {
    const glm::dvec3 q = glm::abs(p) - h;
    return glm::length(glm::max(q, 0.0)) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}

Scene sceneFromJson(const std::string& name, const std::string& json) {
    const fs::path dir = fs::path(MELDRT_TEST_TMP) / "exact-blend";
    fs::create_directories(dir);
    const fs::path file = dir / (name + ".json");
    std::ofstream(file) << json;
    return loadScene(file);
}

// Ray-sphere distance or NaN.
double raySphere(const gpu::Ray& ray, const glm::dvec3& centre, double r) {
    const glm::dvec3 oc = glm::dvec3(ray.origin) - centre, d(ray.direction);
    const double b = glm::dot(oc, d), disc = b * b - (glm::dot(oc, oc) - r * r);
    return disc < 0.0 ? std::nan("") : -b - std::sqrt(disc);
}

} // namespace

TEST_CASE("exact mesh distance matches a box's closed form, signed by the winding number", "[exact]") {
    const Mesh box = makeBoxMesh(0.3f);
    const MeshDistance dist(box);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-0.6, 0.6);
    for (int i = 0; i < 2000; ++i) {
        const glm::dvec3 p(u(rng), u(rng), u(rng));
        const MeshDistance::Result r = dist(p);
        INFO("p = " << p.x << ", " << p.y << ", " << p.z);
        CHECK(std::abs(r.distance - boxSdf(p, 0.3)) < 1e-6);
        CHECK(std::abs(glm::length(r.normal) - 1.0) < 1e-9);
    }
    // The gradient points away from the nearest face, outside and inside alike.
    CHECK(glm::length(dist(glm::dvec3(0.5, 0.0, 0.0)).normal - glm::dvec3(1, 0, 0)) < 1e-9);
    CHECK(glm::length(dist(glm::dvec3(0.0, 0.25, 0.0)).normal - glm::dvec3(0, 1, 0)) < 1e-9);
}

TEST_CASE("exact blend reference: a primitive sphere has the ray-sphere depth", "[exact]") {
    const Scene scene = sceneFromJson("sphere", R"({"render": {"width": 40, "height": 30},
      "camera": {"position": [0, 0.3, 2.5], "target": [0, 0, 0]},
      "light": {"direction": [0, -1, 0], "shadows": true},
      "objects": {"s": {"type": "hybrid", "primitive": "sphere"}}, "instances": [{"object": "s", "scale": 1.5}]})");
    const FrameDesc desc{40, 30, 0.0f, PipelineKind::SdfOnly};
    ExactBlendStats stats;
    const AovImage image = renderExactBlend(scene, desc, {}, &stats);
    const gpu::FrameConstants fc = makeFrameConstants(scene, desc);
    uint32_t hits = 0;
    for (uint32_t y = 0; y < desc.height; ++y)
        for (uint32_t x = 0; x < desc.width; ++x) {
            const gpu::Ray ray = gpu::primaryRay(fc, glm::uvec2(x, y));
            const double t = raySphere(ray, glm::dvec3(0.0), 0.4 * 1.5);
            const gpu::PixelAov& px = image.at(x, y);
            INFO("pixel " << x << ", " << y);
            if (std::isnan(t)) {
                // Grazing rays may stop within the hit tolerance of the silhouette.
                if (std::isfinite(px.depth)) CHECK(std::abs(glm::length(glm::dvec3(ray.origin) + double(px.depth) * glm::dvec3(ray.direction)) - 0.6) < 1e-3);
                continue;
            }
            ++hits;
            REQUIRE(std::isfinite(px.depth));
            const glm::dvec3 n = glm::normalize(glm::dvec3(ray.origin) + t * glm::dvec3(ray.direction));
            const double c = std::max(std::abs(glm::dot(n, glm::dvec3(ray.direction))), 0.05);
            CHECK(std::abs(double(px.depth) - t) * c < 2e-5);
            CHECK(glm::length(glm::dvec3(px.normal) - n) * c < 1e-3);
            CHECK(px.source == 1.0f);
        }
    CHECK(hits > 100);
    CHECK(stats.pixels == 40u * 30u);
    CHECK(stats.unconverged == 0);
}

TEST_CASE("exact blend reference: two spheres bridge where the blend's closed form says", "[exact]") {
    // Mesh spheres (the builtin UV sphere, exact distances to its facets) 1.0 apart with radius
    // 0.4: gap 0.2, blend radius 0.5. Midway the field is the quadratic smooth minimum of two
    // equal distances a = 0.1 (facets aside): a - k/4 < 0, so the middle ray hits a bridge.
    const Scene scene = sceneFromJson("bridge", R"({"render": {"width": 33, "height": 9},
      "camera": {"position": [0, 0, 3], "target": [0, 0, 0], "fov_y_deg": 30},
      "light": {"direction": [0, -1, 0], "shadows": false},
      "objects": {"s": {"type": "hybrid", "mesh": "builtin:sphere"}},
      "instances": [{"object": "s", "position": [-0.5, 0, 0]}, {"object": "s", "position": [0.5, 0, 0]}],
      "blend": {"operator": "quadratic", "radius": 0.5}})");
    const FrameDesc desc{33, 9, 0.0f, PipelineKind::SdfOnly};
    const AovImage blended = renderExactBlend(scene, desc, {});
    const gpu::PixelAov& middle = blended.at(16, 4);
    REQUIRE(std::isfinite(middle.depth));
    CHECK(gpu::smoothMinQuadratic(0.1f, 0.1f, 0.5f) < 0.0f); // the closed form agrees it bridges
    // A radius too small to bridge the gap leaves the middle empty.
    Scene apart = scene;
    apart.blend.radius = 0.05f;
    CHECK_FALSE(std::isfinite(renderExactBlend(apart, desc, {}).at(16, 4).depth));
    // A mask limits the traced pixels; the rest are misses.
    std::vector<uint8_t> mask(33 * 9, 0);
    mask[4 * 33 + 16] = 1;
    ExactBlendStats stats;
    const AovImage masked = renderExactBlend(scene, desc, mask, &stats);
    CHECK(stats.pixels == 1);
    CHECK(masked.at(16, 4).depth == middle.depth);
    CHECK_FALSE(std::isfinite(masked.at(0, 4).depth));
}

TEST_CASE("exact blend reference agrees with the SDF-only render where both are exact", "[exact]") {
    // Primitives have closed-form fields in the renderers too, so the C++ SDF-only reference and
    // the exact-distance reference must show the same bridge: this checks the blending, the
    // shading and the tracing of the exact reference against the renderers' own.
    const Scene scene = loadScene(fs::path(MELDRT_SOURCE_DIR) / "tests/image/scenes/bridge_quadratic.json");
    const FrameDesc desc{scene.render.width, scene.render.height, 0.0f, PipelineKind::SdfOnly};
    const AovImage sdf = renderReference(scene, desc);
    const AovImage exact = renderExactBlend(scene, desc, {});
    size_t hitMismatch = 0, otherSurface = 0, same = 0;
    double sumDz = 0.0;
    for (size_t i = 0; i < sdf.pixels.size(); ++i) {
        const float a = sdf.pixels[i].depth, b = exact.pixels[i].depth;
        if (std::isfinite(a) != std::isfinite(b)) ++hitMismatch;
        if (!std::isfinite(a) || !std::isfinite(b)) continue;
        if (std::abs(a - b) > 2.0f / 64.0f) {
            ++otherSurface;
            continue;
        }
        ++same;
        sumDz += std::abs(double(a) - double(b));
    }
    INFO(hitMismatch << " hit mismatches, " << otherSurface << " on another surface, " << same << " same, mean |dz| "
                     << sumDz / double(same));
    // Measured: 3 and 1 of 14400 (grazing silhouette pixels), mean |dz| 6.5e-5.
    CHECK(hitMismatch + otherSurface <= sdf.pixels.size() / 1000);
    CHECK(same > sdf.pixels.size() / 2);
    CHECK(sumDz / double(same) < 5e-4);
}
