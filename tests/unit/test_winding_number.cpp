// Generalized winding number: solid angles with known closed forms, closed meshes (1 inside, 0
// outside), open shells with exact values, and the hierarchical evaluation against the exact sum.
#include "core/error.h"
#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"
#include "sdf/winding_number.h"

#include <catch2/catch_approx.hpp>
#include <catch2/catch_test_macros.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <random>

using namespace meldrt;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = std::numbers::pi;

Mesh loadNormalised(const fs::path& file) {
    Mesh m = loadGltfMesh(file);
    normaliseToModelCube(m, file.string());
    return m;
}

// A closed box without its top face (the two triangles whose normal points up).
Mesh boxWithoutTop(float half) {
    Mesh box = makeBoxMesh(half);
    Mesh open;
    open.positions = box.positions;
    open.normals = box.normals;
    for (const glm::uvec3& t : box.triangles) {
        const glm::vec3 n = glm::cross(box.positions[t.y] - box.positions[t.x], box.positions[t.z] - box.positions[t.x]);
        if (!(n.y > 0.0f && std::abs(n.y) > std::abs(n.x) && std::abs(n.y) > std::abs(n.z))) open.triangles.push_back(t);
    }
    return open;
}

} // namespace

TEST_CASE("triangle solid angles match closed forms", "[winding]") {
    // One octant face of the unit sphere's circumscribed triangle: 4 pi / 8, sign by orientation.
    const glm::dvec3 x(1, 0, 0), y(0, 1, 0), z(0, 0, 1), o(0.0);
    CHECK(triangleSolidAngle(x, y, z, o) == Catch::Approx(kPi / 2).epsilon(1e-12));
    CHECK(triangleSolidAngle(x, z, y, o) == Catch::Approx(-kPi / 2).epsilon(1e-12));
    // A square of side a seen from height h above its centre: 4 asin(a^2 / (a^2 + 4 h^2)).
    for (double h : {0.01, 0.3, 1.0, 7.0}) {
        const double a = 1.0;
        const glm::dvec3 p(0.5, 0.5, -h);
        const glm::dvec3 c00(0, 0, 0), c10(1, 0, 0), c11(1, 1, 0), c01(0, 1, 0);
        const double sum = triangleSolidAngle(c00, c10, c11, p) + triangleSolidAngle(c00, c11, c01, p);
        INFO("h = " << h);
        CHECK(sum == Catch::Approx(4.0 * std::asin(a * a / (a * a + 4 * h * h))).epsilon(1e-10));
    }
    // In the plane, and degenerate triangles, subtend nothing.
    CHECK(triangleSolidAngle(x, y, z, glm::dvec3(1, 1, -1)) == Catch::Approx(0.0).margin(1e-12));
    CHECK(triangleSolidAngle(x, x, z, glm::dvec3(0.3, -2, 0.1)) == Catch::Approx(0.0).margin(1e-12));
}

TEST_CASE("closed meshes wind once inside and not at all outside", "[winding]") {
    for (const Mesh& mesh : {makeBoxMesh(0.3f), makeSphereMesh(0.35f)}) {
        const WindingNumber fast(mesh);
        std::mt19937 rng(7);
        std::uniform_real_distribution<double> u(-0.6, 0.6);
        int inside = 0, outside = 0;
        for (int i = 0; i < 2000; ++i) {
            const glm::dvec3 p(u(rng), u(rng), u(rng));
            const double r = glm::length(p);
            // Keep clear of both surfaces (box half 0.3, sphere 0.35 with facets).
            const bool in = glm::all(glm::lessThan(glm::abs(p), glm::dvec3(0.28))) && r < 0.33;
            const bool out = r > 0.55;
            if (!in && !out) continue;
            const double expected = in ? 1.0 : 0.0;
            CHECK(exactWindingNumber(mesh, p) == Catch::Approx(expected).margin(1e-9));
            CHECK(fast(p) == Catch::Approx(expected).margin(5e-3));
            (in ? inside : outside)++;
        }
        CHECK(inside > 50);
        CHECK(outside > 50);
    }
}

