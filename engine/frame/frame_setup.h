// CPU-side preparation of one frame, shared by both GPU backends and the CPU reference:
// camera constants, animated instances with their masks, and the instance BVH.
#pragma once

#include "accel/cpu_scene_bvh.h"
#include "scene/scene.h"
#include "shared/gpu_types.h"

#include <vector>

namespace meldrt {

enum class PassKind { Composite, Triangle, Sdf, All };

const char* toString(PassKind pass);

struct FrameDesc {
    uint32_t width = 0;
    uint32_t height = 0;
    float timeS = 0.0f;
    PipelineKind pipeline = PipelineKind::Triangle;
};

// Everything that changes per frame, ready for upload.
struct FrameData {
    gpu::FrameConstants constants{};
    std::vector<gpu::GpuInstance> instances;
    InstanceBvh instanceBvh;
};

gpu::FrameConstants makeFrameConstants(const Scene& scene, const FrameDesc& desc);

// Instances at time t over the scene's geometry buffers (which supply the mesh bounds).
FrameData prepareFrame(const Scene& scene, const GeometryBuffers& geometry, const FrameDesc& desc);

} // namespace meldrt
