// Sphere tracing of blended fields (shaders_glsl/shared/sphere_trace.h) on the CPU: accuracy on
// a sphere against the exact ray-sphere intersection, no tunnelling through thin boxes or along
// grazing rays, inside starts, and blended scenes where dense sampling finds no surface before
// the reported hit.
#include "scene/builtin_meshes.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/sphere_trace.h"

#include <catch2/catch_test_macros.hpp>

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "../common/sdf_test_objects.h"
#include "../common/test_random.h"

using namespace meldrt;

namespace {

using namespace meldrt::test;

// A unit vector at angle `angle` from unit vector n.
glm::vec3 atAngle(Rng& rng, const glm::vec3& n, float angle) {
    glm::vec3 t = glm::normalize(glm::cross(n, randomUnit(rng)));
    return std::cos(angle) * n + std::sin(angle) * t;
}

glm::mat4 placement(const glm::vec3& position, float angle, const glm::vec3& axis, float scale) {
    return glm::scale(glm::rotate(glm::translate(glm::mat4(1.0f), position), angle, axis), glm::vec3(scale));
}

// Instances of primitives (objectIndex == kind), boxes padded by `pad`.
CpuSdfScene sceneOf(const std::vector<std::pair<glm::mat4, uint32_t>>& placed, float pad) {
    std::vector<gpu::GpuInstance> instances;
    std::vector<Aabb> boxes;
    for (const auto& [world, kind] : placed) {
        instances.push_back(makeGpuInstance(world, 0, gpu::MASK_HYBRID_PROCEDURAL, glm::vec3(0.5f), kind));
        boxes.push_back(paddedFieldBounds(world, pad));
    }
    return CpuSdfScene({makeBoxMesh()}, instances, boxes, kindObjects());
}

gpu::ContributorList listOf(uint32_t n) {
    gpu::ContributorList list{};
    for (uint32_t k = 0; k < n; ++k) list.ids[k] = k;
    list.count = n;
    return list;
}

gpu::Ray rayOf(const glm::vec3& origin, const glm::vec3& direction) {
    gpu::Ray r;
    r.origin = origin;
    r.direction = direction;
    return r;
}

// Exact ray/box interval in double precision; false when the ray misses the closed box.
bool slabInterval(const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& lo, const glm::dvec3& hi, double& t0,
                  double& t1) {
    t0 = -1e300;
    t1 = 1e300;
    for (int a = 0; a < 3; ++a) {
        if (d[a] == 0.0) {
            if (o[a] < lo[a] || o[a] > hi[a]) return false;
            continue;
        }
        double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
        t0 = std::max(t0, std::min(ta, tb));
        t1 = std::min(t1, std::max(ta, tb));
    }
    return t0 <= t1;
}

} // namespace

