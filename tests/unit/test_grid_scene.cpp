// The benchmark's grid scene: the requested number of monkeys in a square-ish grid, neighbours
// close enough to blend (and, animated, swinging into and out of reach), and a camera that sees
// every instance at every time.
#include "core/error.h"
#include "scene/grid_scene.h"
#include "sdf/cpu_sdf_data.h"

#include <catch2/catch_test_macros.hpp>

#include <cmath>
#include <filesystem>

using namespace meldrt;

namespace {

GridSceneOptions options(uint32_t count, bool animated) {
    GridSceneOptions o;
    o.model = std::filesystem::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb";
    o.count = count;
    o.animated = animated;
    o.width = 256;
    o.height = 144;
    return o;
}

// World bounds of instance i's mesh at time t.
Aabb meshBoundsAt(const Scene& s, size_t i, float t) {
    Aabb mb = s.meshes[s.objects[s.instances[i].objectIndex].meshIndex].bounds();
    glm::mat4 m = s.worldFromObject(i, t);
    Aabb out;
    for (int k = 0; k < 8; ++k) {
        glm::vec3 c{(k & 1) ? mb.hi.x : mb.lo.x, (k & 2) ? mb.hi.y : mb.lo.y, (k & 4) ? mb.hi.z : mb.lo.z};
        out.expand(glm::vec3(m * glm::vec4(c, 1.0f)));
    }
    return out;
}

// Gap between two boxes along one axis (negative when they overlap on it).
float gapAlong(const Aabb& a, const Aabb& b, int axis) { return std::max(a.lo[axis] - b.hi[axis], b.lo[axis] - a.hi[axis]); }

bool overlaps(const Aabb& a, const Aabb& b) {
    return a.lo.x <= b.hi.x && b.lo.x <= a.hi.x && a.lo.y <= b.hi.y && b.lo.y <= a.hi.y && a.lo.z <= b.hi.z && b.lo.z <= a.hi.z;
}

// Normalised device coordinates of p for the scene's pinhole camera (z > 0: in front).
glm::vec3 project(const Scene& s, const glm::vec3& p) {
    const Camera& c = s.camera;
    glm::vec3 f = glm::normalize(c.target - c.position);
    glm::vec3 r = glm::normalize(glm::cross(f, c.up));
    glm::vec3 u = glm::cross(r, f);
    glm::vec3 v = p - c.position;
    float z = glm::dot(v, f);
    float ty = std::tan(glm::radians(c.fovYDeg) * 0.5f);
    float tx = ty * float(s.render.width) / float(s.render.height);
    return {glm::dot(v, r) / (z * tx), glm::dot(v, u) / (z * ty), z};
}

} // namespace

TEST_CASE("bench grid: shape is the divisor pair closest to square", "[grid]") {
    auto shape = [](uint32_t n) { GridShape g = gridShape(n); return std::make_pair(g.rows, g.cols); };
    CHECK(shape(1) == std::make_pair(1u, 1u));
    CHECK(shape(2) == std::make_pair(1u, 2u));
    CHECK(shape(4) == std::make_pair(2u, 2u));
    CHECK(shape(8) == std::make_pair(2u, 4u));
    CHECK(shape(16) == std::make_pair(4u, 4u));
    CHECK(shape(32) == std::make_pair(4u, 8u));
    CHECK(shape(64) == std::make_pair(8u, 8u));
    CHECK(shape(7) == std::make_pair(1u, 7u));
}

