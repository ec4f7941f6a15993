#include "render/pipelines.h"

#include "shared/bindings.h"
#include "shared/gpu_types.h"

#include <cstring>

namespace meldrt {

namespace {
VkShaderStageFlags sceneStages(const Context& ctx) {
    if (ctx.backend() == BackendKind::Compute) return VK_SHADER_STAGE_COMPUTE_BIT;
    return VK_SHADER_STAGE_COMPUTE_BIT | VK_SHADER_STAGE_RAYGEN_BIT_KHR | VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR |
           VK_SHADER_STAGE_MISS_BIT_KHR | VK_SHADER_STAGE_INTERSECTION_BIT_KHR | VK_SHADER_STAGE_ANY_HIT_BIT_KHR;
}

VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }
} // namespace

DescriptorSetLayout createSceneSetLayout(Context& ctx) {
    std::vector<VkDescriptorSetLayoutBinding> bindings;
    for (uint32_t b = 0; b < gpu::BINDING_COUNT; ++b) {
        if (b == gpu::BINDING_TLAS && ctx.backend() != BackendKind::RayTracing) continue;
        VkDescriptorSetLayoutBinding lb{};
        lb.binding = b;
        lb.descriptorType = b == gpu::BINDING_TLAS ? VK_DESCRIPTOR_TYPE_ACCELERATION_STRUCTURE_KHR
                                                   : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        lb.descriptorCount = 1;
        lb.stageFlags = sceneStages(ctx);
        bindings.push_back(lb);
    }
    VkDescriptorSetLayoutCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
    info.bindingCount = uint32_t(bindings.size());
    info.pBindings = bindings.data();
    VkDescriptorSetLayout layout;
    VK_CHECK(vkCreateDescriptorSetLayout(ctx.device(), &info, nullptr, &layout));
    return {ctx.device(), layout};
}

PipelineLayout createScenePipelineLayout(Context& ctx, VkDescriptorSetLayout setLayout) {
    VkPushConstantRange push{sceneStages(ctx), 0, sizeof(gpu::FrameConstants)};
    VkPipelineLayoutCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
    info.setLayoutCount = 1;
    info.pSetLayouts = &setLayout;
    info.pushConstantRangeCount = 1;
    info.pPushConstantRanges = &push;
    VkPipelineLayout layout;
    VK_CHECK(vkCreatePipelineLayout(ctx.device(), &info, nullptr, &layout));
    return {ctx.device(), layout};
}

ShaderModule createShaderModule(Context& ctx, const std::vector<uint32_t>& spirv) {
    VkShaderModuleCreateInfo info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
    info.codeSize = spirv.size() * sizeof(uint32_t);
    info.pCode = spirv.data();
    VkShaderModule module;
    VK_CHECK(vkCreateShaderModule(ctx.device(), &info, nullptr, &module));
    return {ctx.device(), module};
}

Pipeline createComputePipeline(Context& ctx, VkPipelineLayout layout, const std::vector<uint32_t>& spirv,
                               const std::vector<uint32_t>& specialization) {
    ShaderModule module = createShaderModule(ctx, spirv);
    std::vector<VkSpecializationMapEntry> entries;
    for (uint32_t i = 0; i < specialization.size(); ++i)
        entries.push_back({i, uint32_t(i * sizeof(uint32_t)), sizeof(uint32_t)});
    VkSpecializationInfo spec{};
    spec.mapEntryCount = uint32_t(entries.size());
    spec.pMapEntries = entries.data();
    spec.dataSize = specialization.size() * sizeof(uint32_t);
    spec.pData = specialization.data();
    VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
    info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
    info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    info.stage.module = module.get();
    info.stage.pName = "main";
    info.stage.pSpecializationInfo = specialization.empty() ? nullptr : &spec;
    info.layout = layout;
    VkPipeline pipeline;
    VK_CHECK(vkCreateComputePipelines(ctx.device(), VK_NULL_HANDLE, 1, &info, nullptr, &pipeline));
    return {ctx.device(), pipeline};
}