TEST_CASE("sphere tracing one sphere matches the exact ray-sphere distance", "[sphere-trace]") {
    // Rays meeting the surface at cos(incidence) >= 0.25 always bracket the crossing within the
    // refinement probe, so the secant gives t to 1e-5 * max(1, t); grazing ones (cos down to 0.02)
    // stop within tolerance in front of the surface: error <= 1e-4 * max(1, t) / cos.
    Rng rng(21);
    float worstSteep = 0, worstGrazing = 0;
    for (int i = 0; i < 3000; ++i) {
        glm::vec3 c = randomVec(rng, -3.0f, 3.0f);
        float scale = uniform(rng, 0.25f, 4.0f), r = 0.4f * scale;
        CpuSdfScene scene = sceneOf({{placement(c, uniform(rng, 0, 6), randomUnit(rng), scale), gpu::SDF_KIND_SPHERE}}, 0.0f);
        CpuSdfScene::Bind bind(scene);
        glm::vec3 normal = randomUnit(rng);
        bool steep = i % 2 == 0;
        float cosIn = steep ? uniform(rng, 0.25f, 1.0f) : uniform(rng, 0.02f, 0.25f);
        glm::vec3 dir = -atAngle(rng, normal, std::acos(cosIn));
        glm::vec3 origin = c + r * normal - dir * uniform(rng, 0.01f, 5.0f) * std::max(1.0f, r);
        // Exact t in double for the float ray as given: |dir| differs from 1 by ~1e-7, which moves
        // a grazing root by ~t^2 1e-7 / (r cos), so it enters the quadratic as a = |dir|^2.
        glm::dvec3 oc = glm::dvec3(origin) - glm::dvec3(c), d = glm::dvec3(dir);
        double a = glm::dot(d, d), b = glm::dot(oc, d), cc = glm::dot(oc, oc) - double(r) * r, disc = b * b - a * cc;
        if (disc <= 0.0 || -b - std::sqrt(disc) <= 0.0) continue;
        double exact = (-b - std::sqrt(disc)) / a;
        double cosExact = std::fabs(glm::dot(glm::normalize(oc + exact * d), glm::normalize(d)));
        for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE}) {
            float t = -1.0f;
            bool hit = gpu::sphereTrace(rayOf(origin, dir), 0.0f, float(exact) + 2.0f * r, listOf(1), op, 0.1f, false, t);
            INFO("ray " << i << " exact " << exact << " cos " << cosExact << " t " << t);
            REQUIRE(hit);
            float err = float(std::fabs(t - exact)) / std::max(1.0f, float(exact));
            if (cosExact >= 0.25) {
                worstSteep = std::max(worstSteep, err);
                CHECK(err <= 1e-5f);
            } else {
                worstGrazing = std::max(worstGrazing, err * float(cosExact));
                CHECK(err <= 1e-4f / float(cosExact) + 1e-5f);
            }
        }
    }
    INFO("worst relative error: steep " << worstSteep << ", grazing (times cos) " << worstGrazing);
    CHECK(worstSteep <= 1e-5f);
    // Rays that miss by a margin report no hit.
    CpuSdfScene scene = sceneOf({{glm::mat4(1.0f), gpu::SDF_KIND_SPHERE}}, 0.0f);
    CpuSdfScene::Bind bind(scene);
    for (int i = 0; i < 1000; ++i) {
        glm::vec3 dir = randomUnit(rng);
        glm::vec3 side = glm::normalize(glm::cross(dir, randomUnit(rng)));
        glm::vec3 origin = side * uniform(rng, 0.41f, 1.0f) - dir * uniform(rng, 1.0f, 3.0f);
        float t = -1.0f;
        CHECK_FALSE(gpu::sphereTrace(rayOf(origin, dir), 0.0f, 10.0f, listOf(1), gpu::BLEND_LSE, 0.1f, false, t));
        CHECK(t == 10.0f);
    }
}

TEST_CASE("sphere tracing never tunnels through a thin box", "[sphere-trace]") {
    // Instances scale uniformly only, so the thin box is a box primitive of edge 1e-3, tumbled.
    // Rays aim at points in and around it from every direction (grazing its faces included);
    // every ray that crosses the closed box (exact interval [t0, t1] in double) must report a hit
    // no later than t1. Near misses within the hit tolerance may count as hits.
    Rng rng(22);
    const float edge = 1e-3f, scale = edge / 0.8f;
    int crossing = 0;
    for (int i = 0; i < 10000; ++i) {
        glm::vec3 c = randomVec(rng, -1.0f, 1.0f);
        glm::mat4 world = placement(c, uniform(rng, 0, 6), randomUnit(rng), scale);
        CpuSdfScene scene = sceneOf({{world, gpu::SDF_KIND_BOX}}, 0.0f);
        CpuSdfScene::Bind bind(scene);
        glm::vec3 dir = randomUnit(rng);
        glm::vec3 objectTarget = randomVec(rng, -0.6f, 0.6f); // object units: the box is [-0.4, 0.4]^3
        if (i % 4 == 0) { // skim a face: direction nearly in its plane
            int axis = int(below(rng, 3));
            glm::vec3 inPlane = randomUnit(rng);
            inPlane[axis] = uniform(rng, -0.01f, 0.01f);
            dir = glm::normalize(glm::mat3(world) * inPlane);
        }
        glm::vec3 target = glm::vec3(world * glm::vec4(objectTarget, 1.0f));
        float back = uniform(rng, 0.01f, 3.0f);
        glm::vec3 origin = target - dir * back;
        const gpu::GpuInstance& inst = scene.trace().instances()[0];
        glm::dvec3 o = glm::dvec3(glm::vec3(inst.objectFromWorld * glm::vec4(origin, 1.0f)));
        glm::dvec3 d = glm::dvec3(glm::vec3(inst.objectFromWorld * glm::vec4(dir, 0.0f)));
        double t0, t1;
        if (!slabInterval(o, d, glm::dvec3(-0.4), glm::dvec3(0.4), t0, t1) || t0 < 0.0) continue;
        ++crossing;
        float t = -1.0f;
        bool hit = gpu::sphereTrace(rayOf(origin, dir), 0.0f, back + 1.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, t);
        INFO("ray " << i << " crosses [" << t0 << ", " << t1 << "], reported " << hit << " at " << t);
        REQUIRE(hit);
        CHECK(t <= t1 + 1e-6 * std::max(1.0, t1));
    }
    INFO(crossing << " crossing rays");
    CHECK(crossing > 3000);
}

