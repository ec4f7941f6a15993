#include "render/renderer.h"

#include "frame/blend_regions.h"
#include "frame/brick_schedule.h"
#include "frame/sdf_scene.h"
#include "render/accel_structure.h"
#include "render/pipelines.h"
#include "sdf/sdf_cache.h"
#include "shaders/meldrt_shaders.h"
#include "shared/bindings.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <chrono>
#include <new>

namespace meldrt {

namespace {
constexpr VkBufferUsageFlags kAsInput = VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR;
// Hit-group records. The procedural group comes first: lavapipe (Mesa 25.0) runs the wrong
// intersection shader for AABB instances whose SBT record offset is not 0, while triangle
// instances honour the offset (found by swapping the two: see the commit message).
constexpr uint32_t kProceduralHitGroup = 0;
constexpr uint32_t kTriangleHitGroup = 1;
// gpu::PIPELINE_* values: one specialised compute trace pipeline each.
constexpr size_t kComputeTraceVariants = size_t(gpu::PIPELINE_HYBRID_B_SDF) + 1;
// compute/brick_boxes.comp: its local size, and the most jobs one dispatch's x count reaches.
constexpr uint32_t kBoxGroupSize = 64;
constexpr uint32_t kMaxBoxJobs = 65535u * kBoxGroupSize;

// Acceleration-structure builds recorded so far become readable by the stages in `dst`.
void builtBarrier(VkCommandBuffer cmd, VkPipelineStageFlags dst) {
    VkMemoryBarrier built{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    built.srcAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
    built.dstAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR, dst, 0, 1, &built, 0, nullptr, 0,
                         nullptr);
}

// Timestamp query slots: a begin/end pair per timed pass.
enum TimestampSlot : uint32_t { kTlasBegin, kTlasEnd, kBricksBegin, kBricksEnd, kTraceBegin, kTraceEnd, kSlotCount };
} // namespace

struct Renderer::Impl {
    Context& ctx;
    const Scene& scene;
    GeometryBuffers geometry;
    bool rt;

    // Static scene data.
    Buffer positions, normals, triangles, meshes, meshNodes;
    std::vector<AccelerationStructure> meshBlases;
    std::vector<AccelerationStructure> proceduralBlases; // per object; empty for triangle objects
    SdfGridNeeds gridsBuilt;
    Buffer gridValues, sdfObjects;
    std::unique_ptr<BlendRegionFinder> regionFinder; // over the coarse grids, once they exist

    // Selective scheme: the frame's blend regions and (rt) the world-space BLAS of their boxes.
    Buffer blendRegions;
    AccelerationStructure regionBlas;
    std::vector<gpu::GpuBlendRegion> lastRegions; // for views of them (the demo)
    std::vector<uint32_t> lastRegionCells;

    // Hybrid-B: brick set (built on first use), its scheduler and per-frame buffers.
    std::unique_ptr<BrickSetData> brickSet;
    std::unique_ptr<BrickScheduler> brickScheduler;
    std::vector<AccelerationStructure> brickBlases; // per object (rt)
    // Selective scheme (rt): per procedural entry, a BLAS of its slotted bricks alone, each
    // primitive clipped to its slot's surface box (brickSurfaceAabb), so a ray runs intersections
    // only where a root can be. Rebuilt on the device when the entry's slotted set changes or one
    // of its bricks is refreshed: compute/brick_boxes.comp writes the boxes (brickBoxAabbs, one
    // job per primitive) after the update pass, and the builds read them in the same command
    // buffer. Address 0 (no slotted brick): an inactive TLAS instance.
    std::vector<AccelerationStructure> entryBrickBlases;
    std::vector<std::vector<uint32_t>> entryBrickSlotted; // the slotted bricks each BLAS (rt) or tree (compute) holds
    EntryBrickTrees entryTreeData;                          // compute: the brick node and leaf buffers' contents
    Buffer brickBoxJobs, brickBoxAabbs;
    std::vector<uint32_t> lastBoxJobs; // what brickBoxJobs holds (brickSnapshot)
    uint32_t brickBoxJobCount = 0;
    Pipeline brickBoxesPipeline;
    Buffer blendBricks;
    std::vector<uint32_t> entryRecords; // what blendBricks holds: the entry records
    Buffer blendCells; // the regions' cell masks
    Buffer brickObjects, bricks, brickNodes, brickIndices, brickSlots, brickWords, brickActive, brickWork, brickPoses;
    uint32_t brickSlotCapacity = 0;
    // The brick pool (gpu_types.h): the update pass allocates each refreshed slot's stored texel
    // blocks there. A frame that rewrites every slot in use starts it afresh; others append, and
    // the blocks their refreshes replace stay behind until a frame compacts the pool.
    Buffer brickPool;
    uint32_t brickPoolCapacity = 0;     // words
    uint32_t brickPoolUsed = 0;         // words in use after the last frame
    uint32_t brickPoolStart = 0;        // words in use before this frame's update
    double brickPoolWordsPerWork = 80.0; // pool words a refreshed slot took, last frame that rewrote all (a guess before)
    // Frames that keep some slots: pool words a refresh appended, last such frame. Most rewrite
    // their blocks in place (gpu_types.h), so the guess before is small; a frame that runs out
    // of pool is redone (renderFrameImpl).
    double brickPoolWordsPerAppend = 8.0;
    double brickPoolLastAppendWords = 0.0; // words the last such frame appended
    uint32_t brickNewSlots = 0;            // this frame's refreshes into new slots
    static constexpr double kPoolAppendFrames = 2.0; // appending frames a compacted pool has room for
    // This frame rewrites every slot (plan.allRefreshed): the pool starts afresh, its headers
    // cleared first; otherwise it keeps some, and its refreshes may append.
    bool brickRewritesAll = false;
    // Frames append (some slots keep their values) and the last compaction was forced by a full
    // pool: pools are then sized with room for kPoolAppendFrames frames of the last appending
    // frame's appends, at most half the words in use, so compactions cost at most twice the
    // refreshes between them. Frames that rewrite every slot anyway clear it, and their pools
    // stay tight.
    bool brickPoolAppends = false;
    uint64_t brickPoolLimit = UINT64_MAX; // most words the budget and the largest buffer hold
    uint64_t brickSlotLimit = UINT64_MAX; // most slots the budget holds (set with the brick set)
    std::string brickSlotLimitName;       // what sets that limit, for the message
    uint32_t brickWorkGroups[2] = {0, 0};
    Pipeline brickUpdatePipeline;

