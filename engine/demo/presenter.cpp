#include "demo/presenter.h"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <cstring>
#include <utility>

namespace meldrt {

namespace {

// The ImGui backend reports Vulkan results through a C callback; keep the first failure and
// turn it into an Error on our side of the call.
VkResult g_imguiResult = VK_SUCCESS;
void onImguiResult(VkResult r) {
    if (r != VK_SUCCESS && g_imguiResult == VK_SUCCESS) g_imguiResult = r;
}
void throwIfImguiFailed(const char* what) {
    VkResult r = std::exchange(g_imguiResult, VK_SUCCESS);
    if (r != VK_SUCCESS) throwVkError(r, what, __FILE__, __LINE__);
}

bool isBgra(VkFormat f) { return f == VK_FORMAT_B8G8R8A8_UNORM; }

// A UNORM format: the frame arrives sRGB-encoded already (the PNG writer's conversion), so the
// bytes must reach the screen unchanged; ImGui's colours are sRGB values too.
VkSurfaceFormatKHR chooseFormat(VkPhysicalDevice pd, VkSurfaceKHR surface) {
    uint32_t n = 0;
    VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(pd, surface, &n, nullptr));
    std::vector<VkSurfaceFormatKHR> formats(n);
    VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(pd, surface, &n, formats.data()));
    for (VkFormat want : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM})
        for (const VkSurfaceFormatKHR& f : formats)
            if (f.format == want && f.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) return f;
    throw Error("the window surface offers neither B8G8R8A8_UNORM nor R8G8B8A8_UNORM");
}

void imageBarrier(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to, VkPipelineStageFlags srcStage,
                  VkAccessFlags srcAccess, VkPipelineStageFlags dstStage, VkAccessFlags dstAccess) {
    VkImageMemoryBarrier b{VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER};
    b.srcAccessMask = srcAccess;
    b.dstAccessMask = dstAccess;
    b.oldLayout = from;
    b.newLayout = to;
    b.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    b.image = image;
    b.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, srcStage, dstStage, 0, 0, nullptr, 0, nullptr, 1, &b);
}

} // namespace

Presenter::Presenter(Context& ctx, GLFWwindow* window, bool vsync)
    : ctx_(ctx), window_(window), vsync_(vsync), device_(ctx.device()) {
    if (!ctx.surface()) throw Error("Presenter: the context was created without a surface");
    // A failure half-way must not leave objects for the Context to destroy the device under.
    try {
        init();
    } catch (...) {
        release();
        throw;
    }
}

