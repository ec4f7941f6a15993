// Creation of the per-backend pipelines over one shared descriptor set layout.
#pragma once

#include "gpu/buffer.h"
#include "gpu/handle.h"

#include <vector>

namespace meldrt {

DescriptorSetLayout createSceneSetLayout(Context& ctx);
PipelineLayout createScenePipelineLayout(Context& ctx, VkDescriptorSetLayout setLayout);
ShaderModule createShaderModule(Context& ctx, const std::vector<uint32_t>& spirv);

// specialization[i] is the value of the shader's specialization constant with constant_id i (uint).
Pipeline createComputePipeline(Context& ctx, VkPipelineLayout layout, const std::vector<uint32_t>& spirv,
                               const std::vector<uint32_t>& specialization = {});

// A ray-tracing pipeline with its shader binding table.
struct RtPipeline {
    Pipeline pipeline;
    Buffer sbt;
    VkStridedDeviceAddressRegionKHR raygen{}, miss{}, hit{}, callable{};
};

struct RtShaders {
    const std::vector<uint32_t>* raygen;
    std::vector<const std::vector<uint32_t>*> miss; // miss index i
    const std::vector<uint32_t>* triangleClosestHit;     // hit group 1: triangles
    const std::vector<uint32_t>* proceduralIntersection; // hit group 0: SDF entries
    const std::vector<uint32_t>* proceduralClosestHit;
};

RtPipeline createRtPipeline(Context& ctx, VkPipelineLayout layout, const RtShaders& shaders);

} // namespace meldrt
