// Resource budgets: what a scene will need (host memory, device memory, field samples to build,
// overlapping instances per ray) for the pipelines a run renders, computed from the scene alone
// before anything large is allocated, and checked against this machine's limits. A scene over a
// budget is an input error (exit 2) that names the quantity, the field and both sizes, never a
// std::bad_alloc or a Vulkan out-of-memory error half-way through.
#pragma once

#include "scene/scene.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace meldrt {

// Limits a run must stay within. deviceBytes comes from the Vulkan device (Context); the other
// defaults hold on every machine.
struct ResourceLimits {
    uint64_t hostBytes = 0;            // 0: hostMemoryLimit()
    uint64_t deviceBytes = 0;          // 0: no device check (CPU-only callers)
    bool deviceIsHost = false;         // a CPU device (lavapipe): device memory is host memory too
    uint64_t buildSamples = 1ull << 28; // field evaluations to build Hybrid-B brick lattices
    uint64_t gridBuildVoxels = 1ull << 28; // voxels of mesh grids not in the cache (OpenVDB builds
                                           // about 3 M voxels/s on one core: ~100 s at the limit)
    uint32_t maxOverlap = 64;          // hybrid instances whose padded boxes hold one instance's centre
    uint32_t maxLatticeBricksPerAxis = 1023; // GpuBrick::coord has 10 bits per axis
};

// 3/4 of physical memory, or MELDRT_HOST_MEMORY_LIMIT_MB when set (a positive integer).
uint64_t hostMemoryLimit();

// The environment variable `name` as MiB, in bytes; 0 when unset. Throws InputError(name) when
// it is not a positive integer.
uint64_t megabytesFromEnvironment(const char* name);

// What a run renders: every pipeline it will use (a --pass all run uses several), one image size.
struct ResourceRequest {
    std::vector<PipelineKind> pipelines;
    bool coarseGrids = false; // each object's sdf.resolution grids (needsCoarseGrids of a frame)
    bool fineGrids = false;   // the SDF-only baseline's 256^3 grids (needsFineGrids of a frame)
    uint32_t width = 0, height = 0;
    uint32_t images = 1;    // frames held at once on the host (a contact sheet holds all)
    bool rt = false;        // ray-tracing backend: acceleration structures on the device
    std::filesystem::path cacheDir; // the SDF grid cache: grids found there cost no build time
};

// One line of the estimate.
struct ResourceItem {
    std::string quantity;   // "SDF grids", "Hybrid-B brick lattices", ...
    std::string field;      // the scene field that controls it, for the message
    std::string detail;     // what the size comes from ("3 grids of 256^3 floats")
    uint64_t hostBytes = 0;
    uint64_t deviceBytes = 0;
    uint64_t samples = 0;   // field evaluations to build it
    uint64_t gridVoxels = 0; // mesh-grid voxels to build (grids missing from the cache)
};

struct ResourceEstimate {
    std::vector<ResourceItem> items;
    uint64_t total(uint64_t ResourceItem::*field) const; // summed over items
    uint64_t hostBytes() const { return total(&ResourceItem::hostBytes); }
    uint64_t deviceBytes() const { return total(&ResourceItem::deviceBytes); }
    uint64_t samples() const { return total(&ResourceItem::samples); }
    uint64_t gridVoxels() const { return total(&ResourceItem::gridVoxels); }
};

// Throws ResourceError (exit 2, naming field and sizes) for parameters no budget can hold: a
// Hybrid-B lattice past maxLatticeBricksPerAxis, too many stacked hybrid instances.
ResourceEstimate estimateResources(const Scene& scene, const ResourceRequest& request, const ResourceLimits& limits);

// Throws ResourceError naming the quantity over budget (the largest contributor), both sizes
// and the field that controls it.
void checkResources(const Scene& scene, const ResourceRequest& request, const ResourceLimits& limits);

// "1.5 GiB", "340 MiB", "12 KiB", "17 B"
std::string formatBytes(uint64_t bytes);

} // namespace meldrt