void Presenter::init() {
    Context& ctx = ctx_;
    format_ = chooseFormat(ctx.physicalDevice(), ctx.surface());

    // Drawn on top of the uploaded frame: load it, keep it, leave the layout to explicit barriers.
    VkAttachmentDescription color{};
    color.format = format_.format;
    color.samples = VK_SAMPLE_COUNT_1_BIT;
    color.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    color.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    color.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    color.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    color.initialLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    color.finalLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL;
    VkAttachmentReference ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &ref;
    VkSubpassDependency dep{};
    dep.srcSubpass = VK_SUBPASS_EXTERNAL;
    dep.dstSubpass = 0;
    dep.srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dep.dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dep.dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    VkRenderPassCreateInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO};
    rp.attachmentCount = 1;
    rp.pAttachments = &color;
    rp.subpassCount = 1;
    rp.pSubpasses = &subpass;
    rp.dependencyCount = 1;
    rp.pDependencies = &dep;
    VK_CHECK(vkCreateRenderPass(device_, &rp, nullptr, &renderPass_));

    VkCommandPoolCreateInfo pool{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = ctx.queueFamily();
    VK_CHECK(vkCreateCommandPool(device_, &pool, nullptr, &pool_));
    VkCommandBufferAllocateInfo alloc{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    alloc.commandPool = pool_;
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(device_, &alloc, &cmd_));
    VkFenceCreateInfo fence{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    fence.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    VK_CHECK(vkCreateFence(device_, &fence, nullptr, &frameDone_));
    VkSemaphoreCreateInfo sem{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
    VK_CHECK(vkCreateSemaphore(device_, &sem, nullptr, &imageAvailable_));

    createSwapchain();

    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 4};
    VkDescriptorPoolCreateInfo dp{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    dp.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    dp.maxSets = 4;
    dp.poolSizeCount = 1;
    dp.pPoolSizes = &size;
    VK_CHECK(vkCreateDescriptorPool(device_, &dp, nullptr, &imguiPool_));
    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = ctx.instance();
    info.PhysicalDevice = ctx.physicalDevice();
    info.Device = device_;
    info.QueueFamily = ctx.queueFamily();
    info.Queue = ctx.queue();
    info.DescriptorPool = imguiPool_;
    info.MinImageCount = 2;
    info.ImageCount = std::max<uint32_t>(2, uint32_t(images_.size()));
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = onImguiResult;
    if (!ImGui_ImplVulkan_Init(&info, renderPass_)) throw Error("ImGui_ImplVulkan_Init failed");
    imguiInitialised_ = true;
    throwIfImguiFailed("ImGui_ImplVulkan_Init");
    ctx.submitAndWait([](VkCommandBuffer cmd) { ImGui_ImplVulkan_CreateFontsTexture(cmd); });
    ImGui_ImplVulkan_DestroyFontUploadObjects();
    throwIfImguiFailed("ImGui_ImplVulkan_CreateFontsTexture");
}

Presenter::~Presenter() { release(); }

void Presenter::release() {
    vkDeviceWaitIdle(device_);
    if (imguiInitialised_) ImGui_ImplVulkan_Shutdown();
    imguiInitialised_ = false;
    if (imguiPool_) vkDestroyDescriptorPool(device_, imguiPool_, nullptr);
    destroySwapchainResources();
    if (swapchain_) vkDestroySwapchainKHR(device_, swapchain_, nullptr);
    if (renderPass_) vkDestroyRenderPass(device_, renderPass_, nullptr);
    if (imageAvailable_) vkDestroySemaphore(device_, imageAvailable_, nullptr);
    if (frameDone_) vkDestroyFence(device_, frameDone_, nullptr);
    if (pool_) vkDestroyCommandPool(device_, pool_, nullptr);
    imguiPool_ = VK_NULL_HANDLE, swapchain_ = VK_NULL_HANDLE, renderPass_ = VK_NULL_HANDLE;
    imageAvailable_ = VK_NULL_HANDLE, frameDone_ = VK_NULL_HANDLE, pool_ = VK_NULL_HANDLE;
    staging_.reset();
    readback_.reset();
}

void Presenter::destroySwapchainResources() {
    for (VkFramebuffer f : framebuffers_) vkDestroyFramebuffer(device_, f, nullptr);
    for (VkImageView v : views_) vkDestroyImageView(device_, v, nullptr);
    for (VkSemaphore s : renderDone_) vkDestroySemaphore(device_, s, nullptr);
    framebuffers_.clear();
    views_.clear();
    renderDone_.clear();
    images_.clear();
}

void Presenter::createSwapchain() {
    VkPhysicalDevice pd = ctx_.physicalDevice();
    VkSurfaceKHR surface = ctx_.surface();
    VkSurfaceCapabilitiesKHR caps;
    VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(pd, surface, &caps));
    VkExtent2D extent = caps.currentExtent;
    if (extent.width == UINT32_MAX) { // the surface takes the swapchain's size: use the framebuffer's
        int w = 0, h = 0;
        glfwGetFramebufferSize(window_, &w, &h);
        extent.width = std::clamp(uint32_t(std::max(w, 0)), caps.minImageExtent.width, caps.maxImageExtent.width);
        extent.height = std::clamp(uint32_t(std::max(h, 0)), caps.minImageExtent.height, caps.maxImageExtent.height);
    }
    destroySwapchainResources();
    if (extent.width == 0 || extent.height == 0) { // minimised: no swapchain until it has a size again
        if (swapchain_) vkDestroySwapchainKHR(device_, swapchain_, nullptr);
        swapchain_ = VK_NULL_HANDLE;
        extent_ = {0, 0};
        return;
    }

    const VkImageUsageFlags needed = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    if ((caps.supportedUsageFlags & needed) != needed)
        throw Error("the window surface does not support colour-attachment and transfer-destination images");
    canReadBack_ = (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) != 0;

    uint32_t n = 0;
    VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(pd, surface, &n, nullptr));
    std::vector<VkPresentModeKHR> modes(n);
    VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(pd, surface, &n, modes.data()));
    presentMode_ = VK_PRESENT_MODE_FIFO_KHR; // always available: vsync
    if (!vsync_)
        for (VkPresentModeKHR want : {VK_PRESENT_MODE_MAILBOX_KHR, VK_PRESENT_MODE_IMMEDIATE_KHR})
            if (std::find(modes.begin(), modes.end(), want) != modes.end()) { presentMode_ = want; break; }

    uint32_t imageCount = caps.minImageCount + 1;
    if (caps.maxImageCount > 0) imageCount = std::min(imageCount, caps.maxImageCount);
    VkSwapchainCreateInfoKHR info{VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR};
    info.surface = surface;
    info.minImageCount = imageCount;
    info.imageFormat = format_.format;
    info.imageColorSpace = format_.colorSpace;
    info.imageExtent = extent;
    info.imageArrayLayers = 1;
    info.imageUsage = needed | (canReadBack_ ? VK_IMAGE_USAGE_TRANSFER_SRC_BIT : 0);
    info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.preTransform = caps.currentTransform;
    info.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
    if (!(caps.supportedCompositeAlpha & info.compositeAlpha))
        for (VkCompositeAlphaFlagBitsKHR a : {VK_COMPOSITE_ALPHA_INHERIT_BIT_KHR, VK_COMPOSITE_ALPHA_PRE_MULTIPLIED_BIT_KHR,
                                              VK_COMPOSITE_ALPHA_POST_MULTIPLIED_BIT_KHR})
            if (caps.supportedCompositeAlpha & a) { info.compositeAlpha = a; break; }
    info.presentMode = presentMode_;
    info.clipped = VK_TRUE;
    info.oldSwapchain = swapchain_;
    VkSwapchainKHR created = VK_NULL_HANDLE;
    VkResult r = vkCreateSwapchainKHR(device_, &info, nullptr, &created);
    if (swapchain_) vkDestroySwapchainKHR(device_, swapchain_, nullptr); // retired either way
    swapchain_ = VK_NULL_HANDLE;
    VK_CHECK(r);
    swapchain_ = created;
    extent_ = extent;

    VK_CHECK(vkGetSwapchainImagesKHR(device_, swapchain_, &n, nullptr));
    images_.resize(n);
    VK_CHECK(vkGetSwapchainImagesKHR(device_, swapchain_, &n, images_.data()));
    for (VkImage image : images_) {
        VkImageViewCreateInfo v{VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO};
        v.image = image;
        v.viewType = VK_IMAGE_VIEW_TYPE_2D;
        v.format = format_.format;
        v.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
        VkImageView view;
        VK_CHECK(vkCreateImageView(device_, &v, nullptr, &view));
        views_.push_back(view);
        VkFramebufferCreateInfo f{VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO};
        f.renderPass = renderPass_;
        f.attachmentCount = 1;
        f.pAttachments = &view;
        f.width = extent.width;
        f.height = extent.height;
        f.layers = 1;
        VkFramebuffer fb;
        VK_CHECK(vkCreateFramebuffer(device_, &f, nullptr, &fb));
        framebuffers_.push_back(fb);
        VkSemaphoreCreateInfo s{VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        VkSemaphore sem;
        VK_CHECK(vkCreateSemaphore(device_, &s, nullptr, &sem));
        renderDone_.push_back(sem);
    }
}

