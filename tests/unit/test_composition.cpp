// The triangle/SDF composition policy (shared/composition.h) on the CPU: every branch of
// composeHit, bit-exact endpoints (so isolated instances match the triangle-only pass with ==),
// the smooth transition between the thresholds, degenerate thresholds, the defaults, and that
// the header also compiles as GLSL.
#include "shared/composition.h"

#include <catch2/catch_test_macros.hpp>

#include "../common/glsl_check.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>

using namespace meldrt;
using gpu::Candidate;
using gpu::Composite;
using gpu::composeHit;

namespace {

using Rng = std::mt19937;

// Thresholds for a coarse grid of 64: 0.6 and 2 voxels (upper = 2^-5 exactly).
const float kLower = gpu::defaultCompositionLower(64);
const float kUpper = gpu::defaultCompositionUpper(64);

float uniform(Rng& rng, float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }

glm::vec3 randomUnit(Rng& rng) {
    for (;;) {
        glm::vec3 v(uniform(rng, -1.0f, 1.0f), uniform(rng, -1.0f, 1.0f), uniform(rng, -1.0f, 1.0f));
        float l = glm::length(v);
        if (l > 0.05f && l <= 1.0f) return v / l;
    }
}

Candidate candidate(float t, glm::vec3 normal, glm::vec3 color) { return Candidate{true, t, normal, color}; }
Candidate none() { return Candidate{false, 0.0f, glm::vec3(0.0f), glm::vec3(0.0f)}; }

Candidate triAt(float t) { return candidate(t, glm::vec3(0.0f, 1.0f, 0.0f), glm::vec3(0.9f, 0.5f, 0.3f)); }
Candidate sdfAt(float t) { return candidate(t, glm::normalize(glm::vec3(1.0f, 1.0f, 0.0f)), glm::vec3(0.2f, 0.6f, 0.9f)); }

bool sameBits(float a, float b) { return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b); }
bool sameBits(glm::vec3 a, glm::vec3 b) { return sameBits(a.x, b.x) && sameBits(a.y, b.y) && sameBits(a.z, b.z); }

// The composite is a bit-exact copy of the candidate with the given source.
bool isCopyOf(const Composite& c, const Candidate& hit, float source) {
    return c.valid && sameBits(c.t, hit.t) && sameBits(c.normal, hit.normal) && sameBits(c.color, hit.color) &&
           sameBits(c.source, source);
}

bool isInvalid(const Composite& c) { return !c.valid && std::isinf(c.t) && c.t > 0.0f && c.source == 0.0f; }

bool finite(const Composite& c) {
    return std::isfinite(c.t) && std::isfinite(c.source) && std::isfinite(c.normal.x) && std::isfinite(c.normal.y) &&
           std::isfinite(c.normal.z) && std::isfinite(c.color.x) && std::isfinite(c.color.y) && std::isfinite(c.color.z);
}

bool unitLength(glm::vec3 v) { return std::abs(glm::length(v) - 1.0f) < 1e-5f; }

} // namespace

TEST_CASE("composition: neither candidate valid gives no hit", "[composition]") {
    for (float influence : {0.0f, 0.5f * kLower, 1.0f}) {
        Composite c = composeHit(none(), none(), influence, kLower, kUpper);
        CHECK(isInvalid(c));
    }
}

TEST_CASE("composition: only the triangle is kept whatever the gate", "[composition]") {
    Candidate tri = triAt(2.0f);
    for (float influence : {0.0f, -1.0f, 0.25f * kLower, kLower, 1.0f}) {
        INFO("influence " << influence);
        CHECK(isCopyOf(composeHit(tri, none(), influence, kLower, kUpper), tri, 0.0f));
    }
}

TEST_CASE("composition: a lone SDF hit needs the gate half open", "[composition]") {
    Candidate sdf = sdfAt(1.5f);
    SECTION("influence 0: the coarse silhouette must not show") {
        CHECK(isInvalid(composeHit(none(), sdf, 0.0f, kLower, kUpper)));
        CHECK(isInvalid(composeHit(none(), sdf, -0.0f, kLower, kUpper)));
        CHECK(isInvalid(composeHit(none(), sdf, -1.0f, kLower, kUpper)));
    }
    SECTION("below the gate") {
        float influence = 0.25f * kLower; // g = 0.15625
        REQUIRE(gpu::compositionGate(influence, kLower) < 0.5f);
        CHECK(isInvalid(composeHit(none(), sdf, influence, kLower, kUpper)));
    }
    SECTION("at the gate") {
        float influence = 0.5f * kLower; // s = 0.5 exactly, so g = 0.5 exactly
        REQUIRE(gpu::compositionGate(influence, kLower) == 0.5f);
        CHECK(isCopyOf(composeHit(none(), sdf, influence, kLower, kUpper), sdf, 1.0f));
    }
    SECTION("above the gate") {
        for (float influence : {0.75f * kLower, kLower, 10.0f * kLower}) {
            INFO("influence " << influence);
            CHECK(isCopyOf(composeHit(none(), sdf, influence, kLower, kUpper), sdf, 1.0f));
        }
    }
}

