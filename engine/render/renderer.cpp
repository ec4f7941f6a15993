#include "render/renderer.h"

#include "frame/sdf_scene.h"
#include "render/accel_structure.h"
#include "render/pipelines.h"
#include "sdf/sdf_cache.h"
#include "shaders/meldrt_shaders.h"
#include "shared/bindings.h"

#include <chrono>

namespace meldrt {

namespace {
constexpr VkBufferUsageFlags kAsInput = VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR;
// Hit-group records. The procedural group comes first: lavapipe (Mesa 25.0) runs the wrong
// intersection shader for AABB instances whose SBT record offset is not 0, while triangle
// instances honour the offset (found by swapping the two: see the commit message).
constexpr uint32_t kProceduralHitGroup = 0;
constexpr uint32_t kTriangleHitGroup = 1;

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

    // Per-frame data.
    Buffer entries, entryNodes, entryIndices, entryBounds, proximityNodes, proximityIndices, tlasInstances, output;
    AccelerationStructure tlas;

    DescriptorSetLayout setLayout;
    PipelineLayout pipelineLayout;
    DescriptorPool pool;
    VkDescriptorSet set = VK_NULL_HANDLE;
    Pipeline computePipeline;
    RtPipeline rtPipeline;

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
    }

    void createPipelines() {
        setLayout = createSceneSetLayout(ctx);
        pipelineLayout = createScenePipelineLayout(ctx, setLayout.get());
        if (rt) {
            rtPipeline = createRtPipeline(ctx, pipelineLayout.get(),
                {&spirv::rt_raygen_rgen, {&spirv::rt_triangle_rmiss, &spirv::rt_shadow_rmiss},
                 &spirv::rt_triangle_rchit, &spirv::rt_sdf_rint, &spirv::rt_sdf_rchit});
        } else {
            computePipeline = createComputePipeline(ctx, pipelineLayout.get(), spirv::compute_trace_comp);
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

    std::vector<TlasEntry> tlasEntries(const FrameData& frame) const {
        std::vector<TlasEntry> out;
        for (const gpu::GpuInstance& e : frame.entries) {
            bool procedural = (e.mask & gpu::MASK_HYBRID_PROCEDURAL) != 0;
            VkDeviceAddress blas = procedural ? proceduralBlases[e.objectIndex].address() : meshBlases[e.meshIndex].address();
            out.push_back({e.worldFromObject, e.mask, procedural ? kProceduralHitGroup : kTriangleHitGroup, blas});
        }
        return out;
    }

    void uploadFrame(const FrameData& frame) {
        refillStorageBuffer(ctx, entries, frame.entries, MemoryCategory::Other);
        refillStorageBuffer(ctx, entryNodes, frame.entryBvh.nodes, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, entryIndices, frame.entryBvh.indices, MemoryCategory::AccelStructures);
        refillStorageBuffer(ctx, entryBounds, frame.entryBounds, MemoryCategory::ProximityBvh);
        refillStorageBuffer(ctx, proximityNodes, frame.proximity.nodes, MemoryCategory::ProximityBvh);
        refillStorageBuffer(ctx, proximityIndices, frame.proximity.indices, MemoryCategory::ProximityBvh);
        if (rt) tlas = buildTlas(ctx, tlasEntries(frame), tlasInstances, timestamps.get(), kTlasBegin);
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
            if (timestamps) {
                vkCmdResetQueryPool(cmd, timestamps.get(), kTraceBegin, 2);
                vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps.get(), kTraceBegin);
            }
            vkCmdBindPipeline(cmd, bind, rt ? rtPipeline.pipeline.get() : computePipeline.get());
            vkCmdBindDescriptorSets(cmd, bind, pipelineLayout.get(), 0, 1, &set, 0, nullptr);
            vkCmdPushConstants(cmd, pipelineLayout.get(), stages, 0, sizeof(fc), &fc);
            if (rt)
                ctx.vkCmdTraceRaysKHR(cmd, &rtPipeline.raygen, &rtPipeline.miss, &rtPipeline.hit, &rtPipeline.callable,
                                      fc.width, fc.height, 1);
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

Renderer::Renderer(Context& ctx, const Scene& scene) : impl_(std::make_unique<Impl>(ctx, scene)) {}
Renderer::~Renderer() = default;

void Renderer::renderFrame(const FrameDesc& desc) {
    auto start = std::chrono::steady_clock::now();
    Impl& m = *impl_;
    FrameData frame = prepareFrame(m.scene, m.geometry, desc);
    m.uploadSdfData({needsCoarseGrids(desc), needsFineGrids(desc)});
    m.stats = FrameStats{};
    m.stats.instanceBvhCpuMs = frame.instanceBvhMs;
    m.stats.proximityCpuMs = frame.proximityMs;
    m.uploadFrame(frame);
    m.trace(frame.constants);
    m.outWidth = desc.width;
    m.outHeight = desc.height;
    m.stats.frameCpuMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (m.timestamps) {
        m.stats.gpuTimestamps = true;
        if (m.rt) m.stats.tlasBuildGpuMs = m.pairMs(kTlasBegin);
        m.stats.traceGpuMs = m.pairMs(kTraceBegin);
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

const MemoryStats& Renderer::memory() const { return impl_->ctx.memoryStats(); }

} // namespace meldrt
