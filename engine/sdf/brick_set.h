// Hybrid-B brick sets (thesis 3.4.1): each hybrid object's lattice of 9^3-voxel bricks and the
// candidate bricks kept from it, plus the C++ side of brick_trace.h's fetch contract.
#pragma once

#include "accel/bvh.h"
#include "core/math.h"
#include "scene/scene.h"
#include "shared/gpu_types.h"

#include <cstdint>
#include <vector>

namespace meldrt {

// Every object's bricks, concatenated as the GPU reads them.
struct BrickSetData {
    std::vector<gpu::GpuBrickObject> objects; // per scene object (brickCount 0: none)
    std::vector<gpu::GpuBrick> bricks;
    std::vector<gpu::BvhNode> nodes;          // per-object brick BVHs (node indices local to each)
    std::vector<uint32_t> indices;            // their leaf tables (brick indices local to each object)
    std::vector<Aabb> objectBounds;           // per object: union of its brick boxes (empty: none)
    uint32_t latticeCandidates = 0;           // bricks of all lattices, kept or not (for reports)
};

// The padding (object units) a hybrid object's field volume must cover outward of its surface:
// the scene's blend padding (blendPadding in shared/sdf_blend.h: the radius for the quadratic
// form, 2.125 radii for LSE) over the smallest instance scale. Hybrid-A's box
// (proceduralObjectBox) and Hybrid-B's candidate bricks both use it.
float brickPadding(const Scene& scene, uint32_t objectIndex);

// Builds the lattice of every hybrid object and keeps its candidate bricks: those whose own
// (unblended) texel values have min <= padding and max >= 0 (so every voxel with a zero
// crossing and every voxel of the padded band outward of the surface lies in one; blending only
// lowers values, so all-negative bricks stay inside), plus every brick that a mesh triangle's
// box overlaps. The lattice is aligned with the object's coarse grid (texels on
// its sample points) and extended past the grid to cover the padded model cube.
// objects/gridValues: the coarse field data (SdfSceneData) the own field is evaluated from.
BrickSetData buildBrickSet(const Scene& scene, const std::vector<gpu::GpuSdfObject>& objects,
                           const std::vector<float>& gridValues);

// The own field of object `objectIndex` at every texel of brick `brick` (object units), in
// brickTexelIndex order for slot 0. Used for tests and reports.
std::vector<float> brickOwnValues(const BrickSetData& set, uint32_t objectIndex, uint32_t brick,
                                  const std::vector<gpu::GpuSdfObject>& objects, const std::vector<float>& gridValues);

// Brick data the shared functions read on the CPU (C++ reference, tests), bound per thread.
struct CpuBrickData {
    const BrickSetData* set = nullptr;
    std::vector<uint32_t> slots;     // slot table (entry offsets in GpuInstance::brickSlotOffset)
    std::vector<uint32_t> words;     // BRICK_SLOT_WORDS per slot: its header (gpu_types.h)
    std::vector<uint32_t> active;    // per slot
    std::vector<uint32_t> pool;      // the brick pool: [words in use, size], then the stored texel blocks
    std::vector<uint32_t> records;   // entry records (proximity.h), where C++ reads them as a backend does
    std::vector<gpu::GpuBrickPoses> poses; // per entry: its contributors' poses (brick_update.h)

    class Bind {
    public:
        explicit Bind(const CpuBrickData& data);
        ~Bind();
        Bind(const Bind&) = delete;
        Bind& operator=(const Bind&) = delete;

    private:
        const CpuBrickData* previous_;
    };
};

} // namespace meldrt
