// BVH construction and the shared GLSL/C++ traversal, checked against brute force on seeded
// random triangle soups, random rays and random instance transforms.
#include "accel/bvh.h"
#include "accel/cpu_scene_bvh.h"
#include "core/error.h"

#include <catch2/catch_test_macros.hpp>

#include "../common/glsl_check.h"

#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace meldrt;
using gpu::Ray;
using gpu::TriangleHit;

namespace {

using Rng = std::mt19937;
using Tri = std::array<glm::vec3, 3>;
constexpr float kInf = std::numeric_limits<float>::infinity();

// ---------------------------------------------------------------- random geometry

float uniform(Rng& rng, float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }
uint32_t below(Rng& rng, uint32_t n) { return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng); }
bool chance(Rng& rng, float p) { return uniform(rng, 0.0f, 1.0f) < p; }

glm::vec3 randomVec(Rng& rng, float lo, float hi) {
    return glm::vec3(uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi));
}

glm::vec3 randomUnit(Rng& rng) {
    for (;;) {
        glm::vec3 v = randomVec(rng, -1.0f, 1.0f);
        float l = glm::length(v);
        if (l > 0.05f && l <= 1.0f) return v / l;
    }
}

uint32_t addVertex(Mesh& m, const glm::vec3& p) {
    m.positions.push_back(p);
    m.normals.push_back(glm::vec3(0.0f, 0.0f, 1.0f));
    return uint32_t(m.positions.size() - 1);
}

void addTriangle(Mesh& m, const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
    m.triangles.push_back(glm::uvec3(addVertex(m, a), addVertex(m, b), addVertex(m, c)));
}

void addRandomTriangle(Rng& rng, Mesh& m) {
    glm::vec3 c = randomVec(rng, -10.0f, 10.0f);
    float size = std::exp(uniform(rng, std::log(0.05f), std::log(3.0f)));
    addTriangle(m, c + size * randomVec(rng, -1, 1), c + size * randomVec(rng, -1, 1), c + size * randomVec(rng, -1, 1));
}

// Box centre is exactly `centre` (the builder bins box centres): vertices c+a, c-a, c+b, |b| <= |a|.
void addCentredTriangle(Rng& rng, Mesh& m, const glm::vec3& centre) {
    glm::vec3 a = randomVec(rng, -5.0f, 5.0f);
    glm::vec3 b = a * randomVec(rng, -1.0f, 1.0f);
    addTriangle(m, centre + a, centre - a, centre + b);
}

// Degenerate, duplicate, index-sharing and edge-sharing triangles mixed with ordinary ones.
void addMixedTriangle(Rng& rng, Mesh& m) {
    float r = uniform(rng, 0.0f, 1.0f);
    bool havePrevious = !m.triangles.empty();
    if (r < 0.08f) { // collinear
        glm::vec3 p = randomVec(rng, -10, 10), d = randomVec(rng, -1, 1);
        addTriangle(m, p, p + d, p + 2.5f * d);
    } else if (r < 0.12f) { // a point
        glm::vec3 p = randomVec(rng, -10, 10);
        addTriangle(m, p, p, p);
    } else if (r < 0.22f && havePrevious) { // duplicate (same indices)
        m.triangles.push_back(m.triangles[below(rng, uint32_t(m.triangles.size()))]);
    } else if (r < 0.26f && havePrevious) { // repeated index
        glm::uvec3 t = m.triangles[below(rng, uint32_t(m.triangles.size()))];
        m.triangles.push_back(glm::uvec3(t.x, t.x, t.y));
    } else if (r < 0.42f && havePrevious) { // shares an edge with the previous triangle
        glm::uvec3 t = m.triangles.back();
        glm::vec3 far = m.positions[t.x] + randomVec(rng, -2, 2);
        m.triangles.push_back(glm::uvec3(t.z, t.y, addVertex(m, far)));
    } else if (r < 0.62f) { // shared centroid
        addCentredTriangle(rng, m, glm::vec3(1.0f, -2.0f, 3.0f));
    } else {
        addRandomTriangle(rng, m);
    }
}

enum class Soup { Random, Mixed, SameCentroid, Identical };
const char* soupName(Soup s) {
    switch (s) {
    case Soup::Random: return "random";
    case Soup::Mixed: return "mixed degenerate/duplicate";
    case Soup::SameCentroid: return "same centroid";
    case Soup::Identical: return "identical";
    }
    return "?";
}

Mesh makeSoup(Rng& rng, uint32_t n, Soup kind) {
    Mesh m;
    if (kind == Soup::Identical) {
        addRandomTriangle(rng, m);
        m.triangles.assign(n, m.triangles[0]);
        return m;
    }
    for (uint32_t i = 0; i < n; ++i) {
        if (kind == Soup::Random) addRandomTriangle(rng, m);
        if (kind == Soup::Mixed) addMixedTriangle(rng, m);
        if (kind == Soup::SameCentroid) addCentredTriangle(rng, m, glm::vec3(0.5f, 0.25f, -1.0f));
    }
    return m;
}

// Closed sphere-like mesh: a subdivided cube with shared vertices, projected onto a sphere.
Mesh makeClosedMesh(int n) {
    Mesh m;
    auto vertex = [&](int face, int i, int j) {
        glm::vec3 p(2.0f * float(i) / float(n) - 1.0f, 2.0f * float(j) / float(n) - 1.0f, 1.0f);
        int axis = face / 2;
        float side = (face % 2) ? -1.0f : 1.0f;
        glm::vec3 q = axis == 0 ? glm::vec3(p.z, p.x, p.y) : axis == 1 ? glm::vec3(p.y, p.z, p.x) : p;
        q[axis] *= side;
        return glm::normalize(q);
    };
    // Weld identical corner/edge vertices so adjacent triangles share indices.
    std::vector<std::pair<glm::vec3, uint32_t>> seen;
    auto index = [&](const glm::vec3& p) {
        for (const auto& s : seen)
            if (glm::length(s.first - p) < 1e-6f) return s.second;
        uint32_t i = addVertex(m, p);
        seen.push_back({p, i});
        return i;
    };
    for (int face = 0; face < 6; ++face)
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                uint32_t a = index(vertex(face, i, j)), b = index(vertex(face, i + 1, j));
                uint32_t c = index(vertex(face, i + 1, j + 1)), d = index(vertex(face, i, j + 1));
                m.triangles.push_back(glm::uvec3(a, b, c));
                m.triangles.push_back(glm::uvec3(a, c, d));
            }
    return m;
}

