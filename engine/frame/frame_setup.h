// CPU-side preparation of one frame, shared by both GPU backends and the CPU reference:
// camera constants, the entries the traversal sees (per pipeline), the instance BVH over them,
// and the blend data (padded bounds, proximity BVH).
#pragma once

#include "accel/cpu_scene_bvh.h"
#include "accel/proximity_bvh.h"
#include "scene/scene.h"
#include "shared/gpu_types.h"
#include "shared/proximity.h"

#include <algorithm>
#include <optional>
#include <vector>

namespace meldrt {

enum class PassKind { Composite, Triangle, Sdf, All };

// Hybrid-B brick refresh: only the bricks whose blended values can have changed since the last
// frame (default), or every brick of every instance every frame (the thesis's scheme).
enum class BrickUpdate { Incremental, Full };

const char* toString(BrickUpdate mode);

// Where the hybrids do SDF work. Selective (default): only inside blend regions
// (blend_regions.h); elsewhere a hybrid instance is its triangles, seen as ordinary triangles.
// Thesis: the thesis's scheme, for comparison: Hybrid-A sphere-traces every hybrid instance's
// whole padded box.
enum class HybridScheme { Selective, Thesis };

const char* toString(HybridScheme scheme);

struct BlendRegionStats {
    uint32_t entriesBlending = 0; // procedural entries with a neighbour in their contributor list
    uint32_t regions = 0;
    uint64_t cellsTested = 0;
    uint64_t cellsKept = 0;       // finest octree cells in regions
    uint32_t depthMin = 0, depthMax = 0; // octree depths of the blending entries (0, 0: none)

    // Widens the depth range [min, max] by [lo, hi]; (0, 0) is an empty range either way.
    static void widenDepths(uint32_t& min, uint32_t& max, uint32_t lo, uint32_t hi) {
        if (hi == 0) return;
        min = max == 0 ? lo : std::min(min, lo);
        max = std::max(max, hi);
    }
    double cpuMs = 0.0;
};

class BlendRegionFinder;

const char* toString(PassKind pass);

struct FrameDesc {
    uint32_t width = 0;
    uint32_t height = 0;
    float timeS = 0.0f;
    PipelineKind pipeline = PipelineKind::Triangle;
    bool fineGrids = true; // SdfOnly: the 256^3 baseline grids; false: the coarse grids (a hybrid's sdf pass)
    BrickUpdate brickUpdate = BrickUpdate::Incremental; // HybridB only
    HybridScheme scheme = HybridScheme::Selective;      // HybridA and HybridB
    bool brickSdfOnly = false; // HybridB: the brick-set SDF alone (its sdf pass), no triangles or composition
    // HybridA, selective scheme: the blend regions' octree depth, 0 for one per instance from its
    // size in the image (BlendRegionFinder::autoDepth).
    uint32_t regionDepth = 0;
    std::optional<Camera> camera; // overrides the scene's camera (the demo's interactive camera)
};

// The frame of one stage of base's pipeline, as `meldrt render --pass` and the demo's pass views
// show it: Composite is base itself; Triangle the triangle pipeline; Sdf the SDF alone, which is
// Hybrid-B's brick set (brickSdfOnly), the SDF-only pipeline on the coarse grids for Hybrid-A,
// and on the fine 256^3 grids for SDF-only itself and for the triangle pipeline (which has no
// field of its own: the baseline). PassKind::All is several frames (the CLI's contact sheet).
FrameDesc passFrame(const FrameDesc& base, PassKind pass);

// Which grids a frame samples: fine for the SDF-only baseline, coarse for the hybrid pipelines.
bool needsFineGrids(const FrameDesc& desc);
bool needsCoarseGrids(const FrameDesc& desc);

// Composition thresholds (world units): the scene's, else 0.6 and 2 coarse voxels of the
// smallest coarse resolution among hybrid mesh objects (64 when there are none), at scale 1.
float compositionLower(const Scene& scene);
float compositionUpper(const Scene& scene);

// Everything that changes per frame, ready for upload. "Entries" are what a TLAS would hold:
// a triangle entry per instance seen through its mesh, a procedural entry (mask
// MASK_HYBRID_PROCEDURAL) per hybrid instance seen through its field.
struct FrameData {
    gpu::FrameConstants constants{};
    std::vector<gpu::GpuInstance> entries;
    std::vector<uint32_t> entryInstance;  // scene instance of each entry
    InstanceBvh entryBvh;
    std::vector<gpu::GpuBox> entryBounds; // padded world bounds of procedural entries (empty otherwise)
    ProximityBvh proximity;               // over the procedural entries' padded bounds
    // Per entry, its contributors as the shaders gather them (entryContributorLists): the one
    // list per frame that the region search, the brick scheduler and rt's entry records use.
    std::vector<gpu::ContributorList> contributors;
    // Selective scheme: the blend regions. The instance BVH then holds the non-procedural
    // entries and the regions (slots with ENTRY_REGION_BIT), and the TLAS one world-space BLAS
    // of the region boxes; procedural entries only carry fields and contributors.
    std::vector<gpu::GpuBlendRegion> regions;
    std::vector<uint32_t> regionCells; // their cell masks (GpuBlendRegion::cellMasks)
    BlendRegionStats regionStats;
    double instanceBvhMs = 0.0;           // host time of the two builds, for the benchmark
    double proximityMs = 0.0;             // the proximity BVH and the contributor lists
};

gpu::FrameConstants makeFrameConstants(const Scene& scene, const FrameDesc& desc);

// proceduralBoxes: Hybrid-B only, per object the object-space box of its bricks (the entry's
// bounds in the instance BVH must hold every brick). regions: the finder over the scene's coarse
// fields, needed by frames that use blend regions (usesBlendRegions).
FrameData prepareFrame(const Scene& scene, const GeometryBuffers& geometry, const FrameDesc& desc,
                       const std::vector<Aabb>* proceduralBoxes = nullptr, const BlendRegionFinder* regions = nullptr);

bool usesBlendRegions(const FrameDesc& desc);

// Per entry, its contributors as the shaders gather them (gatherContributors over the frame's
// proximity BVH and entry bounds), for the procedural entries; count 0 for the others.
std::vector<gpu::ContributorList> entryContributorLists(const FrameData& frame);

// Appends an entry record (proximity.h's entryRecordContributors reads it) to the rt backend's
// entry-record buffer: the contributor list, then `bricks` (selective Hybrid-B: within the
// entry's object, one per primitive of its BLAS; empty otherwise).
void appendEntryRecord(std::vector<uint32_t>& buffer, const gpu::ContributorList& list, const std::vector<uint32_t>& bricks);

// The object-space box a procedural entry's BLAS must cover: the model cube padded by the
// largest blend padding (radius / scale) over the object's instances.
Aabb proceduralObjectBox(const Scene& scene, uint32_t objectIndex);

} // namespace meldrt
