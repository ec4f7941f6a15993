#include "gpu/context.h"

#include "frame/resource_budget.h"

#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <string_view>
#include <vector>

namespace meldrt {

namespace {

const char* const kRtExtensions[] = {
    VK_KHR_ACCELERATION_STRUCTURE_EXTENSION_NAME,
    VK_KHR_RAY_TRACING_PIPELINE_EXTENSION_NAME,
    VK_KHR_DEFERRED_HOST_OPERATIONS_EXTENSION_NAME,
};

VKAPI_ATTR VkBool32 VKAPI_CALL onValidationMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT types,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                   void* user) {
    bool counted = (types & VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT) != 0;
    const char* level = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "error" : "warning";
    std::fprintf(stderr, "meldrt: validation %s: %s\n", level, data->pMessage ? data->pMessage : "");
    if (counted) static_cast<Context*>(user)->countValidationMessage();
    return VK_FALSE;
}

bool hasExtension(const std::vector<VkExtensionProperties>& exts, const char* name) {
    for (const auto& e : exts)
        if (std::strcmp(e.extensionName, name) == 0) return true;
    return false;
}

std::vector<VkExtensionProperties> deviceExtensions(VkPhysicalDevice pd) {
    uint32_t n = 0;
    vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr);
    std::vector<VkExtensionProperties> exts(n);
    vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, exts.data());
    return exts;
}

// What a physical device can do, as far as our backends care.
struct Candidate {
    VkPhysicalDevice device = VK_NULL_HANDLE;
    VkPhysicalDeviceProperties props{};
    bool vulkan12 = false;
    bool computeOk = false; // scalar block layout: the compute backend's only requirement
    bool rt = false;
    bool rayQuery = false;
    int score = 0;
};

Candidate probe(VkPhysicalDevice pd) {
    Candidate c;
    c.device = pd;
    vkGetPhysicalDeviceProperties(pd, &c.props);
    c.vulkan12 = c.props.apiVersion >= VK_API_VERSION_1_2;
    if (!c.vulkan12) return c;
    auto exts = deviceExtensions(pd);
    VkPhysicalDeviceRayQueryFeaturesKHR rq{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
    VkPhysicalDeviceRayTracingPipelineFeaturesKHR rtp{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_FEATURES_KHR, &rq};
    VkPhysicalDeviceAccelerationStructureFeaturesKHR as{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR, &rtp};
    VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, &as};
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &v12};
    bool allRtExts = true;
    for (const char* e : kRtExtensions) allRtExts = allRtExts && hasExtension(exts, e);
    // Only chain the extension structs the device knows about.
    if (!allRtExts) v12.pNext = nullptr;
    else if (!hasExtension(exts, VK_KHR_RAY_QUERY_EXTENSION_NAME)) rtp.pNext = nullptr;
    vkGetPhysicalDeviceFeatures2(pd, &f2);
    c.computeOk = v12.scalarBlockLayout;
    c.rt = allRtExts && as.accelerationStructure && rtp.rayTracingPipeline && v12.bufferDeviceAddress && c.computeOk;
    c.rayQuery = c.rt && hasExtension(exts, VK_KHR_RAY_QUERY_EXTENSION_NAME) && rq.rayQuery;
    c.score = (c.rt && c.rayQuery ? 1000 : 0) + (c.rt ? 100 : 0);
    if (c.props.deviceType == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU) c.score += 50;
    else if (c.props.deviceType == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU) c.score += 30;
    else if (c.props.deviceType == VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU) c.score += 10;
    return c;
}

const char* deviceTypeName(VkPhysicalDeviceType t) {
    switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "CPU";
    default: return "other";
    }
}

// The first queue family that can run the renderer (compute) and the overlay (graphics) and
// present to `surface`; -1 if there is none.
int presentQueueFamily(VkPhysicalDevice pd, VkSurfaceKHR surface) {
    uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, nullptr);
    std::vector<VkQueueFamilyProperties> families(n);
    vkGetPhysicalDeviceQueueFamilyProperties(pd, &n, families.data());
    const VkQueueFlags needed = VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT;
    for (uint32_t i = 0; i < n; ++i) {
        if ((families[i].queueFlags & needed) != needed) continue;
        VkBool32 present = VK_FALSE;
        if (vkGetPhysicalDeviceSurfaceSupportKHR(pd, i, surface, &present) == VK_SUCCESS && present) return int(i);
    }
    return -1;
}

