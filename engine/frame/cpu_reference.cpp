#include "frame/cpu_reference.h"

#include "accel/cpu_scene_bvh.h"

#include <thread>

namespace meldrt::gpu {
namespace {

// The two backend questions of render_triangle.h, answered by the shared BVH walk over the
// scene bound with CpuTraceScene::Bind.
bool backendTraceClosest(const Ray& ray, float tMin, float tMax, uint mask, TriangleHit& hit) {
    return traceClosest(ray, tMin, tMax, mask, hit);
}

bool backendOccluded(const Ray& ray, float tMin, float tMax, uint mask) { return traceAny(ray, tMin, tMax, mask); }

} // namespace
} // namespace meldrt::gpu

#include "shared/render_triangle.h"

namespace meldrt {

AovImage renderReference(const Scene& scene, const FrameDesc& desc) {
    GeometryBuffers geometry = buildGeometryBuffers(scene.meshes);
    FrameData frame = prepareFrame(scene, geometry, desc);
    CpuTraceScene trace(scene.meshes, frame.instances);
    AovImage image;
    image.width = desc.width;
    image.height = desc.height;
    image.pixels.resize(size_t(desc.width) * desc.height);
    // Rows are independent: split them over the hardware threads.
    unsigned workers = std::max(1u, std::thread::hardware_concurrency());
    std::vector<std::thread> threads;
    for (unsigned w = 0; w < workers; ++w) {
        threads.emplace_back([&, w] {
            CpuTraceScene::Bind bind(trace);
            for (uint32_t y = w; y < desc.height; y += workers)
                for (uint32_t x = 0; x < desc.width; ++x)
                    image.at(x, y) = gpu::renderTrianglePixel(frame.constants, glm::uvec2(x, y));
        });
    }
    for (auto& t : threads) t.join();
    return image;
}

} // namespace meldrt