TEST_CASE("composition: both hits closer than lower keep the exact triangle", "[composition]") {
    Candidate tri = triAt(0.5f);
    for (float dt : {0.0f, 0.5f * kLower, 0.99f * kLower}) {
        for (float sign : {1.0f, -1.0f}) {
            INFO("dt " << sign * dt);
            CHECK(isCopyOf(composeHit(tri, sdfAt(0.5f + sign * dt), 1.0f, kLower, kUpper), tri, 0.0f));
        }
    }
}

TEST_CASE("composition: both hits past upper with a full gate give the exact SDF", "[composition]") {
    Candidate tri = triAt(0.5f);
    // 0.5 +- k / 32 is exact, so dt equals the threshold exactly for k = 1.
    for (float dt : {kUpper, 2.0f * kUpper, 0.25f}) {
        for (float sign : {1.0f, -1.0f}) {
            INFO("dt " << sign * dt);
            Candidate sdf = sdfAt(0.5f + sign * dt);
            REQUIRE(std::abs(tri.t - sdf.t) >= kUpper);
            CHECK(isCopyOf(composeHit(tri, sdf, kLower, kLower, kUpper), sdf, 1.0f));
        }
    }
}

TEST_CASE("composition: between the thresholds the hits blend smoothly", "[composition]") {
    Candidate tri = triAt(1.0f);
    const int steps = 200;
    float previous = 0.0f;
    for (int i = 1; i < steps; ++i) {
        float dt = kLower + (kUpper - kLower) * float(i) / float(steps);
        Candidate sdf = sdfAt(1.0f + dt);
        Composite c = composeHit(tri, sdf, 1.0f, kLower, kUpper);
        INFO("dt " << dt);
        REQUIRE(c.valid);
        CHECK(c.source > 0.0f);
        CHECK(c.source < 1.0f);
        CHECK(c.source >= previous); // monotone in dt
        CHECK(c.source == gpu::compositionAlpha(tri.t, sdf.t, 1.0f, kLower, kUpper));
        CHECK(c.t > tri.t);
        CHECK(c.t < sdf.t);
        CHECK(unitLength(c.normal));
        for (int k = 0; k < 3; ++k) {
            CHECK(c.color[k] >= std::min(tri.color[k], sdf.color[k]));
            CHECK(c.color[k] <= std::max(tri.color[k], sdf.color[k]));
        }
        previous = c.source;
    }
    // Strictly increasing across the band, reaching the middle at its middle.
    float mid = gpu::compositionAlpha(0.0f, 0.5f * (kLower + kUpper), 1.0f, kLower, kUpper);
    CHECK(std::abs(mid - 0.5f) < 1e-5f);
    CHECK(previous > mid);
}

TEST_CASE("composition: a partly open gate limits the SDF weight", "[composition]") {
    Candidate tri = triAt(1.0f);
    Candidate sdf = sdfAt(1.25f); // far past upper: alpha is the gate alone
    SECTION("half open: an exact half-way blend") {
        Composite c = composeHit(tri, sdf, 0.5f * kLower, kLower, kUpper);
        REQUIRE(c.valid);
        CHECK(c.source == 0.5f);
        CHECK(c.t == 1.125f);
        CHECK(unitLength(c.normal));
    }
    SECTION("alpha is the gate times the separation ramp") {
        for (float fraction : {0.1f, 0.3f, 0.9f}) {
            float influence = fraction * kLower;
            float g = gpu::compositionGate(influence, kLower);
            INFO("influence " << influence << ", g " << g);
            REQUIRE(g > 0.0f);
            REQUIRE(g < 1.0f);
            Composite far = composeHit(tri, sdf, influence, kLower, kUpper);
            CHECK(far.source == g);
            float dt = 0.5f * (kLower + kUpper);
            Composite mid = composeHit(tri, sdfAt(1.0f + dt), influence, kLower, kUpper);
            CHECK(mid.source == gpu::compositionAlpha(1.0f, 1.0f + dt, influence, kLower, kUpper));
            CHECK(mid.source < far.source);
        }
    }
}

