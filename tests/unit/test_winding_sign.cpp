// The winding-number sign of mesh SDF grids: on open meshes (Suzanne and models from
// assimp-testmodels, converted by tests/open_meshes/convert.sh) it agrees with the exact winding
// number away from the surface, where OpenVDB's flood fill does not; on closed meshes the grid
// is OpenVDB's, bit for bit.
#include "../common/mesh_test_util.h"
#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"
#include "sdf/mesh_sdf.h"
#include "sdf/sdf_cache.h"
#include "sdf/winding_number.h"
#include "sdf/winding_sign.h"

#include <catch2/catch_test_macros.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <map>
#include <random>
#include <tuple>

using namespace meldrt;
namespace fs = std::filesystem;

namespace {

// Sanitizer / unoptimised builds (an order of magnitude slower) check smaller grids and fewer
// points; the optimised build checks the 64^3 coarse grids at 125k points in all.
#if defined(__SANITIZE_ADDRESS__) || !defined(__OPTIMIZE__)
constexpr size_t kPointsPerMesh = 1000;
constexpr uint32_t kGridResolution = 24;
constexpr std::initializer_list<uint32_t> kClosedResolutions = {24};
constexpr uint32_t kClassifyResolution = 40;
#else
constexpr size_t kPointsPerMesh = 25000; // 5 meshes: 125k points
constexpr uint32_t kGridResolution = 64;
constexpr std::initializer_list<uint32_t> kClosedResolutions = {24, 64};
constexpr uint32_t kClassifyResolution = 96;
#endif

Mesh loadNormalised(const fs::path& file) {
    Mesh m = loadGltfMesh(file);
    normaliseToModelCube(m, file.string());
    return m;
}

std::vector<fs::path> openMeshFiles() {
    const fs::path dir = MELDRT_OPEN_MESH_DIR;
    return {fs::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb", dir / "teapots.glb", dir / "spider.glb",
            dir / "jeep1.glb", dir / "wuson.glb"};
}


struct SignCheck {
    size_t tested = 0, inside = 0, windingMismatches = 0, floodMismatches = 0;
};

// Random voxels of the mesh's bounds (plus a margin) farther than a voxel from the surface, the
// grids' sign against the exact winding number there.
SignCheck checkSigns(const Mesh& mesh, const DenseGrid& winding, const DenseGrid& flood, size_t count) {
    const uint32_t n = winding.resolution;
    const Aabb b = mesh.bounds();
    auto index = [n](float v) { return uint32_t(std::clamp((v + 0.5f) * float(n), 0.0f, float(n - 1))); };
    const glm::uvec3 lo(index(b.lo.x - 0.05f), index(b.lo.y - 0.05f), index(b.lo.z - 0.05f));
    const glm::uvec3 hi(index(b.hi.x + 0.05f), index(b.hi.y + 0.05f), index(b.hi.z + 0.05f));
    std::mt19937 rng(2024);
    std::vector<glm::uvec3> voxels;
    for (size_t tries = 0; voxels.size() < count && tries < 100 * count; ++tries) {
        const glm::uvec3 v(std::uniform_int_distribution<uint32_t>(lo.x, hi.x)(rng),
                           std::uniform_int_distribution<uint32_t>(lo.y, hi.y)(rng),
                           std::uniform_int_distribution<uint32_t>(lo.z, hi.z)(rng));
        // |value| is OpenVDB's unsigned distance (or the band beyond it) under either sign.
        if (std::abs(winding.at(v.x, v.y, v.z)) > winding.voxelSize()) voxels.push_back(v);
    }
    std::vector<uint8_t> exactInside(voxels.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, voxels.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t i = r.begin(); i != r.end(); ++i) {
            const glm::uvec3& v = voxels[i];
            exactInside[i] = exactWindingNumber(mesh, glm::dvec3(winding.centre(v.x, v.y, v.z))) > 0.5 ? 1 : 0;
        }
    });
    SignCheck c;
    for (size_t i = 0; i < voxels.size(); ++i) {
        const glm::uvec3& v = voxels[i];
        ++c.tested;
        c.inside += exactInside[i];
        c.windingMismatches += (winding.at(v.x, v.y, v.z) < 0.0f) != bool(exactInside[i]) ? 1 : 0;
        c.floodMismatches += (flood.at(v.x, v.y, v.z) < 0.0f) != bool(exactInside[i]) ? 1 : 0;
    }
    return c;
}

} // namespace

