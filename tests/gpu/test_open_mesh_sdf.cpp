// SDF-only renders of open (non-watertight) meshes: with the winding-number sign the 256^3
// field's surface is where the triangles are, on both backends; with OpenVDB's flood fill
// (sdf.sign "flood") the teapots, whose openings let the fill leak in, are not.
#include "gpu_test_util.h"

#include "render/renderer.h"

#include <catch2/generators/catch_generators.hpp>

#include <cmath>
#include <fstream>

using namespace meldrt;
using namespace meldrt::test;
namespace fs = std::filesystem;

namespace {

constexpr uint32_t kSize = 128;

// One hybrid object of the model at the origin, filling most of a small frame.
Scene openMeshScene(const std::string& name, const char* sign) {
    const fs::path model = name == "suzanne" ? sourceDir() / "scenes/assets/suzanne.glb"
                                             : fs::path(MELDRT_OPEN_MESH_DIR) / (name + ".glb");
    const fs::path file = outputDir() / ("open-mesh-" + name + "-" + sign + ".json");
    std::ofstream(file) << R"({"render": {"width": )" << kSize << R"(, "height": )" << kSize << R"(},
  "camera": {"position": [0.66, 0.22, 0.86], "target": [0, 0, 0], "fov_y_deg": 40},
  "light": {"direction": [-0.4, -1.0, -0.3], "ambient": 0.2, "shadows": false},
  "models": {"m": ")" << model.string() << R"("},
  "objects": {"o": {"type": "hybrid", "mesh": "m", "sdf": {"sign": ")" << sign << R"("}}},
  "instances": [{"object": "o"}]})";
    return loadScene(file);
}

AovImage render(BackendKind backend, const Scene& scene, PipelineKind pipeline) {
    Context ctx({backend, true});
    Renderer renderer(ctx, scene);
    AovImage image = renderer.render({kSize, kSize, 0.0f, pipeline});
    CHECK(ctx.validationMessageCount() == 0);
    return image;
}

bool hit(const gpu::PixelAov& p) { return std::isfinite(p.depth); }

struct ZMatch {
    uint32_t interior = 0; // pixels where the triangles hit, and at all 8 neighbours
    uint32_t within = 0;   // of those, SDF-only hits within the tolerance of the triangle Z
    double fraction() const { return interior ? double(within) / interior : 0.0; }
};

// failures (if given): the triangle image with the interior pixels that miss the tolerance in red.
ZMatch matchZ(const AovImage& sdf, const AovImage& tri, float tolerance, AovImage* failures = nullptr) {
    ZMatch m;
    if (failures) *failures = tri;
    for (uint32_t y = 1; y + 1 < tri.height; ++y)
        for (uint32_t x = 1; x + 1 < tri.width; ++x) {
            bool interior = true;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) interior = interior && hit(tri.at(x + dx, y + dy));
            if (!interior) continue;
            ++m.interior;
            const gpu::PixelAov& s = sdf.at(x, y);
            if (hit(s) && std::abs(s.depth - tri.at(x, y).depth) <= tolerance) ++m.within;
            else if (failures) failures->at(x, y).color = glm::vec4(1, 0, 0, 1);
        }
    return m;
}

} // namespace

// 2 fine voxels: the model cube is 1 unit wide at scale 1, and the fine grid has 256 voxels.
TEST_CASE("sdf-only Z of open meshes matches the triangles within 2 fine voxels", "[gpu][sdf][sdf-sign]") {
    const std::string name = GENERATE("suzanne", "teapots", "spider", "jeep1", "wuson");
    const Scene scene = openMeshScene(name, "winding");
    const float tolerance = 2.0f / 256.0f;
    std::vector<AovImage> sdfImages;
    for (BackendKind backend : testBackends()) {
        const AovImage tri = render(backend, scene, PipelineKind::Triangle);
        const AovImage sdf = render(backend, scene, PipelineKind::SdfOnly);
        AovImage failures;
        const ZMatch m = matchZ(sdf, tri, tolerance, &failures);
        const std::string label = "open-mesh-" + name + "-" + toString(backend);
        writePng(outputDir() / (label + "-sdf.png"), sdf);
        writePng(outputDir() / (label + "-z-failures.png"), failures);
        WARN(name << " " << toString(backend) << ": " << m.within << " of " << m.interior
                  << " interior pixels within 2 fine voxels (" << 100.0 * m.fraction() << " %)");
        CHECK(m.interior > kSize * kSize / 20);
        CHECK(m.fraction() >= 0.99);
        sdfImages.push_back(sdf);
    }
    if (sdfImages.size() == 2) {
        CompareTolerance tol;
        tol.maxFailingFraction = 2e-3;
        requireSimilar(sdfImages[0], sdfImages[1], "open-mesh-" + name + "-sdf-rt-vs-compute", tol);
    }
}

TEST_CASE("sdf-only teapots with the flood-fill sign fail the same Z check", "[gpu][sdf][sdf-sign]") {
    // Shows that the check above can tell a wrong sign: the flood fill leaks into the teapots.
    const Scene scene = openMeshScene("teapots", "flood");
    for (BackendKind backend : testBackends()) {
        const AovImage tri = render(backend, scene, PipelineKind::Triangle);
        const AovImage sdf = render(backend, scene, PipelineKind::SdfOnly);
        const ZMatch m = matchZ(sdf, tri, 2.0f / 256.0f);
        writePng(outputDir() / (std::string("open-mesh-teapots-flood-") + toString(backend) + "-sdf.png"), sdf);
        WARN("teapots, flood fill, " << toString(backend) << ": " << 100.0 * m.fraction() << " % of "
                                     << m.interior << " interior pixels within 2 fine voxels");
        CHECK(m.fraction() < 0.9);
    }
}
