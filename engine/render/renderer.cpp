#include "render/renderer.h"

#include "frame/blend_regions.h"
#include "frame/sdf_scene.h"
#include "render/accel_structure.h"
#include "render/brick_stage.h"
#include "render/pipelines.h"
#include "render/region_stage.h"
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

    // Selective scheme: the frame's blend regions on the device (region_stage.h).
    RegionStage regions;

    // Every pipeline's entry records (proximity.h): per procedural entry its contributors, then
    // on Hybrid-B what its bricks need (BrickStage::entryTail).
    Buffer blendBricks;
    std::vector<uint32_t> entryRecords; // what blendBricks holds

    // Hybrid-B: everything it keeps on the device (brick_stage.h), built at its first frame.
    BrickStage bricks;

    // Per-frame data.
    Buffer entries, entryNodes, entryIndices, entryBounds, proximityNodes, proximityIndices, tlasInstances, output;
    AccelerationStructure tlas;
    // The TLAS build recorded into the frame's command buffer (after the brick BLASes' builds).
    DeferredBuilds tlasBuilds{ctx};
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

    Impl(Context& c, const Scene& s)
        : ctx(c), scene(s), rt(c.backend() == BackendKind::RayTracing), regions(c, rt), bricks(c, s, rt) {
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
        // The entry records' binding is valid before the first frame (one placeholder element).
        blendBricks = makeStorageBuffer(ctx, std::vector<uint32_t>(1), MemoryCategory::Other);
        createPipelines();
        createTimestamps();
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
    // BVH, followed on Hybrid-B (plan) by what the brick stage puts there: on rt, selective, the
    // bricks of the entry's BLAS (bricks.rint maps primitives back through it); on compute
    // (FRAME_FLAG_ENTRY_BRICK_TREES), its tree of slotted bricks.
    void updateEntryRecords(const FrameData& frame, const BrickPlan* plan) {
        auto t0 = std::chrono::steady_clock::now();
        if (plan) bricks.prepareEntries(frame, *plan);
        std::vector<uint32_t> records(frame.entries.size(), 0); // per entry: offset of its record
        for (size_t e = 0; e < frame.entries.size(); ++e) {
            if ((frame.entries[e].mask & gpu::MASK_HYBRID_PROCEDURAL) == 0) continue;
            records[e] = uint32_t(records.size());
            appendEntryRecord(records, frame.contributors.at(e), bricks.entryTail(e));
        }
        if (records != entryRecords) { // static frames keep theirs: no upload
            // Hybrid-B's count as brick data (they hold its brick lists); the others' are
            // proximity results.
            refillStorageBuffer(ctx, blendBricks, records, plan ? MemoryCategory::BrickData : MemoryCategory::ProximityBvh);
            entryRecords = std::move(records);
        }
        if (rt && plan && (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0)
            stats.regionBlasMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }

    std::vector<TlasEntry> tlasEntries(const FrameData& frame) const {
        std::vector<TlasEntry> out;
        bool brickEntries = frame.constants.pipeline == gpu::PIPELINE_HYBRID_B ||
                            frame.constants.pipeline == gpu::PIPELINE_HYBRID_B_SDF;
        bool regionFrame = (frame.constants.flags & gpu::FRAME_FLAG_BLEND_REGIONS) != 0;
        bool selectiveBricks = (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0;
        for (size_t i = 0; i < frame.entries.size(); ++i) {
            const gpu::GpuInstance& e = frame.entries[i];
            bool procedural = (e.mask & gpu::MASK_HYBRID_PROCEDURAL) != 0;
            // Address 0 is an inactive TLAS instance: an object without bricks, an entry without
            // slotted bricks, and the field entries of the selective scheme (kept so that custom
            // index = entry index).
            VkDeviceAddress blas = !procedural   ? meshBlases[e.meshIndex].address()
                                   : regionFrame  ? 0
                                   : brickEntries && selectiveBricks ? bricks.entryBlasAddress(i)
                                   : brickEntries ? bricks.objectBlasAddress(e.objectIndex)
                                                  : proceduralBlases[e.objectIndex].address();
            out.push_back({e.worldFromObject, e.mask, procedural ? kProceduralHitGroup : kTriangleHitGroup, blas});
        }
        // All regions in one world-space BLAS (primitive i = region i), placed once.
        if (regions.placed(frame))
            out.push_back({glm::mat4(1.0f), gpu::MASK_BLEND_REGION, kProceduralHitGroup, regions.blasAddress()});
        return out;
    }

    void uploadFrame(const FrameData& frame) {
        refillStorageBuffer(ctx, entries, frame.entries, MemoryCategory::Other);
        refillStorageBuffer(ctx, entryNodes, frame.entryBvh.nodes, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, entryIndices, frame.entryBvh.indices, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, entryBounds, frame.entryBounds, MemoryCategory::ProximityBvh);
        refillStorageBuffer(ctx, proximityNodes, frame.proximity.nodes, MemoryCategory::ProximityBvh);
        refillStorageBuffer(ctx, proximityIndices, frame.proximity.indices, MemoryCategory::ProximityBvh);
        stats.regionBlasMs += regions.upload(frame); // 0 unless it built the region BLAS (Hybrid-A, rt)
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
        buffers[gpu::BINDING_BLEND_BRICKS] = &blendBricks;
        regions.bind(buffers);
        bricks.bind(buffers);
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
            brickPassRecorded = bricks.hasPasses();
            if (brickPassRecorded && timestamps) {
                vkCmdResetQueryPool(cmd, timestamps.get(), kBricksBegin, 2);
                vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps.get(), kBricksBegin);
            }
            if (brickPassRecorded) bricks.recordPasses(cmd, pipelineLayout.get(), set, fc, stages);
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
                recordBuiltBarrier(cmd, VK_PIPELINE_STAGE_RAY_TRACING_SHADER_BIT_KHR);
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
    if (bricks) m.bricks.ensure(m.pipelineLayout.get());
    FrameData frame = prepareFrame(m.scene, m.geometry, desc, bricks ? &m.bricks.set().objectBounds : nullptr,
                                   m.regionFinder.get());
    m.stats = FrameStats{};
    m.bricks.beginFrame();
    // Hybrid-B: a frame whose refreshes overflow the brick pool is redone with every slot
    // refreshed into a pool sized from what they asked for, so it fits the second time; the
    // bound only guards against a bug.
    constexpr uint32_t kMaxPoolRedos = 3;
    for (bool refreshAll = false;; refreshAll = true) {
        uint32_t work = 0;
        if (bricks) {
            auto planFrame = [&](bool all) {
                return m.bricks.scheduler().plan(m.scene, frame, desc.brickUpdate, m.bricks.slotLimit(),
                                                 m.bricks.slotLimitName(), m.regionFinder.get(), all);
            };
            BrickPlan plan = planFrame(refreshAll);
            if (!refreshAll && plan.allRefreshed) m.bricks.pool().noteRewrite(false);
            // Blocks left behind by earlier refreshes fill the pool: compact it (every slot
            // rewritten from the start) rather than grow it.
            if (!m.bricks.pool().holds(plan)) {
                plan = planFrame(true);
                m.stats.brickPoolCompacted = true;
                m.bricks.pool().noteRewrite(true);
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
            m.bricks.upload(std::move(plan));
        } else {
            m.updateEntryRecords(frame, nullptr);
        }
        m.stats.regions = frame.regionStats;
        m.stats.instanceBvhCpuMs = frame.instanceBvhMs;
        m.stats.proximityCpuMs = frame.proximityMs;
        m.uploadFrame(frame);
        m.trace(frame.constants);
        if (!bricks || m.bricks.finishFrame(work)) break;
        if (++m.stats.brickPoolRedos > kMaxPoolRedos)
            throw Error("Hybrid-B: the brick pool overflowed " + std::to_string(kMaxPoolRedos) + " times in one frame");
    }
    if (bricks) m.stats.brickPoolWords = m.bricks.pool().used();
    m.regions.keep(frame);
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

const std::vector<gpu::GpuBlendRegion>& Renderer::lastRegions() const { return impl_->regions.last(); }
const std::vector<uint32_t>& Renderer::lastRegionCells() const { return impl_->regions.lastCells(); }

BrickSnapshot Renderer::brickSnapshot() const { return impl_->bricks.snapshot(); }

void Renderer::setBrickPoolEstimate(double wordsPerRefresh) {
    impl_->bricks.pool().setEstimate(wordsPerRefresh);
}

const MemoryStats& Renderer::memory() const { return impl_->ctx.memoryStats(); }

} // namespace meldrt