    // Per-frame data.
    Buffer entries, entryNodes, entryIndices, entryBounds, proximityNodes, proximityIndices, tlasInstances, output;
    AccelerationStructure tlas;
    // Builds recorded into the frame's command buffer: the brick BLASes, then the TLAS over them.
    DeferredBuilds blasBuilds{ctx}, tlasBuilds{ctx};
    bool brickPassRecorded = false; // the frame ran the update or the box pass (timed together)

    DescriptorSetLayout setLayout;
    PipelineLayout pipelineLayout;
    DescriptorPool pool;
    VkDescriptorSet set = VK_NULL_HANDLE;
    // compute/trace.comp specialised per PIPELINE_* value (index), each created at its first frame:
    // llvmpipe compiles a pipeline's shader at its first dispatch, so only the pipelines used pay.
    std::array<Pipeline, kComputeTraceVariants> computePipelines;
    RtPipeline rtPipeline, rtBrickPipeline;

    QueryPool timestamps;
    FrameStats stats;
    uint32_t outWidth = 0, outHeight = 0;

    Impl(Context& c, const Scene& s) : ctx(c), scene(s), rt(c.backend() == BackendKind::RayTracing) {
        geometry = buildGeometryBuffers(scene.meshes);
        VkBufferUsageFlags extra = rt ? kAsInput : 0;
        positions = makeStorageBuffer(ctx, geometry.positions, MemoryCategory::VertexIndex, extra);
        normals = makeStorageBuffer(ctx, geometry.normals, MemoryCategory::VertexIndex);
        triangles = makeStorageBuffer(ctx, geometry.triangles, MemoryCategory::VertexIndex, extra);
        meshes = makeStorageBuffer(ctx, geometry.meshes, MemoryCategory::Other);
        meshNodes = makeStorageBuffer(ctx, geometry.meshNodes, MemoryCategory::AccelStructures);
        if (rt) {
            meshBlases = buildBlases(ctx, geometry, {&positions, &triangles, uint32_t(geometry.positions.size())});
            proceduralBlases.resize(scene.objects.size());
            for (uint32_t o = 0; o < scene.objects.size(); ++o)
                if (scene.objects[o].type == ObjectType::Hybrid)
                    proceduralBlases[o] = buildProceduralBlas(ctx, proceduralObjectBox(scene, o));
        }
        uploadSdfData({});
        // Hybrid-B bindings stay valid (one placeholder element each, tagged "other") until
        // the pipeline is first used.
        brickObjects = makeStorageBuffer(ctx, std::vector<gpu::GpuBrickObject>(1), MemoryCategory::Other);
        bricks = makeStorageBuffer(ctx, std::vector<gpu::GpuBrick>(1), MemoryCategory::Other);
        brickNodes = makeStorageBuffer(ctx, std::vector<gpu::BvhNode>(1), MemoryCategory::Other);
        brickIndices = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        brickSlots = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        brickWords = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        brickActive = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        brickWork = makeStorageBuffer(ctx, std::vector<gpu::GpuBrickWork>(1), MemoryCategory::Other);
        brickPoses = makeStorageBuffer(ctx, std::vector<gpu::GpuBrickPoses>(1), MemoryCategory::Other);
        brickPool = makeStorageBuffer(ctx, std::vector<uint32_t>(gpu::BRICK_POOL_FIRST_WORD, 0u), MemoryCategory::Other);
        blendRegions = makeStorageBuffer(ctx, std::vector<gpu::GpuBlendRegion>(1), MemoryCategory::Other);
        blendBricks = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        blendCells = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        brickBoxJobs = makeStorageBuffer(ctx, std::vector<uint32_t>(1, 0u), MemoryCategory::Other);
        brickBoxAabbs = makeStorageBuffer(ctx, std::vector<VkAabbPositionsKHR>(1), MemoryCategory::Other, extra);
        createPipelines();
        createTimestamps();
    }

    // The brick set of every hybrid object, from the coarse fields (thesis 3.4.1).
    void ensureBricks() {
        if (brickSet) return;
        // Hybrid-B's passes, created with its data: other pipelines never pay for them.
        brickUpdatePipeline = createComputePipeline(ctx, pipelineLayout.get(), spirv::compute_brick_update_comp);
        if (rt) brickBoxesPipeline = createComputePipeline(ctx, pipelineLayout.get(), spirv::compute_brick_boxes_comp);
        // Bricks come from the coarse fields alone; read from the grid cache once, when needed.
        SdfSceneData coarse = buildSdfSceneData(scene, {true, false}, defaultSdfCacheDir());
        brickSet = std::make_unique<BrickSetData>(buildBrickSet(scene, coarse.objects, coarse.gridValues));
        brickScheduler = std::make_unique<BrickScheduler>(*brickSet);
        // Slots the device budget can hold, as one slot buffer no larger than maxBufferSize and
        // below 2 GiB: llvmpipe addresses storage buffers with signed 32-bit offsets (a 2.9 GB
        // texel buffer crashed its shaders), and other drivers' storage ranges stop at 2-4 GiB.
        constexpr uint64_t kMaxTexelBufferBytes = (uint64_t(1) << 31) - 1;
        // A slot takes its header and at most every block of the pool; on compute its brick
        // also takes a leaf and an inner node of its entry's tree (buildEntryBrickTrees).
        uint64_t slotBytes = uint64_t(gpu::BRICK_SLOT_WORDS + gpu::BRICK_MAX_POOL_WORDS) * sizeof(uint32_t) +
                             (rt ? 0 : 2 * sizeof(gpu::BvhNode) + sizeof(uint32_t));
        uint64_t budget = ctx.deviceMemoryBudget() ? ctx.deviceMemoryBudget() : UINT64_MAX;
        uint64_t bufferCap = std::min<uint64_t>(ctx.maxBufferBytes(), kMaxTexelBufferBytes);
        bool bufferLimited = bufferCap < budget;
        brickSlotLimit = std::min<uint64_t>(budget, bufferCap) / slotBytes;
        brickPoolLimit = std::min<uint64_t>(std::min<uint64_t>(budget, bufferCap) / sizeof(uint32_t), UINT32_MAX);
        brickSlotLimitName = bufferLimited ? "the largest slot buffer (" + formatBytes(bufferCap) +
                                                 ": maxBufferSize, and 2 GiB for 32-bit storage offsets)"
                                           : "the device-memory budget (" + formatBytes(budget) + ")";
        brickSlots.reset(); // the placeholders give way to buffers tagged as brick data
        brickWork.reset();
        brickPoses.reset();
        brickObjects = makeStorageBuffer(ctx, brickSet->objects, MemoryCategory::BrickData);
        bricks = makeStorageBuffer(ctx, brickSet->bricks, MemoryCategory::BrickData);
        // Our brick BVH is the compute backend's traversal; rt has the brick BLASes instead.
        if (!rt) {
            brickNodes = makeStorageBuffer(ctx, brickSet->nodes, MemoryCategory::AccelStructures);
            brickIndices = makeStorageBuffer(ctx, brickSet->indices, MemoryCategory::AccelStructures);
        }
        if (rt) {
            brickBlases.resize(scene.objects.size());
            for (uint32_t o = 0; o < scene.objects.size(); ++o) {
                const gpu::GpuBrickObject& bo = brickSet->objects[o];
                if (bo.brickCount == 0) continue;
                std::vector<Aabb> boxes;
                for (uint32_t b = 0; b < bo.brickCount; ++b) {
                    Aabb box;
                    box.lo = brickSet->bricks[bo.firstBrick + b].lo;
                    box.hi = brickSet->bricks[bo.firstBrick + b].hi;
                    boxes.push_back(box);
                }
                brickBlases[o] = buildProceduralBlas(ctx, boxes);
            }
        }
    }

