// The scene's static field data as the GPU and the C++ reference read it: one GpuSdfObject per
// scene object and every mesh object's dense grids concatenated into one value array.
#pragma once

#include "scene/scene.h"
#include "shared/gpu_types.h"

#include <filesystem>
#include <vector>

namespace meldrt {

// Resolution of the SDF-only baseline's grids (the thesis's 256^3).
inline constexpr uint32_t kFineGridResolution = 256;

struct SdfSceneData {
    std::vector<gpu::GpuSdfObject> objects; // per scene object
    std::vector<float> gridValues;          // coarse and/or fine grids of mesh objects
    uint64_t coarseBytes = 0;               // bytes of coarse grids in gridValues
    uint64_t fineBytes = 0;                 // bytes of fine grids in gridValues
};

struct SdfGridNeeds {
    bool coarse = false; // hybrid pipelines: each object's sdf.resolution
    bool fine = false;   // SDF-only baseline: kFineGridResolution
};

// Narrow band (object units) of a mesh grid at this resolution: it must reach past the model
// cube's 0.1 padding; beyond it OpenVDB's clamped value is still a safe (under-estimating)
// sphere-tracing step. Part of the grid's cache key.
// The shaders' SDF_KIND_* of a hybrid object's field: its primitive, or SDF_KIND_GRID for a mesh.
uint32_t sdfPrimitiveKind(Primitive p);

float sdfGridBand(uint32_t resolution);

// Builds (or loads from the cache in cacheDir) the grids the pipelines need. Primitives get
// their analytic kind and no grid.
SdfSceneData buildSdfSceneData(const Scene& scene, const SdfGridNeeds& needs, const std::filesystem::path& cacheDir);

} // namespace meldrt
