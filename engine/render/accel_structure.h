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

// Builds recorded into a command buffer of the caller's (the frame's), so that they can read
// inputs that earlier commands in it write (selective Hybrid-B's brick boxes) and later commands
// can read them (the TLAS over those BLASes, the trace). queue() creates each structure at once,
// so its address is known before the build runs; record() records every queued build in one
// call (they may run in parallel, each with its own part of one scratch buffer) and empties the
// queue. The scratch buffer is kept for the next frame; the caller waits for each submission.
class DeferredBuilds {
public:
    explicit DeferredBuilds(Context& ctx) : ctx_(&ctx) {}
    // geometry: its data addresses must stay valid until the command buffer has run.
    AccelerationStructure queue(VkAccelerationStructureTypeKHR type, const VkAccelerationStructureGeometryKHR& geometry,
                                const VkAccelerationStructureBuildRangeInfoKHR& range);
    bool empty() const { return items_.empty(); }
    size_t size() const { return items_.size(); }
    void record(VkCommandBuffer cmd);
    // Drops what is queued (a frame that failed before recording it).
    void clear() {
        items_.clear();
        scratchBytes_ = 0;
    }
    Context& context() const { return *ctx_; }

private:
    struct Item {
        VkAccelerationStructureTypeKHR type;
        VkAccelerationStructureKHR target;
        VkAccelerationStructureGeometryKHR geometry;
        VkAccelerationStructureBuildRangeInfoKHR range;
        VkDeviceSize scratchOffset;
    };
    Context* ctx_;
    std::vector<Item> items_;
    VkDeviceSize scratchBytes_ = 0;
    Buffer scratch_;
};

// A procedural BLAS over `count` AABBs of a device buffer, from AABB `first` on (object space,
// VkAabbPositionsKHR), built when `builds` is recorded.
AccelerationStructure queueProceduralBlas(DeferredBuilds& builds, const Buffer& aabbs, uint32_t first, uint32_t count);

// One TLAS record: the entry's transform, mask and hit group, and the BLAS it places.
struct TlasEntry {
    glm::mat4 worldFromObject;
    uint32_t mask;
    uint32_t hitGroup; // shader binding table record offset
    VkDeviceAddress blas;
};

// A TLAS over `entries` (instanceCustomIndex = position in the array), built when `builds` is
// recorded (after the BLAS builds it reads, with a barrier between them).
AccelerationStructure queueTlas(DeferredBuilds& builds, const std::vector<TlasEntry>& entries, Buffer& instanceBuffer);

// Acceleration-structure builds recorded so far become readable by the stages in `dst`.
void recordBuiltBarrier(VkCommandBuffer cmd, VkPipelineStageFlags dst);

} // namespace meldrt