    // Uploads a frame's brick plan; grows the slot storage keeping the values already there.
    void uploadBrickPlan(BrickPlan plan) {
        // After a compaction every slot in use is rewritten this frame: storage may shrink to it.
        bool shrink = plan.compacted && plan.slotCount * 2 < brickSlotCapacity;
        if (shrink) {
            brickWords.reset();
            brickActive.reset();
            brickSlotCapacity = 0;
        }
        if (plan.slotCount > brickSlotCapacity) {
            // Grow by an eighth at least: animated scenes creep up a few slots a frame, and the
            // slot storage is most of Hybrid-B's memory.
            uint32_t capacity = std::max(plan.slotCount, brickSlotCapacity + brickSlotCapacity / 8);
            VkBufferUsageFlags usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
            Buffer words(ctx, VkDeviceSize(capacity) * gpu::BRICK_SLOT_WORDS * sizeof(uint32_t), usage,
                         MemoryCategory::SdfRecalculated);
            Buffer active(ctx, VkDeviceSize(capacity) * sizeof(uint32_t), usage, MemoryCategory::BrickData);
            ctx.submitAndWait([&](VkCommandBuffer cmd) {
                vkCmdFillBuffer(cmd, active.handle(), 0, VK_WHOLE_SIZE, 0);
                // New slots own no pool blocks (capacity 0): the update pass reads their headers.
                vkCmdFillBuffer(cmd, words.handle(), 0, VK_WHOLE_SIZE, 0);
                if (brickSlotCapacity > 0) {
                    VkMemoryBarrier cleared{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                    cleared.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                    cleared.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &cleared,
                                         0, nullptr, 0, nullptr);
                    VkBufferCopy t{0, 0, VkDeviceSize(brickSlotCapacity) * gpu::BRICK_SLOT_WORDS * sizeof(uint32_t)};
                    vkCmdCopyBuffer(cmd, brickWords.handle(), words.handle(), 1, &t);
                    VkMemoryBarrier fill{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
                    fill.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                    fill.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
                    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &fill,
                                         0, nullptr, 0, nullptr);
                    VkBufferCopy a{0, 0, VkDeviceSize(brickSlotCapacity) * sizeof(uint32_t)};
                    vkCmdCopyBuffer(cmd, brickActive.handle(), active.handle(), 1, &a);
                }
            });
            brickWords = std::move(words);
            brickActive = std::move(active);
            brickSlotCapacity = capacity;
        }
        refillStorageBuffer(ctx, brickSlots, plan.slotTable, MemoryCategory::BrickData);
        brickRewritesAll = plan.allRefreshed;
        brickNewSlots = std::min<uint32_t>(plan.newSlots, uint32_t(plan.work.size()));
        preparePool(plan); // before the padding below
        // One workgroup per work item on a 2D grid (the x count is limited); the grid's tail
        // is padded with items of no contributors, which the update pass skips (a repeated item
        // would allocate its blocks in the pool again).
        uint32_t n = uint32_t(plan.work.size());
        brickWorkGroups[0] = std::min<uint32_t>(n, 65535u);
        brickWorkGroups[1] = n == 0 ? 0 : (n + 65534u) / 65535u;
        gpu::GpuBrickWork skip{};
        skip.count = 0;
        if (n > 0) plan.work.resize(size_t(brickWorkGroups[0]) * brickWorkGroups[1], skip);
        refillStorageBuffer(ctx, brickWork, plan.work, MemoryCategory::BrickData);
        refillStorageBuffer(ctx, brickPoses, plan.poses, MemoryCategory::BrickData);
    }

    // Pool words this frame's refreshes are expected to take: the last frame's average per slot,
    // plus an eighth and a margin (a frame that takes more is redone, renderFrameImpl).
    uint64_t poolEstimate(const BrickPlan& plan) const {
        if (plan.work.empty()) return 0;
        if (plan.allRefreshed) return uint64_t(std::ceil(double(plan.work.size()) * brickPoolWordsPerWork * 1.125)) + 1024;
        // A slot allocated this frame appends all its blocks; the others only when they outgrow
        // theirs, which scatters more from frame to frame: a wider margin.
        uint32_t fresh = std::min<uint32_t>(plan.newSlots, uint32_t(plan.work.size()));
        return uint64_t(std::ceil(double(fresh) * brickPoolWordsPerWork * 1.125 +
                                  double(plan.work.size() - fresh) * brickPoolWordsPerAppend * 1.5)) + 1024;
    }

    // Whether this frame's refreshes fit after the words in use (false: compact the pool).
    bool poolHolds(const BrickPlan& plan) const {
        return plan.allRefreshed || brickPoolUsed + poolEstimate(plan) <= brickPoolCapacity;
    }