TEST_CASE("open meshes: the grid's sign is the exact winding number's", "[sdf-sign]") {
    size_t total = 0;
    for (const fs::path& file : openMeshFiles()) {
        INFO(file.string());
        REQUIRE(fs::exists(file));
        const Mesh mesh = loadNormalised(file);
        const size_t open = meldrt::test::openEdgeCount(mesh);
        const uint32_t n = kGridResolution;
        const float band = 0.1f + 3.0f / float(n); // the renderers' band (sdfGridBand)
        const auto t0 = std::chrono::steady_clock::now();
        const DenseGrid winding = buildMeshSdf(mesh, n, band, SdfSign::Winding);
        const auto t1 = std::chrono::steady_clock::now();
        const DenseGrid flood = buildMeshSdf(mesh, n, band, SdfSign::Flood);
        const SignCheck c = checkSigns(mesh, winding, flood, kPointsPerMesh);
        std::printf("[sdf-sign] %s: %zu triangles, %zu boundary edges; n=%u winding build %.0f ms; %zu points "
                    "(%zu inside): winding sign wrong at %zu, flood fill wrong at %zu\n",
                    file.filename().c_str(), mesh.triangles.size(), open, n,
                    std::chrono::duration<double, std::milli>(t1 - t0).count(), c.tested, c.inside,
                    c.windingMismatches, c.floodMismatches);
        CHECK(open > 0);
        CHECK(c.tested == kPointsPerMesh);
        CHECK(c.inside * 400 >= c.tested); // thin models (the spider) have few inside voxels
        CHECK(c.windingMismatches == 0);
        total += c.tested;
    }
    CHECK(total >= 5 * kPointsPerMesh);
}

TEST_CASE("teapots at 256^3: the flood fill turns them inside out, the winding sign does not", "[sdf-sign]") {
    // The teapots' openings are narrower than a 64^3 voxel, so only the fine grid (the SDF-only
    // baseline's) lets the flood fill leak in.
#if defined(__SANITIZE_ADDRESS__) || !defined(__OPTIMIZE__)
    SKIP("two 256^3 builds take minutes unoptimised; run in the optimised build");
#endif
    const Mesh teapots = loadNormalised(fs::path(MELDRT_OPEN_MESH_DIR) / "teapots.glb");
    const float band = 0.1f + 3.0f / 256.0f;
    const DenseGrid winding = buildMeshSdf(teapots, 256, band, SdfSign::Winding);
    const DenseGrid flood = buildMeshSdf(teapots, 256, band, SdfSign::Flood);
    const SignCheck c = checkSigns(teapots, winding, flood, kPointsPerMesh);
    std::printf("[sdf-sign] teapots n=256: %zu points (%zu inside): winding sign wrong at %zu, flood fill at %zu\n",
                c.tested, c.inside, c.windingMismatches, c.floodMismatches);
    CHECK(c.windingMismatches == 0);
    CHECK(c.floodMismatches > c.inside / 2);
}

TEST_CASE("a box open at the top: the flood fill leaks in, the winding number does not", "[sdf-sign]") {
    // Guards the test above: a mesh whose hole is many voxels wide, where OpenVDB's flood fill
    // reaches the inside, must be told apart.
    Mesh box = makeBoxMesh(0.3f);
    std::erase_if(box.triangles, [&](const glm::uvec3& t) {
        const glm::vec3 n = glm::cross(box.positions[t.y] - box.positions[t.x], box.positions[t.z] - box.positions[t.x]);
        return n.y > 0.0f && std::abs(n.y) > std::abs(n.x) && std::abs(n.y) > std::abs(n.z);
    });
    REQUIRE(box.triangles.size() == 10);
    const uint32_t n = 48;
    const float band = 0.1f + 3.0f / float(n);
    const DenseGrid winding = buildMeshSdf(box, n, band, SdfSign::Winding);
    const DenseGrid flood = buildMeshSdf(box, n, band, SdfSign::Flood);
    const SignCheck c = checkSigns(box, winding, flood, 4000);
    std::printf("[sdf-sign] open-top box n=%u: %zu points (%zu inside): winding wrong at %zu, flood fill at %zu\n", n,
                c.tested, c.inside, c.windingMismatches, c.floodMismatches);
    CHECK(c.inside > 400);
    CHECK(c.windingMismatches == 0);
    CHECK(c.floodMismatches > c.inside / 2);
}