TEST_CASE("composition: influence 0 renders exactly the triangle-only pass", "[composition]") {
    Rng rng(20240607u);
    for (int i = 0; i < 5000; ++i) {
        float lower = uniform(rng, 0.0f, 0.05f);
        float upper = lower + uniform(rng, 0.0f, 0.1f);
        float triT = uniform(rng, 0.01f, 20.0f);
        // SDF in front of and behind the triangle, near and far.
        float sdfT = triT + (i % 2 == 0 ? 1.0f : -1.0f) * uniform(rng, 0.0f, i % 3 == 0 ? 5.0f : 0.1f);
        Candidate tri = candidate(triT, randomUnit(rng), glm::vec3(uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1)));
        Candidate sdf = candidate(sdfT, randomUnit(rng), glm::vec3(uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1)));
        float influence = i % 4 == 0 ? -0.0f : (i % 4 == 1 ? -uniform(rng, 0.0f, 1.0f) : 0.0f);
        INFO("case " << i << ": tri.t " << triT << ", sdf.t " << sdfT << ", lower " << lower << ", upper " << upper);
        REQUIRE(isCopyOf(composeHit(tri, sdf, influence, lower, upper), tri, 0.0f));
        REQUIRE(isInvalid(composeHit(none(), sdf, influence, lower, upper)));
        REQUIRE(isCopyOf(composeHit(tri, none(), influence, lower, upper), tri, 0.0f));
    }
}

TEST_CASE("composition: the separation counts the same in front and behind", "[composition]") {
    Candidate tri = triAt(1.0f);
    for (int k = 0; k <= 64; ++k) {
        float d = float(k) / 1024.0f; // dyadic, so 1 +- d is exact
        for (float influence : {0.3f * kLower, kLower}) {
            Composite behind = composeHit(tri, sdfAt(1.0f + d), influence, kLower, kUpper);
            Composite front = composeHit(tri, sdfAt(1.0f - d), influence, kLower, kUpper);
            INFO("d " << d << ", influence " << influence);
            CHECK(behind.source == front.source);
            CHECK(sameBits(behind.normal, front.normal));
            CHECK(sameBits(behind.color, front.color));
            CHECK(std::abs((behind.t - 1.0f) + (front.t - 1.0f)) < 1e-6f); // mirrored about tri.t
        }
    }
}

TEST_CASE("composition: degenerate inputs give no NaN", "[composition]") {
    Candidate tri = triAt(1.0f);
    SECTION("lower == upper: a step in the separation") {
        float th = 0.02f;
        for (float dt : {0.0f, 0.5f * th, th, 1.5f * th}) {
            Composite c = composeHit(tri, sdfAt(1.0f + dt), 1.0f, th, th);
            INFO("dt " << dt);
            CHECK(finite(c));
            CHECK((c.source == 0.0f || c.source == 1.0f));
        }
        CHECK(isCopyOf(composeHit(tri, sdfAt(1.0f), 1.0f, th, th), tri, 0.0f));
        CHECK(isCopyOf(composeHit(tri, sdfAt(1.0f + 2.0f * th), 1.0f, th, th), sdfAt(1.0f + 2.0f * th), 1.0f));
    }
    SECTION("lower == 0: the gate is a step at 0+") {
        CHECK(gpu::compositionGate(0.0f, 0.0f) == 0.0f);
        CHECK(gpu::compositionGate(1e-30f, 0.0f) == 1.0f);
        CHECK(isCopyOf(composeHit(tri, sdfAt(2.0f), 0.0f, 0.0f, kUpper), tri, 0.0f));
        CHECK(isInvalid(composeHit(none(), sdfAt(2.0f), 0.0f, 0.0f, kUpper)));
        CHECK(isCopyOf(composeHit(none(), sdfAt(2.0f), 1e-6f, 0.0f, kUpper), sdfAt(2.0f), 1.0f));
        CHECK(isCopyOf(composeHit(tri, sdfAt(2.0f), 1e-6f, 0.0f, kUpper), sdfAt(2.0f), 1.0f));
        Composite c = composeHit(tri, sdfAt(1.0f + 0.5f * kUpper), 1e-6f, 0.0f, kUpper);
        CHECK(finite(c));
        CHECK(c.source == 0.5f);
    }
    SECTION("lower == upper == 0") {
        for (float influence : {0.0f, 1e-6f}) {
            for (float dt : {0.0f, 1e-6f, 1.0f}) {
                CHECK(finite(composeHit(tri, sdfAt(1.0f + dt), influence, 0.0f, 0.0f)));
            }
        }
    }
    SECTION("opposite normals mixed half-way fall back to a candidate's normal") {
        Candidate up = candidate(1.0f, glm::vec3(0.0f, 1.0f, 0.0f), glm::vec3(1.0f, 0.0f, 0.0f));
        Candidate down = candidate(2.0f, glm::vec3(0.0f, -1.0f, 0.0f), glm::vec3(0.0f, 0.0f, 1.0f));
        Composite c = composeHit(up, down, 0.5f * kLower, kLower, kUpper); // alpha = 0.5 exactly
        REQUIRE(c.source == 0.5f);
        CHECK(finite(c));
        CHECK(unitLength(c.normal));
        CHECK(sameBits(c.normal, up.normal)); // a tie keeps the triangle's normal
        Composite more = composeHit(up, down, 0.75f * kLower, kLower, kUpper); // alpha > 0.5
        CHECK(finite(more));
        CHECK(unitLength(more.normal));
        CHECK(more.normal.y < -0.99f); // the SDF's side wins
    }
    SECTION("NaN influence closes the gate") {
        float nan = std::numeric_limits<float>::quiet_NaN();
        CHECK(isCopyOf(composeHit(tri, sdfAt(2.0f), nan, kLower, kUpper), tri, 0.0f));
        CHECK(isInvalid(composeHit(none(), sdfAt(2.0f), nan, kLower, kUpper)));
    }
}

