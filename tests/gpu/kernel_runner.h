// A minimal compute harness for kernel tests: one compute shader with storage buffers at
// bindings 0..N-1 of set 0, a push-constant block and a uint specialisation constant (id 0) that
// selects a variant; each run uploads the buffers, dispatches once and reads one buffer back.
// Its own descriptor and pipeline layouts, so engine pipelines stay untouched.
#pragma once

#include "gpu/buffer.h"
#include "gpu/context.h"
#include "gpu/handle.h"
#include "render/pipelines.h"

#include <cstdint>
#include <cstring>
#include <map>
#include <vector>

namespace meldrt::test {

using Bytes = std::vector<uint8_t>;

template <class T>
Bytes bytesOf(const std::vector<T>& v) {
    Bytes b(v.size() * sizeof(T));
    if (!b.empty()) std::memcpy(b.data(), v.data(), b.size());
    return b;
}

class KernelRunner {
public:
    static constexpr uint32_t kLocalSize = 64; // the kernels' local_size_x

    KernelRunner(Context& ctx, const std::vector<uint32_t>& spirv, uint32_t bindingCount, uint32_t pushBytes)
        : ctx_(ctx), bindingCount_(bindingCount), pushBytes_(pushBytes) {
        std::vector<VkDescriptorSetLayoutBinding> bindings(bindingCount);
        for (uint32_t b = 0; b < bindingCount; ++b)
            bindings[b] = {b, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
        VkDescriptorSetLayoutCreateInfo setInfo{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        setInfo.bindingCount = bindingCount;
        setInfo.pBindings = bindings.data();
        VkDescriptorSetLayout setLayout;
        VK_CHECK(vkCreateDescriptorSetLayout(ctx.device(), &setInfo, nullptr, &setLayout));
        setLayout_ = DescriptorSetLayout(ctx.device(), setLayout);

        VkPushConstantRange push{VK_SHADER_STAGE_COMPUTE_BIT, 0, pushBytes};
        VkPipelineLayoutCreateInfo layoutInfo{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        layoutInfo.setLayoutCount = 1;
        layoutInfo.pSetLayouts = &setLayout;
        layoutInfo.pushConstantRangeCount = 1;
        layoutInfo.pPushConstantRanges = &push;
        VkPipelineLayout layout;
        VK_CHECK(vkCreatePipelineLayout(ctx.device(), &layoutInfo, nullptr, &layout));
        layout_ = PipelineLayout(ctx.device(), layout);
        module_ = createShaderModule(ctx, spirv);
    }

    // Runs variant `variant` (the value of specialisation constant 0; its pipeline is built on
    // first use). buffers[b] is binding b's contents (empty ones get 4 zero bytes, so they still
    // bind); binding `output` gets outputBytes of zeros instead and is returned after the
    // dispatch of ceil(invocations / kLocalSize) groups.
    Bytes run(uint32_t variant, const std::vector<Bytes>& buffers, uint32_t output, size_t outputBytes,
              const void* push, uint32_t invocations) {
        VkPipeline pipeline = pipelineFor(variant);
        std::vector<Buffer> gpuBuffers;
        gpuBuffers.reserve(bindingCount_);
        for (uint32_t b = 0; b < bindingCount_; ++b) {
            Bytes contents = b == output ? Bytes(outputBytes, 0) : buffers.at(b);
            if (contents.empty()) contents.assign(4, 0);
            gpuBuffers.emplace_back(ctx_, contents.size(), VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryCategory::Other);
            gpuBuffers.back().upload(contents.data(), contents.size());
        }
        DescriptorPool pool = makePool();
        VkDescriptorSet set = allocateSet(pool.get());
        writeSet(set, gpuBuffers);
        ctx_.submitAndWait([&](VkCommandBuffer cmd) { record(cmd, pipeline, set, push, invocations); });
        Bytes out(outputBytes);
        if (outputBytes > 0) gpuBuffers[output].download(out.data(), outputBytes);
        return out;
    }

private:
    VkPipeline pipelineFor(uint32_t variant) {
        auto found = pipelines_.find(variant);
        if (found != pipelines_.end()) return found->second.get();
        VkSpecializationMapEntry entry{0, 0, sizeof(uint32_t)};
        VkSpecializationInfo spec{1, &entry, sizeof(uint32_t), &variant};
        VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
        info.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
        info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
        info.stage.module = module_.get();
        info.stage.pName = "main";
        info.stage.pSpecializationInfo = &spec;
        info.layout = layout_.get();
        VkPipeline pipeline;
        VK_CHECK(vkCreateComputePipelines(ctx_.device(), VK_NULL_HANDLE, 1, &info, nullptr, &pipeline));
        return pipelines_.emplace(variant, Pipeline(ctx_.device(), pipeline)).first->second.get();
    }

    DescriptorPool makePool() {
        VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, bindingCount_};
        VkDescriptorPoolCreateInfo info{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        info.maxSets = 1;
        info.poolSizeCount = 1;
        info.pPoolSizes = &size;
        VkDescriptorPool pool;
        VK_CHECK(vkCreateDescriptorPool(ctx_.device(), &info, nullptr, &pool));
        return DescriptorPool(ctx_.device(), pool);
    }

    VkDescriptorSet allocateSet(VkDescriptorPool pool) {
        VkDescriptorSetLayout layout = setLayout_.get();
        VkDescriptorSetAllocateInfo alloc{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
        alloc.descriptorPool = pool;
        alloc.descriptorSetCount = 1;
        alloc.pSetLayouts = &layout;
        VkDescriptorSet set;
        VK_CHECK(vkAllocateDescriptorSets(ctx_.device(), &alloc, &set));
        return set;
    }

    void writeSet(VkDescriptorSet set, const std::vector<Buffer>& buffers) {
        std::vector<VkDescriptorBufferInfo> infos(bindingCount_);
        std::vector<VkWriteDescriptorSet> writes(bindingCount_);
        for (uint32_t b = 0; b < bindingCount_; ++b) {
            infos[b] = {buffers[b].handle(), 0, VK_WHOLE_SIZE};
            writes[b] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
            writes[b].dstSet = set;
            writes[b].dstBinding = b;
            writes[b].descriptorCount = 1;
            writes[b].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
            writes[b].pBufferInfo = &infos[b];
        }
        vkUpdateDescriptorSets(ctx_.device(), bindingCount_, writes.data(), 0, nullptr);
    }

    void record(VkCommandBuffer cmd, VkPipeline pipeline, VkDescriptorSet set, const void* push, uint32_t invocations) {
        // The uploads of earlier submissions become visible to the shader, and its writes to the
        // copy that reads the output back.
        VkMemoryBarrier before{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        before.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        before.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &before, 0,
                             nullptr, 0, nullptr);
        vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
        vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout_.get(), 0, 1, &set, 0, nullptr);
        vkCmdPushConstants(cmd, layout_.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0, pushBytes_, push);
        vkCmdDispatch(cmd, (invocations + kLocalSize - 1) / kLocalSize, 1, 1);
        VkMemoryBarrier after{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        after.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        after.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_HOST_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                             VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &after, 0, nullptr, 0,
                             nullptr);
    }

    Context& ctx_;
    uint32_t bindingCount_, pushBytes_;
    DescriptorSetLayout setLayout_;
    PipelineLayout layout_;
    ShaderModule module_;
    std::map<uint32_t, Pipeline> pipelines_;
};

} // namespace meldrt::test