// Closed meshes: OpenVDB's flood fill is right almost everywhere, so the grids agree but for
// the few voxels within about a voxel of the surface where OpenVDB's sign is wrong (thin parts,
// facets grazing a voxel centre); there the winding sign is the exact winding number's.
TEST_CASE("closed meshes: the winding sign changes only voxels OpenVDB got wrong", "[sdf-sign]") {
    const Mesh duck = loadNormalised(fs::path(MELDRT_OPEN_MESH_DIR) / "duck.glb");
    REQUIRE(meldrt::test::openEdgeCount(duck) == 0);
    const Mesh box = makeBoxMesh(0.3f), sphere = makeSphereMesh(0.37f);
    for (const Mesh* mesh : {&box, &sphere, &duck})
        for (uint32_t n : kClosedResolutions) {
            const float band = 0.1f + 3.0f / float(n);
            const DenseGrid a = buildMeshSdf(*mesh, n, band, SdfSign::Winding);
            const DenseGrid b = buildMeshSdf(*mesh, n, band, SdfSign::Flood);
            REQUIRE(a.values.size() == b.values.size());
            size_t differ = 0, wrong = 0;
            float farthest = 0.0f;
            for (uint32_t z = 0; z < n; ++z)
                for (uint32_t y = 0; y < n; ++y)
                    for (uint32_t x = 0; x < n; ++x) {
                        const float va = a.at(x, y, z), vb = b.at(x, y, z);
                        if (std::memcmp(&va, &vb, sizeof(float)) == 0) continue;
                        ++differ;
                        farthest = std::max(farthest, std::abs(va) * float(n));
                        const bool inside = exactWindingNumber(*mesh, glm::dvec3(a.centre(x, y, z))) > 0.5;
                        wrong += (va < 0.0f) != inside || va != -vb ? 1 : 0;
                    }
            std::printf("[sdf-sign] closed mesh, %zu triangles, n=%u: %zu of %zu voxels differ from the flood fill "
                        "(farthest %.3f voxel from the surface)\n",
                        mesh->triangles.size(), n, differ, a.values.size(), farthest);
            INFO("n = " << n << ", " << mesh->triangles.size() << " triangles");
            CHECK(wrong == 0);
            CHECK(farthest < 1.5f);
            CHECK(differ * 100 < a.values.size());
            if (mesh == &box) CHECK(differ == 0); // axis-aligned faces: no voxel centre is in doubt
        }
}

TEST_CASE("the SDF cache keeps the sign methods apart", "[sdf-sign]") {
    const Mesh box = makeBoxMesh(0.3f);
    CHECK(meshSdfCacheKey(box, 32, 0.1f, SdfSign::Winding) != meshSdfCacheKey(box, 32, 0.1f, SdfSign::Flood));
    CHECK(meshSdfCacheKey(box, 32, 0.1f) == meshSdfCacheKey(box, 32, 0.1f, SdfSign::Winding));
    // An open mesh, whose grids differ by sign method: each read back is its own.
    const Mesh teapots = loadNormalised(fs::path(MELDRT_OPEN_MESH_DIR) / "teapots.glb");
    const fs::path dir = fs::path(MELDRT_TEST_TMP) / "sdf-sign-cache";
    fs::remove_all(dir);
    SdfCacheReport r;
    const DenseGrid w = loadOrBuildMeshSdf(teapots, 24, 0.15f, dir, &r, SdfSign::Winding);
    CHECK(r.outcome == SdfCacheOutcome::Built);
    const DenseGrid f = loadOrBuildMeshSdf(teapots, 24, 0.15f, dir, &r, SdfSign::Flood);
    CHECK(r.outcome == SdfCacheOutcome::Built);
    CHECK(loadOrBuildMeshSdf(teapots, 24, 0.15f, dir, &r, SdfSign::Winding).values == w.values);
    CHECK(r.outcome == SdfCacheOutcome::Hit);
    CHECK(loadOrBuildMeshSdf(teapots, 24, 0.15f, dir, &r, SdfSign::Flood).values == f.values);
    CHECK(r.outcome == SdfCacheOutcome::Hit);
    fs::remove_all(dir);
}

TEST_CASE("winding classification evaluates a fraction of the voxels", "[sdf-sign]") {
    // The adaptive cubes are what makes the sign affordable at 256^3; a regression to per-voxel
    // evaluation would still be correct but many times slower.
    const Mesh suzanne = loadNormalised(fs::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb");
    const uint32_t n = kClassifyResolution;
    const float band = 0.1f + 3.0f / float(n);
    const DenseGrid flood = buildMeshSdf(suzanne, n, band, SdfSign::Flood);
    WindingSignStats stats;
    const std::vector<uint8_t> inside = windingInside(suzanne, flood, band, &stats);
    REQUIRE(inside.size() == flood.values.size());
    std::printf("[sdf-sign] suzanne n=%u: %llu winding evaluations for %zu voxels\n", n,
                static_cast<unsigned long long>(stats.evaluations), inside.size());
    CHECK(stats.evaluations > 0);
    CHECK(stats.evaluations < inside.size() / 3);
}