glm::mat4 randomTransform(Rng& rng, float spread) {
    glm::mat4 m = glm::translate(glm::mat4(1.0f), randomVec(rng, -spread, spread));
    m = glm::rotate(m, uniform(rng, 0.0f, 6.2831853f), randomUnit(rng));
    return glm::scale(m, glm::vec3(std::exp(uniform(rng, std::log(0.2f), std::log(3.0f)))));
}

// ---------------------------------------------------------------- random rays

struct RayCase {
    Ray ray;
    float tMin, tMax;
};

glm::vec3 pointOn(Rng& rng, const Tri& t) {
    int kind = int(below(rng, 6));
    if (kind == 0) return t[below(rng, 3)];                     // a vertex
    if (kind == 1) return 0.5f * (t[0] + t[1]);                 // an edge midpoint
    float u = uniform(rng, 0, 1), v = uniform(rng, 0, 1);
    if (u + v > 1.0f) { u = 1.0f - u; v = 1.0f - v; }
    return t[0] + u * (t[1] - t[0]) + v * (t[2] - t[0]);
}

glm::vec3 axisDir(Rng& rng) {
    glm::vec3 d(0.0f);
    d[below(rng, 3)] = chance(rng, 0.5f) ? 1.0f : -1.0f;
    return d;
}

// Mix of random, axis-aligned, zero-component and aimed rays; origins often inside boxes.
RayCase randomRay(Rng& rng, const Aabb& bounds, const std::vector<Tri>& aim) {
    glm::vec3 centre = bounds.empty() ? glm::vec3(0.0f) : bounds.centre();
    glm::vec3 extent = glm::max(bounds.extent(), glm::vec3(1e-2f));
    RayCase rc;
    rc.ray.origin = centre + extent * randomVec(rng, -1.0f, 1.0f);
    int kind = int(below(rng, 8));
    if (aim.empty() && kind >= 5) kind = 0;
    if (kind <= 1) rc.ray.direction = randomUnit(rng) * uniform(rng, 0.1f, 10.0f);
    else if (kind == 2) rc.ray.direction = axisDir(rng);
    else if (kind == 3) {
        glm::vec3 d = randomUnit(rng);
        d[below(rng, 3)] = 0.0f;
        rc.ray.direction = d;
    } else if (kind == 4) rc.ray.direction = axisDir(rng) * uniform(rng, 0.01f, 5.0f);
    else if (kind <= 6) rc.ray.direction = (pointOn(rng, aim[below(rng, uint32_t(aim.size()))]) - rc.ray.origin) * uniform(rng, 0.2f, 5.0f);
    else { // axis-aligned ray aimed at a triangle point
        glm::vec3 d = axisDir(rng);
        rc.ray.direction = d;
        rc.ray.origin = pointOn(rng, aim[below(rng, uint32_t(aim.size()))]) - d * uniform(rng, 0.5f, 30.0f);
    }
    rc.tMin = chance(rng, 0.7f) ? 0.0f : uniform(rng, 0.0f, 0.5f);
    rc.tMax = chance(rng, 0.6f) ? kInf : rc.tMin + uniform(rng, 0.01f, 3.0f);
    return rc;
}

// ---------------------------------------------------------------- brute force

struct BruteHit {
    bool hit = false;
    float t = 0.0f;
    uint32_t instance = gpu::BVH_INVALID_INDEX, triangle = gpu::BVH_INVALID_INDEX;
    glm::vec2 bary{0.0f};
};

Tri fetchTri(const GeometryBuffers& g, uint32_t tri) {
    glm::uvec3 i = g.triangles[tri];
    return Tri{g.positions[i.x], g.positions[i.y], g.positions[i.z]};
}

// Every triangle of every visible instance, in object space with the traversal's own ray
// transform: same arithmetic, so results must agree exactly (up to ties).
BruteHit bruteClosest(const CpuTraceScene& scene, const RayCase& rc, uint32_t cullMask, bool anyHit = false) {
    BruteHit best;
    best.t = rc.tMax;
    const GeometryBuffers& g = scene.geometry();
    for (uint32_t i = 0; i < scene.instances().size(); ++i) {
        const gpu::GpuInstance& inst = scene.instances()[i];
        if ((inst.mask & cullMask) == 0) continue;
        Ray objectRay = gpu::transformRay(inst.objectFromWorld, rc.ray);
        const gpu::GpuMesh& mesh = g.meshes[inst.meshIndex];
        for (uint32_t k = 0; k < mesh.triangleCount; ++k) {
            Tri tri = fetchTri(g, mesh.triangleOffset + k);
            float t;
            glm::vec2 bary;
            if (!gpu::intersectTriangle(objectRay, tri[0], tri[1], tri[2], rc.tMin, best.t, t, bary)) continue;
            best = BruteHit{true, t, i, mesh.triangleOffset + k, bary};
            if (anyHit) return best;
        }
    }
    return best;
}

