// Blend regions, per frame (the selective hybrid scheme): for each hybrid instance, the boxes of
// world space where blending can change its surface (see shaders_glsl/shared/blend_regions.h for
// what a region promises and why its reach suffices). This is the one place that decides where
// SDF work happens: outside its regions an instance is its triangles.
//
// How they are found. The instance's padded box is subdivided as an octree. A cell is dropped as
// soon as its Lipschitz bounds show that fewer than two contributors come within reach of it, or
// that the blended surface cannot lie within `band` of it: with the cell's centre c and world
// half-diagonal h, a field f with Lipschitz constant L lies in [f(c) - L h, f(c) + L h] over the
// cell. Cells kept at the finest level are merged into boxes (connected groups, then
// overlapping boxes), clipped to the padded box; each box keeps the grid of its kept cells
// (GpuBlendRegion's cell masks), so the trace confines SDF work to those cells.
//
// Lipschitz constants. Primitives are exact distances: 1. A grid's trilinear interpolant has, in
// each voxel, partial derivatives bounded by the largest difference along that axis over the
// voxel's four edges, divided by the voxel size; the field outside the voxel centres' span
// (sdf_field.h's sampleGrid) adds a 1-Lipschitz term. So L = max(1, max over voxels of the norm
// of those three bounds), measured from the grid values themselves, sign errors included.
// Uniform scale leaves it unchanged (world distance and world length scale alike).
#pragma once

#include "frame/frame_setup.h"
#include "io/aov_image.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/proximity.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace meldrt {

// Lipschitz constant of a grid of resolution n (values in z, y, x order): see above.
float gridLipschitz(const float* values, uint32_t n);

// The same bound per block of kBlockVoxels^3 voxels, so one bad voxel (a sign flip, the edge of
// the narrow band) only widens the bounds near it.
class GridLipschitzBlocks {
public:
    static constexpr uint32_t kBlockVoxels = 4;
    GridLipschitzBlocks() = default;
    GridLipschitzBlocks(const float* values, uint32_t n);
    // Over every voxel that an object-space box [lo, hi] touches (clamped to the grid, where the
    // field outside it takes its values from), at least 1.
    float over(const glm::vec3& lo, const glm::vec3& hi) const;
    float max() const { return values_.empty() ? 1.0f : *std::max_element(values_.begin(), values_.end()); }

private:
    // Window maxima: for spans (sx, sy, sz) of up to kWindow blocks, the maximum over the
    // window of that span starting at each block, so the usual query (a cell's ball spans 1-3
    // blocks per axis) is one read; wider ones walk values_. The same answer either way.
    static constexpr uint32_t kWindow = 3;
    uint32_t n_ = 0, blocks_ = 0;
    std::vector<float> values_;
    std::vector<float> windows_; // [sz - 1][sy - 1][sx - 1][block z][block y][block x]
};

// A view of where SDF work happens (the demo's "regions" pass): every pixel whose primary ray
// (FrameConstants fc) crosses a kept cell of a blend region before its hit is tinted orange,
// more where the hit itself lies in one; the rest is left as rendered. cells: the regions'
// cell masks (FrameData::regionCells).
void tintBlendRegions(AovImage& image, const gpu::FrameConstants& fc, const std::vector<gpu::GpuBlendRegion>& regions,
                      const std::vector<uint32_t>& cells);

// The fraction of the image's pixels whose primary ray crosses a kept cell of a blend region
// before its hit.
double regionPixelShare(const AovImage& image, const gpu::FrameConstants& fc, const std::vector<gpu::GpuBlendRegion>& regions,
                        const std::vector<uint32_t>& cells);

class BlendRegionFinder {
public:
    // objects and gridValues: the scene's SDF data (SdfSceneData); only the coarse grids are kept.
    BlendRegionFinder(const std::vector<gpu::GpuSdfObject>& objects, const std::vector<float>& gridValues);

    // The regions of every procedural entry of the frame (entries, entryBounds and proximity
    // must be those of prepareFrame), in entry order. Entries are searched on all hardware
    // threads, and an entry whose inputs (box, contributors and their transforms, blend) are
    // those of the last call reuses its result, so a static scene searches once. Not for
    // concurrent calls on one finder. band: world half-width around the blended
    // surface that the regions must hold (compositionLower: far more than the sphere tracer's
    // tolerance). depth: octree levels below the padded box (4: cells of 1/16 of it), or
    // kAutoDepth: per entry, from its size in the image (autoDepth).
    // cells: set to the regions' cell masks (GpuBlendRegion::cellMasks indexes it).
    std::vector<gpu::GpuBlendRegion> find(const FrameData& frame, float band, std::vector<uint32_t>& cells,
                                          uint32_t depth = kAutoDepth, BlendRegionStats* stats = nullptr) const;

    // The octree depth for an entry of padded world box `box` in the frame's image: the finest
    // level, between kMinAutoDepth and kMaxAutoDepth, whose cells still span kCellPixels pixels
    // of the box's extent on screen (its projected bounding rectangle, clipped to the image; a
    // box reaching behind the camera counts as filling it). Why a screen size: finer cells
    // save sphere-tracing steps in proportion to the rays that cross them, while the search
    // costs 3-4x more per level whatever the image size (measured on the bench grid at 64
    // instances, lavapipe: depth 5 over 4 pays at 960x540, about 120 pixels per instance, and
    // not at 480x270). Every depth gives conservative regions; only the cost changes.
    static uint32_t autoDepth(const gpu::FrameConstants& fc, const gpu::GpuBox& box);

