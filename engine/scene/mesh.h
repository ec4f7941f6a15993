// Triangle mesh as used by every backend: indexed positions with per-vertex normals.
#pragma once

#include "core/math.h"

#include <cstdint>
#include <vector>

namespace meldrt {

struct Mesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;    // one unit normal per position
    std::vector<glm::uvec3> triangles; // indices into positions

    Aabb bounds() const {
        Aabb b;
        for (const glm::vec3& p : positions) b.expand(p);
        return b;
    }
};

} // namespace meldrt
