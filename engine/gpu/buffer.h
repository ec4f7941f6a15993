// RAII buffer with its own memory, tagged with a memory category. Host-visible buffers stay
// mapped; device-local ones are filled through a staging copy.
#pragma once

#include "gpu/context.h"

#include <algorithm>
#include <cstring>
#include <vector>

namespace meldrt {

enum class BufferMemory { DeviceLocal, HostVisible };

class Buffer {
public:
    Buffer() = default;
    Buffer(Context& ctx, VkDeviceSize size, VkBufferUsageFlags usage, MemoryCategory category,
           BufferMemory memory = BufferMemory::DeviceLocal);
    ~Buffer() { reset(); }
    Buffer(Buffer&& other) noexcept { *this = std::move(other); }
    Buffer& operator=(Buffer&& other) noexcept;
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;

    VkBuffer handle() const { return buffer_; }
    VkDeviceSize size() const { return size_; }
    VkDeviceAddress address() const { return address_; }
    void* mapped() const { return mapped_; }
    explicit operator bool() const { return buffer_ != VK_NULL_HANDLE; }

    // Copies bytes into the buffer (through a staging buffer when not host-visible).
    void upload(const void* data, VkDeviceSize bytes, VkDeviceSize offset = 0);
    template <class T> void upload(const std::vector<T>& v) { if (!v.empty()) upload(v.data(), v.size() * sizeof(T)); }
    // Copies the buffer's contents back to the host.
    void download(void* data, VkDeviceSize bytes) const;

    void reset();

private:
    void allocate(BufferMemory memory, bool wantAddress); // the constructor's second half

    Context* ctx_ = nullptr;
    VkBuffer buffer_ = VK_NULL_HANDLE;
    VkDeviceMemory memory_ = VK_NULL_HANDLE;
    VkDeviceSize size_ = 0;
    VkDeviceSize allocated_ = 0;
    VkDeviceAddress address_ = 0;
    void* mapped_ = nullptr;
    MemoryCategory category_ = MemoryCategory::Other;
};

// A storage buffer holding `v` (at least one element, so empty arrays still bind).
template <class T>
Buffer makeStorageBuffer(Context& ctx, const std::vector<T>& v, MemoryCategory category,
                         VkBufferUsageFlags extraUsage = 0) {
    VkDeviceSize bytes = std::max<VkDeviceSize>(sizeof(T), v.size() * sizeof(T));
    Buffer b(ctx, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | extraUsage, category);
    b.upload(v);
    return b;
}

// Per-frame data: refills `buffer` when it is large enough, reallocates it only when it grows.
template <class T>
void refillStorageBuffer(Context& ctx, Buffer& buffer, const std::vector<T>& v, MemoryCategory category) {
    VkDeviceSize bytes = std::max<VkDeviceSize>(sizeof(T), v.size() * sizeof(T));
    if (!buffer || buffer.size() < bytes) buffer = Buffer(ctx, bytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, category);
    buffer.upload(v);
}

} // namespace meldrt
