// Hybrid-B brick scheduling (CPU, per frame): which slot each (instance, brick) reads and which
// bricks the update pass must refresh.
//
// Every brick of instance i is blended only from the contributors that can reach it: i itself
// and those of i's proximity list (gatherContributors) whose padded world box overlaps the
// brick's world box. A brick reached by nobody else is exactly i's unblended field, so it reads
// the "base" slot of that object brick, shared by all the object's instances and computed once;
// only reached bricks get a slot of their own.
//
// Incremental update (default): a reached brick is refreshed when it got its slot this frame,
// when its contributor set changed, when any of its contributors moved relative to the
// instance (its pose, brickPose, changed), or when the blend parameters changed. Its texels lie
// in the instance's object space and the update reads the contributors through their poses
// alone (shaders_glsl/shared/brick_update.h), so its values equal those a full update would
// compute; a frame where nothing moved refreshes nothing, and neither does one where a group of
// instances moves rigidly (on the bench grid, the instances of a column).
// Full update (the thesis's scheme, for comparison): every brick of every instance has its own
// slot and is refreshed every frame.
// Selective scheme (FRAME_FLAG_BLEND_BRICKS, the default): only bricks where the blend can move
// the instance's surface and that surface can lie (BlendRegionFinder::findBricks, the
// blend-region test on the brick and its sub-boxes, within brickRootBand of 0) have a slot and
// are refreshed (by either update mode); every other brick has none (NO_BLEND_REGION in the
// slot table, no base slot) and the trace skips it: there the instance is its triangles.
#pragma once

#include "frame/frame_setup.h"
#include "sdf/brick_set.h"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace meldrt {

struct BrickPlan {
    std::vector<uint32_t> slotTable;        // read through GpuInstance::brickSlotOffset
    std::vector<gpu::GpuBrickWork> work;    // refreshes of this frame (base slots included)
    std::vector<gpu::GpuBrickPoses> poses;  // per entry: its contributors' poses (brickPose; BINDING_BRICK_POSES)
    uint32_t slotCount = 0;                 // slots the texel/active buffers must hold
    uint32_t bricksTotal = 0;               // bricks of all hybrid instances this frame
    uint32_t ownSlots = 0;                  // slots in use that are not base slots
    uint32_t newSlots = 0;                  // refreshes into a slot allocated this frame (their blocks append)
    BlendRegionStats regionStats;           // selective frames: the region search of this plan
    bool compacted = false;                 // slots were renumbered from 0: all in use are refreshed
    bool allRefreshed = false;              // every slot the table names is refreshed this frame
};

class BrickScheduler {
public:
    static constexpr uint32_t kCompactMinSlots = 256; // below this, storage is not worth compacting
    static constexpr uint32_t kRegionBatch = 256;     // selective: entries region-tested per batch

    explicit BrickScheduler(const BrickSetData& set) : set_(&set) {}

    // Plans one Hybrid-B frame and writes each procedural entry's brickSlotOffset.
    // slotLimit: the most slots the caller can store (its memory budget); past it plan() stops
    // at once with ResourceError instead of building states for every brick of every instance.
    // limitName says what sets the limit, for the message.
    // regions: the blend-region finder, needed by selective frames (FRAME_FLAG_BLEND_BRICKS);
    // their region statistics go to plan.regionStats.
    // refreshAll: refresh every slot in use (base slots too), as when the blend changed; the
    // renderer asks for it to rewrite its brick pool from the start (plan.allRefreshed).
    BrickPlan plan(const Scene& scene, FrameData& frame, BrickUpdate mode, uint64_t slotLimit = UINT64_MAX,
                   const std::string& limitName = "the slot limit", const BlendRegionFinder* regions = nullptr,
                   bool refreshAll = false);

private:
    static constexpr uint32_t kNoSlot = 0xFFFFFFFFu;
    // Eight bytes a brick: a scene of 10^5 instances holds tens of millions of them, and most
    // have no slot in the selective scheme.
    struct BrickState {
        uint32_t slot = kNoSlot;   // own slot, kNoSlot when it reads the base slot or has none
        uint32_t contributors = 0; // with an own slot: offset in its instance's pool of the
                                   // contributors it was last computed from
    };
    struct InstanceState {
        bool seen = false;
        // Last frame's poses of its contributors (scene instance, pose), to tell which moved.
        std::vector<std::pair<uint32_t, gpu::GpuBrickPose>> poses;
        std::vector<BrickState> bricks;
        std::vector<uint32_t> pool; // per brick with a slot: count, then that many scene instances
    };

    uint32_t allocate();
    void release(uint32_t slot);
    void reset();

    const BrickSetData* set_;
    std::vector<InstanceState> instances_;
    std::vector<uint32_t> baseSlot_;  // per brick of the set: its unblended slot, kNoSlot until computed
    std::vector<uint32_t> freeSlots_;
    uint32_t slotCount_ = 0;
    bool haveMode_ = false;
    BrickUpdate mode_ = BrickUpdate::Incremental;
    bool selective_ = false; // the last frame's scheme (FRAME_FLAG_BLEND_BRICKS)
    uint32_t blendOp_ = 0;
    float blendRadius_ = -1.0f;
};