bool layerAvailable(const char* name) {
    uint32_t n = 0;
    vkEnumerateInstanceLayerProperties(&n, nullptr);
    std::vector<VkLayerProperties> layers(n);
    vkEnumerateInstanceLayerProperties(&n, layers.data());
    for (const auto& l : layers)
        if (std::strcmp(l.layerName, name) == 0) return true;
    return false;
}

// The largest device-local heap: VK_EXT_memory_budget's heapBudget where the device has the
// extension (it accounts for other processes), else 90 % of the heap's size. The environment
// variable MELDRT_DEVICE_MEMORY_LIMIT_MB lowers it (tests use it to reach the budget cheaply).
uint64_t queryDeviceBudget(VkPhysicalDevice pd, const VkPhysicalDeviceMemoryProperties& mem) {
    VkPhysicalDeviceMemoryBudgetPropertiesEXT budget{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_BUDGET_PROPERTIES_EXT};
    bool hasBudget = hasExtension(deviceExtensions(pd), VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
    if (hasBudget) {
        VkPhysicalDeviceMemoryProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_PROPERTIES_2, &budget};
        vkGetPhysicalDeviceMemoryProperties2(pd, &p2);
    }
    uint64_t best = 0;
    for (uint32_t h = 0; h < mem.memoryHeapCount; ++h) {
        if (!(mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)) continue;
        uint64_t bytes = hasBudget && budget.heapBudget[h] > 0 ? budget.heapBudget[h] : mem.memoryHeaps[h].size / 10 * 9;
        best = std::max(best, bytes);
    }
    if (uint64_t limit = megabytesFromEnvironment("MELDRT_DEVICE_MEMORY_LIMIT_MB"))
        best = best ? std::min(best, limit) : limit;
    return best;
}

} // namespace

const char* toString(BackendKind kind) {
    switch (kind) {
    case BackendKind::Auto: return "auto";
    case BackendKind::RayTracing: return "rt";
    case BackendKind::Compute: return "compute";
    }
    return "?";
}

const char* toString(MemoryCategory c) {
    switch (c) {
    case MemoryCategory::SdfInitial: return "sdf-initial";
    case MemoryCategory::SdfRecalculated: return "sdf-recalculated";
    case MemoryCategory::AccelStructures: return "accel-structures";
    case MemoryCategory::ProximityBvh: return "proximity-bvh";
    case MemoryCategory::VertexIndex: return "vertex-index";
    case MemoryCategory::BrickData: return "brick-data";
    case MemoryCategory::Images: return "images";
    case MemoryCategory::Other: return "other";
    case MemoryCategory::Count: break;
    }
    return "?";
}

bool validationRequestedByEnvironment() {
    const char* v = std::getenv("MELDRT_VALIDATION");
    return v && std::string_view(v) != "0" && *v != '\0';
}

Context::Context(const ContextOptions& options) {
    createInstance(options.validation, options.instanceExtensions);
    if (options.createSurface) {
        surfaceFactory_ = options.createSurface;
        surface_ = surfaceFactory_(instance_);
    }
    pickPhysicalDevice(options.backend);
    createDevice();
}

Context::~Context() {
    if (device_) {
        vkDeviceWaitIdle(device_);
        if (commandPool_) vkDestroyCommandPool(device_, commandPool_, nullptr);
        vkDestroyDevice(device_, nullptr);
    }
    if (surface_) vkDestroySurfaceKHR(instance_, surface_, nullptr);
    if (messenger_) {
        auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
        if (destroy) destroy(instance_, messenger_, nullptr);
    }
    if (instance_) vkDestroyInstance(instance_, nullptr);
}

void Context::recreateSurface() {
    if (!surfaceFactory_) throw Error("recreateSurface: this context has no surface");
    if (surface_) vkDestroySurfaceKHR(instance_, surface_, nullptr);
    surface_ = VK_NULL_HANDLE;
    surface_ = surfaceFactory_(instance_);
    VkBool32 present = VK_FALSE;
    VK_CHECK(vkGetPhysicalDeviceSurfaceSupportKHR(physicalDevice_, queueFamily_, surface_, &present));
    if (!present) throw Error("the device's queue cannot present to the recreated window surface");
}