TEST_CASE("grazing rays over a face: hits before the face, and no march passes it", "[sphere-trace]") {
    // A box of half-extent 1; rays come down onto its top face at elevation phi. For phi >= 1.5
    // degrees the march converges within SPHERE_TRACE_MAX_STEPS (steps ~ ln(h0 / eps) / sin phi);
    // below that it may run out of steps, but wherever it stops it is still in front of the face.
    Rng rng(23);
    CpuSdfScene scene = sceneOf({{glm::scale(glm::mat4(1.0f), glm::vec3(2.5f)), gpu::SDF_KIND_BOX}}, 0.0f);
    CpuSdfScene::Bind bind(scene);
    const float deg = 3.14159265f / 180.0f;
    int exhausted = 0;
    for (int i = 0; i < 4000; ++i) {
        bool shallow = i % 2 == 1;
        float phi = shallow ? std::exp(uniform(rng, std::log(0.01f * deg), std::log(1.5f * deg)))
                            : uniform(rng, 1.5f * deg, 90.0f * deg);
        float azimuth = uniform(rng, 0.0f, 6.2831853f);
        glm::vec3 dir(std::cos(phi) * std::cos(azimuth), -std::sin(phi), std::cos(phi) * std::sin(azimuth));
        glm::vec3 target(uniform(rng, -0.9f, 0.9f), 1.0f, uniform(rng, -0.9f, 0.9f));
        float length = uniform(rng, 0.05f, 2.0f);
        glm::vec3 origin = target - dir * length; // above y = 1 until t = length: the face is the first crossing
        gpu::SphereTraceResult r = gpu::sphereTraceMarch(rayOf(origin, dir), 0.0f, length + 1.0f, listOf(1),
                                                         gpu::BLEND_LSE, 0.1f, false, false);
        float tol = gpu::sphereTraceTolerance(length);
        INFO("ray " << i << " phi " << phi / deg << " deg, face at " << length << ", status " << r.status << " t " << r.t
                    << " steps " << r.steps);
        CHECK(r.status != gpu::SPHERE_TRACE_MISS);
        CHECK(r.t <= length + 1e-6f);
        if (!shallow) {
            CHECK(r.status == gpu::SPHERE_TRACE_HIT);
            CHECK(r.t >= length - tol / std::sin(phi) - 1e-6f);
        }
        exhausted += r.status == gpu::SPHERE_TRACE_EXHAUSTED;
    }
    INFO(exhausted << " of the 2000 shallow rays ran out of steps");
    CHECK(exhausted < 2000);
}

TEST_CASE("a ray that starts inside hits at tEnter; empty intervals miss", "[sphere-trace]") {
    CpuSdfScene scene = sceneOf({{glm::mat4(1.0f), gpu::SDF_KIND_TORUS}}, 0.0f);
    CpuSdfScene::Bind bind(scene);
    float t = -1.0f;
    gpu::Ray ray = rayOf(glm::vec3(0.0f, 0.0f, -5.0f), glm::vec3(0.0f, 0.0f, 1.0f));
    // z = -0.28 is the tube's centre.
    CHECK(gpu::sphereTrace(ray, 5.0f - 0.28f, 10.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, t));
    CHECK(t == 5.0f - 0.28f);
    CHECK(gpu::sphereTrace(ray, 0.0f, 10.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, t));
    CHECK(std::fabs(t - (5.0f - 0.4f)) < 1e-5f);
    CHECK_FALSE(gpu::sphereTrace(ray, 6.0f, 5.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, t));
    CHECK_FALSE(gpu::sphereTrace(ray, 0.0f, 4.5f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, t));
}