// Where contributor's field lies relative to entry's (gpu::GpuBrickPose): computed in double from
// the two entries' matrices, each element rounded to a multiple of kBrickPoseSnap, so that a
// rigid pair keeps its bits when float rounding of its world transforms changes (a world
// translation rounds to its ulp, about 5e-7 near 4 units). The snap moves a contributor's
// point by at most 2^-17 (|p.x| + |p.y| + |p.z| + 1) of its object units (about 1.3e-3 voxel of a
// 64^3 grid at the model cube's corners), under a tenth of the quantization's half step.
constexpr double kBrickPoseSnap = 1.0 / 65536.0;
gpu::GpuBrickPose brickPose(const gpu::GpuInstance& entry, const gpu::GpuInstance& contributor);

// Entry e's GpuBrickPoses: its contributor list (frame.contributors, the entry first, with the
// identity) and their poses; an empty record (ids BVH_INVALID_INDEX) for e past the entries.
gpu::GpuBrickPoses entryBrickPoses(const FrameData& frame, uint32_t e);

// Per brick of entry e's object, the list entries (bit k: frame.contributors[e].ids[k]; bit 0,
// the entry, always) whose padded world boxes overlap the brick's world box: the contributors
// that can reach it, as the scheduler gives the update and the region test.
std::vector<uint8_t> entryBrickReaches(const BrickSetData& set, const FrameData& frame, uint32_t e);

// The band (world units) within which the selective scheme keeps a brick whose blended field
// may come: one quantization step of the slot's distances (BRICK_DISTANCE_RANGE /
// BRICK_DISTANCE_STEPS voxels). A texel rounds to 0, where the trace can find a root, only
// within half a step of 0, so a brick whose field stays a step or more from 0 everywhere stores
// no voxel that can hold a root (brickVoxelHoldsZero): in the selective scheme such a brick
// reports nothing (brick_trace.h), and it needs no slot. The other half step covers the float
// differences between the bound and the update.
float brickRootBand(const gpu::GpuBrickObject& object, float scale);

// The surface box word of a slot (BRICK_BOX_WORD) from its BRICK_TEXELS quantized texels, as the
// update pass computes it.
uint32_t brickSurfaceBox(const std::vector<int>& texels);

// The slot header (BRICK_SLOT_WORDS words) and stored blocks of a brick's BRICK_TEXELS quantized
// texels, as the update pass writes them (gpu_types.h): the blocks replace those the slot owns
// (header, as it was: its offset and BRICK_BLOCK_CAPACITY_WORD) when there are enough of them,
// and are appended to `pool` otherwise (its word 0, the words in use, follows; pool must hold at
// least BRICK_POOL_FIRST_WORD words); header[BRICK_POOL_OFFSET_WORD] is where they start. A
// cleared header (zeros) owns nothing.
void encodeBrickSlot(const std::vector<int>& texels, uint32_t* header, std::vector<uint32_t>& pool);

// A slot's texels as the trace can read them: the stored ones, and kBrickTexelNotStored for each
// texel of a block the slot does not store.
constexpr int kBrickTexelNotStored = 1000;
std::vector<int> decodeBrickSlot(const uint32_t* header, const std::vector<uint32_t>& pool);

// The update pass on the CPU: runs every work item with the shared per-texel function and
// writes slot words and active words into `data` (grown to plan.slotCount). Needs the frame's
// instances and SDF data bound (CpuSdfScene::Bind or equivalent) besides `data`'s brick set.
void runBrickWorkCpu(const gpu::FrameConstants& fc, const BrickPlan& plan, CpuBrickData& data);

// Compute backend, selective scheme: per procedural entry, a BVH over its slotted bricks alone
// (object space, the bricks' boxes), so a ray walks none of the candidate bricks without a slot
// (on the bench grid three in four). The trees follow the brick set's object trees in one node
// and one leaf buffer; entryNode[e] and entryIndex[e] are entry e's root and first leaf there
// (absolute), entryNode[e] = NO_BLEND_REGION when it has no slotted brick. Leaves hold brick
// indices local to the object, as the object trees' do. The trace reads both offsets from the
// entry's record (FRAME_FLAG_ENTRY_BRICK_TREES, brick_trace.h).
struct EntryBrickTrees {
    std::vector<gpu::BvhNode> nodes;
    std::vector<uint32_t> indices;
    std::vector<uint32_t> entryNode, entryIndex;
};
// slotted: per entry, its slotted bricks (entrySlottedBricks).
EntryBrickTrees buildEntryBrickTrees(const BrickSetData& set, const std::vector<gpu::GpuInstance>& entries,
                                     const std::vector<std::vector<uint32_t>>& slotted);

// Per entry, the bricks (within its object) that have a slot in slotTable, in brick order; none
// for entries that are not selective Hybrid-B field entries (MASK_HYBRID_PROCEDURAL alone).
std::vector<std::vector<uint32_t>> entrySlottedBricks(const BrickSetData& set, const std::vector<gpu::GpuInstance>& entries,
                                                      const std::vector<uint32_t>& slotTable);

} // namespace meldrt