void Presenter::recreate() {
    VK_CHECK(vkDeviceWaitIdle(device_));
    createSwapchain();
}

void Presenter::handleSurfaceLost() {
    // The old swapchain belongs to the lost surface: drop it entirely, then start over.
    VK_CHECK(vkDeviceWaitIdle(device_));
    destroySwapchainResources();
    if (swapchain_) vkDestroySwapchainKHR(device_, swapchain_, nullptr);
    swapchain_ = VK_NULL_HANDLE;
    ctx_.recreateSurface();
    if (chooseFormat(ctx_.physicalDevice(), ctx_.surface()).format != format_.format)
        throw Error("the recreated window surface has a different format");
    createSwapchain();
}

void Presenter::setVsync(bool on) {
    if (on == vsync_) return;
    vsync_ = on;
    recreate();
}

const char* Presenter::presentModeName() const {
    switch (presentMode_) {
    case VK_PRESENT_MODE_FIFO_KHR: return "fifo (vsync)";
    case VK_PRESENT_MODE_MAILBOX_KHR: return "mailbox";
    case VK_PRESENT_MODE_IMMEDIATE_KHR: return "immediate";
    default: return "other";
    }
}

bool Presenter::acquire() {
    acquired_ = false;
    if (!swapchain_) {
        int w = 0, h = 0;
        glfwGetFramebufferSize(window_, &w, &h);
        if (w <= 0 || h <= 0) return false;
        recreate();
        if (!swapchain_) return false;
    }
    VK_CHECK(vkWaitForFences(device_, 1, &frameDone_, VK_TRUE, UINT64_MAX));
    // A bounded wait: a window system that stops handing out images must not hang the demo.
    VkResult r = vkAcquireNextImageKHR(device_, swapchain_, 1000000000ull, imageAvailable_, VK_NULL_HANDLE, &imageIndex_);
    if (r == VK_ERROR_OUT_OF_DATE_KHR) { recreate(); return false; }
    if (r == VK_ERROR_SURFACE_LOST_KHR) { handleSurfaceLost(); return false; }
    if (r == VK_TIMEOUT || r == VK_NOT_READY) return false;
    if (r != VK_SUBOPTIMAL_KHR) VK_CHECK(r); // suboptimal: the image is ours, present it, recreate after
    suboptimal_ = r == VK_SUBOPTIMAL_KHR;
    acquired_ = true;
    return true;
}