// Compares with brute force; returns "" or a description of the first disagreement.
std::string compareClosest(const CpuTraceScene& scene, const RayCase& rc, uint32_t cullMask, uint32_t& ties,
                           uint32_t* hits = nullptr) {
    BruteHit brute = bruteClosest(scene, rc, cullMask);
    if (hits && brute.hit) ++*hits;
    TriangleHit hit;
    bool found = scene.traceClosest(rc.ray, rc.tMin, rc.tMax, cullMask, hit);
    bool any = scene.traceAny(rc.ray, rc.tMin, rc.tMax, cullMask);
    std::ostringstream msg;
    msg.precision(9);
    msg << "ray o=(" << rc.ray.origin.x << "," << rc.ray.origin.y << "," << rc.ray.origin.z << ") d=("
        << rc.ray.direction.x << "," << rc.ray.direction.y << "," << rc.ray.direction.z << ") t in (" << rc.tMin
        << "," << rc.tMax << ") mask " << cullMask << ": ";
    if (found != brute.hit) return msg.str() + "closest hit " + std::to_string(found) + " vs brute " + std::to_string(brute.hit);
    if (any != brute.hit) return msg.str() + "any hit " + std::to_string(any) + " vs brute " + std::to_string(brute.hit);
    if (!found) {
        if (hit.t != rc.tMax || hit.instanceIndex != gpu::BVH_INVALID_INDEX) return msg.str() + "miss record not reset";
        return "";
    }
    if (hit.t != brute.t) {
        msg << "t " << hit.t << " vs brute " << brute.t;
        return msg.str();
    }
    if (hit.instanceIndex != brute.instance || hit.triangleIndex != brute.triangle) {
        ++ties; // a different triangle at exactly the same t
        return "";
    }
    if (hit.barycentrics != brute.bary) return msg.str() + "barycentrics differ";
    return "";
}

struct Tally {
    uint32_t rays = 0, hits = 0, ties = 0, failures = 0;
    std::string first;
    void add(const std::string& failure) {
        ++rays;
        if (failure.empty()) return;
        if (failures++ == 0) first = failure;
    }
};

// ---------------------------------------------------------------- invariants

bool contains(const glm::vec3& lo, const glm::vec3& hi, const Aabb& b) {
    return glm::all(glm::lessThanEqual(lo, b.lo)) && glm::all(glm::lessThanEqual(b.hi, hi));
}

Aabb nodeBox(const gpu::BvhNode& n) { return Aabb{n.lo, n.hi}; }

// Walks the whole tree: every node reached once, children contained (and tight), every
// expected primitive in exactly one leaf, leaf sizes and depth within bounds.
std::string checkBvh(const std::vector<gpu::BvhNode>& nodes, const std::vector<uint32_t>& order,
                     const std::vector<Aabb>& primBoxes, const std::vector<uint32_t>& expected, uint32_t maxLeaf,
                     uint32_t reportedDepth) {
    if (nodes.empty()) return "no nodes";
    if (expected.empty()) return isEmptyBvh(nodes) && order.empty() ? "" : "empty input must give the empty BVH";
    std::vector<int> nodeSeen(nodes.size(), 0), primSeen(primBoxes.size(), 0);
    std::vector<std::pair<uint32_t, uint32_t>> stack{{0u, 0u}};
    uint32_t depth = 0;
    while (!stack.empty()) {
        auto [index, d] = stack.back();
        stack.pop_back();
        if (index >= nodes.size() || nodeSeen[index]++) return "node " + std::to_string(index) + " bad or shared";
        const gpu::BvhNode& n = nodes[index];
        depth = std::max(depth, d);
        Aabb tight;
        if (n.count == 0) {
            if (n.first == 0 || n.first + 1 >= nodes.size()) return "bad child index";
            for (uint32_t c = n.first; c <= n.first + 1; ++c) {
                if (!contains(n.lo, n.hi, nodeBox(nodes[c]))) return "child not contained";
                tight.expand(nodeBox(nodes[c]));
                stack.push_back({c, d + 1});
            }
        } else {
            if (n.count > maxLeaf || n.first + n.count > order.size()) return "bad leaf range";
            for (uint32_t k = n.first; k < n.first + n.count; ++k) {
                uint32_t p = order[k];
                if (p >= primBoxes.size() || primSeen[p]++) return "primitive bad or in two leaves";
                if (!contains(n.lo, n.hi, primBoxes[p])) return "primitive not contained";
                tight.expand(primBoxes[p]);
            }
        }
        if (tight.lo != n.lo || tight.hi != n.hi) return "node bounds not tight";
    }
    if (std::count(nodeSeen.begin(), nodeSeen.end(), 1) != long(nodes.size())) return "unreachable nodes";
    for (uint32_t p : expected)
        if (primSeen[p] != 1) return "primitive " + std::to_string(p) + " in no leaf";
    if (order.size() != expected.size()) return "order has extra entries";
    if (depth != reportedDepth) return "reported depth " + std::to_string(reportedDepth) + " != " + std::to_string(depth);
    if (depth > gpu::BVH_MAX_DEPTH) return "too deep";
    return "";
}

std::vector<Aabb> triangleBoxes(const Mesh& m) {
    std::vector<Aabb> boxes(m.triangles.size());
    for (size_t i = 0; i < boxes.size(); ++i)
        for (int k = 0; k < 3; ++k) boxes[i].expand(m.positions[m.triangles[i][k]]);
    return boxes;
}

std::vector<uint32_t> iota(size_t n) {
    std::vector<uint32_t> v(n);
    for (size_t i = 0; i < n; ++i) v[i] = uint32_t(i);
    return v;
}

std::string checkTriangleBvh(const Mesh& m, const TriangleBvh& bvh) {
    return checkBvh(bvh.nodes, bvh.triangleOrder, triangleBoxes(m), iota(m.triangles.size()), kTriangleLeafSize,
                    bvh.depth);
}

std::vector<Tri> worldTriangles(const CpuTraceScene& scene) {
    std::vector<Tri> out;
    const GeometryBuffers& g = scene.geometry();
    for (const gpu::GpuInstance& inst : scene.instances()) {
        const gpu::GpuMesh& mesh = g.meshes[inst.meshIndex];
        for (uint32_t k = 0; k < mesh.triangleCount; ++k) {
            Tri t = fetchTri(g, mesh.triangleOffset + k);
            for (glm::vec3& p : t) p = glm::vec3(inst.worldFromObject * glm::vec4(p, 1.0f));
            out.push_back(t);
        }
    }
    return out;
}

Aabb worldBounds(const std::vector<Tri>& tris) {
    Aabb b;
    for (const Tri& t : tris)
        for (const glm::vec3& p : t) b.expand(p);
    return b;
}

