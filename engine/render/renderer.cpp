#include "render/renderer.h"

#include "render/accel_structure.h"
#include "render/pipelines.h"
#include "shaders/meldrt_shaders.h"
#include "shared/bindings.h"

namespace meldrt {

namespace {
constexpr VkBufferUsageFlags kAsInput = VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR;
}

struct Renderer::Impl {
    Context& ctx;
    const Scene& scene;
    GeometryBuffers geometry;

    // Static scene data.
    Buffer positions, normals, triangles, meshes, meshNodes;
    std::vector<AccelerationStructure> blases;

    // Per-frame data.
    Buffer instances, instanceNodes, instanceIndices, tlasInstances, output;
    AccelerationStructure tlas;

    DescriptorSetLayout setLayout;
    PipelineLayout pipelineLayout;
    DescriptorPool pool;
    VkDescriptorSet set = VK_NULL_HANDLE;
    Pipeline computePipeline;
    RtPipeline rtPipeline;

    Impl(Context& c, const Scene& s) : ctx(c), scene(s) {
        geometry = buildGeometryBuffers(scene.meshes);
        VkBufferUsageFlags extra = ctx.backend() == BackendKind::RayTracing ? kAsInput : 0;
        positions = makeStorageBuffer(ctx, geometry.positions, MemoryCategory::VertexIndex, extra);
        normals = makeStorageBuffer(ctx, geometry.normals, MemoryCategory::VertexIndex);
        triangles = makeStorageBuffer(ctx, geometry.triangles, MemoryCategory::VertexIndex, extra);
        meshes = makeStorageBuffer(ctx, geometry.meshes, MemoryCategory::Other);
        meshNodes = makeStorageBuffer(ctx, geometry.meshNodes, MemoryCategory::AccelStructures);
        if (ctx.backend() == BackendKind::RayTracing)
            blases = buildBlases(ctx, geometry, {&positions, &triangles, uint32_t(geometry.positions.size())});
        createPipelines();
    }

    void createPipelines() {
        setLayout = createSceneSetLayout(ctx);
        pipelineLayout = createScenePipelineLayout(ctx, setLayout.get());
        if (ctx.backend() == BackendKind::RayTracing) {
            rtPipeline = createRtPipeline(ctx, pipelineLayout.get(),
                {&spirv::rt_triangle_rgen, {&spirv::rt_triangle_rmiss, &spirv::rt_shadow_rmiss}, &spirv::rt_triangle_rchit});
        } else {
            computePipeline = createComputePipeline(ctx, pipelineLayout.get(), spirv::compute_triangle_comp);
        }
        VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, gpu::BINDING_COUNT},
                                        {VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR, 1}};
        VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        info.maxSets = 1;
        info.poolSizeCount = ctx.backend() == BackendKind::RayTracing ? 2 : 1;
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

    void uploadFrame(const FrameData& frame) {
        instances = makeStorageBuffer(ctx, frame.instances, MemoryCategory::Other);
        instanceNodes = makeStorageBuffer(ctx, frame.instanceBvh.nodes, MemoryCategory::AccelStructures);
        instanceIndices = makeStorageBuffer(ctx, frame.instanceBvh.indices, MemoryCategory::AccelStructures);
        if (ctx.backend() == BackendKind::RayTracing) tlas = buildTlas(ctx, frame.instances, blases, tlasInstances);
        VkDeviceSize outBytes = VkDeviceSize(frame.constants.width) * frame.constants.height * sizeof(gpu::PixelAov);
        if (!output || output.size() < outBytes)
            output = Buffer(ctx, outBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryCategory::Images, BufferMemory::HostVisible);
        writeDescriptors();
    }

    void writeDescriptors() {
        const Buffer* buffers[] = {&output, &positions, &normals, &triangles, &meshes, &meshNodes,
                                   &instances, &instanceNodes, &instanceIndices};
        VkDescriptorBufferInfo infos[9];
        std::vector<VkWriteDescriptorSet> writes;
        for (uint32_t b = 0; b < 9; ++b) {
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
        if (ctx.backend() == BackendKind::RayTracing) {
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
        bool rt = ctx.backend() == BackendKind::RayTracing;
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
            vkCmdBindPipeline(cmd, bind, rt ? rtPipeline.pipeline.get() : computePipeline.get());
            vkCmdBindDescriptorSets(cmd, bind, pipelineLayout.get(), 0, 1, &set, 0, nullptr);
            vkCmdPushConstants(cmd, pipelineLayout.get(), stages, 0, sizeof(fc), &fc);
            if (rt)
                ctx.vkCmdTraceRaysKHR(cmd, &rtPipeline.raygen, &rtPipeline.miss, &rtPipeline.hit, &rtPipeline.callable,
                                      fc.width, fc.height, 1);
            else
                vkCmdDispatch(cmd, (fc.width + 7) / 8, (fc.height + 7) / 8, 1);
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

AovImage Renderer::render(const FrameDesc& desc) {
    FrameData frame = prepareFrame(impl_->scene, impl_->geometry, desc);
    impl_->uploadFrame(frame);
    impl_->trace(frame.constants);
    AovImage image;
    image.width = desc.width;
    image.height = desc.height;
    image.pixels.resize(size_t(desc.width) * desc.height);
    impl_->output.download(image.pixels.data(), image.pixels.size() * sizeof(gpu::PixelAov));
    return image;
}

} // namespace meldrt
