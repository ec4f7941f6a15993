#include "render/accel_structure.h"

#include <utility>

namespace meldrt {

namespace {

constexpr VkBufferUsageFlags kAsStorageUsage =
    VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_STORAGE_BIT_KHR | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;

// Scratch memory aligned as the device requires.
struct Scratch {
    Buffer buffer;
    VkDeviceAddress address = 0;
    Scratch(Context& ctx, VkDeviceSize size) {
        VkDeviceSize align = std::max<VkDeviceSize>(1, ctx.asProperties().minAccelerationStructureScratchOffsetAlignment);
        buffer = Buffer(ctx, size + align, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT,
                        MemoryCategory::AccelStructures);
        address = (buffer.address() + align - 1) / align * align;
    }
};

VkAccelerationStructureBuildGeometryInfoKHR buildInfo(VkAccelerationStructureTypeKHR type,
                                                      const VkAccelerationStructureGeometryKHR* geometry) {
    VkAccelerationStructureBuildGeometryInfoKHR build{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_GEOMETRY_INFO_KHR};
    build.type = type;
    build.flags = VK_BUILD_ACCELERATION_STRUCTURE_PREFER_FAST_TRACE_BIT_KHR;
    build.mode = VK_BUILD_ACCELERATION_STRUCTURE_MODE_BUILD_KHR;
    build.geometryCount = 1;
    build.pGeometries = geometry;
    return build;
}

VkAccelerationStructureGeometryKHR aabbGeometry(VkDeviceAddress aabbs) {
    VkAccelerationStructureGeometryKHR geom{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
    geom.geometryType = VK_GEOMETRY_TYPE_AABBS_KHR;
    geom.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
    geom.geometry.aabbs.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_AABBS_DATA_KHR;
    geom.geometry.aabbs.data.deviceAddress = aabbs;
    geom.geometry.aabbs.stride = sizeof(VkAabbPositionsKHR);
    return geom;
}

// The instance records of a TLAS over `entries`, uploaded to instanceBuffer (grown as needed),
// and the geometry that reads them.
VkAccelerationStructureGeometryKHR tlasGeometry(Context& ctx, const std::vector<TlasEntry>& entries,
                                                Buffer& instanceBuffer) {
    std::vector<VkAccelerationStructureInstanceKHR> records;
    for (size_t i = 0; i < entries.size(); ++i) {
        const TlasEntry& in = entries[i];
        VkAccelerationStructureInstanceKHR r{};
        for (int row = 0; row < 3; ++row)
            for (int col = 0; col < 4; ++col) r.transform.matrix[row][col] = in.worldFromObject[col][row];
        r.instanceCustomIndex = uint32_t(i);
        r.mask = in.mask & 0xFFu;
        r.instanceShaderBindingTableRecordOffset = in.hitGroup;
        r.flags = VK_GEOMETRY_INSTANCE_TRIANGLE_FACING_CULL_DISABLE_BIT_KHR;
        r.accelerationStructureReference = in.blas;
        records.push_back(r);
    }
    VkDeviceSize bytes = std::max<size_t>(1, records.size()) * sizeof(VkAccelerationStructureInstanceKHR);
    if (!instanceBuffer || instanceBuffer.size() < bytes)
        instanceBuffer = Buffer(ctx, bytes, VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR,
                                MemoryCategory::AccelStructures, BufferMemory::HostVisible);
    instanceBuffer.upload(records.data(), records.size() * sizeof(VkAccelerationStructureInstanceKHR));
    VkAccelerationStructureGeometryKHR geom{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
    geom.geometryType = VK_GEOMETRY_TYPE_INSTANCES_KHR;
    geom.geometry.instances.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_INSTANCES_DATA_KHR;
    geom.geometry.instances.data.deviceAddress = instanceBuffer.address();
    return geom;
}

AccelerationStructure buildOne(Context& ctx, VkAccelerationStructureTypeKHR type,
                               const VkAccelerationStructureGeometryKHR& geometry, uint32_t primitiveCount,
                               const VkAccelerationStructureBuildRangeInfoKHR& range) {
    VkAccelerationStructureBuildGeometryInfoKHR build = buildInfo(type, &geometry);
    VkAccelerationStructureBuildSizesInfoKHR sizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
    ctx.vkGetAccelerationStructureBuildSizesKHR(ctx.device(), VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &build,
                                                &primitiveCount, &sizes);
    AccelerationStructure as(ctx, type, sizes.accelerationStructureSize);
    Scratch scratch(ctx, sizes.buildScratchSize);
    build.dstAccelerationStructure = as.handle();
    build.scratchData.deviceAddress = scratch.address;
    const VkAccelerationStructureBuildRangeInfoKHR* ranges = &range;
    ctx.submitAndWait([&](VkCommandBuffer cmd) { ctx.vkCmdBuildAccelerationStructuresKHR(cmd, 1, &build, &ranges); });
    return as;
}

} // namespace

AccelerationStructure::AccelerationStructure(Context& ctx, VkAccelerationStructureTypeKHR type, VkDeviceSize size)
    : ctx_(&ctx), storage_(ctx, size, kAsStorageUsage, MemoryCategory::AccelStructures) {
    VkAccelerationStructureCreateInfoKHR info{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_CREATE_INFO_KHR};
    info.buffer = storage_.handle();
    info.size = size;
    info.type = type;
    VK_CHECK(ctx.vkCreateAccelerationStructureKHR(ctx.device(), &info, nullptr, &handle_));
    VkAccelerationStructureDeviceAddressInfoKHR addr{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_DEVICE_ADDRESS_INFO_KHR};
    addr.accelerationStructure = handle_;
    address_ = ctx.vkGetAccelerationStructureDeviceAddressKHR(ctx.device(), &addr);
}

AccelerationStructure& AccelerationStructure::operator=(AccelerationStructure&& o) noexcept {
    if (this != &o) {
        reset();
        ctx_ = o.ctx_;
        storage_ = std::move(o.storage_);
        handle_ = std::exchange(o.handle_, VK_NULL_HANDLE);
        address_ = std::exchange(o.address_, 0);
    }
    return *this;
}

void AccelerationStructure::reset() {
    if (handle_) ctx_->vkDestroyAccelerationStructureKHR(ctx_->device(), handle_, nullptr);
    handle_ = VK_NULL_HANDLE;
    address_ = 0;
    storage_.reset();
}

std::vector<AccelerationStructure> buildBlases(Context& ctx, const GeometryBuffers& geometry, const DeviceGeometry& dev) {
    std::vector<AccelerationStructure> out;
    for (const gpu::GpuMesh& mesh : geometry.meshes) {
        VkAccelerationStructureGeometryKHR geom{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_KHR};
        geom.geometryType = VK_GEOMETRY_TYPE_TRIANGLES_KHR;
        geom.flags = VK_GEOMETRY_OPAQUE_BIT_KHR;
        auto& tri = geom.geometry.triangles;
        tri.sType = VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_GEOMETRY_TRIANGLES_DATA_KHR;
        tri.vertexFormat = VK_FORMAT_R32G32B32_SFLOAT;
        tri.vertexData.deviceAddress = dev.positions->address();
        tri.vertexStride = sizeof(glm::vec3);
        tri.maxVertex = dev.vertexCount > 0 ? dev.vertexCount - 1 : 0;
        tri.indexType = VK_INDEX_TYPE_UINT32;
        tri.indexData.deviceAddress = dev.triangles->address();
        VkAccelerationStructureBuildRangeInfoKHR range{};
        range.primitiveCount = mesh.triangleCount;
        range.primitiveOffset = uint32_t(mesh.triangleOffset * sizeof(glm::uvec3));
        out.push_back(buildOne(ctx, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, geom, mesh.triangleCount, range));
    }
    return out;
}

AccelerationStructure buildProceduralBlas(Context& ctx, const Aabb& box) {
    return buildProceduralBlas(ctx, std::vector<Aabb>{box});
}

AccelerationStructure buildProceduralBlas(Context& ctx, const std::vector<Aabb>& boxes) {
    std::vector<VkAabbPositionsKHR> aabb;
    for (const Aabb& b : boxes) aabb.push_back({b.lo.x, b.lo.y, b.lo.z, b.hi.x, b.hi.y, b.hi.z});
    VkDeviceSize bytes = aabb.size() * sizeof(VkAabbPositionsKHR);
    Buffer aabbs(ctx, bytes, VK_BUFFER_USAGE_ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_BIT_KHR,
                 MemoryCategory::AccelStructures, BufferMemory::HostVisible);
    aabbs.upload(aabb.data(), bytes);
    VkAccelerationStructureGeometryKHR geom = aabbGeometry(aabbs.address());
    VkAccelerationStructureBuildRangeInfoKHR range{};
    range.primitiveCount = uint32_t(aabb.size());
    return buildOne(ctx, VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, geom, range.primitiveCount, range);
}

AccelerationStructure queueTlas(DeferredBuilds& builds, const std::vector<TlasEntry>& entries, Buffer& instanceBuffer) {
    VkAccelerationStructureBuildRangeInfoKHR range{};
    range.primitiveCount = uint32_t(entries.size());
    return builds.queue(VK_ACCELERATION_STRUCTURE_TYPE_TOP_LEVEL_KHR, tlasGeometry(builds.context(), entries, instanceBuffer),
                        range);
}

AccelerationStructure queueProceduralBlas(DeferredBuilds& builds, const Buffer& aabbs, uint32_t first, uint32_t count) {
    VkAccelerationStructureBuildRangeInfoKHR range{};
    range.primitiveCount = count;
    // A multiple of 8, as AABB geometry requires: VkAabbPositionsKHR is 24 bytes.
    range.primitiveOffset = uint32_t(first * sizeof(VkAabbPositionsKHR));
    return builds.queue(VK_ACCELERATION_STRUCTURE_TYPE_BOTTOM_LEVEL_KHR, aabbGeometry(aabbs.address()), range);
}

AccelerationStructure DeferredBuilds::queue(VkAccelerationStructureTypeKHR type,
                                            const VkAccelerationStructureGeometryKHR& geometry,
                                            const VkAccelerationStructureBuildRangeInfoKHR& range) {
    VkAccelerationStructureBuildGeometryInfoKHR build = buildInfo(type, &geometry);
    VkAccelerationStructureBuildSizesInfoKHR sizes{VK_STRUCTURE_TYPE_ACCELERATION_STRUCTURE_BUILD_SIZES_INFO_KHR};
    ctx_->vkGetAccelerationStructureBuildSizesKHR(ctx_->device(), VK_ACCELERATION_STRUCTURE_BUILD_TYPE_DEVICE_KHR, &build,
                                                  &range.primitiveCount, &sizes);
    AccelerationStructure as(*ctx_, type, sizes.accelerationStructureSize);
    VkDeviceSize align = std::max<VkDeviceSize>(1, ctx_->asProperties().minAccelerationStructureScratchOffsetAlignment);
    Item item{type, as.handle(), geometry, range, (scratchBytes_ + align - 1) / align * align};
    scratchBytes_ = item.scratchOffset + std::max<VkDeviceSize>(1, sizes.buildScratchSize);
    items_.push_back(item);
    return as;
}

void DeferredBuilds::record(VkCommandBuffer cmd) {
    if (items_.empty()) return;
    VkDeviceSize align = std::max<VkDeviceSize>(1, ctx_->asProperties().minAccelerationStructureScratchOffsetAlignment);
    if (!scratch_ || scratch_.size() < scratchBytes_ + align)
        scratch_ = Buffer(*ctx_, scratchBytes_ + align,
                          VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT,
                          MemoryCategory::AccelStructures);
    VkDeviceAddress base = (scratch_.address() + align - 1) / align * align;
    std::vector<VkAccelerationStructureBuildGeometryInfoKHR> infos;
    std::vector<const VkAccelerationStructureBuildRangeInfoKHR*> ranges;
    for (const Item& item : items_) {
        VkAccelerationStructureBuildGeometryInfoKHR build = buildInfo(item.type, &item.geometry);
        build.dstAccelerationStructure = item.target;
        build.scratchData.deviceAddress = base + item.scratchOffset;
        infos.push_back(build);
        ranges.push_back(&item.range);
    }
    ctx_->vkCmdBuildAccelerationStructuresKHR(cmd, uint32_t(infos.size()), infos.data(), ranges.data());
    items_.clear();
    scratchBytes_ = 0;
}

void recordBuiltBarrier(VkCommandBuffer cmd, VkPipelineStageFlags dst) {
    VkMemoryBarrier built{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    built.srcAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_WRITE_BIT_KHR;
    built.dstAccessMask = VK_ACCESS_ACCELERATION_STRUCTURE_READ_BIT_KHR;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ACCELERATION_STRUCTURE_BUILD_BIT_KHR, dst, 0, 1, &built, 0, nullptr, 0,
                         nullptr);
}

} // namespace meldrt