TEST_CASE("blended scenes: dense sampling finds no surface before the reported hit", "[sphere-trace]") {
    Rng rng(24);
    const uint32_t kinds[] = {gpu::SDF_KIND_SPHERE, gpu::SDF_KIND_BOX, gpu::SDF_KIND_CAPSULE, gpu::SDF_KIND_TORUS};
    int hits = 0, misses = 0;
    for (int s = 0; s < 40; ++s) {
        std::vector<std::pair<glm::mat4, uint32_t>> placed;
        uint32_t n = 2 + below(rng, gpu::MAX_BLEND_CONTRIBUTORS - 1);
        for (uint32_t k = 0; k < n; ++k)
            placed.push_back({placement(randomVec(rng, -0.4f, 0.4f), uniform(rng, 0, 6), randomUnit(rng),
                                        uniform(rng, 0.1f, 1.2f)),
                              kinds[below(rng, 4)]});
        float radius = uniform(rng, 0.02f, 0.3f);
        CpuSdfScene scene = sceneOf(placed, radius);
        CpuSdfScene::Bind bind(scene);
        gpu::ContributorList list = listOf(n);
        for (int i = 0; i < 60; ++i) {
            glm::vec3 dir = randomUnit(rng);
            glm::vec3 origin = randomVec(rng, -0.3f, 0.3f) - dir * 2.0f;
            uint32_t op = i % 2 ? gpu::BLEND_LSE : gpu::BLEND_QUADRATIC;
            auto f = [&](float t) { return gpu::evalBlendedDistance(origin + t * dir, list, op, radius, false); };
            if (f(0.0f) < 0.0f) continue;
            gpu::SphereTraceResult r = gpu::sphereTraceMarch(rayOf(origin, dir), 0.0f, 4.0f, list, op, radius, false, false);
            bool hit = r.status == gpu::SPHERE_TRACE_HIT;
            float t = r.t;
            float end = r.status == gpu::SPHERE_TRACE_MISS ? 4.0f : t; // exhausted: checked up to where it stopped
            INFO("scene " << s << " ray " << i << " hit " << hit << " t " << t);
            if (hit) CHECK(std::fabs(f(t)) <= 2.0f * gpu::sphereTraceTolerance(t));
            // Before the hit (less the tolerance band) the field stays positive.
            for (int k = 0; k < 1000; ++k) {
                float tk = end * float(k) / 1000.0f;
                if (hit && tk > t - 4.0f * gpu::sphereTraceTolerance(t)) break;
                if (f(tk) < 0.0f) {
                    FAIL_CHECK("surface crossed at t = " << tk << " before t = " << end);
                    break;
                }
            }
            (hit ? hits : misses)++;
        }
    }
    INFO(hits << " hits, " << misses << " misses");
    CHECK(hits > 400);
    CHECK(misses > 100);
}

