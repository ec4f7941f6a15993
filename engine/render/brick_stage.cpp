#include "render/brick_stage.h"

#include "frame/resource_budget.h"
#include "frame/sdf_scene.h"
#include "render/pipelines.h"
#include "sdf/sdf_cache.h"
#include "shaders/meldrt_shaders.h"
#include "shared/bindings.h"

#include <algorithm>
#include <utility>

namespace meldrt {

namespace {
constexpr VkBufferUsageFlags kAsInput = VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR;
// compute/brick_boxes.comp: its local size, and the most jobs one dispatch's x count reaches.
constexpr uint32_t kBoxGroupSize = 64;
constexpr uint32_t kMaxBoxJobs = 65535u * kBoxGroupSize;
const std::vector<uint32_t> kNoTail;
} // namespace

BrickStage::BrickStage(Context& ctx, const Scene& scene, bool rt) : ctx_(ctx), scene_(scene), rt_(rt), blasBuilds_(ctx) {
    objects_ = makeStorageBuffer(ctx_, std::vector<gpu::GpuBrickObject>(1), MemoryCategory::Other);
    bricks_ = makeStorageBuffer(ctx_, std::vector<gpu::GpuBrick>(1), MemoryCategory::Other);
    nodes_ = makeStorageBuffer(ctx_, std::vector<gpu::BvhNode>(1), MemoryCategory::Other);
    indices_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(1), MemoryCategory::Other);
    slots_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(1), MemoryCategory::Other);
    words_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(1), MemoryCategory::Other);
    active_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(1), MemoryCategory::Other);
    work_ = makeStorageBuffer(ctx_, std::vector<gpu::GpuBrickWork>(1), MemoryCategory::Other);
    poses_ = makeStorageBuffer(ctx_, std::vector<gpu::GpuBrickPoses>(1), MemoryCategory::Other);
    poolBuffer_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(gpu::BRICK_POOL_FIRST_WORD, 0u), MemoryCategory::Other);
    boxJobs_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(1, 0u), MemoryCategory::Other);
    boxAabbs_ = makeStorageBuffer(ctx_, std::vector<VkAabbPositionsKHR>(1), MemoryCategory::Other, rt_ ? kAsInput : 0);
}

