// DenseGrid helpers (see dense_grid.h).
#include "sdf/dense_grid.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>

namespace meldrt {
namespace {

// Voxel-centre coordinate of p along one axis (centre i sits at i), clamped to [0, n - 1], split
// into the lower cell index and the fraction towards the next one. The lower index stops at
// n - 2 so that i0 + 1 stays in range; the fraction is then 1 at the last centre. NaN goes to
// the first centre rather than into an undefined float-to-integer conversion.
void cellAndFraction(float p, uint32_t n, uint32_t& i0, float& t) {
    float u = (p + 0.5f) * float(n) - 0.5f;
    u = u > 0.0f ? std::min(u, float(n - 1)) : 0.0f;
    i0 = std::min(uint32_t(u), n - 2);
    t = u - float(i0);
}

} // namespace

bool DenseGrid::valid() const {
    return resolution > 0 && values.size() == size_t(resolution) * resolution * resolution;
}

glm::vec3 DenseGrid::centre(uint32_t x, uint32_t y, uint32_t z) const {
    const float h = voxelSize();
    return glm::vec3(-0.5f) + (glm::vec3(float(x), float(y), float(z)) + 0.5f) * h;
}

float DenseGrid::sample(const glm::vec3& p) const {
    if (!valid()) throw Error("DenseGrid::sample: grid is empty or its value count does not match its resolution");
    if (resolution == 1) return values[0]; // one centre: nothing to interpolate between
    uint32_t i[3];
    float t[3];
    for (int a = 0; a < 3; ++a) cellAndFraction(p[a], resolution, i[a], t[a]);
    float c[2][2];
    for (uint32_t dz = 0; dz < 2; ++dz)
        for (uint32_t dy = 0; dy < 2; ++dy) {
            const float v0 = at(i[0], i[1] + dy, i[2] + dz), v1 = at(i[0] + 1, i[1] + dy, i[2] + dz);
            c[dz][dy] = v0 + (v1 - v0) * t[0];
        }
    const float c0 = c[0][0] + (c[0][1] - c[0][0]) * t[1];
    const float c1 = c[1][0] + (c[1][1] - c[1][0]) * t[1];
    return c0 + (c1 - c0) * t[2];
}

} // namespace meldrt