    // One entry's search, with its contributor list (gatherContributors(e)): appends its regions
    // to `regions` and their cell masks to `cells` (cellMasks relocated to it), and adds to the
    // statistics.
    void findEntry(const FrameData& frame, uint32_t entry, const gpu::ContributorList& list, float band, uint32_t depth,
                   BlendRegionStats& stats, std::vector<gpu::GpuBlendRegion>& regions,
                   std::vector<uint32_t>& cells) const;

    // Hybrid-B: the same test on the entry's bricks instead of an octree over its padded box.
    // brickBoxes: the object-space boxes of its object's bricks; keep: on entry 1 for the bricks
    // to test (the scheduler's candidates), 0 for the others; on return 1 only for the bricks
    // that can hold a point where the blend differs from the union within `band` (world units)
    // of 0, found by testing each brick's box and then up to `levels` octree levels below it (a
    // brick is dropped when every sub-box fails). The scheduler calls it entry by entry, so that
    // a scene over the slot budget stops at the first instance past it.
    // The test runs in the entry's object space on the fields the update pass blends: each
    // contributor through its pose (poses: the entry's GpuBrickPoses, brick_update.h), and per
    // brick only the contributors whose boxes reach it (reach: bit k for list entry k, as the
    // scheduler gives the update). So a brick's answer depends on those poses alone, and a brick
    // whose reaching contributors kept their poses since the last call keeps its answer (a
    // static scene, or a group moving rigidly, tests nothing again).
    // masks: set per brick to the contributors (bit k: list entry k) that can change the blend
    // anywhere on the brick's texels; the others are exact no-ops
    // there, so the update may leave them out. All bits for a dropped brick.
    void findBricks(const FrameData& frame, uint32_t entry, const gpu::ContributorList& list,
                    const gpu::GpuBrickPoses& poses, float band, const std::vector<Aabb>& brickBoxes,
                    const std::vector<uint8_t>& reach, uint32_t levels, BlendRegionStats& stats,
                    std::vector<uint8_t>& keep, std::vector<uint8_t>& masks) const;

    // Sizes the per-entry cache for a frame of `entries` entries, so that findEntry/findBricks
    // calls for distinct entries may run on several threads.
    void reserve(size_t entries) const {
        if (cache_.size() < entries) cache_.resize(entries);
    }

    float lipschitz(uint32_t objectIndex) const { return lipschitz_.at(objectIndex); }
    const CpuSdfData& fields() const { return data_; }

    static constexpr uint32_t kAutoDepth = 0;
    static constexpr uint32_t kMinAutoDepth = 2, kMaxAutoDepth = 5;
    static constexpr float kCellPixels = 3.0f;
    // Levels below a brick (9^3 voxels): sub-boxes of 1.125 voxels, so a brick is kept only where
    // the blended surface can come within about L voxels of it (L: the Lipschitz bound). On the
    // bench grid (64 animated instances, t = 0.5 s) 2 levels kept 13998 bricks, 3 keep 12637 and
    // 4 would keep 11649, of which about 10900 hold a root; each level costs more search than
    // the update it saves past 3.
    static constexpr uint32_t kBrickLevels = 3;
    static constexpr uint32_t kMaxDepth = 8;

private:
    // What one entry's search depends on: its box, its contributors (ids, objects, transforms)
    // and the blend. An entry whose inputs are unchanged since the last frame (all of a static
    // scene's) reuses its result.
    struct EntryInputs {
        gpu::GpuBox bounds{};
        uint32_t op = 0, depth = 0;
        float radius = 0.0f, band = 0.0f;
        std::vector<uint32_t> ids, objects;
        std::vector<glm::mat4> transforms;
        bool operator==(const EntryInputs& o) const;
    };
    struct EntryResult {
        bool valid = false;
        EntryInputs inputs;
        std::vector<gpu::GpuBlendRegion> regions; // cellMasks relative to `cells`
        std::vector<uint32_t> cells;
        // findBricks: what its answers depend on (list, poses, blend, levels), then per brick the
        // candidates, reaches and answers of the last call.
        bool bricksValid = false;
        uint32_t brickLevels = 0, brickOp = 0;
        float brickRadius = 0.0f, brickBand = 0.0f;
        std::vector<uint32_t> brickIds, brickObjects;
        std::vector<gpu::GpuBrickPose> brickPoses;
        std::vector<uint8_t> bricksIn, bricksReach, bricksOut, bricksMasks;
    };

    CpuSdfData data_; // coarse grids only (fine resolutions cleared)
    std::vector<float> lipschitz_;
    std::vector<GridLipschitzBlocks> blocks_;
    mutable std::vector<EntryResult> cache_; // per entry index; each written by one thread

    EntryInputs inputsOf(const FrameData& frame, uint32_t entry, const gpu::ContributorList& list, float band,
                         uint32_t depth) const;

    void search(const FrameData& frame, uint32_t entry, const gpu::ContributorList& list, float band, uint32_t depth,
                BlendRegionStats& stats, EntryResult& out) const;
};

} // namespace meldrt