TEST_CASE("fromOutside: a ray that starts inside leaves that solid and hits the next surface it enters", "[sphere-trace]") {
    CpuSdfScene scene = sceneOf({{glm::mat4(1.0f), gpu::SDF_KIND_TORUS}}, 0.0f);
    CpuSdfScene::Bind bind(scene);
    gpu::Ray ray = rayOf(glm::vec3(0.0f, 0.0f, -5.0f), glm::vec3(0.0f, 0.0f, 1.0f));
    float t = -1.0f;
    // From the near tube's centre (z = -0.28): out at z = -0.16, into the far tube at z = +0.16.
    REQUIRE(gpu::sphereTraceFrom(ray, 5.0f - 0.28f, 10.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, true, t));
    CHECK(std::fabs(t - (5.0f + 0.16f)) < 1e-4f);
    // The exit at z = -0.16 is never reported, not even when the interval ends just past it.
    CHECK_FALSE(gpu::sphereTraceFrom(ray, 5.0f - 0.28f, 5.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, true, t));
    CHECK(t == 5.0f);
    // Starting outside, fromOutside changes nothing.
    float plain = -1.0f;
    REQUIRE(gpu::sphereTraceFrom(ray, 0.0f, 10.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, true, t));
    REQUIRE(gpu::sphereTrace(ray, 0.0f, 10.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, plain));
    CHECK(t == plain);
    // Random rays from points inside the tube: the reported hit is outside-to-inside, and the
    // field is non-negative on a dense sampling between the exit and the hit.
    Rng rng(7);
    int hits = 0;
    for (int i = 0; i < 500; ++i) {
        float a = uniform(rng, 0.0f, 6.2831853f);
        glm::vec3 centre(0.28f * std::cos(a), 0.0f, 0.28f * std::sin(a));
        glm::vec3 origin = centre + 0.08f * randomUnit(rng);
        glm::vec3 dir = randomUnit(rng);
        auto f = [&](float s) {
            return gpu::evalBlendedDistance(origin + s * dir, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false);
        };
        REQUIRE(f(0.0f) < 0.0f);
        float tHit = 0.0f;
        if (!gpu::sphereTraceFrom(rayOf(origin, dir), 0.0f, 3.0f, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, true, tHit))
            continue;
        hits++;
        INFO("ray " << i << " hit at " << tHit);
        float exit = 0.0f;
        while (exit < tHit && f(exit) < 0.0f) exit += 1e-4f;
        CHECK(exit < tHit);
        CHECK(f(tHit - 2e-3f) > 0.0f);   // approached from outside ...
        CHECK(f(tHit + 2e-3f) < 2e-3f); // ... and entering
        for (float s = exit + 2e-3f; s < tHit - 2e-3f; s += 1e-3f) REQUIRE(f(s) > -1e-5f);
    }
    CHECK(hits > 10); // some rays cross the ring's hole to its far side (29 of 500 with this seed)
}

TEST_CASE("relaxed steps: a ray leaving a face needs far fewer evaluations than plain steps", "[sphere-trace]") {
    // A shadow ray's march: from just above a box's top face, away from it at elevation phi. Plain
    // sphere tracing grows its steps by (1 + sin phi) each; relaxed steps, each checked against the
    // last sphere (sphere_trace.h), grow them about (1 + 1.8 sin phi / (1 - sin phi)). Both must
    // miss: nothing lies ahead.
    Rng rng(24);
    CpuSdfScene scene = sceneOf({{glm::scale(glm::mat4(1.0f), glm::vec3(2.5f)), gpu::SDF_KIND_BOX}}, 0.0f);
    CpuSdfScene::Bind bind(scene);
    const float deg = 3.14159265f / 180.0f;
    uint64_t relaxedSteps = 0, plainSteps = 0;
    for (int i = 0; i < 500; ++i) {
        float phi = uniform(rng, 10.0f * deg, 80.0f * deg);
        float azimuth = uniform(rng, 0.0f, 6.2831853f);
        glm::vec3 dir(std::cos(phi) * std::cos(azimuth), std::sin(phi), std::cos(phi) * std::sin(azimuth));
        glm::vec3 origin(uniform(rng, -0.9f, 0.9f), 1.0f + 1e-3f, uniform(rng, -0.9f, 0.9f));
        gpu::Ray ray = rayOf(origin, dir);
        const float tExit = 2.0f;
        gpu::SphereTraceResult r = gpu::sphereTraceMarch(ray, 0.0f, tExit, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false, true);
        uint32_t plain = 0;
        for (float t = 0.0f; t <= tExit && plain < gpu::SPHERE_TRACE_MAX_STEPS; ++plain)
            t += gpu::evalBlendedDistance(origin + t * dir, listOf(1), gpu::BLEND_QUADRATIC, 0.1f, false);
        INFO("ray " << i << " phi " << phi / deg << " deg: " << r.steps << " relaxed steps, " << plain << " plain");
        REQUIRE(r.status == gpu::SPHERE_TRACE_MISS);
        CHECK(r.steps <= plain);
        relaxedSteps += r.steps;
        plainSteps += plain;
    }
    INFO(relaxedSteps << " relaxed steps against " << plainSteps << " plain");
    CHECK(double(relaxedSteps) < 0.6 * double(plainSteps));
}
