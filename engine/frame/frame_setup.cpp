#include "frame/frame_setup.h"

#include "core/error.h"

#include <cmath>

namespace meldrt {

const char* toString(PassKind pass) {
    switch (pass) {
    case PassKind::Composite: return "composite";
    case PassKind::Triangle: return "triangle";
    case PassKind::Sdf: return "sdf";
    case PassKind::All: return "all";
    }
    return "?";
}

gpu::FrameConstants makeFrameConstants(const Scene& scene, const FrameDesc& desc) {
    const Camera& cam = scene.camera;
    gpu::FrameConstants fc{};
    glm::vec3 forward = glm::normalize(cam.target - cam.position);
    glm::vec3 right = glm::normalize(glm::cross(forward, cam.up));
    fc.cameraPosition = cam.position;
    fc.cameraForward = forward;
    fc.cameraRight = right;
    fc.cameraUp = glm::cross(right, forward);
    fc.tanHalfFovY = std::tan(glm::radians(cam.fovYDeg) * 0.5f);
    fc.aspect = float(desc.width) / float(desc.height);
    fc.width = desc.width;
    fc.height = desc.height;
    fc.lightDirection = glm::normalize(scene.light.direction);
    fc.ambient = scene.light.ambient;
    fc.background = scene.render.background;
    fc.shadows = scene.light.shadows ? 1u : 0u;
    // The triangle pipeline sees hybrid objects through their triangles.
    fc.cullMask = gpu::MASK_TRIANGLE_OBJECT | gpu::MASK_HYBRID_TRIANGLES;
    fc.shadowMask = gpu::MASK_TRIANGLE_OBJECT | gpu::MASK_HYBRID_TRIANGLES;
    return fc;
}

FrameData prepareFrame(const Scene& scene, const GeometryBuffers& geometry, const FrameDesc& desc) {
    if (desc.pipeline != PipelineKind::Triangle)
        throw NotImplementedError(std::string("pipeline '") + toString(desc.pipeline) + "'");
    FrameData frame;
    frame.constants = makeFrameConstants(scene, desc);
    for (size_t i = 0; i < scene.instances.size(); ++i) {
        const Object& obj = scene.objects[scene.instances[i].objectIndex];
        uint32_t mask = obj.type == ObjectType::Triangle ? gpu::MASK_TRIANGLE_OBJECT : gpu::MASK_HYBRID_TRIANGLES;
        frame.instances.push_back(makeGpuInstance(scene.worldFromObject(i, desc.timeS), obj.meshIndex, mask, obj.color,
                                                  scene.instances[i].objectIndex));
    }
    frame.instanceBvh = buildInstanceBvh(geometry, frame.instances);
    return frame;
}

} // namespace meldrt