void Context::createInstance(bool validation, const std::vector<const char*>& extraExtensions) {
    const char* layer = "VK_LAYER_KHRONOS_validation";
    if (validation && !layerAvailable(layer))
        throw Error("validation requested but VK_LAYER_KHRONOS_validation is not installed "
                    "(Debian: vulkan-validationlayers; run scripts/setup.sh)");
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "meldrt";
    app.pEngineName = "MeldRT";
    app.apiVersion = VK_API_VERSION_1_2;

    std::vector<const char*> extensions = extraExtensions;
    if (validation) extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    VkDebugUtilsMessengerCreateInfoEXT dbg{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
    dbg.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    dbg.pfnUserCallback = onValidationMessage;
    dbg.pUserData = this;

    VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    info.pApplicationInfo = &app;
    info.enabledLayerCount = validation ? 1 : 0;
    info.ppEnabledLayerNames = &layer;
    info.enabledExtensionCount = uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    info.pNext = validation ? &dbg : nullptr; // also catches messages from instance creation
    VkResult r = vkCreateInstance(&info, nullptr, &instance_);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
        throw Error("no Vulkan 1.2 driver found (on a machine without GPU install Mesa's lavapipe: scripts/setup.sh)");
    VK_CHECK(r);
    if (validation) {
        auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
        if (!create) throw Error("VK_EXT_debug_utils is not available");
        VK_CHECK(create(instance_, &dbg, nullptr, &messenger_));
    }
}

void Context::pickPhysicalDevice(BackendKind requested) {
    uint32_t n = 0;
    VK_CHECK(vkEnumeratePhysicalDevices(instance_, &n, nullptr));
    std::vector<VkPhysicalDevice> devices(n);
    VK_CHECK(vkEnumeratePhysicalDevices(instance_, &n, devices.data()));
    Candidate best;
    bool found = false;
    for (VkPhysicalDevice pd : devices) {
        Candidate c = probe(pd);
        if (!c.vulkan12 || !c.computeOk) continue;
        if (requested == BackendKind::RayTracing && !(c.rt && c.rayQuery)) continue;
        if (surface_ && presentQueueFamily(pd, surface_) < 0) continue;
        if (!found || c.score > best.score) best = c, found = true;
    }
    if (!found) {
        if (requested == BackendKind::RayTracing)
            throw Error("--backend rt: no device has VK_KHR_ray_tracing_pipeline with VK_KHR_ray_query "
                        "and acceleration structures (use --backend compute)");
        throw Error(surface_ ? "no Vulkan 1.2 device with scalar block layout can present to the window"
                             : "no Vulkan 1.2 device with scalar block layout found");
    }
    physicalDevice_ = best.device;
    report_.deviceName = best.props.deviceName;
    report_.deviceType = deviceTypeName(best.props.deviceType);
    report_.apiVersion = best.props.apiVersion;
    report_.rayTracingPipeline = best.rt;
    report_.rayQuery = best.rayQuery;
    report_.backend = requested == BackendKind::Compute ? BackendKind::Compute
                    : (best.rt && best.rayQuery ? BackendKind::RayTracing : BackendKind::Compute);
    timestampPeriodNs_ = best.props.limits.timestampPeriod;

    // maxBufferSize (Vulkan 1.3): vkCreateBuffer fails past it, so the budget refuses it first.
    VkPhysicalDeviceMaintenance4Properties m4{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_4_PROPERTIES};
    bool hasM4 = best.props.apiVersion >= VK_API_VERSION_1_3;
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES, hasM4 ? &m4 : nullptr};
    VkPhysicalDeviceProperties2 p2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2, &driver};
    if (best.rt) {
        asProperties_ = {VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_PROPERTIES_KHR, &driver};
        rtProperties_ = {VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_PROPERTIES_KHR, &asProperties_};
        p2.pNext = &rtProperties_;
    }
    vkGetPhysicalDeviceProperties2(physicalDevice_, &p2);
    report_.driverName = driver.driverName;
    report_.driverInfo = driver.driverInfo;
    vkGetPhysicalDeviceMemoryProperties(physicalDevice_, &memoryProperties_);
    deviceIsHost_ = best.props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
    if (hasM4 && m4.maxBufferSize > 0) maxBuffer_ = m4.maxBufferSize;
    deviceBudget_ = queryDeviceBudget(physicalDevice_, memoryProperties_);
    // A CPU device's heap is this machine's RAM, which the host-memory limit already governs.
    if (deviceIsHost_) deviceBudget_ = std::min(deviceBudget_ ? deviceBudget_ : ~uint64_t(0), hostMemoryLimit());
}