TEST_CASE("bench grid: scene has the requested monkeys and a triangle floor", "[grid]") {
    for (uint32_t n : {2u, 4u, 8u, 16u, 32u, 64u}) {
        Scene s = makeGridScene(options(n, true));
        REQUIRE(s.instances.size() == n + 1);
        uint32_t hybrids = 0;
        for (const Instance& i : s.instances) hybrids += s.objects[i.objectIndex].type == ObjectType::Hybrid;
        CHECK(hybrids == n);
        const Instance& floor = s.instances.back();
        CHECK(s.objects[floor.objectIndex].type == ObjectType::Triangle);
        CHECK(s.meshNames[s.objects[floor.objectIndex].meshIndex] == "builtin:plane");
        CHECK(s.objects[0].sdf.resolution == 64);
        CHECK(s.blend.radius == 0.18f);
        // The floor lies below every monkey, so it never cuts through one.
        for (size_t i = 0; i < n; ++i) CHECK(meshBoundsAt(s, i, 0.0f).lo.y > floor.position.y);
    }
}

TEST_CASE("bench grid: neighbours at rest are within blend reach and their padded bounds overlap", "[grid]") {
    Scene s = makeGridScene(options(16, false));
    GridShape g = gridShape(16);
    float r = s.blend.radius;
    for (uint32_t row = 0; row < g.rows; ++row)
        for (uint32_t col = 0; col < g.cols; ++col) {
            size_t i = row * g.cols + col;
            for (auto [j, axis] : {std::pair<size_t, int>{i + 1, 0}, {i + g.cols, 2}}) {
                if ((axis == 0 && col + 1 >= g.cols) || (axis == 2 && row + 1 >= g.rows)) continue;
                Aabb a = meshBoundsAt(s, i, 0.0f), b = meshBoundsAt(s, j, 0.0f);
                float gap = gapAlong(a, b, axis);
                CHECK(gap > 0.0f);  // separate surfaces at rest
                CHECK(gap < r);     // but within the blend radius
                CHECK(overlaps(paddedFieldBounds(s.worldFromObject(i, 0.0f), r),
                               paddedFieldBounds(s.worldFromObject(j, 0.0f), r)));
            }
        }
}

TEST_CASE("bench grid: animated neighbours swing into and out of blend reach", "[grid]") {
    Scene s = makeGridScene(options(8, true));
    float r = s.blend.radius;
    float period = s.instances[0].animation.periodS;
    float minGap = 1e9f, maxGap = -1e9f;
    for (int k = 0; k < 64; ++k) {
        float t = period * float(k) / 64.0f;
        float gap = gapAlong(meshBoundsAt(s, 0, t), meshBoundsAt(s, 1, t), 0); // columns 0 and 1
        minGap = std::min(minGap, gap);
        maxGap = std::max(maxGap, gap);
    }
    CHECK(minGap < r);
    CHECK(maxGap > r);
    CHECK(s.instances.back().animation.type == Animation::Type::None); // the floor stays put
}

TEST_CASE("bench grid: the camera frames every instance at every time, from above", "[grid]") {
    for (uint32_t n : {2u, 16u, 64u})
        for (bool animated : {false, true}) {
            Scene s = makeGridScene(options(n, animated));
            CHECK(s.camera.position.y > s.camera.target.y);
            for (size_t i = 0; i < n; ++i)
                for (float t : {0.0f, 0.5f, 1.0f, 1.5f}) {
                    Aabb b = meshBoundsAt(s, i, t);
                    for (int k = 0; k < 8; ++k) {
                        glm::vec3 c{(k & 1) ? b.hi.x : b.lo.x, (k & 2) ? b.hi.y : b.lo.y, (k & 4) ? b.hi.z : b.lo.z};
                        glm::vec3 p = project(s, c);
                        INFO("count " << n << " instance " << i << " t " << t << " ndc " << p.x << ", " << p.y);
                        CHECK(p.z > 0.0f);
                        CHECK(std::abs(p.x) <= 1.0f);
                        CHECK(std::abs(p.y) <= 1.0f);
                    }
                }
        }
}

TEST_CASE("bench grid: a missing model is an input error", "[grid]") {
    GridSceneOptions o = options(4, false);
    o.model = std::filesystem::path(MELDRT_TEST_TMP) / "no-such-model.glb";
    CHECK_THROWS_AS(makeGridScene(o), InputError);
    o = options(0, false);
    CHECK_THROWS_AS(makeGridScene(o), Error);
}