    // Sizes the pool for the frame and sets its words in use and size (pool words 0 and 1).
    // A frame that rewrites every slot in use starts the pool afresh, so the pool may be
    // replaced without a copy and follows the regions down as well as up.
    void preparePool(const BrickPlan& plan) {
        brickPoolStart = plan.allRefreshed ? gpu::BRICK_POOL_FIRST_WORD : std::max(brickPoolUsed, gpu::BRICK_POOL_FIRST_WORD);
        uint64_t estimate = poolEstimate(plan);
        uint64_t need = uint64_t(brickPoolStart) + estimate;
        // Room for the appends of the next frames, from the last appending frame's (at most half
        // the rewrite: compactions then cost at most twice the refreshes between them).
        if (plan.allRefreshed && brickPoolAppends)
            need += std::min<uint64_t>(estimate / 2, uint64_t(kPoolAppendFrames * brickPoolLastAppendWords));
        bool grow = need > brickPoolCapacity;
        bool shrink = plan.allRefreshed && brickPoolCapacity > 2 * need + 65536;
        bool replace = grow || shrink || !brickPool || brickPoolCapacity == 0;
        if (replace) {
            if (need > brickPoolLimit)
                throw ResourceError("", "instances",
                                    "Hybrid-B needs a brick pool of " + formatBytes(need * sizeof(uint32_t)) + ", more than " +
                                        brickSlotLimitName + " holds");
            // Only a frame that rewrites every slot replaces a pool in use: an appending frame
            // is uploaded only when it holds (poolHolds, renderFrameImpl), so its need is within
            // the capacity. Replacing a pool under slots that keep their blocks would lose them.
            if (!plan.allRefreshed && brickPoolCapacity > 0 && brickPoolStart > gpu::BRICK_POOL_FIRST_WORD)
                throw Error("Hybrid-B: an appending frame would replace the brick pool (internal error)");
            brickPool = Buffer(ctx, VkDeviceSize(need) * sizeof(uint32_t), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                               MemoryCategory::SdfRecalculated);
            brickPoolCapacity = uint32_t(need); // uploadFrame binds it
        }
        // An appending frame's pool already holds its words in use and size (readPool).
        if (replace || plan.allRefreshed) {
            uint32_t head[2] = {brickPoolStart, brickPoolCapacity};
            brickPool.upload(head, sizeof(head));
        }
    }

    // After the frame: the pool's words in use; false when the update ran out of pool (the slots
    // that did not fit were written as holding no root, so the frame must be redone).
    bool readPool(uint32_t work) {
        if (work == 0) { // nothing allocated: the words in use are the start
            brickPoolUsed = brickPoolStart;
            return true;
        }
        uint32_t head[2] = {0, 0};
        brickPool.download(head, sizeof(head));
        if (head[0] >= brickPoolStart) {
            double perWork = std::max(1.0, double(head[0] - brickPoolStart) / double(work));
            if (!brickRewritesAll) {
                // Per refresh of a slot that had blocks: the new slots' share taken out.
                double others = double(head[0] - brickPoolStart) - double(brickNewSlots) * brickPoolWordsPerWork;
                perWork = std::max(1.0, others / std::max(1.0, double(work - std::min(work, brickNewSlots))));
                // Appends scatter from frame to frame (1-9 words a refresh on the animated
                // bench grid): the estimate follows a rise at once and a fall slowly, since a
                // frame that outgrows its pool is redone, which costs more than compacting.
                brickPoolWordsPerAppend = std::max(perWork, 0.9 * brickPoolWordsPerAppend);
                brickPoolLastAppendWords = double(head[0] - brickPoolStart);
            } else {
                brickPoolWordsPerWork = perWork;
            }
        }
        bool fits = head[0] <= brickPoolCapacity;
        brickPoolUsed = fits ? head[0] : brickPoolStart;
        return fits;
    }

    void createTimestamps() {
        VkPhysicalDeviceProperties props;
        vkGetPhysicalDeviceProperties(ctx.physicalDevice(), &props);
        if (!props.limits.timestampComputeAndGraphics) return;
        VkQueryPoolCreateInfo info{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
        info.queryType = VK_QUERY_TYPE_TIMESTAMP;
        info.queryCount = kSlotCount;
        VkQueryPool p;
        VK_CHECK(vkCreateQueryPool(ctx.device(), &info, nullptr, &p));
        timestamps = QueryPool(ctx.device(), p);
    }

    // GPU milliseconds between slots `begin` and `begin + 1`, both written by a submission
    // that has completed (every submission waits).
    double pairMs(uint32_t begin) const {
        uint64_t ticks[2] = {};
        VK_CHECK(vkGetQueryPoolResults(ctx.device(), timestamps.get(), begin, 2, sizeof(ticks), ticks, sizeof(uint64_t),
                                       VK_QUERY_RESULT_64_BIT));
        return double(ticks[1] - ticks[0]) * ctx.timestampPeriodNs() * 1e-6;
    }

    // Grids are built the first time a pipeline needs them (the fine ones are large).
    void uploadSdfData(const SdfGridNeeds& needs) {
        if (sdfObjects && (!needs.coarse || gridsBuilt.coarse) && (!needs.fine || gridsBuilt.fine)) return;
        gridsBuilt.coarse |= needs.coarse;
        gridsBuilt.fine |= needs.fine;
        SdfSceneData data = buildSdfSceneData(scene, gridsBuilt, defaultSdfCacheDir());
        gridValues = makeStorageBuffer(ctx, data.gridValues, MemoryCategory::SdfInitial);
        sdfObjects = makeStorageBuffer(ctx, data.objects, MemoryCategory::Other);
        if (gridsBuilt.coarse) regionFinder = std::make_unique<BlendRegionFinder>(data.objects, data.gridValues);
    }

    void createPipelines() {
        setLayout = createSceneSetLayout(ctx);
        pipelineLayout = createScenePipelineLayout(ctx, setLayout.get());
        if (rt) {
            rtPipeline = createRtPipeline(ctx, pipelineLayout.get(),
                {&spirv::rt_raygen_rgen, {&spirv::rt_triangle_rmiss, &spirv::rt_shadow_rmiss},
                 &spirv::rt_triangle_rchit, &spirv::rt_sdf_rint, &spirv::rt_sdf_rchit});
        }
        if (rt) {
            rtBrickPipeline = createRtPipeline(ctx, pipelineLayout.get(),
                {&spirv::rt_raygen_rgen, {&spirv::rt_triangle_rmiss, &spirv::rt_shadow_rmiss},
                 &spirv::rt_triangle_rchit, &spirv::rt_bricks_rint, &spirv::rt_sdf_rchit});
        }
        VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, gpu::BINDING_COUNT},
                                        {VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, 1}};
        VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        info.maxSets = 1;
        info.poolSizeCount = rt ? 2 : 1;
        info.pPoolSizes = sizes;
        VkDescriptorPool p;
        VK_CHECK(vkCreateDescriptorPool(ctx.device(), &info, nullptr, &p));
        pool = DescriptorPool(ctx.device(), p);
        VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
        alloc.descriptorPool = p;
        alloc.descriptorSetCount = 1;
        VkDescriptorSetLayout l = setLayout.get();
        alloc.pSetLayouts = &l;
        VK_CHECK(vkAllocateDescriptorSets(ctx.device(), &alloc, &set));
    }