// The brick set of every hybrid object, from the coarse fields (thesis 3.4.1).
void BrickStage::ensure(VkPipelineLayout layout) {
    if (set_) return;
    updatePipeline_ = createComputePipeline(ctx_, layout, spirv::compute_brick_update_comp);
    if (rt_) boxesPipeline_ = createComputePipeline(ctx_, layout, spirv::compute_brick_boxes_comp);
    // Bricks come from the coarse fields alone; read from the grid cache once, when needed.
    SdfSceneData coarse = buildSdfSceneData(scene_, {true, false}, defaultSdfCacheDir());
    set_ = std::make_unique<BrickSetData>(buildBrickSet(scene_, coarse.objects, coarse.gridValues));
    scheduler_ = std::make_unique<BrickScheduler>(*set_);
    // Slots the device budget can hold, as one slot buffer no larger than maxBufferSize and
    // below 2 GiB: llvmpipe addresses storage buffers with signed 32-bit offsets (a 2.9 GB
    // texel buffer crashed its shaders), and other drivers' storage ranges stop at 2-4 GiB.
    constexpr uint64_t kMaxTexelBufferBytes = (uint64_t(1) << 31) - 1;
    // A slot takes its header and at most every block of the pool; on compute its brick
    // also takes a leaf and an inner node of its entry's tree (buildEntryBrickTrees).
    uint64_t slotBytes = uint64_t(gpu::BRICK_SLOT_WORDS + gpu::BRICK_MAX_POOL_WORDS) * sizeof(uint32_t) +
                         (rt_ ? 0 : 2 * sizeof(gpu::BvhNode) + sizeof(uint32_t));
    uint64_t budget = ctx_.deviceMemoryBudget() ? ctx_.deviceMemoryBudget() : UINT64_MAX;
    uint64_t bufferCap = std::min<uint64_t>(ctx_.maxBufferBytes(), kMaxTexelBufferBytes);
    bool bufferLimited = bufferCap < budget;
    slotLimit_ = std::min<uint64_t>(budget, bufferCap) / slotBytes;
    slotLimitName_ = bufferLimited ? "the largest slot buffer (" + formatBytes(bufferCap) +
                                         ": maxBufferSize, and 2 GiB for 32-bit storage offsets)"
                                   : "the device-memory budget (" + formatBytes(budget) + ")";
    poolSizer_.setLimit(std::min<uint64_t>(std::min<uint64_t>(budget, bufferCap) / sizeof(uint32_t), UINT32_MAX),
                        slotLimitName_);
    slots_.reset(); // the placeholders give way to buffers tagged as brick data
    work_.reset();
    poses_.reset();
    objects_ = makeStorageBuffer(ctx_, set_->objects, MemoryCategory::BrickData);
    bricks_ = makeStorageBuffer(ctx_, set_->bricks, MemoryCategory::BrickData);
    // Our brick BVH is the compute backend's traversal; rt has the brick BLASes instead.
    if (!rt_) {
        nodes_ = makeStorageBuffer(ctx_, set_->nodes, MemoryCategory::AccelStructures);
        indices_ = makeStorageBuffer(ctx_, set_->indices, MemoryCategory::AccelStructures);
    }
    if (rt_) {
        objectBlases_.resize(scene_.objects.size());
        for (uint32_t o = 0; o < scene_.objects.size(); ++o) {
            const gpu::GpuBrickObject& bo = set_->objects[o];
            if (bo.brickCount == 0) continue;
            std::vector<Aabb> boxes;
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                Aabb box;
                box.lo = set_->bricks[bo.firstBrick + b].lo;
                box.hi = set_->bricks[bo.firstBrick + b].hi;
                boxes.push_back(box);
            }
            objectBlases_[o] = buildProceduralBlas(ctx_, boxes);
        }
    }
}

void BrickStage::beginFrame() {
    workGroups_[0] = workGroups_[1] = 0;
    tails_.clear();
    dropQueuedBuilds();
}

void BrickStage::dropQueuedBuilds() {
    blasBuilds_.clear();
    boxJobCount_ = 0;
}

