// Window presentation for the demo: a swapchain on the Context's surface, the rendered frame
// uploaded into the acquired image, the Dear ImGui overlay drawn on top, present. Handles
// out-of-date / suboptimal swapchains (resize), zero-sized windows (minimised) and a lost
// surface (recreated through the Context).
//
// The frame travels host -> staging buffer -> vkCmdCopyBufferToImage, because the Renderer
// reads its AOVs back to the host anyway (cheap on lavapipe). A GPU-resident path (the
// Renderer's output buffer converted and blitted into the swapchain image on the device) would
// be the next step for real GPUs.
#pragma once

#include "gpu/buffer.h"
#include "gpu/context.h"

#include <cstdint>
#include <vector>

struct GLFWwindow;
struct ImDrawData;

namespace meldrt {

class Presenter {
public:
    // Initialises the ImGui Vulkan backend for this context (the ImGui context and its GLFW
    // backend must exist already and outlive the presenter).
    Presenter(Context& ctx, GLFWwindow* window, bool vsync);
    ~Presenter();
    Presenter(const Presenter&) = delete;
    Presenter& operator=(const Presenter&) = delete;

    // Waits for the previous frame and acquires the next image. False when there is nothing to
    // draw into this time (window 0x0, or the swapchain had to be recreated): skip the frame.
    bool acquire();
    // Size of the acquired image; the frame passed to present() must have exactly this size.
    VkExtent2D extent() const { return extent_; }

    // Uploads `rgba` (extent().width * height pixels, sRGB-encoded 8-bit RGBA, top row first),
    // draws `overlay` (may be null) on top and presents. With `keepCopy` the presented image is
    // read back and available from lastPresentedRgb(). Returns whether the image reached the
    // window (false when the swapchain went out of date on the way; it is recreated).
    bool present(const std::vector<uint8_t>& rgba, ImDrawData* overlay, bool keepCopy);
    // RGB8 copy of the last image presented with keepCopy (overlay included).
    const std::vector<uint8_t>& lastPresentedRgb() const { return lastRgb_; }
    VkExtent2D lastPresentedExtent() const { return lastExtent_; }

    // Tests: take the path of VK_ERROR_SURFACE_LOST_KHR (new surface, new swapchain) between
    // frames, since no window system loses a surface on request.
    void simulateSurfaceLost() { handleSurfaceLost(); }

    bool vsync() const { return vsync_; }
    void setVsync(bool on);
    const char* presentModeName() const;

private:
    void init();
    void release();
    void createSwapchain();
    void destroySwapchainResources();
    void recreate();
    void handleSurfaceLost();

    Context& ctx_;
    GLFWwindow* window_;
    bool vsync_;
    VkDevice device_;
    VkSurfaceFormatKHR format_{};
    VkPresentModeKHR presentMode_ = VK_PRESENT_MODE_FIFO_KHR;
    VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
    VkExtent2D extent_{0, 0};
    bool canReadBack_ = false;
    std::vector<VkImage> images_;
    std::vector<VkImageView> views_;
    std::vector<VkFramebuffer> framebuffers_;
    std::vector<VkSemaphore> renderDone_; // per image: the presentation engine waits on it
    VkSemaphore imageAvailable_ = VK_NULL_HANDLE;
    VkFence frameDone_ = VK_NULL_HANDLE;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkCommandBuffer cmd_ = VK_NULL_HANDLE;
    VkRenderPass renderPass_ = VK_NULL_HANDLE;
    VkDescriptorPool imguiPool_ = VK_NULL_HANDLE;
    bool imguiInitialised_ = false;
    uint32_t imageIndex_ = 0;
    bool acquired_ = false;
    bool suboptimal_ = false; // acquired from a suboptimal swapchain: recreate after presenting
    Buffer staging_, readback_;
    std::vector<uint8_t> lastRgb_;
    VkExtent2D lastExtent_{0, 0};
};

} // namespace meldrt