    // The compute trace pipeline of frames with FrameConstants::pipeline == kind (trace.comp with
    // specialization constant 0 = kind), created the first time such a frame is traced.
    VkPipeline computeTracePipeline(uint32_t kind) {
        if (kind >= computePipelines.size()) throw Error("compute trace: unknown pipeline " + std::to_string(kind));
        Pipeline& p = computePipelines[kind];
        if (!p) p = createComputePipeline(ctx, pipelineLayout.get(), spirv::compute_trace_comp, {kind});
        return p.get();
    }

    // Both backends: the frame's entry records (proximity.h): each procedural entry's
    // contributors (frame.contributors, gathered once per frame), so no ray walks the proximity
    // BVH. Selective Hybrid-B (plan), rt: each procedural entry's BLAS holds only its slotted
    // bricks, and its record maps its primitives back to bricks (bricks.rint); compute
    // (FRAME_FLAG_ENTRY_BRICK_TREES): its record names its tree of slotted bricks.
    void updateEntryRecords(const FrameData& frame, const BrickPlan* plan) {
        auto t0 = std::chrono::steady_clock::now();
        bool selective = plan && (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0;
        bool selectiveBricks = rt && selective;
        bool entryTrees = plan && (frame.constants.flags & gpu::FRAME_FLAG_ENTRY_BRICK_TREES) != 0;
        std::vector<std::vector<uint32_t>> slottedOf; // per entry, its slotted bricks
        if (selective) slottedOf = entrySlottedBricks(*brickSet, frame.entries, plan->slotTable);
        if (entryTrees) updateEntryBrickTrees(frame, std::move(slottedOf));
        blasBuilds.clear();
        brickBoxJobCount = 0;
        std::vector<uint8_t> refreshed(frame.entries.size(), 0); // entries with a brick refreshed this frame
        if (selectiveBricks) {
            entryBrickBlases.resize(frame.entries.size());
            entryBrickSlotted.resize(frame.entries.size());
            for (const gpu::GpuBrickWork& w : plan->work)
                if (w.entry < refreshed.size()) refreshed[w.entry] = 1;
        }
        struct Rebuild {
            size_t entry;
            uint32_t first, count; // its jobs
        };
        std::vector<Rebuild> rebuilds;
        std::vector<uint32_t> jobs{0u}; // brick_boxes.comp's: [count, (entry, brick) per job]
        std::vector<uint32_t> records(frame.entries.size(), 0); // per entry: offset of its record
        std::vector<uint32_t> tail; // after the contributors: rt, the BLAS's bricks; compute, the tree
        for (size_t e = 0; e < frame.entries.size(); ++e) {
            const gpu::GpuInstance& entry = frame.entries[e];
            if ((entry.mask & gpu::MASK_HYBRID_PROCEDURAL) == 0) continue;
            tail.clear();
            if (selectiveBricks && entry.mask == gpu::MASK_HYBRID_PROCEDURAL) {
                const std::vector<uint32_t>& slotted = slottedOf[e];
                tail = slotted;
                // The surface boxes change with the values: a refreshed brick rebuilds its BLAS.
                bool changed = slotted != entryBrickSlotted[e] || (entryBrickBlases[e].address() == 0 && !slotted.empty());
                if (changed || (refreshed[e] && !slotted.empty())) {
                    entryBrickSlotted[e] = slotted;
                    entryBrickBlases[e] = AccelerationStructure{};
                    if (!slotted.empty()) {
                        rebuilds.push_back({e, uint32_t(jobs.size() / 2), uint32_t(slotted.size())});
                        for (uint32_t b : slotted) {
                            jobs.push_back(uint32_t(e));
                            jobs.push_back(b);
                        }
                    }
                }
            }
            if (entryTrees) tail = {entryTreeData.entryNode.at(e), entryTreeData.entryIndex.at(e)};
            records[e] = uint32_t(records.size());
            appendEntryRecord(records, frame.contributors.at(e), tail);
        }
        if (!rebuilds.empty()) {
            brickBoxJobCount = uint32_t(jobs.size() / 2);
            if (brickBoxJobCount > kMaxBoxJobs)
                throw Error("Hybrid-B: " + std::to_string(brickBoxJobCount) + " slotted bricks to rebuild in one frame, more than " +
                            std::to_string(kMaxBoxJobs) + " (one dispatch of the box pass)");
            jobs[0] = brickBoxJobCount;
            refillStorageBuffer(ctx, brickBoxJobs, jobs, MemoryCategory::BrickData);
            lastBoxJobs = jobs;
            VkDeviceSize bytes = VkDeviceSize(brickBoxJobCount) * sizeof(VkAabbPositionsKHR);
            if (brickBoxAabbs.size() < bytes)
                brickBoxAabbs = Buffer(ctx, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | kAsInput, MemoryCategory::AccelStructures);
            for (const Rebuild& r : rebuilds)
                entryBrickBlases[r.entry] = queueProceduralBlas(blasBuilds, brickBoxAabbs, r.first, r.count);
        }
        if (records != entryRecords) { // static frames keep theirs: no upload
            // Hybrid-B's count as brick data (they hold its brick lists); the others' are
            // proximity results.
            refillStorageBuffer(ctx, blendBricks, records, plan ? MemoryCategory::BrickData : MemoryCategory::ProximityBvh);
            entryRecords = std::move(records);
        }
        if (selectiveBricks)
            stats.regionBlasMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }

    // Compute, selective Hybrid-B: the entries' trees of their slotted bricks, after the object
    // trees in the brick node and leaf buffers; rebuilt when a slotted set changes.
    void updateEntryBrickTrees(const FrameData& frame, std::vector<std::vector<uint32_t>> slotted) {
        if (slotted == entryBrickSlotted && entryTreeData.entryNode.size() == frame.entries.size()) return;
        entryBrickSlotted = std::move(slotted);
        entryTreeData = buildEntryBrickTrees(*brickSet, frame.entries, entryBrickSlotted);
        refillStorageBuffer(ctx, brickNodes, entryTreeData.nodes, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, brickIndices, entryTreeData.indices, MemoryCategory::AccelStructures);
    }

    std::vector<TlasEntry> tlasEntries(const FrameData& frame) const {
        std::vector<TlasEntry> out;
        bool brickEntries = frame.constants.pipeline == gpu::PIPELINE_HYBRID_B ||
                            frame.constants.pipeline == gpu::PIPELINE_HYBRID_B_SDF;
        bool regions = (frame.constants.flags & gpu::FRAME_FLAG_BLEND_REGIONS) != 0;
        bool blendBricks = (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0;
        for (size_t i = 0; i < frame.entries.size(); ++i) {
            const gpu::GpuInstance& e = frame.entries[i];
            bool procedural = (e.mask & gpu::MASK_HYBRID_PROCEDURAL) != 0;
            // Address 0 is an inactive TLAS instance: an object without bricks, an entry without
            // slotted bricks, and the field entries of the selective scheme (kept so that custom
            // index = entry index).
            VkDeviceAddress blas = !procedural   ? meshBlases[e.meshIndex].address()
                                   : regions      ? 0
                                   : brickEntries && blendBricks
                                       ? (i < entryBrickBlases.size() ? entryBrickBlases[i].address() : 0)
                                   : brickEntries ? brickBlases[e.objectIndex].address()
                                                  : proceduralBlases[e.objectIndex].address();
            out.push_back({e.worldFromObject, e.mask, procedural ? kProceduralHitGroup : kTriangleHitGroup, blas});
        }
        // All regions in one world-space BLAS (primitive i = region i), placed once.
        if (regions && !frame.regions.empty())
            out.push_back({glm::mat4(1.0f), gpu::MASK_BLEND_REGION, kProceduralHitGroup, regionBlas.address()});
        return out;
    }

    void uploadFrame(const FrameData& frame) {
        refillStorageBuffer(ctx, entries, frame.entries, MemoryCategory::Other);
        refillStorageBuffer(ctx, entryNodes, frame.entryBvh.nodes, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, entryIndices, frame.entryBvh.indices, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, entryBounds, frame.entryBounds, MemoryCategory::ProximityBvh);
        refillStorageBuffer(ctx, proximityNodes, frame.proximity.nodes, MemoryCategory::ProximityBvh);
        refillStorageBuffer(ctx, proximityIndices, frame.proximity.indices, MemoryCategory::ProximityBvh);
        if (!frame.regions.empty()) {
            refillStorageBuffer(ctx, blendRegions, frame.regions, MemoryCategory::ProximityBvh);
            if (!frame.regionCells.empty())
                refillStorageBuffer(ctx, blendCells, frame.regionCells, MemoryCategory::ProximityBvh);
            if (rt) {
                std::vector<Aabb> boxes;
                for (const gpu::GpuBlendRegion& r : frame.regions) {
                    Aabb b;
                    b.lo = r.lo;
                    b.hi = r.hi;
                    boxes.push_back(b);
                }
                auto t0 = std::chrono::steady_clock::now();
                regionBlas = buildProceduralBlas(ctx, boxes);
                stats.regionBlasMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
            }
        }
        tlasBuilds.clear();
        if (rt) tlas = queueTlas(tlasBuilds, tlasEntries(frame), tlasInstances);
        VkDeviceSize outBytes = VkDeviceSize(frame.constants.width) * frame.constants.height * sizeof(gpu::PixelAov);
        if (!output || output.size() < outBytes)
            output = Buffer(ctx, outBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryCategory::Images, BufferMemory::HostVisible);
        writeDescriptors();
    }

    void writeDescriptors() {
        const Buffer* buffers[gpu::BINDING_COUNT] = {};
        buffers[gpu::BINDING_OUTPUT] = &output;
        buffers[gpu::BINDING_POSITIONS] = &positions;
        buffers[gpu::BINDING_NORMALS] = &normals;
        buffers[gpu::BINDING_TRIANGLES] = &triangles;
        buffers[gpu::BINDING_MESHES] = &meshes;
        buffers[gpu::BINDING_MESH_NODES] = &meshNodes;
        buffers[gpu::BINDING_INSTANCES] = &entries;
        buffers[gpu::BINDING_INSTANCE_NODES] = &entryNodes;
        buffers[gpu::BINDING_INSTANCE_INDICES] = &entryIndices;
        buffers[gpu::BINDING_GRID_VALUES] = &gridValues;
        buffers[gpu::BINDING_SDF_OBJECTS] = &sdfObjects;
        buffers[gpu::BINDING_PROXIMITY_NODES] = &proximityNodes;
        buffers[gpu::BINDING_PROXIMITY_INDICES] = &proximityIndices;
        buffers[gpu::BINDING_INSTANCE_BOUNDS] = &entryBounds;
        buffers[gpu::BINDING_BRICK_OBJECTS] = &brickObjects;
        buffers[gpu::BINDING_BRICKS] = &bricks;
        buffers[gpu::BINDING_BRICK_SLOTS] = &brickSlots;
        buffers[gpu::BINDING_BRICK_TEXELS] = &brickWords;
        buffers[gpu::BINDING_BLEND_BRICKS] = &blendBricks;
        buffers[gpu::BINDING_BRICK_ACTIVE] = &brickActive;
        buffers[gpu::BINDING_BRICK_NODES] = &brickNodes;
        buffers[gpu::BINDING_BRICK_INDICES] = &brickIndices;
        buffers[gpu::BINDING_BRICK_WORK] = &brickWork;
        buffers[gpu::BINDING_BRICK_POSES] = &brickPoses;
        buffers[gpu::BINDING_BLEND_REGIONS] = &blendRegions;
        buffers[gpu::BINDING_BLEND_CELLS] = &blendCells;
        buffers[gpu::BINDING_BRICK_BOX_JOBS] = &brickBoxJobs;
        buffers[gpu::BINDING_BRICK_AABBS] = &brickBoxAabbs;
        buffers[gpu::BINDING_BRICK_POOL] = &brickPool;
        VkDescriptorBufferInfo infos[gpu::BINDING_COUNT];
        std::vector<VkWriteDescriptorSet> writes;
        for (uint32_t b = 0; b < gpu::BINDING_COUNT; ++b) {
            if (!buffers[b]) continue;
            infos[b] = {buffers[b]->handle(), 0, VK_WHOLE_SIZE};
            VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
            w.dstSet = set;
            w.dstBinding = b;
            w.descriptorCount = 1;
            w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            w.pBufferInfo = &infos[b];
            writes.push_back(w);
        }
        VkAccelerationStructureKHR tlasHandle = tlas.handle();
        VkWriteDescriptorSetAccelerationStructureKHR asWrite{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET_ACCELERATION_STRUCTURE_KHR};
        asWrite.accelerationStructureCount = 1;
        asWrite.pAccelerationStructures = &tlasHandle;
        if (rt) {
            VkWriteDescriptorSet w{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET, &asWrite};
            w.dstSet = set;
            w.dstBinding = gpu::BINDING_TLAS;
            w.descriptorCount = 1;
            w.descriptorType = VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR;
            writes.push_back(w);
        }
        vkUpdateDescriptorSets(ctx.device(), uint32_t(writes.size()), writes.data(), 0, nullptr);
    }

    // The Hybrid-B update pass, then a barrier so the box pass and the trace read the new texels.
    void updateBricks(VkCommandBuffer cmd, const gpu::FrameConstants& fc, VkShaderStageFlags stages) {
        if (brickRewritesAll) { // the pool starts afresh: no slot owns blocks of the old one
            vkCmdFillBuffer(cmd, brickWords.handle(), 0, VK_WHOLE_SIZE, 0);
            VkMemoryBarrier cleared{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
            cleared.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
            cleared.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
            vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &cleared, 0,
                                 nullptr, 0, nullptr);
        }
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, brickUpdatePipeline.get());
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelineLayout.get(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, pipelineLayout.get(), stages, 0, sizeof(fc), &fc);
        vkCmdDispatch(cmd, brickWorkGroups[0], brickWorkGroups[1], 1);
        VkMemoryBarrier b{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        b.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        b.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 1, &b, 0,
                             nullptr, 0, nullptr);
    }

    // Selective Hybrid-B (rt): the box pass writes the surface boxes of the rebuilt entries'
    // slotted bricks, then their BLASes are built from them.
    void recordBrickBlases(VkCommandBuffer cmd, const gpu::FrameConstants& fc, VkShaderStageFlags stages) {
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, brickBoxesPipeline.get());
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipelineLayout.get(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, pipelineLayout.get(), stages, 0, sizeof(fc), &fc);
        vkCmdDispatch(cmd, (brickBoxJobCount + kBoxGroupSize - 1) / kBoxGroupSize, 1, 1);
        VkMemoryBarrier toBuild{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        toBuild.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        toBuild.dstAccessMask = VK_ACCESS_SHADER_READ_BIT; // how builds read their inputs
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR,
                             0, 1, &toBuild, 0, nullptr, 0, nullptr);
        blasBuilds.record(cmd);
        builtBarrier(cmd, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR | VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR);
    }