void BrickStage::prepareEntries(const FrameData& frame, const BrickPlan& plan) {
    bool selective = (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0;
    bool selectiveBricks = rt_ && selective;
    bool entryTrees = (frame.constants.flags & gpu::FRAME_FLAG_ENTRY_BRICK_TREES) != 0;
    std::vector<std::vector<uint32_t>> slottedOf; // per entry, its slotted bricks
    if (selective) slottedOf = entrySlottedBricks(*set_, frame.entries, plan.slotTable);
    if (entryTrees) updateEntryBrickTrees(frame, std::move(slottedOf)); // compute only: slottedOf is not read below
    std::vector<uint8_t> refreshed(frame.entries.size(), 0); // entries with a brick refreshed this frame
    if (selectiveBricks) {
        entryBlases_.resize(frame.entries.size());
        entrySlotted_.resize(frame.entries.size());
        for (const gpu::GpuBrickWork& w : plan.work)
            if (w.entry < refreshed.size()) refreshed[w.entry] = 1;
    }
    dropQueuedBuilds(); // a redone frame prepares its entries again: nothing of the first try stays
    // The rebuilt BLASes and the box pass's jobs: [count, (entry, brick) per job].
    struct Rebuild {
        size_t entry;
        uint32_t first, count; // its jobs
    };
    std::vector<Rebuild> rebuilds;
    std::vector<uint32_t> jobs{0u};
    tails_.assign(frame.entries.size(), {});
    for (size_t e = 0; e < frame.entries.size(); ++e) {
        const gpu::GpuInstance& entry = frame.entries[e];
        if ((entry.mask & gpu::MASK_HYBRID_PROCEDURAL) == 0) continue;
        if (selectiveBricks && entry.mask == gpu::MASK_HYBRID_PROCEDURAL) {
            const std::vector<uint32_t>& slotted = slottedOf[e];
            tails_[e] = slotted;
            // The surface boxes change with the values: a refreshed brick rebuilds its BLAS.
            bool changed = slotted != entrySlotted_[e] || (entryBlases_[e].address() == 0 && !slotted.empty());
            if (changed || (refreshed[e] && !slotted.empty())) {
                entrySlotted_[e] = slotted;
                entryBlases_[e] = AccelerationStructure{};
                if (!slotted.empty()) {
                    rebuilds.push_back({e, uint32_t(jobs.size() / 2), uint32_t(slotted.size())});
                    for (uint32_t b : slotted) {
                        jobs.push_back(uint32_t(e));
                        jobs.push_back(b);
                    }
                }
            }
        }
        if (entryTrees) tails_[e] = {entryTrees_.entryNode.at(e), entryTrees_.entryIndex.at(e)};
    }
    if (rebuilds.empty()) return;
    boxJobCount_ = uint32_t(jobs.size() / 2);
    if (boxJobCount_ > kMaxBoxJobs)
        throw Error("Hybrid-B: " + std::to_string(boxJobCount_) + " slotted bricks to rebuild in one frame, more than " +
                    std::to_string(kMaxBoxJobs) + " (one dispatch of the box pass)");
    jobs[0] = boxJobCount_;
    refillStorageBuffer(ctx_, boxJobs_, jobs, MemoryCategory::BrickData);
    lastBoxJobs_ = std::move(jobs);
    VkDeviceSize bytes = VkDeviceSize(boxJobCount_) * sizeof(VkAabbPositionsKHR);
    if (boxAabbs_.size() < bytes)
        boxAabbs_ = Buffer(ctx_, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | kAsInput, MemoryCategory::AccelStructures);
    for (const Rebuild& r : rebuilds) entryBlases_[r.entry] = queueProceduralBlas(blasBuilds_, boxAabbs_, r.first, r.count);
}

const std::vector<uint32_t>& BrickStage::entryTail(size_t e) const {
    return e < tails_.size() ? tails_[e] : kNoTail;
}

// Compute, selective Hybrid-B: the entries' trees of their slotted bricks, after the object
// trees in the brick node and leaf buffers; rebuilt when a slotted set changes.
void BrickStage::updateEntryBrickTrees(const FrameData& frame, std::vector<std::vector<uint32_t>> slotted) {
    if (slotted == entrySlotted_ && entryTrees_.entryNode.size() == frame.entries.size()) return;
    entrySlotted_ = std::move(slotted);
    entryTrees_ = buildEntryBrickTrees(*set_, frame.entries, entrySlotted_);
    refillStorageBuffer(ctx_, nodes_, entryTrees_.nodes, MemoryCategory::AccelStructures);
    refillStorageBuffer(ctx_, indices_, entryTrees_.indices, MemoryCategory::AccelStructures);
}

void BrickStage::upload(BrickPlan plan) {
    // After a compaction every slot in use is rewritten this frame: storage may shrink to it.
    bool shrink = plan.compacted && plan.slotCount * 2 < slotCapacity_;
    if (shrink) {
        words_.reset();
        active_.reset();
        slotCapacity_ = 0;
    }
    if (plan.slotCount > slotCapacity_) {
        // Grow by an eighth at least: animated scenes creep up a few slots a frame, and the
        // slot storage is most of Hybrid-B's memory.
        uint32_t capacity = std::max(plan.slotCount, slotCapacity_ + slotCapacity_ / 8);
        VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
        Buffer words(ctx_, VkDeviceSize(capacity) * gpu::BRICK_SLOT_WORDS * sizeof(uint32_t), usage,
                     MemoryCategory::SdfRecalculated);
        Buffer active(ctx_, VkDeviceSize(capacity) * sizeof(uint32_t), usage, MemoryCategory::BrickData);
        ctx_.submitAndWait([&](VkCommandBuffer cmd) {
            vkCmdFillBuffer(cmd, active.handle(), 0, VK_WHOLE_SIZE, 0);
            // New slots own no pool blocks (capacity 0): the update pass reads their headers.
            vkCmdFillBuffer(cmd, words.handle(), 0, VK_WHOLE_SIZE, 0);
            if (slotCapacity_ > 0) {
                VkMemoryBarrier cleared{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                cleared.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                cleared.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &cleared, 0,
                                     nullptr, 0, nullptr);
                VkBufferCopy t{0, 0, VkDeviceSize(slotCapacity_) * gpu::BRICK_SLOT_WORDS * sizeof(uint32_t)};
                vkCmdCopyBuffer(cmd, words_.handle(), words.handle(), 1, &t);
                VkMemoryBarrier fill{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                fill.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                fill.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &fill, 0,
                                     nullptr, 0, nullptr);
                VkBufferCopy a{0, 0, VkDeviceSize(slotCapacity_) * sizeof(uint32_t)};
                vkCmdCopyBuffer(cmd, active_.handle(), active.handle(), 1, &a);
            }
        });
        words_ = std::move(words);
        active_ = std::move(active);
        slotCapacity_ = capacity;
    }
    refillStorageBuffer(ctx_, slots_, plan.slotTable, MemoryCategory::BrickData);
    preparePool(plan); // before the padding below
    // One workgroup per work item on a 2D grid (the x count is limited); the grid's tail is
    // padded with items of no contributors, which the update pass skips (a repeated item would
    // allocate its blocks in the pool again).
    uint32_t n = uint32_t(plan.work.size());
    workGroups_[0] = std::min<uint32_t>(n, 65535u);
    workGroups_[1] = n == 0 ? 0 : (n + 65534u) / 65535u;
    gpu::GpuBrickWork skip{};
    skip.count = 0;
    if (n > 0) plan.work.resize(size_t(workGroups_[0]) * workGroups_[1], skip);
    refillStorageBuffer(ctx_, work_, plan.work, MemoryCategory::BrickData);
    refillStorageBuffer(ctx_, poses_, plan.poses, MemoryCategory::BrickData);
}

// Sizes the pool for the frame (poolSizer_) and does what that decided.
void BrickStage::preparePool(const BrickPlan& plan) {
    BrickPoolSizer::Frame f = poolSizer_.prepare(plan);
    if (f.replace) // the renderer binds it
        poolBuffer_ = Buffer(ctx_, VkDeviceSize(poolSizer_.capacity()) * sizeof(uint32_t), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                             MemoryCategory::SdfRecalculated);
    if (f.writeHead) poolBuffer_.upload(f.head, sizeof(f.head));
}

bool BrickStage::finishFrame(uint32_t work) {
    uint32_t head[2] = {0, 0};
    if (work > 0) poolBuffer_.download(head, sizeof(head));
    return poolSizer_.finish(work, head[0]);
}

VkDeviceAddress BrickStage::objectBlasAddress(uint32_t object) const {
    return object < objectBlases_.size() ? objectBlases_[object].address() : 0;
}

VkDeviceAddress BrickStage::entryBlasAddress(size_t entry) const {
    return entry < entryBlases_.size() ? entryBlases_[entry].address() : 0;
}

void BrickStage::bind(const Buffer* buffers[]) const {
    buffers[gpu::BINDING_BRICK_OBJECTS] = &objects_;
    buffers[gpu::BINDING_BRICKS] = &bricks_;
    buffers[gpu::BINDING_BRICK_SLOTS] = &slots_;
    buffers[gpu::BINDING_BRICK_TEXELS] = &words_;
    buffers[gpu::BINDING_BRICK_ACTIVE] = &active_;
    buffers[gpu::BINDING_BRICK_NODES] = &nodes_;
    buffers[gpu::BINDING_BRICK_INDICES] = &indices_;
    buffers[gpu::BINDING_BRICK_WORK] = &work_;
    buffers[gpu::BINDING_BRICK_POSES] = &poses_;
    buffers[gpu::BINDING_BRICK_BOX_JOBS] = &boxJobs_;
    buffers[gpu::BINDING_BRICK_AABBS] = &boxAabbs_;
    buffers[gpu::BINDING_BRICK_POOL] = &poolBuffer_;
}

void BrickStage::recordPasses(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSet set,
                              const gpu::FrameConstants& fc, VkShaderStageFlags stages) {
    if (workGroups_[0] > 0) recordUpdate(cmd, layout, set, fc, stages);
    if (boxJobCount_ > 0) recordBoxesAndBuilds(cmd, layout, set, fc, stages);
}

// The update pass, then a barrier so the box pass and the trace read the new texels.
void BrickStage::recordUpdate(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSet set,
                              const gpu::FrameConstants& fc, VkShaderStageFlags stages) {
    if (poolSizer_.rewritesAll()) { // the pool starts afresh: no slot owns blocks of the old one
        vkCmdFillBuffer(cmd, words_.handle(), 0, VK_WHOLE_SIZE, 0);
        VkMemoryBarrier cleared{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        cleared.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        cleared.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &cleared, 0,
                             nullptr, 0, nullptr);
    }
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, updatePipeline_.get());
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 1, &set, 0, nullptr);
    vkCmdPushConstants(cmd, layout, stages, 0, sizeof(fc), &fc);
    vkCmdDispatch(cmd, workGroups_[0], workGroups_[1], 1);
    VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 1, &b, 0, nullptr,
                         0, nullptr);
}

