// Hybrid-B on the device: the brick set and its scheduler, the slot storage and the brick pool,
// the update pass, and the brick BLASes (rt) or brick trees (compute) that the trace walks. The
// renderer owns one and drives it per frame; nothing here is built before the first Hybrid-B
// frame (ensure), so the other pipelines never pay for it.
//
// Per frame, in the renderer's order:
//   beginFrame                 no brick pass recorded unless this frame plans one
//   plan (scheduler), holds    the frame's BrickPlan; a plan the pool does not hold is replanned
//                              with every slot refreshed (a compaction)
//   prepareEntries, entryTail  per procedural entry: what its entry record names after its
//                              contributors (rt: its BLAS's bricks; compute: its tree); rt,
//                              selective: the box pass's jobs and the BLAS builds they feed
//   upload                     the slot table, the work items, the poses; slot and pool storage
//   bind, recordPasses         descriptors; the update and box passes and the builds
//   finishFrame                reads the pool's words in use; false: the frame must be redone
#pragma once

#include "frame/brick_pool.h"
#include "frame/brick_schedule.h"
#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/handle.h"
#include "render/accel_structure.h"
#include "render/renderer.h"
#include "scene/scene.h"

#include <memory>
#include <string>
#include <vector>

namespace meldrt {

class BrickStage {
public:
    // Placeholder buffers (one element each, tagged "other"), so that every binding is valid
    // before the first Hybrid-B frame.
    BrickStage(Context& ctx, const Scene& scene, bool rt);

    // Builds the brick set from the coarse fields, its buffers, passes and object BLASes, and
    // the slot and pool limits from the device budget; once.
    void ensure(VkPipelineLayout layout);
    bool ready() const { return set_ != nullptr; }
    const BrickSetData& set() const { return *set_; }
    BrickScheduler& scheduler() { return *scheduler_; }
    uint64_t slotLimit() const { return slotLimit_; }
    const std::string& slotLimitName() const { return slotLimitName_; }
    BrickPoolSizer& pool() { return poolSizer_; }

    // No brick pass, no queued build and no entry-record tail until this frame plans them.
    void beginFrame();
    // Per-entry data of a frame (plan: its BrickPlan). rt, selective: the entries whose BLAS is
    // rebuilt (their slotted set changed or a brick of theirs was refreshed), the box pass's jobs
    // for them (uploaded) and their builds (queued, recorded by recordPasses); compute with
    // FRAME_FLAG_ENTRY_BRICK_TREES: the entries' trees of slotted bricks. A frame that is redone
    // prepares them again.
    void prepareEntries(const FrameData& frame, const BrickPlan& plan);
    // What entry e's record holds after its contributors (empty unless prepareEntries gave it one
    // this frame).
    const std::vector<uint32_t>& entryTail(size_t e) const;
    // Uploads a frame's plan; grows the slot storage keeping the values already there, and
    // sizes the pool (BrickPoolSizer).
    void upload(BrickPlan plan);

    // TLAS addresses (0: an inactive instance): the object's BLAS of all candidate bricks
    // (thesis scheme), the entry's BLAS of its slotted bricks (selective scheme).
    VkDeviceAddress objectBlasAddress(uint32_t object) const;
    VkDeviceAddress entryBlasAddress(size_t entry) const;

    // Sets the brick bindings (gpu::BINDING_BRICK_*) of the renderer's descriptor table.
    void bind(const Buffer* buffers[]) const;
    // Whether this frame records a brick pass (the update, or the box pass and builds).
    bool hasPasses() const { return workGroups_[0] > 0 || boxJobCount_ > 0; }
    void recordPasses(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSet set, const gpu::FrameConstants& fc,
                      VkShaderStageFlags stages);
    // After the frame's submission: false when the update ran out of pool (redo the frame).
    bool finishFrame(uint32_t work);

    BrickSnapshot snapshot() const;

private:
    void updateEntryBrickTrees(const FrameData& frame, std::vector<std::vector<uint32_t>> slotted);
    void dropQueuedBuilds();
    void preparePool(const BrickPlan& plan);
    void recordUpdate(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSet set, const gpu::FrameConstants& fc,
                      VkShaderStageFlags stages);
    void recordBoxesAndBuilds(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSet set,
                              const gpu::FrameConstants& fc, VkShaderStageFlags stages);

    Context& ctx_;
    const Scene& scene_;
    bool rt_;

    std::unique_ptr<BrickSetData> set_;
    std::unique_ptr<BrickScheduler> scheduler_;
    std::vector<AccelerationStructure> objectBlases_; // per object (rt, thesis scheme)
    // Selective scheme (rt): per procedural entry, a BLAS of its slotted bricks alone, each
    // primitive clipped to its slot's surface box (brickSurfaceAabb), so a ray runs intersections
    // only where a root can be. Rebuilt on the device when the entry's slotted set changes or one
    // of its bricks is refreshed: compute/brick_boxes.comp writes the boxes (boxAabbs_, one job
    // per primitive) after the update pass, and the builds read them in the same command buffer.
    // Address 0 (no slotted brick): an inactive TLAS instance.
    std::vector<AccelerationStructure> entryBlases_;
    std::vector<std::vector<uint32_t>> entrySlotted_; // the slotted bricks each BLAS (rt) or tree (compute) holds
    EntryBrickTrees entryTrees_;                      // compute: the brick node and leaf buffers' contents
    std::vector<std::vector<uint32_t>> tails_;        // this frame's entry-record tails
    Buffer boxJobs_, boxAabbs_;
    std::vector<uint32_t> lastBoxJobs_; // what boxJobs_ holds: [count, (entry, brick) per job] (snapshot)
    uint32_t boxJobCount_ = 0;
    DeferredBuilds blasBuilds_;
    Pipeline boxesPipeline_, updatePipeline_;

    Buffer objects_, bricks_, nodes_, indices_, slots_, words_, active_, work_, poses_;
    uint32_t slotCapacity_ = 0;
    Buffer poolBuffer_;
    BrickPoolSizer poolSizer_;
    uint64_t slotLimit_ = UINT64_MAX; // most slots the budget holds (set in ensure)
    std::string slotLimitName_;       // what sets that limit, for the message
    uint32_t workGroups_[2] = {0, 0};
};

} // namespace meldrt