TEST_CASE("open shells have the winding numbers of their solid angles", "[winding]") {
    // A box without its top: at the centre each face subtends 4 pi / 6, so w = 5 / 6.
    const Mesh open = boxWithoutTop(0.3f);
    REQUIRE(open.triangles.size() == 10);
    CHECK(exactWindingNumber(open, glm::dvec3(0.0)) == Catch::Approx(5.0 / 6.0).epsilon(1e-12));
    CHECK(WindingNumber(open)(glm::dvec3(0.0)) == Catch::Approx(5.0 / 6.0).epsilon(1e-12));
    // Far above, the walls cancel but for the missing face: w = its solid angle / 4 pi.
    const double h = 50.0 - 0.3, a = 0.6;
    CHECK(exactWindingNumber(open, glm::dvec3(0, 50, 0)) ==
          Catch::Approx(std::asin(a * a / (a * a + 4 * h * h)) / kPi).epsilon(1e-6));
    // Just inside the hole's plane, at its centre: the missing face subtends 2 pi, w = 1/2.
    CHECK(exactWindingNumber(open, glm::dvec3(0, 0.3 - 1e-9, 0)) == Catch::Approx(0.5).margin(1e-6));
    // A single triangle: antisymmetric across its plane, close to 1/2 just behind it.
    Mesh one;
    one.positions = {glm::vec3(0, 0, 0), glm::vec3(0.4f, 0, 0), glm::vec3(0, 0.4f, 0)};
    one.normals.assign(3, glm::vec3(0, 0, 1));
    one.triangles = {glm::uvec3(0, 1, 2)};
    const glm::dvec3 front(0.1, 0.1, 0.05), back(0.1, 0.1, -0.05);
    CHECK(exactWindingNumber(one, back) == Catch::Approx(-exactWindingNumber(one, front)).epsilon(1e-12));
    CHECK(exactWindingNumber(one, back) > 0.3); // close behind a triangle: nearly half the sphere
    CHECK(WindingNumber(one)(back) == Catch::Approx(exactWindingNumber(one, back)).epsilon(1e-12));
}

TEST_CASE("hierarchical winding numbers agree with the exact sum", "[winding]") {
    const fs::path dir = MELDRT_OPEN_MESH_DIR;
    const std::vector<fs::path> files = {fs::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb",
                                         dir / "teapots.glb", dir / "spider.glb"};
    for (const fs::path& file : files) {
        const Mesh mesh = loadNormalised(file);
        std::mt19937 rng(3);
        std::uniform_real_distribution<double> u(-0.5, 0.5);
        std::vector<glm::dvec3> points(300);
        for (glm::dvec3& p : points) p = glm::dvec3(u(rng), u(rng), u(rng));
        std::vector<double> exact;
        for (const glm::dvec3& p : points) exact.push_back(exactWindingNumber(mesh, p));
        // The second-order expansion's error falls as (radius / distance)^3 per node. Measured max
        // errors on teapots, the worst of the three: 3.2e-3, 2.3e-4, 3.9e-6; bounds with headroom.
        const std::vector<std::pair<double, double>> betaMaxError = {{2.0, 8e-3}, {4.0, 6e-4}, {8.0, 1.5e-5}};
        for (const auto& [beta, bound] : betaMaxError) {
            const WindingNumber fast(mesh, beta);
            double maxError = 0.0, sumError = 0.0;
            for (size_t i = 0; i < points.size(); ++i) {
                const double e = std::abs(fast(points[i]) - exact[i]);
                maxError = std::max(maxError, e);
                sumError += e;
            }
            std::printf("[winding] %s: %zu triangles, beta %.0f: |fast - exact| max %.2e, mean %.2e over %zu points\n",
                        file.filename().c_str(), mesh.triangles.size(), beta, maxError, sumError / double(points.size()),
                        points.size());
            INFO(file.filename().string() << " beta " << beta);
            CHECK(maxError < bound);
            CHECK(sumError / double(points.size()) < bound / 8.0);
        }
    }
}

TEST_CASE("winding number rejects a non-converging beta and bad meshes", "[winding]") {
    const Mesh box = makeBoxMesh(0.3f);
    CHECK_THROWS_AS(WindingNumber(box, 1.0), Error);
    CHECK_THROWS_AS(WindingNumber(box, std::nan("")), Error);
    Mesh bad = box;
    bad.triangles[0].x = 1000;
    CHECK_THROWS_AS(WindingNumber(bad), Error);
}
