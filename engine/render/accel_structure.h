// Ray-tracing acceleration structures: one BLAS per mesh, one TLAS per frame carrying the
// instance masks of DESIGN.md.
#pragma once

#include "accel/cpu_scene_bvh.h"
#include "gpu/buffer.h"

#include <vector>

namespace meldrt {

class AccelerationStructure {
public:
    AccelerationStructure() = default;
    AccelerationStructure(Context& ctx, VkAccelerationStructureTypeKHR type, VkDeviceSize size);
    ~AccelerationStructure() { reset(); }
    AccelerationStructure(AccelerationStructure&& o) noexcept { *this = std::move(o); }
    AccelerationStructure& operator=(AccelerationStructure&& o) noexcept;

    VkAccelerationStructureKHR handle() const { return handle_; }
    VkDeviceAddress address() const { return address_; }
    void reset();

private:
    Context* ctx_ = nullptr;
    Buffer storage_;
    VkAccelerationStructureKHR handle_ = VK_NULL_HANDLE;
    VkDeviceAddress address_ = 0;
};

// Geometry buffers already on the device, as the BLAS builds read them.
struct DeviceGeometry {
    const Buffer* positions;
    const Buffer* triangles;
    uint32_t vertexCount;
};

std::vector<AccelerationStructure> buildBlases(Context& ctx, const GeometryBuffers& geometry, const DeviceGeometry& dev);

// Builds a TLAS over `instances` (instanceCustomIndex = position in the array).
AccelerationStructure buildTlas(Context& ctx, const std::vector<gpu::GpuInstance>& instances,
                                const std::vector<AccelerationStructure>& blases, Buffer& instanceBuffer);

} // namespace meldrt
