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

// A procedural BLAS holding one AABB (object space), for an SDF entry's padded volume.
AccelerationStructure buildProceduralBlas(Context& ctx, const Aabb& box);
// A procedural BLAS over several AABBs (Hybrid-B: an object's candidate bricks; primitive i is box i).
AccelerationStructure buildProceduralBlas(Context& ctx, const std::vector<Aabb>& boxes);

// One TLAS record: the entry's transform, mask and hit group, and the BLAS it places.
struct TlasEntry {
    glm::mat4 worldFromObject;
    uint32_t mask;
    uint32_t hitGroup; // shader binding table record offset
    VkDeviceAddress blas;
};

// Builds a TLAS over `entries` (instanceCustomIndex = position in the array). With a query
// pool, timestamps `firstQuery` and `firstQuery + 1` bracket the build on the GPU.
AccelerationStructure buildTlas(Context& ctx, const std::vector<TlasEntry>& entries, Buffer& instanceBuffer,
                                VkQueryPool timestamps = VK_NULL_HANDLE, uint32_t firstQuery = 0);

} // namespace meldrt