// Selective scheme (rt): the box pass writes the surface boxes of the rebuilt entries' slotted
// bricks, then their BLASes are built from them.
void BrickStage::recordBoxesAndBuilds(VkCommandBuffer cmd, VkPipelineLayout layout, VkDescriptorSet set,
                                      const gpu::FrameConstants& fc, VkShaderStageFlags stages) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, boxesPipeline_.get());
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 1, &set, 0, nullptr);
    vkCmdPushConstants(cmd, layout, stages, 0, sizeof(fc), &fc);
    vkCmdDispatch(cmd, (boxJobCount_ + kBoxGroupSize - 1) / kBoxGroupSize, 1, 1);
    VkMemoryBarrier toBuild{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    toBuild.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    toBuild.dstAccessMask = VK_ACCESS_SHADER_READ_BIT; // how builds read their inputs
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR, 0,
                         1, &toBuild, 0, nullptr, 0, nullptr);
    blasBuilds_.record(cmd);
    recordBuiltBarrier(cmd, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR | VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR);
}

BrickSnapshot BrickStage::snapshot() const {
    if (!set_) throw Error("brickSnapshot: no Hybrid-B frame rendered yet");
    BrickSnapshot out;
    out.set = set_.get();
    out.slots.resize(slots_.size() / sizeof(uint32_t));
    slots_.download(out.slots.data(), slots_.size());
    out.words.resize(size_t(slotCapacity_) * gpu::BRICK_SLOT_WORDS);
    words_.download(out.words.data(), out.words.size() * sizeof(uint32_t));
    out.active.resize(slotCapacity_);
    active_.download(out.active.data(), out.active.size() * sizeof(uint32_t));
    out.pool.resize(poolSizer_.capacity());
    if (!out.pool.empty()) poolBuffer_.download(out.pool.data(), out.pool.size() * sizeof(uint32_t));
    out.poses.resize(poses_.size() / sizeof(gpu::GpuBrickPoses));
    poses_.download(out.poses.data(), out.poses.size() * sizeof(gpu::GpuBrickPoses));
    if (rt_ && !lastBoxJobs_.empty()) {
        out.boxJobs = lastBoxJobs_;
        out.boxAabbs.resize(size_t(lastBoxJobs_[0]) * 6);
        boxAabbs_.download(out.boxAabbs.data(), out.boxAabbs.size() * sizeof(float));
    }
    return out;
}

} // namespace meldrt