bool Presenter::present(const std::vector<uint8_t>& rgba, ImDrawData* overlay, bool keepCopy) {
    if (!acquired_) throw Error("Presenter::present without a successful acquire");
    acquired_ = false;
    const uint32_t w = extent_.width, h = extent_.height;
    const VkDeviceSize bytes = VkDeviceSize(w) * h * 4;
    if (rgba.size() != bytes) throw Error("Presenter::present: frame size does not match the swapchain");
    if (keepCopy && !canReadBack_) throw Error("the window surface does not allow reading the presented image back");
    if (!staging_ || staging_.size() < bytes)
        staging_ = Buffer(ctx_, bytes, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, MemoryCategory::Other, BufferMemory::HostVisible);
    auto* dst = static_cast<uint8_t*>(staging_.mapped());
    if (isBgra(format_.format)) {
        for (size_t i = 0; i < rgba.size(); i += 4) {
            dst[i] = rgba[i + 2], dst[i + 1] = rgba[i + 1], dst[i + 2] = rgba[i], dst[i + 3] = rgba[i + 3];
        }
    } else {
        std::memcpy(dst, rgba.data(), rgba.size());
    }
    if (keepCopy && (!readback_ || readback_.size() < bytes))
        readback_ = Buffer(ctx_, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, MemoryCategory::Other, BufferMemory::HostVisible);

    VkImage image = images_[imageIndex_];
    VK_CHECK(vkResetFences(device_, 1, &frameDone_));
    VK_CHECK(vkResetCommandBuffer(cmd_, 0));
    VkCommandBufferBeginInfo begin{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    VK_CHECK(vkBeginCommandBuffer(cmd_, &begin));
    imageBarrier(cmd_, image, VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                 VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {w, h, 1};
    vkCmdCopyBufferToImage(cmd_, staging_.handle(), image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    imageBarrier(cmd_, image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
                 VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                 VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT);
    VkRenderPassBeginInfo rp{VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO};
    rp.renderPass = renderPass_;
    rp.framebuffer = framebuffers_[imageIndex_];
    rp.renderArea = {{0, 0}, extent_};
    vkCmdBeginRenderPass(cmd_, &rp, VK_SUBPASS_CONTENTS_INLINE);
    if (overlay) ImGui_ImplVulkan_RenderDrawData(overlay, cmd_);
    vkCmdEndRenderPass(cmd_);
    if (keepCopy) {
        imageBarrier(cmd_, image, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                     VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
        vkCmdCopyImageToBuffer(cmd_, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.handle(), 1, &region);
        VkBufferMemoryBarrier toHost{VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER};
        toHost.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
        toHost.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
        toHost.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        toHost.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
        toHost.buffer = readback_.handle();
        toHost.size = VK_WHOLE_SIZE;
        vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 0, nullptr, 1, &toHost, 0,
                             nullptr);
        imageBarrier(cmd_, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                     VK_PIPELINE_STAGE_TRANSFER_BIT, 0, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
    } else {
        imageBarrier(cmd_, image, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                     VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT, VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
                     VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
    }
    VK_CHECK(vkEndCommandBuffer(cmd_));
    throwIfImguiFailed("ImGui_ImplVulkan_RenderDrawData");

    VkPipelineStageFlags waitStage = VK_PIPELINE_STAGE_TRANSFER_BIT;
    VkSubmitInfo submit{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    submit.waitSemaphoreCount = 1;
    submit.pWaitSemaphores = &imageAvailable_;
    submit.pWaitDstStageMask = &waitStage;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd_;
    submit.signalSemaphoreCount = 1;
    submit.pSignalSemaphores = &renderDone_[imageIndex_];
    VK_CHECK(vkQueueSubmit(ctx_.queue(), 1, &submit, frameDone_));

    VkPresentInfoKHR pi{VK_STRUCTURE_TYPE_PRESENT_INFO_KHR};
    pi.waitSemaphoreCount = 1;
    pi.pWaitSemaphores = &renderDone_[imageIndex_];
    pi.swapchainCount = 1;
    pi.pSwapchains = &swapchain_;
    pi.pImageIndices = &imageIndex_;
    VkResult r = vkQueuePresentKHR(ctx_.queue(), &pi);

    if (keepCopy) {
        VK_CHECK(vkWaitForFences(device_, 1, &frameDone_, VK_TRUE, UINT64_MAX));
        const auto* src = static_cast<const uint8_t*>(readback_.mapped());
        lastRgb_.resize(size_t(w) * h * 3);
        bool bgra = isBgra(format_.format);
        for (size_t p = 0; p < size_t(w) * h; ++p) {
            lastRgb_[3 * p + 0] = src[4 * p + (bgra ? 2 : 0)];
            lastRgb_[3 * p + 1] = src[4 * p + 1];
            lastRgb_[3 * p + 2] = src[4 * p + (bgra ? 0 : 2)];
        }
        lastExtent_ = extent_;
    }
    bool presented = r == VK_SUCCESS || r == VK_SUBOPTIMAL_KHR;
    if (r == VK_ERROR_OUT_OF_DATE_KHR || r == VK_SUBOPTIMAL_KHR || suboptimal_) recreate();
    else if (r == VK_ERROR_SURFACE_LOST_KHR) handleSurfaceLost();
    else VK_CHECK(r);
    suboptimal_ = false;
    return presented;
}

} // namespace meldrt
