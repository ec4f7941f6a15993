// Generated meshes (see builtin_meshes.h). Surfaces of revolution share one builder with single
// pole vertices and no duplicated seam column, so sphere and capsule are watertight by index;
// the torus wraps both ways; only the box duplicates corners, for its flat normals.
#include "scene/builtin_meshes.h"

#include <glm/gtc/constants.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace meldrt {
namespace {

constexpr uint32_t kSegments = 64;      // around the Y axis
constexpr uint32_t kSphereRings = 32;   // pole to pole
constexpr uint32_t kCapRings = 16;      // pole to equator, per capsule cap
constexpr uint32_t kTorusSegments = 96; // around the ring; finer than the sphere so the
constexpr uint32_t kTorusSides = 48;    // inscribed volume stays well within 1% of 2 pi^2 R r^2

// One ring of a surface of revolution: distance from the axis, height, and the outward normal
// in the (radial, y) plane.
struct Ring {
    float radius;
    float y;
    float normalRadial;
    float normalY;
};

glm::vec3 aroundY(float radial, float y, float angle) {
    return {radial * std::cos(angle), y, radial * std::sin(angle)};
}

// Revolves rings (top to bottom, excluding the poles) around Y and closes both ends with a
// single pole vertex each. With x = r cos a, z = r sin a, the order (upper i, upper i+1, lower i)
// is counter-clockwise seen from outside.
Mesh revolve(const std::vector<Ring>& rings, float topY, float bottomY) {
    Mesh mesh;
    const float step = glm::two_pi<float>() / float(kSegments);
    mesh.positions.push_back({0.0f, topY, 0.0f});
    mesh.normals.push_back({0.0f, 1.0f, 0.0f});
    for (const Ring& ring : rings)
        for (uint32_t i = 0; i < kSegments; ++i) {
            mesh.positions.push_back(aroundY(ring.radius, ring.y, float(i) * step));
            mesh.normals.push_back(glm::normalize(aroundY(ring.normalRadial, ring.normalY, float(i) * step)));
        }
    const uint32_t bottom = uint32_t(mesh.positions.size());
    mesh.positions.push_back({0.0f, bottomY, 0.0f});
    mesh.normals.push_back({0.0f, -1.0f, 0.0f});

    auto at = [](uint32_t ring, uint32_t i) { return 1 + ring * kSegments + i % kSegments; };
    const uint32_t last = uint32_t(rings.size()) - 1;
    for (uint32_t i = 0; i < kSegments; ++i) {
        mesh.triangles.push_back({0, at(0, i + 1), at(0, i)});
        for (uint32_t r = 0; r < last; ++r) {
            mesh.triangles.push_back({at(r, i), at(r, i + 1), at(r + 1, i)});
            mesh.triangles.push_back({at(r, i + 1), at(r + 1, i + 1), at(r + 1, i)});
        }
        mesh.triangles.push_back({at(last, i), at(last, i + 1), bottom});
    }
    return mesh;
}

// A ring on a sphere of the given radius centred at height centreY; theta is the polar angle.
Ring sphereRing(float radius, float centreY, float theta) {
    const float s = std::sin(theta), c = std::cos(theta);
    return {radius * s, centreY + radius * c, s, c};
}

} // namespace

Mesh makePlaneMesh() {
    Mesh mesh;
    mesh.positions = {{-0.5f, 0.0f, -0.5f}, {0.5f, 0.0f, -0.5f}, {0.5f, 0.0f, 0.5f}, {-0.5f, 0.0f, 0.5f}};
    mesh.normals.assign(4, glm::vec3(0.0f, 1.0f, 0.0f));
    // (-z to +z) x (-x to +x) points up: counter-clockwise seen from +Y.
    mesh.triangles = {{0, 3, 2}, {0, 2, 1}};
    return mesh;
}

Mesh makeSphereMesh(float radius) {
    std::vector<Ring> rings;
    for (uint32_t j = 1; j < kSphereRings; ++j)
        rings.push_back(sphereRing(radius, 0.0f, glm::pi<float>() * float(j) / float(kSphereRings)));
    return revolve(rings, radius, -radius);
}

Mesh makeBoxMesh(float halfExtent) {
    Mesh mesh;
    const float h = halfExtent;
    for (int axis = 0; axis < 3; ++axis)
        for (float sign : {1.0f, -1.0f}) {
            glm::vec3 n(0.0f), u(0.0f), v(0.0f);
            n[axis] = sign;
            u[(axis + 1) % 3] = 1.0f;
            v[(axis + 2) % 3] = 1.0f;
            if (sign < 0.0f) std::swap(u, v); // keep u x v == n
            const uint32_t base = uint32_t(mesh.positions.size());
            for (glm::vec2 c : {glm::vec2(-1, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(-1, 1)}) {
                mesh.positions.push_back(h * (n + c.x * u + c.y * v));
                mesh.normals.push_back(n);
            }
            mesh.triangles.push_back({base, base + 1, base + 2});
            mesh.triangles.push_back({base, base + 2, base + 3});
        }
    return mesh;
}

Mesh makeCapsuleMesh(float radius, float halfLength) {
    halfLength = std::max(halfLength, 0.0f); // a negative length would fold the caps into each other
    const float quarter = glm::half_pi<float>();
    std::vector<Ring> rings;
    for (uint32_t k = 1; k <= kCapRings; ++k) // top cap down to its equator at y = +halfLength
        rings.push_back(sphereRing(radius, halfLength, quarter * float(k) / float(kCapRings)));
    // The cylinder is the band between the two equators; with no length they coincide.
    const uint32_t first = halfLength > 0.0f ? 0 : 1;
    for (uint32_t k = first; k < kCapRings; ++k)
        rings.push_back(sphereRing(radius, -halfLength, quarter + quarter * float(k) / float(kCapRings)));
    return revolve(rings, halfLength + radius, -halfLength - radius);
}

Mesh makeTorusMesh(float majorRadius, float minorRadius) {
    Mesh mesh;
    const float ringStep = glm::two_pi<float>() / float(kTorusSegments);
    const float sideStep = glm::two_pi<float>() / float(kTorusSides);
    for (uint32_t i = 0; i < kTorusSegments; ++i)
        for (uint32_t j = 0; j < kTorusSides; ++j) {
            const float a = float(i) * ringStep, b = float(j) * sideStep;
            const glm::vec3 outward = aroundY(std::cos(b), std::sin(b), a);
            mesh.positions.push_back(aroundY(majorRadius, 0.0f, a) + minorRadius * outward);
            mesh.normals.push_back(glm::normalize(outward));
        }
    auto at = [](uint32_t i, uint32_t j) { return (i % kTorusSegments) * kTorusSides + j % kTorusSides; };
    // Around the ring is +z at a = 0 and around the tube is +y there: (j+1) before (i+1) faces out.
    for (uint32_t i = 0; i < kTorusSegments; ++i)
        for (uint32_t j = 0; j < kTorusSides; ++j) {
            mesh.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j)});
            mesh.triangles.push_back({at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)});
        }
    return mesh;
}

} // namespace meldrt