    void trace(const gpu::FrameConstants& fc) {
        VkPipelineBindPoint bind = rt ? VK_PIPELINE_BIND_POINT_RAY_TRACING_KHR : VK_PIPELINE_BIND_POINT_COMPUTE;
        VkPipeline tracePipeline = rt ? VK_NULL_HANDLE : computeTracePipeline(fc.pipeline);
        VkShaderStageFlags stages = rt ? VK_SHADER_STAGE_COMPUTE_BIT | VK_SHADER_STAGE_RAYGEN_BIT_KHR |
                                             VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR | VK_SHADER_STAGE_MISS_BIT_KHR |
                                             VK_SHADER_STAGE_INTERSECTION_BIT_KHR | VK_SHADER_STAGE_ANY_HIT_BIT_KHR
                                       : VK_SHADER_STAGE_COMPUTE_BIT;
        ctx.submitAndWait([&](VkCommandBuffer cmd) {
            // Uploads and acceleration-structure builds of earlier submissions become visible.
            VkMemoryBarrier barrier{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
            barrier.srcAccessMask = VK_ACCESS_MEMORY_WRITE_BIT;
            barrier.dstAccessMask = VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT;
            vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 1,
                                 &barrier, 0, nullptr, 0, nullptr);
            brickPassRecorded = brickWorkGroups[0] > 0 || brickBoxJobCount > 0;
            if (brickPassRecorded && timestamps) {
                vkCmdResetQueryPool(cmd, timestamps.get(), kBricksBegin, 2);
                vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps.get(), kBricksBegin);
            }
            if (brickWorkGroups[0] > 0) updateBricks(cmd, fc, stages);
            if (brickBoxJobCount > 0) recordBrickBlases(cmd, fc, stages);
            if (brickPassRecorded && timestamps)
                vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps.get(), kBricksEnd);
            if (rt) {
                if (timestamps) {
                    vkCmdResetQueryPool(cmd, timestamps.get(), kTlasBegin, 2);
                    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps.get(), kTlasBegin);
                }
                tlasBuilds.record(cmd);
                if (timestamps)
                    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR, timestamps.get(), kTlasEnd);
                builtBarrier(cmd, VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR);
            }
            if (timestamps) {
                vkCmdResetQueryPool(cmd, timestamps.get(), kTraceBegin, 2);
                vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps.get(), kTraceBegin);
            }
            bool bricks = fc.pipeline == gpu::PIPELINE_HYBRID_B || fc.pipeline == gpu::PIPELINE_HYBRID_B_SDF;
            const RtPipeline& rtp = bricks ? rtBrickPipeline : rtPipeline;
            vkCmdBindPipeline(cmd, bind, rt ? rtp.pipeline.get() : tracePipeline);
            vkCmdBindDescriptorSets(cmd, bind, pipelineLayout.get(), 0, 1, &set, 0, nullptr);
            vkCmdPushConstants(cmd, pipelineLayout.get(), stages, 0, sizeof(fc), &fc);
            if (rt)
                ctx.vkCmdTraceRaysKHR(cmd, &rtp.raygen, &rtp.miss, &rtp.hit, &rtp.callable, fc.width, fc.height, 1);
            else
                vkCmdDispatch(cmd, (fc.width + 7) / 8, (fc.height + 7) / 8, 1);
            if (timestamps)
                vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps.get(), kTraceEnd);
            VkMemoryBarrier toHost{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
            toHost.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
            toHost.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
            vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &toHost, 0,
                                 nullptr, 0, nullptr);
        });
    }
};