RtPipeline createRtPipeline(Context& ctx, VkPipelineLayout layout, const RtShaders& shaders) {
    std::vector<ShaderModule> modules;
    std::vector<VkPipelineShaderStageCreateInfo> stages;
    std::vector<VkRayTracingShaderGroupCreateInfoKHR> groups;
    auto addStage = [&](const std::vector<uint32_t>& code, VkShaderStageFlagBits stage) {
        modules.push_back(createShaderModule(ctx, code));
        VkPipelineShaderStageCreateInfo s{VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
        s.stage = stage;
        s.module = modules.back().get();
        s.pName = "main";
        stages.push_back(s);
        return uint32_t(stages.size() - 1);
    };
    auto group = [&](VkRayTracingShaderGroupTypeKHR type) {
        VkRayTracingShaderGroupCreateInfoKHR g{VK_STRUCTURE_TYPE_RAY_TRACING_SHADER_GROUP_CREATE_INFO_KHR};
        g.type = type;
        g.generalShader = g.closestHitShader = g.anyHitShader = g.intersectionShader = VK_SHADER_UNUSED_KHR;
        return g;
    };
    auto general = group(VK_RAY_TRACING_SHADER_GROUP_TYPE_GENERAL_KHR);
    general.generalShader = addStage(*shaders.raygen, VK_SHADER_STAGE_RAYGEN_BIT_KHR);
    groups.push_back(general);
    for (const auto* miss : shaders.miss) {
        auto g = group(VK_RAY_TRACING_SHADER_GROUP_TYPE_GENERAL_KHR);
        g.generalShader = addStage(*miss, VK_SHADER_STAGE_MISS_BIT_KHR);
        groups.push_back(g);
    }
    auto procedural = group(VK_RAY_TRACING_SHADER_GROUP_TYPE_PROCEDURAL_HIT_GROUP_KHR);
    procedural.intersectionShader = addStage(*shaders.proceduralIntersection, VK_SHADER_STAGE_INTERSECTION_BIT_KHR);
    procedural.closestHitShader = addStage(*shaders.proceduralClosestHit, VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR);
    groups.push_back(procedural);
    auto triangles = group(VK_RAY_TRACING_SHADER_GROUP_TYPE_TRIANGLES_HIT_GROUP_KHR);
    triangles.closestHitShader = addStage(*shaders.triangleClosestHit, VK_SHADER_STAGE_CLOSEST_HIT_BIT_KHR);
    groups.push_back(triangles);
    const uint32_t hitGroupCount = 2;

    VkRayTracingPipelineCreateInfoKHR info{VK_STRUCTURE_TYPE_RAY_TRACING_PIPELINE_CREATE_INFO_KHR};
    info.stageCount = uint32_t(stages.size());
    info.pStages = stages.data();
    info.groupCount = uint32_t(groups.size());
    info.pGroups = groups.data();
    info.maxPipelineRayRecursionDepth = 1; // shadow rays are traced from ray generation
    info.layout = layout;
    VkPipeline pipeline;
    VK_CHECK(ctx.vkCreateRayTracingPipelinesKHR(ctx.device(), VK_NULL_HANDLE, VK_NULL_HANDLE, 1, &info, nullptr, &pipeline));
    RtPipeline out;
    out.pipeline = Pipeline(ctx.device(), pipeline);

    // Shader binding table: raygen | miss... | hit groups, each region aligned to the base alignment.
    const auto& props = ctx.rtProperties();
    uint32_t handleSize = props.shaderGroupHandleSize;
    VkDeviceSize stride = alignUp(handleSize, props.shaderGroupHandleAlignment);
    VkDeviceSize base = props.shaderGroupBaseAlignment;
    uint32_t missCount = uint32_t(shaders.miss.size());
    VkDeviceSize raygenSize = alignUp(stride, base);
    VkDeviceSize missSize = alignUp(stride * missCount, base);
    VkDeviceSize hitSize = alignUp(stride * hitGroupCount, base);
    std::vector<uint8_t> handles(size_t(handleSize) * groups.size());
    VK_CHECK(ctx.vkGetRayTracingShaderGroupHandlesKHR(ctx.device(), pipeline, 0, uint32_t(groups.size()),
                                                      handles.size(), handles.data()));
    std::vector<uint8_t> table(raygenSize + missSize + hitSize + base, 0);
    auto put = [&](uint32_t groupIndex, VkDeviceSize offset) {
        std::memcpy(table.data() + offset, handles.data() + size_t(groupIndex) * handleSize, handleSize);
    };
    put(0, 0);
    for (uint32_t m = 0; m < missCount; ++m) put(1 + m, raygenSize + m * stride);
    for (uint32_t h = 0; h < hitGroupCount; ++h) put(1 + missCount + h, raygenSize + missSize + h * stride);
    out.sbt = Buffer(ctx, table.size(), VK_BUFFER_USAGE_SHADER_BINDING_TABLE_BIT_KHR, MemoryCategory::Other,
                     BufferMemory::HostVisible);
    // The table must start on a base-aligned address: shift the contents if needed.
    VkDeviceAddress start = alignUp(out.sbt.address(), base);
    VkDeviceSize shift = start - out.sbt.address();
    out.sbt.upload(table.data(), table.size() - shift, shift);
    out.raygen = {start, raygenSize, raygenSize};
    out.miss = {start + raygenSize, stride, missSize};
    out.hit = {start + raygenSize + missSize, stride, hitSize};
    return out;
}

} // namespace meldrt