CpuTraceScene singleMeshScene(const Mesh& m) {
    return CpuTraceScene({m}, {makeGpuInstance(glm::mat4(1.0f), 0, gpu::MASK_TRIANGLE_OBJECT)});
}

Tally traceAgainstBruteForce(Rng& rng, const CpuTraceScene& scene, uint32_t rays, bool randomMasks) {
    std::vector<Tri> aim = worldTriangles(scene);
    Aabb bounds = worldBounds(aim);
    const uint32_t masks[] = {0xFFu, 0x01u, 0x02u, 0x04u, 0x06u, 0x00u};
    Tally tally;
    for (uint32_t r = 0; r < rays; ++r) {
        RayCase rc = randomRay(rng, bounds, aim);
        uint32_t mask = randomMasks ? masks[below(rng, 6)] : 0xFFu;
        tally.add(compareClosest(scene, rc, mask, tally.ties, &tally.hits));
    }
    return tally;
}

} // namespace

// ================================================================ primitive tests

TEST_CASE("ray/box slab test handles zero direction components without NaN", "[bvh]") {
    glm::vec3 lo(-1.0f), hi(1.0f);
    auto test = [&](glm::vec3 o, glm::vec3 d, float tMax, float& tEnter) {
        Ray r{o, d};
        return gpu::intersectAabb(r, gpu::bvhSafeInverse(d), lo, hi, 0.0f, tMax, tEnter);
    };
    float t = -1.0f;
    CHECK(test({-5, 0, 0}, {1, 0, 0}, kInf, t));
    CHECK(t == 4.0f);
    CHECK(test({0, 0, 0}, {0, 0, 1}, kInf, t)); // inside
    CHECK(t == 0.0f);
    CHECK_FALSE(test({-5, 2, 0}, {1, 0, 0}, kInf, t)); // parallel, outside the y slab
    CHECK(test({-5, 1, 1}, {1, 0, 0}, kInf, t));       // parallel, on the slab planes
    CHECK(!std::isnan(t));
    CHECK(test({-1, -1, -1}, {0, 0, 0.5f}, kInf, t)); // on a corner edge
    CHECK(!std::isnan(t));
    CHECK_FALSE(test({-5, 0, 0}, {1, 0, 0}, 3.9f, t)); // box beyond tMax
    CHECK_FALSE(test({5, 0, 0}, {1, 0, 0}, kInf, t));  // box behind
    CHECK(test({5, 0, 0}, {-1e-30f, 0, 0}, kInf, t));  // tiny direction component
    CHECK(t == 4e30f);
    CHECK(test({-5, 1, 1}, {1, 1e-38f, 0}, kInf, t));  // denormal counts as parallel
    CHECK_FALSE(test({-5, 1.5f, 0}, {1, -1e-38f, 0}, kInf, t));
    // Flat box (a plane's bounds) hit along its normal.
    Ray r{{0.25f, 3.0f, 0.0f}, {0.0f, -1.0f, 0.0f}};
    CHECK(gpu::intersectAabb(r, gpu::bvhSafeInverse(r.direction), glm::vec3(-0.5f, 0, -0.5f), glm::vec3(0.5f, 0, 0.5f),
                             0.0f, kInf, t));
    CHECK(t == 3.0f);
}

TEST_CASE("ray/triangle test: two-sided, strict t range, edges and vertices count", "[bvh]") {
    glm::vec3 p0(0, 0, 0), p1(1, 0, 0), p2(0, 1, 0);
    float t;
    glm::vec2 b;
    Ray front{{0.25f, 0.5f, -2.0f}, {0, 0, 2.0f}};
    REQUIRE(gpu::intersectTriangle(front, p0, p1, p2, 0.0f, kInf, t, b));
    CHECK(t == 1.0f); // t in units of the unnormalised direction
    CHECK(b == glm::vec2(0.25f, 0.5f));
    Ray back{{0.25f, 0.5f, 2.0f}, {0, 0, -1.0f}};
    CHECK(gpu::intersectTriangle(back, p0, p1, p2, 0.0f, kInf, t, b));
    CHECK(t == 2.0f);
    CHECK_FALSE(gpu::intersectTriangle(back, p0, p1, p2, 2.0f, kInf, t, b)); // t == tMin excluded
    CHECK_FALSE(gpu::intersectTriangle(back, p0, p1, p2, 0.0f, 2.0f, t, b)); // t == tMax excluded
    CHECK(gpu::intersectTriangle(Ray{{0.5f, 0.0f, 1.0f}, {0, 0, -1}}, p0, p1, p2, 0.0f, kInf, t, b)); // edge
    CHECK(gpu::intersectTriangle(Ray{{0.5f, 0.5f, 1.0f}, {0, 0, -1}}, p0, p1, p2, 0.0f, kInf, t, b)); // hypotenuse
    CHECK(gpu::intersectTriangle(Ray{{1.0f, 0.0f, 1.0f}, {0, 0, -1}}, p0, p1, p2, 0.0f, kInf, t, b)); // vertex
    CHECK(b == glm::vec2(1.0f, 0.0f));
    CHECK_FALSE(gpu::intersectTriangle(Ray{{0.6f, 0.6f, 1.0f}, {0, 0, -1}}, p0, p1, p2, 0.0f, kInf, t, b));
    CHECK_FALSE(gpu::intersectTriangle(Ray{{-1, 0.2f, 0}, {1, 0, 0}}, p0, p1, p2, 0.0f, kInf, t, b)); // in plane
    CHECK_FALSE(gpu::intersectTriangle(Ray{{0.2f, 0.2f, 1}, {0, 0, 0}}, p0, p1, p2, 0.0f, kInf, t, b)); // no direction
    CHECK_FALSE(gpu::intersectTriangle(Ray{{0.2f, 0.2f, 1}, {0, 0, -1}}, p0, p0, p2, 0.0f, kInf, t, b)); // degenerate
}