namespace {
// Resource failures deep inside get the scene's file; a host allocation failure that the
// budgets did not foresee becomes the same clean error instead of std::bad_alloc.
template <class F> auto withResourceErrors(const Scene& scene, F&& f) {
    try {
        return f();
    } catch (const ResourceError& e) {
        throw e.withSceneFile(scene.file.string());
    } catch (const std::bad_alloc&) {
        throw ResourceError(scene.file.string(), "resources", "out of host memory (an allocation failed); the scene needs "
                                                              "more memory than this machine has");
    }
}
} // namespace

ResourceRequest resourceRequest(const Context& ctx, const std::vector<FrameDesc>& frames) {
    ResourceRequest r;
    r.rt = ctx.backend() == BackendKind::RayTracing;
    r.images = uint32_t(frames.size());
    r.cacheDir = defaultSdfCacheDir();
    for (const FrameDesc& f : frames) {
        r.pipelines.push_back(f.pipeline);
        r.coarseGrids |= needsCoarseGrids(f);
        r.fineGrids |= needsFineGrids(f);
        r.width = std::max(r.width, f.width);
        r.height = std::max(r.height, f.height);
    }
    return r;
}

void checkRenderResources(const Context& ctx, const Scene& scene, const std::vector<FrameDesc>& frames) {
    ResourceLimits limits;
    limits.deviceBytes = ctx.deviceMemoryBudget();
    limits.deviceIsHost = ctx.deviceIsHost();
    withResourceErrors(scene, [&] { checkResources(scene, resourceRequest(ctx, frames), limits); });
}