void Context::createDevice() {
    uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice_, &n, nullptr);
    std::vector<VkQueueFamilyProperties> families(n);
    vkGetPhysicalDeviceQueueFamilyProperties(physicalDevice_, &n, families.data());
    bool found = false;
    if (surface_) {
        int family = presentQueueFamily(physicalDevice_, surface_);
        if (family >= 0) queueFamily_ = uint32_t(family), found = true;
    } else {
        for (uint32_t i = 0; i < n && !found; ++i)
            if (families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) queueFamily_ = i, found = true;
    }
    if (!found) throw Error("the selected device has no compute queue");

    float priority = 1.0f;
    VkDeviceQueueCreateInfo q{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
    q.queueFamilyIndex = queueFamily_;
    q.queueCount = 1;
    q.pQueuePriorities = &priority;

    // Enable exactly what the chosen backend uses: the compute backend enables no ray-tracing
    // extension at all, so it also proves it runs where those are missing.
    bool rt = report_.backend == BackendKind::RayTracing;
    VkPhysicalDeviceRayQueryFeaturesKHR rq{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_QUERY_FEATURES_KHR};
    rq.rayQuery = VK_TRUE;
    VkPhysicalDeviceRayTracingPipelineFeaturesKHR rtp{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_RAY_TRACING_PIPELINE_FEATURES_KHR, &rq};
    rtp.rayTracingPipeline = VK_TRUE;
    VkPhysicalDeviceAccelerationStructureFeaturesKHR as{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_ACCELERATION_STRUCTURE_FEATURES_KHR, &rtp};
    as.accelerationStructure = VK_TRUE;
    VkPhysicalDeviceVulkan12Features v12{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES, rt ? &as : nullptr};
    v12.scalarBlockLayout = VK_TRUE;
    v12.bufferDeviceAddress = rt ? VK_TRUE : VK_FALSE;
    VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2, &v12};

    std::vector<const char*> extensions;
    if (rt) {
        extensions.assign(std::begin(kRtExtensions), std::end(kRtExtensions));
        extensions.push_back(VK_KHR_RAY_QUERY_EXTENSION_NAME);
    }
    if (surface_) extensions.push_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
    VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO, &f2};
    info.queueCreateInfoCount = 1;
    info.pQueueCreateInfos = &q;
    info.enabledExtensionCount = uint32_t(extensions.size());
    info.ppEnabledExtensionNames = extensions.data();
    VK_CHECK(vkCreateDevice(physicalDevice_, &info, nullptr, &device_));
    vkGetDeviceQueue(device_, queueFamily_, 0, &queue_);

    VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = queueFamily_;
    VK_CHECK(vkCreateCommandPool(device_, &pool, nullptr, &commandPool_));
    if (rt) loadRayTracingFunctions();
}

void Context::loadRayTracingFunctions() {
    auto load = [&](auto& fn, const char* name) {
        fn = reinterpret_cast<std::remove_reference_t<decltype(fn)>>(vkGetDeviceProcAddr(device_, name));
        if (!fn) throw Error(std::string("device does not provide ") + name);
    };
    load(vkCreateAccelerationStructureKHR, "vkCreateAccelerationStructureKHR");
    load(vkDestroyAccelerationStructureKHR, "vkDestroyAccelerationStructureKHR");
    load(vkGetAccelerationStructureBuildSizesKHR, "vkGetAccelerationStructureBuildSizesKHR");
    load(vkCmdBuildAccelerationStructuresKHR, "vkCmdBuildAccelerationStructuresKHR");
    load(vkGetAccelerationStructureDeviceAddressKHR, "vkGetAccelerationStructureDeviceAddressKHR");
    load(vkCreateRayTracingPipelinesKHR, "vkCreateRayTracingPipelinesKHR");
    load(vkGetRayTracingShaderGroupHandlesKHR, "vkGetRayTracingShaderGroupHandlesKHR");
    load(vkCmdTraceRaysKHR, "vkCmdTraceRaysKHR");
}