TEST_CASE("composition: default thresholds are 0.6 and 2 coarse voxels", "[composition]") {
    CHECK(std::abs(gpu::defaultCompositionLower(64) - 0.009375f) < 1e-7f);
    CHECK(gpu::defaultCompositionUpper(64) == 0.03125f);
    CHECK(std::abs(gpu::defaultCompositionLower(256) - 0.6f / 256.0f) < 1e-8f);
    CHECK(gpu::defaultCompositionLower(64) < gpu::defaultCompositionUpper(64));
    CHECK(std::isfinite(gpu::defaultCompositionLower(0)));
    CHECK(std::isfinite(gpu::defaultCompositionUpper(0)));
}

TEST_CASE("composition: shadow rays see the blended surface where it moved, triangles where it does not cover them",
          "[composition]") {
    using gpu::shadowSdfCounts;
    using gpu::shadowTriangleCounts;
    // Nothing blends (influence exactly 0): the SDF casts no shadow, every triangle does, as in
    // the triangle pass.
    CHECK_FALSE(shadowSdfCounts(0.0f, kLower));
    CHECK(shadowTriangleCounts(0.0f, kLower, kUpper));
    // The SDF counts from the gate's half-open point on (the lone-candidate rule of composeHit).
    CHECK_FALSE(shadowSdfCounts(0.49f * kLower, kLower));
    CHECK(shadowSdfCounts(0.5f * kLower, kLower));
    CHECK(shadowSdfCounts(10.0f * kUpper, kLower));
    // A triangle stops casting once the blended surface covers it by upper.
    CHECK(shadowTriangleCounts(0.99f * kUpper, kLower, kUpper));
    CHECK_FALSE(shadowTriangleCounts(kUpper, kLower, kUpper));
    CHECK_FALSE(shadowTriangleCounts(10.0f * kUpper, kLower, kUpper));
    // No influence is judged "neither": the ranges overlap, so no light leaks between them.
    Rng rng(11);
    for (int i = 0; i < 10000; ++i) {
        float lower = uniform(rng, 0.0f, 0.05f), upper = lower + uniform(rng, 0.0f, 0.05f);
        float influence = uniform(rng, -0.01f, 0.2f);
        INFO("lower " << lower << " upper " << upper << " influence " << influence);
        REQUIRE((shadowSdfCounts(influence, lower) || shadowTriangleCounts(influence, lower, upper)));
    }
    // NaN: the triangle casts its shadow and the SDF none, as composeHit keeps the triangle.
    float nan = std::numeric_limits<float>::quiet_NaN();
    CHECK_FALSE(shadowSdfCounts(nan, kLower));
    CHECK(shadowTriangleCounts(nan, kLower, kUpper));
}

TEST_CASE("composition.h compiles as GLSL", "[composition][glsl]") {
    test::requireCompilesAsGlsl("compose", R"(#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_scalar_block_layout : require
#include "composition.h"
layout(local_size_x = 64) in;
layout(scalar, binding = 0) readonly buffer A { vec4 inputs[]; };
layout(scalar, binding = 1) writeonly buffer B { vec4 results[]; };
void main() {
    vec4 v = inputs[gl_GlobalInvocationID.x];
    Candidate tri;
    tri.valid = v.x > 0.0;
    tri.t = v.x;
    tri.normal = vec3(0.0, 1.0, 0.0);
    tri.color = vec3(1.0, 0.0, 0.0);
    Candidate sdf;
    sdf.valid = v.y > 0.0;
    sdf.t = v.y;
    sdf.normal = vec3(1.0, 0.0, 0.0);
    sdf.color = vec3(0.0, 0.0, 1.0);
    uint res = uint(v.w);
    Composite c = composeHit(tri, sdf, v.z, defaultCompositionLower(res), defaultCompositionUpper(res));
    results[gl_GlobalInvocationID.x] = vec4(c.valid ? c.t : -1.0, c.normal.x + c.color.z, c.source, 0.0);
}
)");
}
