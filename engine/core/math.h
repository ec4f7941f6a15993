// Small math helpers on top of GLM used by CPU code.
#pragma once

#include <glm/glm.hpp>

#include <algorithm>
#include <limits>

namespace meldrt {

struct Aabb {
    glm::vec3 lo{std::numeric_limits<float>::infinity()};
    glm::vec3 hi{-std::numeric_limits<float>::infinity()};

    void expand(const glm::vec3& p) { lo = glm::min(lo, p); hi = glm::max(hi, p); }
    void expand(const Aabb& b) { lo = glm::min(lo, b.lo); hi = glm::max(hi, b.hi); }
    bool empty() const { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
    glm::vec3 extent() const { return empty() ? glm::vec3(0.0f) : hi - lo; }
    glm::vec3 centre() const { return 0.5f * (lo + hi); }
    float surfaceArea() const {
        glm::vec3 e = extent();
        return 2.0f * (e.x * e.y + e.y * e.z + e.z * e.x);
    }
    int longestAxis() const {
        glm::vec3 e = extent();
        return (e.x >= e.y && e.x >= e.z) ? 0 : (e.y >= e.z ? 1 : 2);
    }
};

// World-space box of an object-space box under an affine transform (conservative).
inline Aabb transformAabb(const glm::mat4& m, const Aabb& b) {
    Aabb out;
    for (int i = 0; i < 8; ++i) {
        glm::vec3 c((i & 1) ? b.hi.x : b.lo.x, (i & 2) ? b.hi.y : b.lo.y, (i & 4) ? b.hi.z : b.lo.z);
        out.expand(glm::vec3(m * glm::vec4(c, 1.0f)));
    }
    return out;
}

} // namespace meldrt
