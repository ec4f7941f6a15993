// GpuSdfObject tables for tests of the shared SDF code.
#pragma once

#include "shared/gpu_types.h"

#include <vector>

namespace meldrt::test {

// objectIndex == kind: object k has kind k (the grid object, kind SDF_KIND_GRID, has no grid).
inline std::vector<gpu::GpuSdfObject> kindObjects() {
    std::vector<gpu::GpuSdfObject> objects;
    for (uint32_t kind = 0; kind <= gpu::SDF_KIND_TORUS; ++kind) {
        gpu::GpuSdfObject o{};
        o.kind = kind;
        objects.push_back(o);
    }
    return objects;
}

} // namespace meldrt::test
