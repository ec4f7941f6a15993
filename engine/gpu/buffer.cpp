#include "gpu/buffer.h"

#include <algorithm>

namespace meldrt {

Buffer::Buffer(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, MemoryCategory category,
               BufferMemory memory)
    : ctx_(&ctx), size_(size), category_(category) {
    // Every buffer can be a copy source/target and has a device address when the device has
    // ray tracing (acceleration-structure inputs need one).
    usage |= VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT;
    bool wantAddress = ctx.backend() == BackendKind::RayTracing;
    if (wantAddress) usage |= VK_BUFFER_USAGE_SHADER_DEVICE_ADDRESS_BIT;

    ctx.reserveDeviceMemory(size, toString(category));
    VkBufferCreateInfo info{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    info.size = std::max<VkDeviceSize>(size, 4);
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    VK_CHECK(vkCreateBuffer(ctx.device(), &info, nullptr, &buffer_));
    try {
        allocate(memory, wantAddress);
    } catch (...) {
        reset(); // a failed allocation (out of memory) must not leak the buffer
        throw;
    }
}

void Buffer::allocate(BufferMemory memory, bool wantAddress) {
    Context& ctx = *ctx_;

    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx.device(), buffer_, &req);
    VkMemoryPropertyFlags flags = memory == BufferMemory::HostVisible
        ? VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
        : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
    VkMemoryAllocateFlagsInfo flagsInfo{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_FLAGS_INFO};
    flagsInfo.flags = VK_MEMORY_ALLOCATE_DEVICE_ADDRESS_BIT;
    VkMemoryAllocateInfo alloc{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    alloc.pNext = wantAddress ? &flagsInfo : nullptr;
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = ctx.memoryTypeIndex(req.memoryTypeBits, flags);
    VK_CHECK(vkAllocateMemory(ctx.device(), &alloc, nullptr, &memory_));
    VK_CHECK(vkBindBufferMemory(ctx.device(), buffer_, memory_, 0));
    allocated_ = req.size;
    ctx.memoryStats().add(category_, allocated_);

    if (memory == BufferMemory::HostVisible)
        VK_CHECK(vkMapMemory(ctx.device(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
    if (wantAddress) {
        VkBufferDeviceAddressInfo addr{VK_STRUCTURE_TYPE_BUFFER_DEVICE_ADDRESS_INFO};
        addr.buffer = buffer_;
        address_ = vkGetBufferDeviceAddress(ctx.device(), &addr);
    }
}

Buffer& Buffer::operator=(Buffer&& other) noexcept {
    if (this != &other) {
        reset();
        std::swap(ctx_, other.ctx_);
        std::swap(buffer_, other.buffer_);
        std::swap(memory_, other.memory_);
        std::swap(size_, other.size_);
        std::swap(allocated_, other.allocated_);
        std::swap(address_, other.address_);
        std::swap(mapped_, other.mapped_);
        std::swap(category_, other.category_);
    }
    return *this;
}

void Buffer::reset() {
    if (!ctx_) return;
    if (buffer_) vkDestroyBuffer(ctx_->device(), buffer_, nullptr);
    if (memory_) {
        vkFreeMemory(ctx_->device(), memory_, nullptr);
        ctx_->memoryStats().remove(category_, allocated_);
    }
    buffer_ = VK_NULL_HANDLE;
    memory_ = VK_NULL_HANDLE;
    mapped_ = nullptr;
    address_ = 0;
    size_ = allocated_ = 0;
}

void Buffer::upload(const void* data, VkDeviceSize bytes, VkDeviceSize offset) {
    if (bytes == 0) return;
    if (offset + bytes > size_) throw Error("Buffer::upload: write past the end of the buffer");
    if (mapped_) {
        std::memcpy(static_cast<char*>(mapped_) + offset, data, bytes);
        return;
    }
    Buffer staging(*ctx_, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryCategory::Other, BufferMemory::HostVisible);
    std::memcpy(staging.mapped(), data, bytes);
    ctx_->submitAndWait([&](VkCommandBuffer cmd) {
        VkBufferCopy region{0, offset, bytes};
        vkCmdCopyBuffer(cmd, staging.handle(), buffer_, 1, &region);
    });
}

void Buffer::download(void* data, VkDeviceSize bytes) const {
    if (bytes > size_) throw Error("Buffer::download: read past the end of the buffer");
    if (mapped_) {
        std::memcpy(data, mapped_, bytes);
        return;
    }
    Buffer staging(*ctx_, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryCategory::Other, BufferMemory::HostVisible);
    ctx_->submitAndWait([&](VkCommandBuffer cmd) {
        VkBufferCopy region{0, 0, bytes};
        vkCmdCopyBuffer(cmd, buffer_, staging.handle(), 1, &region);
    });
    std::memcpy(data, staging.mapped(), bytes);
}

} // namespace meldrt
