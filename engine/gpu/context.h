// Vulkan instance and device: device choice, capability report, extension/feature enabling,
// validation-message accounting, one-shot command submission and memory accounting.
#pragma once

#include "gpu/memory.h"
#include "gpu/vk_check.h"

#include <atomic>
#include <functional>
#include <string>
#include <vector>

namespace meldrt {

enum class BackendKind { Auto, RayTracing, Compute };

const char* toString(BackendKind kind);

struct DeviceReport {
    std::string deviceName;
    std::string deviceType;
    std::string driverName;
    std::string driverInfo;
    uint32_t apiVersion = 0;
    bool rayTracingPipeline = false; // VK_KHR_ray_tracing_pipeline + acceleration structures
    bool rayQuery = false;           // VK_KHR_ray_query
    BackendKind backend = BackendKind::Compute; // the backend this context was created for
};

// Creates a window surface for a freshly created instance (the demo passes GLFW's); throws on failure.
using SurfaceFactory = std::function<VkSurfaceKHR(VkInstance)>;

struct ContextOptions {
    BackendKind backend = BackendKind::Auto;
    bool validation = false; // Khronos validation layer; every message is counted
    // Presentation (the demo only; empty for headless use, which then behaves exactly as
    // before): extra instance extensions (the window system's) and the surface to present to.
    // With a surface, the device must have a graphics+compute queue family that can present
    // to it, and VK_KHR_swapchain is enabled.
    std::vector<const char*> instanceExtensions;
    SurfaceFactory createSurface;
};

// Validation defaults to the MELDRT_VALIDATION environment variable (1 = on).
bool validationRequestedByEnvironment();

class Context {
public:
    explicit Context(const ContextOptions& options);
    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;

    const DeviceReport& report() const { return report_; }
    BackendKind backend() const { return report_.backend; }
    VkInstance instance() const { return instance_; }
    VkDevice device() const { return device_; }
    uint32_t queueFamily() const { return queueFamily_; }
    // The presentation surface (VK_NULL_HANDLE for headless contexts).
    VkSurfaceKHR surface() const { return surface_; }
    // Replaces a lost surface with a new one from the factory; the caller must have destroyed
    // every swapchain of the old one. Throws Error if the device cannot present to the new one.
    void recreateSurface();
    VkPhysicalDevice physicalDevice() const { return physicalDevice_; }
    VkQueue queue() const { return queue_; }
    const VkPhysicalDeviceRayTracingPipelinePropertiesKHR& rtProperties() const { return rtProperties_; }
    const VkPhysicalDeviceAccelerationStructurePropertiesKHR& asProperties() const { return asProperties_; }
    float timestampPeriodNs() const { return timestampPeriodNs_; }

    uint32_t memoryTypeIndex(uint32_t typeBits, VkMemoryPropertyFlags flags) const;
    MemoryStats& memoryStats() { return memoryStats_; }
    const MemoryStats& memoryStats() const { return memoryStats_; }
    // Device memory this run may allocate (see queryDeviceBudget in context.cpp); 0: unknown.
    uint64_t deviceMemoryBudget() const { return deviceBudget_; }
    // A CPU device (lavapipe): its "device" memory is host memory.
    bool deviceIsHost() const { return deviceIsHost_; }
    // Throws ResourceError when `bytes` more would take the live tagged allocations past the
    // budget; every Buffer and acceleration structure asks before it allocates.
    void reserveDeviceMemory(uint64_t bytes, const char* what) const;
    // The largest buffer the device can create (maxBufferSize, Vulkan 1.3; unlimited where not
    // reported); reserveDeviceMemory refuses larger ones. Note: buffers are bound whole, and
    // lavapipe accepts ranges past its maxStorageBufferRange (128 MiB), which is not checked.
    uint64_t maxBufferBytes() const { return maxBuffer_; }

    // Records commands with `record`, submits them and waits for completion.
    void submitAndWait(const std::function<void(VkCommandBuffer)>& record);

    // Number of validation-layer warnings and errors reported so far.
    uint32_t validationMessageCount() const { return validationMessages_.load(); }
    void countValidationMessage() { ++validationMessages_; }

    // Ray-tracing entry points (loaded only when the ray-tracing backend is active).
    PFN_vkCreateAccelerationStructureKHR vkCreateAccelerationStructureKHR = nullptr;
    PFN_vkDestroyAccelerationStructureKHR vkDestroyAccelerationStructureKHR = nullptr;
    PFN_vkGetAccelerationStructureBuildSizesKHR vkGetAccelerationStructureBuildSizesKHR = nullptr;
    PFN_vkCmdBuildAccelerationStructuresKHR vkCmdBuildAccelerationStructuresKHR = nullptr;
    PFN_vkGetAccelerationStructureDeviceAddressKHR vkGetAccelerationStructureDeviceAddressKHR = nullptr;
    PFN_vkCreateRayTracingPipelinesKHR vkCreateRayTracingPipelinesKHR = nullptr;
    PFN_vkGetRayTracingShaderGroupHandlesKHR vkGetRayTracingShaderGroupHandlesKHR = nullptr;
    PFN_vkCmdTraceRaysKHR vkCmdTraceRaysKHR = nullptr;

private:
    void createInstance(bool validation, const std::vector<const char*>& extraExtensions);
    void pickPhysicalDevice(BackendKind requested);
    void createDevice();
    void loadRayTracingFunctions();

    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    SurfaceFactory surfaceFactory_;
    VkSurfaceKHR surface_ = VK_NULL_HANDLE;
    VkPhysicalDevice physicalDevice_ = VK_NULL_HANDLE;
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueue queue_ = VK_NULL_HANDLE;
    uint32_t queueFamily_ = 0;
    VkCommandPool commandPool_ = VK_NULL_HANDLE;
    VkPhysicalDeviceMemoryProperties memoryProperties_{};
    VkPhysicalDeviceRayTracingPipelinePropertiesKHR rtProperties_{};
    VkPhysicalDeviceAccelerationStructurePropertiesKHR asProperties_{};
    float timestampPeriodNs_ = 1.0f;
    DeviceReport report_;
    MemoryStats memoryStats_;
    uint64_t deviceBudget_ = 0;
    uint64_t maxBuffer_ = UINT64_MAX;
    bool deviceIsHost_ = false;
    std::atomic<uint32_t> validationMessages_{0};
};

} // namespace meldrt