TEST_CASE("closed mesh is watertight: rays from inside always hit", "[bvh]") {
    Rng rng(7);
    Mesh sphere = makeClosedMesh(9);
    std::vector<gpu::GpuInstance> instances{makeGpuInstance(glm::mat4(1.0f), 0, 1),
                                            makeGpuInstance(randomTransform(rng, 50.0f), 0, 2)};
    CpuTraceScene scene({sphere}, instances);
    uint32_t misses = 0, rays = 0;
    for (uint32_t i = 0; i < 20000; ++i) {
        const gpu::GpuInstance& inst = instances[i % 2];
        glm::vec3 local = 0.5f * randomVec(rng, -1.0f, 1.0f);
        if (i % 5 == 0) local = glm::vec3(0.0f); // the centre, where rays pass through many vertices
        glm::vec3 dir = (i % 3 == 0) ? axisDir(rng) : randomUnit(rng);
        if (i % 7 == 0) dir = glm::normalize(glm::vec3(float(below(rng, 3)) - 1.0f, float(below(rng, 3)) - 1.0f, 1.0f));
        Ray ray{glm::vec3(inst.worldFromObject * glm::vec4(local, 1.0f)), glm::vec3(inst.worldFromObject * glm::vec4(dir, 0.0f))};
        TriangleHit hit;
        ++rays;
        if (!scene.traceClosest(ray, 0.0f, kInf, inst.mask, hit)) ++misses;
    }
    INFO(misses << " of " << rays << " rays escaped");
    CHECK(misses == 0);
}

// ================================================================ build invariants

TEST_CASE("triangle BVH invariants on random soups", "[bvh]") {
    Rng rng(12345);
    for (Soup kind : {Soup::Random, Soup::Mixed, Soup::SameCentroid, Soup::Identical})
        for (uint32_t n : {1u, 2u, 3u, 4u, 5u, 7u, 16u, 33u, 100u, 257u, 1000u, 5000u}) {
            Mesh m = makeSoup(rng, n, kind);
            TriangleBvh bvh = buildTriangleBvh(m);
            INFO(soupName(kind) << " soup of " << n << " triangles, depth " << bvh.depth);
            CHECK(checkTriangleBvh(m, bvh) == "");
            if (n <= kTriangleLeafSize) CHECK(bvh.nodes.size() <= 2 * n - 1);
        }
}

TEST_CASE("empty inputs give the empty BVH", "[bvh]") {
    TriangleBvh tri = buildTriangleBvh(Mesh{});
    REQUIRE(isEmptyBvh(tri.nodes));
    CHECK(tri.triangleOrder.empty());
    CHECK(tri.depth == 0);
    InstanceBvh none = buildInstanceBvh(std::vector<Aabb>{});
    CHECK(isEmptyBvh(none.nodes));
    CHECK(none.indices.empty());
    InstanceBvh allEmpty = buildInstanceBvh(std::vector<Aabb>(3));
    CHECK(isEmptyBvh(allEmpty.nodes));
}