uint32_t Context::memoryTypeIndex(uint32_t typeBits, VkMemoryPropertyFlags flags) const {
    for (uint32_t i = 0; i < memoryProperties_.memoryTypeCount; ++i)
        if ((typeBits & (1u << i)) && (memoryProperties_.memoryTypes[i].propertyFlags & flags) == flags) return i;
    throw Error("no suitable Vulkan memory type");
}

void Context::submitAndWait(const std::function<void(VkCommandBuffer)>& record) {
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = commandPool_;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VkCommandBuffer cmd;
    VK_CHECK(vkAllocateCommandBuffers(device_, &alloc, &cmd));
    struct Free { VkDevice d; VkCommandPool p; VkCommandBuffer c; ~Free() { vkFreeCommandBuffers(d, p, 1, &c); } } guard{device_, commandPool_, cmd};
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(cmd, &begin));
    record(cmd);
    VK_CHECK(vkEndCommandBuffer(cmd));
    VkFenceCreateInfo fi{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    VkFence fence;
    VK_CHECK(vkCreateFence(device_, &fi, nullptr, &fence));
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    VkResult r = vkQueueSubmit(queue_, 1, &submit, fence);
    if (r == VK_SUCCESS) r = vkWaitForFences(device_, 1, &fence, VK_TRUE, UINT64_MAX);
    vkDestroyFence(device_, fence, nullptr);
    VK_CHECK(r);
}

std::string vkResultName(VkResult r) {
    switch (r) {
#define CASE(x) case x: return #x;
    CASE(VK_NOT_READY) CASE(VK_TIMEOUT) CASE(VK_INCOMPLETE) CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY) CASE(VK_ERROR_INITIALIZATION_FAILED) CASE(VK_ERROR_DEVICE_LOST)
    CASE(VK_ERROR_MEMORY_MAP_FAILED) CASE(VK_ERROR_LAYER_NOT_PRESENT) CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    CASE(VK_ERROR_FEATURE_NOT_PRESENT) CASE(VK_ERROR_INCOMPATIBLE_DRIVER) CASE(VK_ERROR_TOO_MANY_OBJECTS)
    CASE(VK_ERROR_FORMAT_NOT_SUPPORTED) CASE(VK_ERROR_OUT_OF_DATE_KHR) CASE(VK_ERROR_SURFACE_LOST_KHR)
#undef CASE
    default: return "VkResult(" + std::to_string(int(r)) + ")";
    }
}

void Context::reserveDeviceMemory(uint64_t bytes, const char* what) const {
    uint64_t live = 0;
    for (uint64_t b : memoryStats_.bytes) live += b;
    if (bytes > maxBuffer_)
        throw ResourceError("", "resources",
                            std::string("one buffer of ") + formatBytes(bytes) + " of " + what +
                                " is larger than the device allows (maxBufferSize " + formatBytes(maxBuffer_) + ")");
    if (deviceBudget_ && live + bytes > deviceBudget_)
        throw ResourceError("", "resources",
                            std::string("allocating ") + formatBytes(bytes) + " of " + what + " would bring device memory to " +
                                formatBytes(live + bytes) + ", more than the device-memory budget of " +
                                formatBytes(deviceBudget_));
}

void throwVkError(VkResult result, const char* call, const char* file, int line) {
    // Out-of-memory is the scene's size meeting this device, not a bug: exit 2 like a budget.
    if (result == VK_ERROR_OUT_OF_DEVICE_MEMORY || result == VK_ERROR_OUT_OF_HOST_MEMORY ||
        result == VK_ERROR_OUT_OF_POOL_MEMORY)
        throw ResourceError("", "resources",
                            std::string("the device ran out of memory: ") + call + " returned " + vkResultName(result) +
                                "; the scene needs more memory than this device has");
    throw Error(std::string("Vulkan call failed: ") + call + " returned " + vkResultName(result) + " (" + file +
                ":" + std::to_string(line) + ")");
}

} // namespace meldrt
