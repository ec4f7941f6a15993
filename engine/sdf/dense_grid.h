// Dense grid of signed distances over the model cube [-0.5, 0.5]^3 in object space. The layout
// is the one uploaded to the GPU (GpuSdfObject in shaders_glsl/shared/gpu_types.h): value
// (x, y, z) belongs to the voxel centre -0.5 + (i + 0.5) / n per axis and is stored at
// (z * n + y) * n + x. Distances are in object units, negative inside.
#pragma once

#include "core/math.h"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace meldrt {

struct DenseGrid {
    uint32_t resolution = 0;   // n: voxels per axis
    std::vector<float> values; // n^3 values, x fastest

    // True when values holds exactly resolution^3 entries and resolution > 0.
    bool valid() const;
    float voxelSize() const { return 1.0f / float(resolution); }
    // Object-space position of voxel (x, y, z)'s centre.
    glm::vec3 centre(uint32_t x, uint32_t y, uint32_t z) const;
    size_t index(uint32_t x, uint32_t y, uint32_t z) const {
        return (size_t(z) * resolution + y) * resolution + x;
    }
    // Unchecked (like operator[]): x, y, z < resolution.
    float at(uint32_t x, uint32_t y, uint32_t z) const { return values[index(x, y, z)]; }
    float& at(uint32_t x, uint32_t y, uint32_t z) { return values[index(x, y, z)]; }

    // Trilinear interpolation between voxel centres, as the GPU samples the grid; p is clamped
    // to the box spanned by the outermost voxel centres. Throws Error on an invalid grid.
    float sample(const glm::vec3& p) const;
};

} // namespace meldrt