TEST_CASE("bad meshes are rejected", "[bvh]") {
    Mesh m;
    addTriangle(m, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
    m.triangles.push_back(glm::uvec3(0, 1, 3));
    CHECK_THROWS_AS(buildTriangleBvh(m), Error);
    m.triangles.pop_back();
    m.positions[1].x = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(buildTriangleBvh(m), Error);
    m.positions[1].x = 1.0f;
    m.normals.pop_back();
    CHECK_THROWS_AS(buildGeometryBuffers({m}), Error);
}

TEST_CASE("instance BVH invariants, including empty and identical boxes", "[bvh]") {
    Rng rng(99);
    for (uint32_t n : {1u, 2u, 3u, 5u, 17u, 200u, 1000u}) {
        std::vector<Aabb> boxes(n);
        std::vector<uint32_t> expected;
        for (uint32_t i = 0; i < n; ++i) {
            if (chance(rng, 0.1f)) continue; // stays empty
            if (chance(rng, 0.3f)) boxes[i] = Aabb{glm::vec3(-1.0f), glm::vec3(1.0f)};
            else {
                glm::vec3 c = randomVec(rng, -50, 50), e = randomVec(rng, 0, 4);
                boxes[i] = Aabb{c - e, c + e};
            }
            expected.push_back(i);
        }
        InstanceBvh bvh = buildInstanceBvh(boxes);
        INFO(n << " boxes, depth " << bvh.depth);
        CHECK(checkBvh(bvh.nodes, bvh.indices, boxes, expected, kInstanceLeafSize, bvh.depth) == "");
    }
    std::vector<Aabb> same(1000, Aabb{glm::vec3(0.0f), glm::vec3(1.0f)});
    InstanceBvh bvh = buildInstanceBvh(same);
    CHECK(checkBvh(bvh.nodes, bvh.indices, same, iota(same.size()), kInstanceLeafSize, bvh.depth) == "");
    CHECK(bvh.depth <= 10); // median splits: ceil(log2(1000 / 2)) levels
}

TEST_CASE("depth bound: SAH falls back to median splits and the tree stays valid", "[bvh]") {
    // Geometrically growing triangles make SAH peel off the largest ones, giving a deep tree
    // (43 levels unbounded); bounds below that must force median splits without breaking anything.
    Mesh deep;
    for (int i = 0; i < 300; ++i) {
        float s = std::pow(1.3f, float(i)) * 1e-10f;
        addTriangle(deep, glm::vec3(s, 0, 0), glm::vec3(2 * s, s, 0), glm::vec3(s, s, s));
    }
    TriangleBvh natural = buildTriangleBvh(deep);
    INFO("unbounded depth " << natural.depth);
    CHECK(checkTriangleBvh(deep, natural) == "");
    CHECK(natural.depth > 24);
    for (uint32_t bound : {24u, 12u, 7u}) {
        TriangleBvh bounded = buildTriangleBvh(deep, bound);
        INFO("bound " << bound << ", depth " << bounded.depth);
        CHECK(bounded.depth <= bound);
        CHECK(checkBvh(bounded.nodes, bounded.triangleOrder, triangleBoxes(deep), iota(300), kTriangleLeafSize,
                       bounded.depth) == "");
    }
    CHECK_THROWS_AS(buildTriangleBvh(deep, 6), Error); // 300 triangles need 7 median levels

    std::vector<Aabb> boxes;
    Rng boxRng(17);
    for (int i = 0; i < 1000; ++i) {
        glm::vec3 c = randomVec(boxRng, -50, 50);
        boxes.push_back(Aabb{c - glm::vec3(1.0f), c + glm::vec3(1.0f)});
    }
    InstanceBvh instances = buildInstanceBvh(boxes, 9);
    CHECK(instances.depth <= 9);
    CHECK(checkBvh(instances.nodes, instances.indices, boxes, iota(1000), kInstanceLeafSize, instances.depth) == "");
}

TEST_CASE("depth-bounded trees trace like brute force", "[bvh]") {
    Rng rng(31);
    for (Soup kind : {Soup::Random, Soup::Mixed}) {
        Mesh m = makeSoup(rng, 5000, kind);
        TriangleBvh bvh = buildTriangleBvh(m, 12); // unbounded SAH goes deeper than 12 here
        REQUIRE(checkTriangleBvh(m, bvh) == "");
        GeometryBuffers g;
        g.positions = m.positions;
        g.normals = m.normals;
        for (uint32_t original : bvh.triangleOrder) g.triangles.push_back(m.triangles[original]);
        g.meshNodes = bvh.nodes;
        g.meshes.push_back(gpu::GpuMesh{0, 0, uint32_t(m.triangles.size()), uint32_t(m.positions.size())});
        g.meshBounds.push_back(Aabb{bvh.nodes[0].lo, bvh.nodes[0].hi});
        CpuTraceScene scene = CpuTraceScene::fromBuffers(std::move(g), {makeGpuInstance(glm::mat4(1.0f), 0, 1)});
        Tally tally = traceAgainstBruteForce(rng, scene, 300, false);
        INFO(soupName(kind) << ": depth " << bvh.depth << " (unbounded " << buildTriangleBvh(m).depth << "), "
                            << tally.hits << " hits; first failure: " << tally.first);
        CHECK(buildTriangleBvh(m).depth > 12);
        CHECK(tally.failures == 0);
    }
}

// ================================================================ traversal vs brute force

TEST_CASE("single-mesh traversal equals brute force on random soups and rays", "[bvh]") {
    Rng rng(2024);
    for (Soup kind : {Soup::Random, Soup::Mixed, Soup::SameCentroid, Soup::Identical})
        for (uint32_t n : {1u, 2u, 3u, 5u, 9u, 33u, 100u, 400u, 1500u, 5000u}) {
            Mesh m = makeSoup(rng, n, kind);
            CpuTraceScene scene = singleMeshScene(m);
            uint32_t rays = std::clamp(300000u / n, 150u, 2000u);
            Tally tally = traceAgainstBruteForce(rng, scene, rays, false);
            INFO(soupName(kind) << " soup of " << n << " triangles: " << tally.rays << " rays, " << tally.hits
                                << " hits, " << tally.ties << " ties; first failure: " << tally.first);
            CHECK(tally.failures == 0);
            CHECK(tally.hits > 0);
        }
}

TEST_CASE("two-level traversal equals brute force with transforms and cull masks", "[bvh]") {
    Rng rng(777);
    std::vector<Mesh> meshes{makeSoup(rng, 60, Soup::Random), makeSoup(rng, 250, Soup::Mixed), makeClosedMesh(3),
                             Mesh{}, makeSoup(rng, 40, Soup::SameCentroid)};
    // Instance masks of triangle entries only: MASK_HYBRID_PROCEDURAL marks SDF volumes, which
    // the traversal hands to intersectProceduralEntry instead of a mesh BVH.
    const uint32_t masks[] = {gpu::MASK_TRIANGLE_OBJECT, gpu::MASK_HYBRID_TRIANGLES, 0x08u, 0x3u};
    for (uint32_t count : {1u, 2u, 3u, 8u, 30u}) {
        std::vector<gpu::GpuInstance> instances;
        for (uint32_t i = 0; i < count; ++i)
            instances.push_back(makeGpuInstance(randomTransform(rng, 15.0f), below(rng, uint32_t(meshes.size())),
                                                masks[below(rng, 4)]));
        CpuTraceScene scene(meshes, instances);
        CHECK(checkBvh(scene.instanceBvh().nodes, scene.instanceBvh().indices, [&] {
                  std::vector<Aabb> boxes;
                  for (const auto& inst : instances)
                      boxes.push_back(instanceWorldBounds(inst.worldFromObject, scene.geometry().meshBounds[inst.meshIndex]));
                  return boxes;
              }(), [&] {
                  std::vector<uint32_t> ids;
                  for (uint32_t i = 0; i < count; ++i)
                      if (scene.geometry().meshes[instances[i].meshIndex].triangleCount > 0) ids.push_back(i);
                  return ids;
              }(), kInstanceLeafSize, scene.instanceBvh().depth) == "");
        Tally tally = traceAgainstBruteForce(rng, scene, 1500, true);
        INFO(count << " instances: " << tally.rays << " rays, " << tally.hits << " hits, " << tally.ties
                   << " ties; first failure: " << tally.first);
        CHECK(tally.failures == 0);
    }
}

// First-order float error of a hit computed in world space versus object space: positions
// carry about eps * |coordinates| of error, amplified by grazing incidence (1 / cos) and, for
// barycentrics, divided by the triangle's size.
struct Conditioning {
    float relT, bary;
};

Conditioning conditioning(const Ray& ray, float t, const Tri& tri) {
    constexpr float kEps = 16.0f * std::numeric_limits<float>::epsilon();
    glm::vec3 n = glm::cross(tri[1] - tri[0], tri[2] - tri[0]);
    float cosine = std::max(1e-3f, std::fabs(glm::dot(glm::normalize(n), glm::normalize(ray.direction))));
    glm::vec3 p = ray.origin + t * ray.direction;
    float positionError = kEps * (glm::length(ray.origin) + glm::length(p)) / cosine;
    float size = std::max(glm::length(tri[1] - tri[0]), glm::length(tri[2] - tri[0]));
    float dist = std::max(1e-30f, t * glm::length(ray.direction));
    return Conditioning{1e-5f + positionError / dist, 1e-4f + positionError / size};
}

float minBarycentric(glm::vec2 b) { return std::min(std::min(b.x, b.y), 1.0f - b.x - b.y); }

TEST_CASE("two-level traversal matches world-space brute force", "[bvh]") {
    // The traversal intersects in object space with an unnormalised direction; the hit must be
    // the same world-space point and t as intersecting the transformed triangles directly, up
    // to the rounding of the two transforms (the object-space comparison above is exact).
    Rng rng(4242);
    std::vector<Mesh> meshes{makeSoup(rng, 80, Soup::Random), makeClosedMesh(4)};
    std::vector<gpu::GpuInstance> instances;
    for (uint32_t i = 0; i < 20; ++i)
        instances.push_back(makeGpuInstance(randomTransform(rng, 20.0f), i % 2, (i % 3) == 2 ? 0x08u : 1u << (i % 3)));
    CpuTraceScene scene(meshes, instances);
    std::vector<Tri> world = worldTriangles(scene); // instance-major, triangle order of the buffers
    std::vector<std::pair<uint32_t, uint32_t>> owner;
    for (uint32_t i = 0; i < instances.size(); ++i) {
        const gpu::GpuMesh& mesh = scene.geometry().meshes[instances[i].meshIndex];
        for (uint32_t k = 0; k < mesh.triangleCount; ++k) owner.push_back({i, mesh.triangleOffset + k});
    }
    auto worldTri = [&](uint32_t instance, uint32_t triangle) {
        return world[std::find(owner.begin(), owner.end(), std::make_pair(instance, triangle)) - owner.begin()];
    };
    Aabb bounds = worldBounds(world);
    uint32_t rays = 0, hits = 0, compared = 0, nearEdge = 0, bad = 0;
    std::string first;
    for (; rays < 3000; ++rays) {
        RayCase rc = randomRay(rng, bounds, world);
        uint32_t cull = rays % 4 == 0 ? 0x5u : 0xFFu;
        BruteHit brute;
        brute.t = rc.tMax;
        for (size_t j = 0; j < world.size(); ++j) {
            if ((instances[owner[j].first].mask & cull) == 0) continue;
            float t;
            glm::vec2 b;
            if (gpu::intersectTriangle(rc.ray, world[j][0], world[j][1], world[j][2], rc.tMin, brute.t, t, b))
                brute = BruteHit{true, t, owner[j].first, owner[j].second, b};
        }
        TriangleHit hit;
        bool found = scene.traceClosest(rc.ray, rc.tMin, rc.tMax, cull, hit);
        if (!found && !brute.hit) continue;
        ++hits;
        std::ostringstream m;
        m.precision(9);
        m << "hit " << found << " t " << hit.t << " bary " << hit.barycentrics.x << "," << hit.barycentrics.y
          << " vs world brute " << brute.hit << " t " << brute.t << " bary " << brute.bary.x << "," << brute.bary.y;
        if (found && brute.hit && hit.instanceIndex == brute.instance && hit.triangleIndex == brute.triangle) {
            ++compared;
            Conditioning c = conditioning(rc.ray, brute.t, worldTri(brute.instance, brute.triangle));
            bool tOk = std::fabs(hit.t - brute.t) <= c.relT * brute.t;
            if ((!tOk || glm::length(hit.barycentrics - brute.bary) > c.bary) && bad++ == 0) first = m.str();
            continue;
        }
        // Different outcome: only acceptable where rounding decides, i.e. the ray passes within
        // the error bound of an edge (a third of the aimed rays target vertices and edges
        // exactly), or two triangles are hit at the same t within the error bound.
        bool edge = false, tie = false;
        if (brute.hit) {
            Conditioning c = conditioning(rc.ray, brute.t, worldTri(brute.instance, brute.triangle));
            edge = minBarycentric(brute.bary) < c.bary;
            tie = found && std::fabs(hit.t - brute.t) <= c.relT * brute.t;
        }
        if (found) {
            Conditioning c = conditioning(rc.ray, hit.t, worldTri(hit.instanceIndex, hit.triangleIndex));
            edge = edge || minBarycentric(hit.barycentrics) < c.bary;
        }
        if (edge || tie) ++nearEdge;
        else if (bad++ == 0) first = m.str();
    }
    INFO(rays << " rays, " << hits << " hit by either, " << compared << " same-triangle hits, " << nearEdge
              << " edge/tie differences; first failure: " << first);
    CHECK(bad == 0);
    CHECK(compared > hits * 3 / 4);
    CHECK(nearEdge <= rays / 10);
}

TEST_CASE("zero instances and instances without triangles: every ray misses", "[bvh]") {
    Rng rng(3);
    Mesh soup = makeSoup(rng, 50, Soup::Random);
    CpuTraceScene none({soup}, {});
    CpuTraceScene noMeshes({}, {});
    CpuTraceScene emptyMesh({Mesh{}, soup}, {makeGpuInstance(glm::mat4(1.0f), 0, 0xFF)});
    for (const CpuTraceScene* scene : {&none, &noMeshes, &emptyMesh}) {
        REQUIRE(isEmptyBvh(scene->instanceBvh().nodes));
        for (int r = 0; r < 200; ++r) {
            Ray ray{randomVec(rng, -20, 20), randomUnit(rng)};
            TriangleHit hit;
            CHECK_FALSE(scene->traceClosest(ray, 0.0f, kInf, 0xFFu, hit));
            CHECK(hit.instanceIndex == gpu::BVH_INVALID_INDEX);
            CHECK_FALSE(scene->traceAny(ray, 0.0f, kInf, 0xFFu));
        }
    }
    CHECK_THROWS_AS(CpuTraceScene({soup}, {makeGpuInstance(glm::mat4(1.0f), 1, 0xFF)}), Error);
}

TEST_CASE("geometry buffers concatenate meshes with global indices", "[bvh]") {
    Rng rng(11);
    std::vector<Mesh> meshes{makeSoup(rng, 20, Soup::Mixed), Mesh{}, makeClosedMesh(2)};
    GeometryBuffers g = buildGeometryBuffers(meshes);
    REQUIRE(g.meshes.size() == 3);
    REQUIRE(g.meshBounds.size() == 3);
    CHECK(g.positions.size() == g.normals.size());
    uint32_t vertexBase = 0;
    for (size_t i = 0; i < meshes.size(); ++i) {
        const gpu::GpuMesh& rec = g.meshes[i];
        CHECK(rec.triangleCount == meshes[i].triangles.size());
        CHECK(rec.vertexCount == meshes[i].positions.size());
        // Reordered triangles are a permutation of the mesh's, shifted to global vertex indices.
        std::vector<std::array<uint32_t, 3>> a, b;
        for (const glm::uvec3& t : meshes[i].triangles) a.push_back({t.x + vertexBase, t.y + vertexBase, t.z + vertexBase});
        for (uint32_t k = 0; k < rec.triangleCount; ++k) {
            glm::uvec3 t = g.triangles[rec.triangleOffset + k];
            b.push_back({t.x, t.y, t.z});
        }
        std::sort(a.begin(), a.end());
        std::sort(b.begin(), b.end());
        CHECK(a == b);
        CHECK(g.meshBounds[i].empty() == meshes[i].triangles.empty());
        vertexBase += rec.vertexCount;
    }
    CHECK(gpu::isEmptyBvhRoot(g.meshNodes[g.meshes[1].nodeOffset]));
    gpu::GpuInstance inst = makeGpuInstance(glm::scale(glm::mat4(1.0f), glm::vec3(2.5f)), 0, 1);
    CHECK(std::fabs(inst.scale - 2.5f) < 1e-5f);
}

TEST_CASE("SAH quality: traversal touches a small fraction of 5000 triangles", "[bvh]") {
    Rng rng(8);
    Mesh m;
    for (int i = 0; i < 5000; ++i) { // small triangles spread through a cube, like a real scene
        glm::vec3 c = randomVec(rng, -10, 10);
        addTriangle(m, c + 0.4f * randomVec(rng, -1, 1), c + 0.4f * randomVec(rng, -1, 1), c + 0.4f * randomVec(rng, -1, 1));
    }
    CpuTraceScene scene = singleMeshScene(m);
    CpuTraceScene::threadCounters() = {};
    const uint32_t rays = 2000;
    for (uint32_t r = 0; r < rays; ++r) {
        Ray ray{randomVec(rng, -15, 15), randomUnit(rng)};
        TriangleHit hit;
        scene.traceClosest(ray, 0.0f, kInf, 0xFFu, hit);
    }
    CpuTraceScene::Counters c = CpuTraceScene::threadCounters();
    double trianglesPerRay = double(c.triangles) / rays, nodesPerRay = double(c.meshNodes) / rays;
    INFO("per ray: " << trianglesPerRay << " triangle tests, " << nodesPerRay << " node fetches");
    CHECK(trianglesPerRay < 250.0); // brute force: 5000
    CHECK(nodesPerRay < 1000.0);
}

TEST_CASE("bvh_traversal.h compiles as GLSL", "[bvh][glsl]") {
    test::requireCompilesAsGlsl("trace", R"(#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_scalar_block_layout : require
#include "gpu_types.h"
layout(local_size_x = 64) in;
layout(scalar, binding = 0) readonly buffer A { BvhNode instanceNodes[]; };
layout(scalar, binding = 1) readonly buffer B { uint instanceIndices[]; };
layout(scalar, binding = 2) readonly buffer C { GpuInstance instances[]; };
layout(scalar, binding = 3) readonly buffer D { GpuMesh meshes[]; };
layout(scalar, binding = 4) readonly buffer E { BvhNode meshNodes[]; };
layout(scalar, binding = 5) readonly buffer F { uvec3 triangles[]; };
layout(scalar, binding = 6) readonly buffer G { vec3 positions[]; };
layout(scalar, binding = 7) writeonly buffer H { vec4 results[]; };
BvhNode fetchInstanceNode(uint i) { return instanceNodes[i]; }
uint fetchInstanceIndex(uint i) { return instanceIndices[i]; }
GpuInstance fetchInstance(uint i) { return instances[i]; }
GpuBlendRegion fetchBlendRegion(uint i) { GpuBlendRegion r; r.lo = vec3(0.0); r.hi = vec3(0.0); r.entry = 0u; r.count = 0u; for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) r.ids[k] = 0u; r.cellOrigin = vec3(0.0f); r.cellMasks = 0u; r.cellSize = vec3(1.0f); r.cellDims = 0u; return r; }
uint fetchBlendCellWord(uint) { return 0u; }
GpuMesh fetchMesh(uint i) { return meshes[i]; }
BvhNode fetchMeshNode(uint i) { return meshNodes[i]; }
uvec3 fetchTriangle(uint i) { return triangles[i]; }
vec3 fetchPosition(uint i) { return positions[i]; }
#include "bvh_traversal.h"
// This test has no SDF entries; every includer defines the procedural hook.
bool intersectProceduralEntry(uint entry, uint region, Ray worldRay, float tMin, float tMax, out float tHit) {
    tHit = tMax;
    return false;
}
void main() {
    Ray ray;
    ray.origin = vec3(float(gl_GlobalInvocationID.x), 0.0, -5.0);
    ray.direction = vec3(0.0, 0.0, 1.0);
    TriangleHit hit;
    bool h = traceClosest(ray, 0.0, 1e30, 0xFFu, hit);
    bool s = traceAny(ray, 0.0, 1e30, 0xFFu);
    results[gl_GlobalInvocationID.x] = vec4(h ? hit.t : -1.0, hit.barycentrics, s ? float(hit.triangleIndex) : 0.0);
}
)");
}