Renderer::Renderer(Context& ctx, const Scene& scene)
    : impl_(withResourceErrors(scene, [&] { return std::make_unique<Impl>(ctx, scene); })) {}
Renderer::~Renderer() = default;

void Renderer::renderFrame(const FrameDesc& desc) {
    withResourceErrors(impl_->scene, [&] { renderFrameImpl(desc); });
}

void Renderer::renderFrameImpl(const FrameDesc& desc) {
    auto start = std::chrono::steady_clock::now();
    Impl& m = *impl_;
    m.uploadSdfData({needsCoarseGrids(desc), needsFineGrids(desc)});
    bool bricks = desc.pipeline == PipelineKind::HybridB;
    if (bricks) m.ensureBricks();
    FrameData frame = prepareFrame(m.scene, m.geometry, desc, bricks ? &m.brickSet->objectBounds : nullptr,
                                   m.regionFinder.get());
    m.stats = FrameStats{};
    m.brickWorkGroups[0] = m.brickWorkGroups[1] = 0;
    // Hybrid-B: a frame whose refreshes overflow the brick pool is redone with every slot
    // refreshed into a pool sized from what they asked for, so it fits the second time; the
    // bound only guards against a bug.
    constexpr uint32_t kMaxPoolRedos = 3;
    for (bool refreshAll = false;; refreshAll = true) {
        uint32_t work = 0;
        if (bricks) {
            auto planFrame = [&](bool all) {
                return m.brickScheduler->plan(m.scene, frame, desc.brickUpdate, m.brickSlotLimit, m.brickSlotLimitName,
                                              m.regionFinder.get(), all);
            };
            BrickPlan plan = planFrame(refreshAll);
            if (!refreshAll && plan.allRefreshed) m.brickPoolAppends = false;
            // Blocks left behind by earlier refreshes fill the pool: compact it (every slot
            // rewritten from the start) rather than grow it.
            if (!m.poolHolds(plan)) {
                plan = planFrame(true);
                m.stats.brickPoolCompacted = true;
                m.brickPoolAppends = true;
            }
            frame.regionStats = plan.regionStats;
            work = uint32_t(plan.work.size());
            m.stats.bricksUpdated = work;
            m.stats.bricksTotal = plan.bricksTotal;
            m.stats.bricksSlotted = plan.ownSlots;
            // compute: walk each entry's tree of slotted bricks, not its object's of all.
            if (!m.rt && (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0)
                frame.constants.flags |= gpu::FRAME_FLAG_ENTRY_BRICK_TREES;
            m.updateEntryRecords(frame, &plan);
            m.uploadBrickPlan(std::move(plan));
        } else {
            m.updateEntryRecords(frame, nullptr);
        }
        m.stats.regions = frame.regionStats;
        m.stats.instanceBvhCpuMs = frame.instanceBvhMs;
        m.stats.proximityCpuMs = frame.proximityMs;
        m.uploadFrame(frame);
        m.trace(frame.constants);
        if (!bricks || m.readPool(work)) break;
        if (++m.stats.brickPoolRedos > kMaxPoolRedos)
            throw Error("Hybrid-B: the brick pool overflowed " + std::to_string(kMaxPoolRedos) + " times in one frame");
    }
    if (bricks) m.stats.brickPoolWords = m.brickPoolUsed;
    m.lastRegions = frame.regions;
    m.lastRegionCells = frame.regionCells;
    m.outWidth = desc.width;
    m.outHeight = desc.height;
    m.stats.frameCpuMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (m.timestamps) {
        m.stats.gpuTimestamps = true;
        if (m.rt) m.stats.tlasBuildGpuMs = m.pairMs(kTlasBegin);
        m.stats.traceGpuMs = m.pairMs(kTraceBegin);
        if (m.brickPassRecorded) m.stats.brickUpdateGpuMs = m.pairMs(kBricksBegin);
    }
}

AovImage Renderer::readback() const {
    AovImage image;
    image.width = impl_->outWidth;
    image.height = impl_->outHeight;
    image.pixels.resize(size_t(image.width) * image.height);
    if (!image.pixels.empty())
        impl_->output.download(image.pixels.data(), image.pixels.size() * sizeof(gpu::PixelAov));
    return image;
}

AovImage Renderer::render(const FrameDesc& desc) {
    renderFrame(desc);
    return readback();
}

const FrameStats& Renderer::lastStats() const { return impl_->stats; }

const std::vector<gpu::GpuBlendRegion>& Renderer::lastRegions() const { return impl_->lastRegions; }
const std::vector<uint32_t>& Renderer::lastRegionCells() const { return impl_->lastRegionCells; }

BrickSnapshot Renderer::brickSnapshot() const {
    const Impl& m = *impl_;
    if (!m.brickSet) throw Error("brickSnapshot: no Hybrid-B frame rendered yet");
    BrickSnapshot out;
    out.set = m.brickSet.get();
    out.slots.resize(m.brickSlots.size() / sizeof(uint32_t));
    m.brickSlots.download(out.slots.data(), m.brickSlots.size());
    out.words.resize(size_t(m.brickSlotCapacity) * gpu::BRICK_SLOT_WORDS);
    m.brickWords.download(out.words.data(), out.words.size() * sizeof(uint32_t));
    out.active.resize(m.brickSlotCapacity);
    m.brickActive.download(out.active.data(), out.active.size() * sizeof(uint32_t));
    out.pool.resize(m.brickPoolCapacity);
    if (!out.pool.empty()) m.brickPool.download(out.pool.data(), out.pool.size() * sizeof(uint32_t));
    out.poses.resize(m.brickPoses.size() / sizeof(gpu::GpuBrickPoses));
    m.brickPoses.download(out.poses.data(), out.poses.size() * sizeof(gpu::GpuBrickPoses));
    if (m.rt && !m.lastBoxJobs.empty()) {
        out.boxJobs = m.lastBoxJobs;
        out.boxAabbs.resize(size_t(m.lastBoxJobs[0]) * 6);
        m.brickBoxAabbs.download(out.boxAabbs.data(), out.boxAabbs.size() * sizeof(float));
    }
    return out;
}

void Renderer::setBrickPoolEstimate(double wordsPerRefresh) {
    impl_->brickPoolWordsPerWork = std::max(1.0, wordsPerRefresh);
    impl_->brickPoolWordsPerAppend = std::max(1.0, wordsPerRefresh);
}

const MemoryStats& Renderer::memory() const { return impl_->ctx.memoryStats(); }

} // namespace meldrt
