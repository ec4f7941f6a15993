// `meldrt demo`: a GLFW window rendering the scene live with the CLI's Renderer, an orbit/fly
// camera, a Dear ImGui overlay with the switches and per-pass timings, and --frames /
// --screenshot for tests and documentation.
#include "cli/commands.h"
#include "cli/options.h"
#include "core/error.h"
#include "core/platform.h"
#include "demo/camera_control.h"
#include "demo/demo_options.h"
#include "demo/presenter.h"
#include "frame/blend_regions.h"
#include "io/png_io.h"
#include "render/renderer.h"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace meldrt {
namespace {


struct GlfwLibrary {
    GlfwLibrary() {
        glfwSetErrorCallback([](int code, const char* message) { std::fprintf(stderr, "meldrt: glfw error %d: %s\n", code, message); });
        if (!glfwInit()) throw Error("cannot open a window: GLFW failed to initialise (no display? set DISPLAY or use xvfb-run)");
        if (!glfwVulkanSupported()) {
            glfwTerminate();
            throw Error("cannot open a window: GLFW found no Vulkan loader with window-system support");
        }
    }
    ~GlfwLibrary() { glfwTerminate(); }
};

struct Window {
    GLFWwindow* handle = nullptr;
    Window(uint32_t w, uint32_t h) {
        glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
        glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
        handle = glfwCreateWindow(int(w), int(h), "MeldRT demo", nullptr, nullptr);
        if (!handle) throw Error("cannot open a " + std::to_string(w) + "x" + std::to_string(h) + " window");
    }
    ~Window() { glfwDestroyWindow(handle); }
};

struct ImguiContext {
    ImguiContext(GLFWwindow* window) {
        IMGUI_CHECKVERSION();
        ImGui::CreateContext();
        ImGui::GetIO().IniFilename = nullptr; // no imgui.ini next to the user's files
        ImGui::StyleColorsDark();
        ImGui::GetStyle().Alpha = 0.92f;
        // Installs its callbacks chained to the demo's (set before this).
        if (!ImGui_ImplGlfw_InitForVulkan(window, true)) throw Error("ImGui_ImplGlfw_InitForVulkan failed");
    }
    ~ImguiContext() {
        ImGui_ImplGlfw_Shutdown();
        ImGui::DestroyContext();
    }
};

// One backend's GPU objects; members are destroyed renderer first, context last.
struct GpuSession {
    std::unique_ptr<Context> ctx;
    std::unique_ptr<Presenter> presenter;
    std::unique_ptr<Renderer> renderer;
};

// False-colour view of the `source` channel, with the colours of `meldrt render --pass all`'s
// contact sheet (sourceMask in engine/cli/main.cpp): blue triangle, orange SDF, black miss.
void applySourceMask(AovImage& image) {
    for (gpu::PixelAov& px : image.pixels) {
        glm::vec3 c = std::isfinite(px.depth) ? glm::mix(glm::vec3(0.05f, 0.1f, 0.35f), glm::vec3(1.0f, 0.35f, 0.0f), px.source)
                                               : glm::vec3(0.0f);
        px.color = glm::vec4(c, 1.0f);
    }
}

// The frame as the window shows it: the PNG writer's exact sRGB encoding (so a screenshot
// equals `meldrt render --png`), nearest-neighbour upscaled to the swapchain when the demo
// renders at a reduced resolution.
std::vector<uint8_t> toRgba8(const AovImage& image, VkExtent2D extent) {
    std::vector<uint8_t> rgb = srgbPreviewRgb8(image);
    std::vector<uint8_t> rgba(size_t(extent.width) * extent.height * 4);
    for (uint32_t y = 0; y < extent.height; ++y) {
        uint32_t sy = std::min(image.height - 1, uint32_t(uint64_t(y) * image.height / extent.height));
        for (uint32_t x = 0; x < extent.width; ++x) {
            uint32_t sx = std::min(image.width - 1, uint32_t(uint64_t(x) * image.width / extent.width));
            const uint8_t* s = &rgb[(size_t(sy) * image.width + sx) * 3];
            uint8_t* d = &rgba[(size_t(y) * extent.width + x) * 4];
            d[0] = s[0], d[1] = s[1], d[2] = s[2], d[3] = 255;
        }
    }
    return rgba;
}

// Fixed-length history for the overlay's plots.
struct History {
    static constexpr int kSize = 180;
    std::array<float, kSize> values{};
    int next = 0, count = 0;
    void push(float v) { values[next] = v; next = (next + 1) % kSize; count = std::min(count + 1, kSize); }
    float last() const { return count ? values[(next + kSize - 1) % kSize] : 0.0f; }
    float max() const { return count ? *std::max_element(values.begin(), values.begin() + (count < kSize ? count : kSize)) : 0.0f; }
    void plot(const char* label, const char* unit) const {
        char overlay[64];
        std::snprintf(overlay, sizeof overlay, "%.2f %s", last(), unit);
        // Oldest first: the ring buffer from `next` on when full.
        ImGui::PlotLines(label, values.data(), count, count < kSize ? 0 : next, overlay, 0.0f, std::max(1e-3f, max() * 1.1f),
                         ImVec2(0, 26));
    }
};

const PipelineKind kPipelines[] = {PipelineKind::Triangle, PipelineKind::SdfOnly, PipelineKind::HybridA, PipelineKind::HybridB};
const PassView kPassViews[] = {PassView::Composite, PassView::Triangle, PassView::Sdf, PassView::Source,
                               PassView::Regions};
constexpr int kPassViewCount = int(sizeof(kPassViews) / sizeof(kPassViews[0]));

class DemoApp {
public:
    explicit DemoApp(const DemoOptions& opt)
        : opt_(opt), scene_(loadScene(opt.scene)), camera_(scene_.camera) {
        pipeline_ = opt.pipeline.value_or(scene_.pipeline);
        pass_ = opt.pass;
        overlay_ = opt.overlay;
        vsync_ = opt.vsync;
        if (opt.timeS) timeS_ = *opt.timeS, paused_ = true;
        width_ = opt.width.value_or(scene_.render.width);
        height_ = opt.height.value_or(scene_.render.height);
    }

    int run() {
        DeferredInterrupts interrupts; // SIGINT/SIGTERM end the loop; the window closes cleanly
        GlfwLibrary glfw;
        Window window(width_, height_);
        window_ = window.handle;
        glfwSetWindowUserPointer(window_, this);
        glfwSetKeyCallback(window_, [](GLFWwindow* w, int key, int, int action, int mods) {
            if (action == GLFW_PRESS || action == GLFW_REPEAT) static_cast<DemoApp*>(glfwGetWindowUserPointer(w))->onKey(key, mods);
        });
        glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double dy) {
            static_cast<DemoApp*>(glfwGetWindowUserPointer(w))->onScroll(float(dy));
        });
        ImguiContext imgui(window_);

        int code = 0;
        try {
            startSession(opt_.backend);
            // The backends this device offers; the first context tells (auto picks rt where it can).
            backends_ = {BackendKind::Compute};
            if (session_.ctx->report().rayTracingPipeline && session_.ctx->report().rayQuery)
                backends_.insert(backends_.begin(), BackendKind::RayTracing);
            code = loop();
        } catch (...) {
            endSession();
            throw;
        }
        endSession();
        if (interruptRequested()) std::fprintf(stderr, "meldrt: demo: interrupted\n");
        printSummary();
        if (validationMessages_ > 0)
            throw Error(std::to_string(validationMessages_) + " Vulkan validation message(s) reported");
        return code;
    }

private:
    // ---- GPU session ----
    void startSession(BackendKind backend) {
        ContextOptions co;
        co.backend = backend;
        co.validation = opt_.validation;
        uint32_t n = 0;
        const char** ext = glfwGetRequiredInstanceExtensions(&n);
        if (!ext) throw Error("GLFW reports no Vulkan instance extensions for window surfaces");
        co.instanceExtensions.assign(ext, ext + n);
        GLFWwindow* window = window_;
        co.createSurface = [window](VkInstance instance) {
            VkSurfaceKHR surface = VK_NULL_HANDLE;
            VK_CHECK(glfwCreateWindowSurface(instance, window, nullptr, &surface));
            return surface;
        };
        session_.ctx = std::make_unique<Context>(co);
        session_.presenter = std::make_unique<Presenter>(*session_.ctx, window_, vsync_);
        // The first frame's needs, checked before the Renderer allocates (switches later are
        // held to the same budgets by the allocations themselves).
        checkRenderResources(*session_.ctx, scene_, {frameDesc(session_.presenter->extent())});
        session_.renderer = std::make_unique<Renderer>(*session_.ctx, scene_);
    }

    void endSession() {
        session_.renderer.reset();
        session_.presenter.reset();
        if (session_.ctx) validationMessages_ += session_.ctx->validationMessageCount();
        session_.ctx.reset();
    }

    // Structural changes wait for the top of the loop: the Renderer holds the scene by
    // reference and builds per-object data (blend padding, BLASes) from it, so the scene is
    // only edited while no Renderer exists.
    void applyPending() {
        if (pendingBackend_) {
            BackendKind b = *pendingBackend_;
            pendingBackend_.reset();
            endSession();
            startSession(b);
            setStatus(std::string("backend: ") + toString(session_.ctx->backend()));
        }
        if (!pendingEdits_.empty()) {
            session_.renderer.reset();
            for (auto& edit : pendingEdits_) edit(scene_);
            pendingEdits_.clear();
            session_.renderer = std::make_unique<Renderer>(*session_.ctx, scene_);
        }
        if (pendingVsync_) {
            session_.presenter->setVsync(*pendingVsync_);
            pendingVsync_.reset();
        }
    }

    // ---- main loop ----
    int loop() {
        auto last = std::chrono::steady_clock::now();
        uint64_t iterations = 0;
        // A window system that never lets us present must not loop forever in --frames runs.
        const uint64_t maxIterations = opt_.frames ? uint64_t(opt_.frames) * 20 + 200 : UINT64_MAX;
        const std::array<std::pair<uint32_t, uint32_t>, 4> resizes = {
            {{width_ + 64, height_ + 32}, {std::max(1u, width_ / 2), std::max(1u, height_ / 2)}, {64, 48}, {width_, height_}}};
        size_t nextResize = 0;
        std::vector<std::function<void()>> script = opt_.testSwitches ? testScript() : std::vector<std::function<void()>>{};
        size_t nextStep = 0;
        VkExtent2D shownExtent{0, 0};
        while (!glfwWindowShouldClose(window_) && !interruptRequested()) {
            if (++iterations > maxIterations) throw Error("the window could not present " + std::to_string(opt_.frames) + " frames");
            glfwPollEvents();
            applyPending();
            int fbw = 0, fbh = 0;
            glfwGetFramebufferSize(window_, &fbw, &fbh);
            if (fbw <= 0 || fbh <= 0) { // minimised: nothing to draw into; wait without spinning
                glfwWaitEventsTimeout(0.1);
                continue;
            }
            if (!session_.presenter->acquire()) continue;

            auto now = std::chrono::steady_clock::now();
            float dt = std::chrono::duration<float>(now - last).count();
            last = now;
            if (!paused_) timeS_ += opt_.stepS ? double(*opt_.stepS) : double(dt) * speed_;
            if (stepOnce_) timeS_ += opt_.stepS ? double(*opt_.stepS) : 1.0 / 30.0, stepOnce_ = false;

            ImGui_ImplVulkan_NewFrame();
            ImGui_ImplGlfw_NewFrame();
            ImGui::NewFrame();
            handleContinuousInput(std::min(dt, 0.1f));
            if (overlay_) buildOverlay();
            ImGui::Render();

            VkExtent2D extent = session_.presenter->extent();
            if (opt_.testResize && (extent.width != shownExtent.width || extent.height != shownExtent.height))
                std::fprintf(stderr, "meldrt: demo: swapchain %ux%u\n", extent.width, extent.height);
            shownExtent = extent;
            FrameDesc desc = frameDesc(extent);
            AovImage image;
            try {
                image = session_.renderer->render(desc);
            } catch (const ResourceError& e) {
                // A switch took the scene past a budget: say so and fall back to triangles
                // (which fit: the session started), instead of ending the demo.
                if (desc.pipeline == PipelineKind::Triangle) throw;
                setStatus(std::string("pipeline ") + toString(desc.pipeline) + " over budget; back to triangle");
                std::fprintf(stderr, "meldrt: demo: %s\n", e.what());
                pipeline_ = PipelineKind::Triangle;
                pass_ = PassView::Composite;
                session_.renderer.reset(); // its half-built data goes too
                session_.renderer = std::make_unique<Renderer>(*session_.ctx, scene_);
                // The swapchain image is acquired already: present the fallback in its place.
                desc = frameDesc(extent);
                image = session_.renderer->render(desc);
            }
            if (pass_ == PassView::Source) applySourceMask(image);
            if (pass_ == PassView::Regions)
                tintBlendRegions(image, makeFrameConstants(scene_, desc), session_.renderer->lastRegions(),
                                 session_.renderer->lastRegionCells());
            std::vector<uint8_t> rgba = toRgba8(image, extent);

            bool last_frame = opt_.frames && presented_ + 1 == opt_.frames;
            bool keep = last_frame && !opt_.screenshot.empty();
            if (!session_.presenter->present(rgba, overlay_ ? ImGui::GetDrawData() : nullptr, keep)) continue;
            ++presented_;
            recordStats(dt);
            if (keep) {
                VkExtent2D e = session_.presenter->lastPresentedExtent();
                if (opt_.screenshot.has_parent_path()) std::filesystem::create_directories(opt_.screenshot.parent_path());
                writePngRgb8(opt_.screenshot, e.width, e.height, session_.presenter->lastPresentedRgb());
                std::fprintf(stderr, "meldrt: demo: wrote %s (%ux%u, pipeline %s, pass %s, backend %s, t=%.3f s)\n",
                             opt_.screenshot.c_str(), e.width, e.height, toString(desc.pipeline), toString(pass_),
                             toString(session_.ctx->backend()), timeS_);
            }
            if (opt_.testResize && presented_ % 4 == 0 && nextResize < resizes.size()) {
                glfwSetWindowSize(window_, int(resizes[nextResize].first), int(resizes[nextResize].second));
                ++nextResize;
            }
            if (opt_.testResize && presented_ == 18) {
                session_.presenter->simulateSurfaceLost();
                std::fprintf(stderr, "meldrt: demo: surface recreated\n");
            }
            if (!script.empty() && presented_ % 3 == 0 && nextStep < script.size()) script[nextStep++]();
            if (opt_.frames && presented_ >= opt_.frames) break;
        }
        return 0;
    }

    FrameDesc frameDesc(VkExtent2D extent) const {
        FrameDesc d;
        d.width = std::max(1u, (extent.width + renderScale_ - 1) / renderScale_);
        d.height = std::max(1u, (extent.height + renderScale_ - 1) / renderScale_);
        d.timeS = float(timeS_);
        d.pipeline = pipeline_;
        d.brickUpdate = brickUpdate_;
        d.camera = camera_.camera();
        // The pass views are `meldrt render --pass`'s frames (passFrame); the triangle
        // pipeline's SDF view, which the CLI refuses, shows the SDF-only baseline.
        if (pass_ == PassView::Triangle) return passFrame(d, PassKind::Triangle);
        if (pass_ == PassView::Sdf) return passFrame(d, PassKind::Sdf);
        return d;
    }

    // ---- input ----
    void setStatus(std::string s) {
        status_ = std::move(s);
        std::fprintf(stderr, "meldrt: demo: %s\n", status_.c_str());
    }

    // --test-switches: the keys a user would press (through the same handler) and camera moves.
    std::vector<std::function<void()>> testScript() {
        std::vector<std::function<void()>> steps;
        for (int key : {GLFW_KEY_3, GLFW_KEY_TAB, GLFW_KEY_TAB, GLFW_KEY_TAB, GLFW_KEY_TAB, GLFW_KEY_4, GLFW_KEY_O,
                        GLFW_KEY_RIGHT_BRACKET, GLFW_KEY_EQUAL, GLFW_KEY_EQUAL, GLFW_KEY_MINUS, GLFW_KEY_U, GLFW_KEY_V,
                        GLFW_KEY_B, GLFW_KEY_B, GLFW_KEY_2, GLFW_KEY_1, GLFW_KEY_SPACE, GLFW_KEY_N, GLFW_KEY_H, GLFW_KEY_H})
            steps.push_back([this, key] { onKey(key, 0); });
        steps.push_back([this] { camera_.orbit(0.4f, 0.2f); setStatus("camera orbit"); });
        steps.push_back([this] { camera_.zoom(3.0f); setStatus("camera zoom"); });
        steps.push_back([this] { camera_.fly(glm::vec3(0.1f, 0.05f, 0.2f)); setStatus("camera fly"); });
        steps.push_back([this] { onKey(GLFW_KEY_R, 0); });
        return steps;
    }

    void selectPipeline(PipelineKind p) {
        pipeline_ = p;
        setStatus(std::string("pipeline: ") + toString(p));
    }

    void selectBackend(BackendKind b) {
        if (b == session_.ctx->backend()) return;
        if (std::find(backends_.begin(), backends_.end(), b) == backends_.end()) {
            setStatus(std::string("backend ") + toString(b) + ": not available on this device");
            return;
        }
        pendingBackend_ = b;
    }

    void setBlendRadius(float r) {
        r = std::clamp(r, 0.01f, 2.0f);
        pendingEdits_.push_back([r](Scene& s) { s.blend.radius = r; });
        radiusEdit_ = r;
        char text[64];
        std::snprintf(text, sizeof text, "blend radius %.3f: renderer rebuilt", r);
        setStatus(text);
    }

    void addInstance() {
        pendingEdits_.push_back([](Scene& s) {
            size_t i = s.instances.size() - 1;
            for (size_t k = s.instances.size(); k-- > 0;)
                if (s.objects[s.instances[k].objectIndex].type == ObjectType::Hybrid) { i = k; break; }
            Instance copy = s.instances[i];
            copy.position += glm::vec3(0.35f, 0.0f, 0.25f);
            s.instances.push_back(copy);
        });
        setStatus("instance added");
    }

    void removeInstance() {
        if (scene_.instances.size() <= 1) { setStatus("the last instance stays"); return; }
        pendingEdits_.push_back([](Scene& s) { if (s.instances.size() > 1) s.instances.pop_back(); });
        setStatus("instance removed");
    }

    void onKey(int key, int mods) {
        if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureKeyboard) return;
        switch (key) {
        case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(window_, GLFW_TRUE); break;
        case GLFW_KEY_1: case GLFW_KEY_2: case GLFW_KEY_3: case GLFW_KEY_4: selectPipeline(kPipelines[key - GLFW_KEY_1]); break;
        case GLFW_KEY_TAB: {
            int i = int(pass_) + ((mods & GLFW_MOD_SHIFT) ? kPassViewCount - 1 : 1);
            pass_ = kPassViews[i % kPassViewCount];
            setStatus(std::string("pass view: ") + toString(pass_));
            break;
        }
        case GLFW_KEY_B: {
            auto it = std::find(backends_.begin(), backends_.end(), session_.ctx->backend());
            size_t i = it == backends_.end() ? 0 : size_t(it - backends_.begin());
            if (backends_.size() > 1) selectBackend(backends_[(i + 1) % backends_.size()]);
            else setStatus("only one backend on this device");
            break;
        }
        case GLFW_KEY_O:
            scene_.blend.op = scene_.blend.op == BlendOperator::Quadratic ? BlendOperator::Lse : BlendOperator::Quadratic;
            setStatus(std::string("blend operator: ") + (scene_.blend.op == BlendOperator::Lse ? "lse" : "quadratic"));
            break;
        case GLFW_KEY_LEFT_BRACKET: setBlendRadius(scene_.blend.radius * 0.8f); break;
        case GLFW_KEY_RIGHT_BRACKET: setBlendRadius(scene_.blend.radius * 1.25f); break;
        case GLFW_KEY_U:
            brickUpdate_ = brickUpdate_ == BrickUpdate::Incremental ? BrickUpdate::Full : BrickUpdate::Incremental;
            setStatus(std::string("brick update: ") + toString(brickUpdate_));
            break;
        case GLFW_KEY_SPACE: paused_ = !paused_; setStatus(paused_ ? "animation paused" : "animation running"); break;
        case GLFW_KEY_N: paused_ = true, stepOnce_ = true; setStatus("animation step"); break;
        case GLFW_KEY_EQUAL: case GLFW_KEY_KP_ADD: case GLFW_KEY_INSERT: addInstance(); break;
        case GLFW_KEY_MINUS: case GLFW_KEY_KP_SUBTRACT: case GLFW_KEY_DELETE: removeInstance(); break;
        case GLFW_KEY_R: camera_.reset(); setStatus("camera reset"); break;
        case GLFW_KEY_V: pendingVsync_ = vsync_ = !vsync_; setStatus(vsync_ ? "vsync on" : "vsync off"); break;
        case GLFW_KEY_H: case GLFW_KEY_F1: overlay_ = !overlay_; setStatus(overlay_ ? "overlay on" : "overlay off"); break;
        default: break;
        }
    }

    void onScroll(float dy) {
        if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
        camera_.zoom(dy);
    }

    void handleContinuousInput(float dt) {
        const ImGuiIO& io = ImGui::GetIO();
        double x = 0, y = 0;
        glfwGetCursorPos(window_, &x, &y);
        bool dragging = glfwGetMouseButton(window_, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS && !io.WantCaptureMouse;
        if (dragging && wasDragging_) camera_.orbit(float(x - cursorX_) * 0.008f, float(y - cursorY_) * 0.008f);
        wasDragging_ = dragging;
        cursorX_ = x, cursorY_ = y;
        if (io.WantCaptureKeyboard) return;
        auto down = [&](int k) { return glfwGetKey(window_, k) == GLFW_PRESS ? 1.0f : 0.0f; };
        glm::vec3 move(down(GLFW_KEY_D) - down(GLFW_KEY_A), down(GLFW_KEY_E) - down(GLFW_KEY_Q), down(GLFW_KEY_W) - down(GLFW_KEY_S));
        float speed = (down(GLFW_KEY_LEFT_SHIFT) > 0 ? 2.0f : 0.6f) * dt; // distances to the target per second
        if (move != glm::vec3(0.0f)) camera_.fly(move * speed);
    }

    // ---- overlay ----
    void recordStats(float dt) {
        const FrameStats& s = session_.renderer->lastStats();
        frameMs_.push(dt * 1000.0f);
        renderCpuMs_.push(float(s.frameCpuMs));
        traceMs_.push(float(s.traceGpuMs));
        tlasMs_.push(float(s.tlasBuildGpuMs));
        brickMs_.push(float(s.brickUpdateGpuMs));
        proximityMs_.push(float(s.proximityCpuMs));
        instanceBvhMs_.push(float(s.instanceBvhCpuMs));
        bricks_.push(float(s.bricksUpdated));
        bricksTotal_ = s.bricksTotal;
        if (presented_ > 1) frameMsSum_ += dt * 1000.0, ++frameMsCount_; // the first frame includes start-up
    }

    void printSummary() const {
        if (frameMsCount_ > 0)
            std::fprintf(stderr, "meldrt: demo: %llu frames presented, mean frame time %.1f ms\n",
                         static_cast<unsigned long long>(presented_), frameMsSum_ / double(frameMsCount_));
    }

    // Two small windows in the top corners: statistics left, switches right.
    void buildOverlay() {
        const ImGuiWindowFlags flags = ImGuiWindowFlags_AlwaysAutoResize | ImGuiWindowFlags_NoFocusOnAppearing;
        ImGui::SetNextWindowPos(ImVec2(6, 6), ImGuiCond_FirstUseEver);
        ImGui::SetNextWindowBgAlpha(0.75f);
        ImGui::Begin("MeldRT", nullptr, flags);
        const DeviceReport& r = session_.ctx->report();
        ImGui::Text("%s (%s)", r.deviceName.c_str(), r.deviceType.c_str());
        ImGui::Text("backend %s, %ux%u, %s", toString(r.backend), session_.presenter->extent().width,
                    session_.presenter->extent().height, session_.presenter->presentModeName());
        ImGui::Text("t = %.2f s%s, %zu instances", timeS_, paused_ ? " (paused)" : "", scene_.instances.size());
        if (!status_.empty()) ImGui::TextColored(ImVec4(1.0f, 0.8f, 0.3f, 1.0f), "%s", status_.c_str());

        if (ImGui::CollapsingHeader("Timings", ImGuiTreeNodeFlags_DefaultOpen)) {
            frameMs_.plot("frame", "ms");
            renderCpuMs_.plot("render cpu", "ms");
            if (session_.renderer->lastStats().gpuTimestamps) {
                traceMs_.plot("trace gpu", "ms");
                if (r.backend == BackendKind::RayTracing) tlasMs_.plot("tlas gpu", "ms");
                if (pipeline_ == PipelineKind::HybridB) brickMs_.plot("bricks gpu", "ms");
            } else {
                ImGui::TextDisabled("no GPU timestamps on this device");
            }
            instanceBvhMs_.plot("inst bvh cpu", "ms");
            proximityMs_.plot("proximity cpu", "ms");
            if (pipeline_ == PipelineKind::HybridB) {
                bricks_.plot("bricks", "");
                ImGui::Text("bricks updated %u / %u", uint32_t(bricks_.last()), bricksTotal_);
            }
        }
        if (ImGui::CollapsingHeader("Memory")) {
            const MemoryStats& m = session_.renderer->memory();
            for (size_t c = 0; c < size_t(MemoryCategory::Count); ++c)
                if (m.peakBytes[c] > 0)
                    ImGui::Text("%-17s %8.2f MiB (peak %.2f)", toString(MemoryCategory(c)), double(m.bytes[c]) / 1048576.0,
                                double(m.peakBytes[c]) / 1048576.0);
            ImGui::TextDisabled("(includes the demo's staging buffers under 'other')");
        }
        ImGui::End();

        ImGui::SetNextWindowPos(ImVec2(ImGui::GetIO().DisplaySize.x - 6, 6), ImGuiCond_Always, ImVec2(1.0f, 0.0f));
        ImGui::SetNextWindowBgAlpha(0.75f);
        ImGui::Begin("Switches", nullptr, flags);
        buildSwitches();
        if (ImGui::CollapsingHeader("Keys")) {
            ImGui::TextUnformatted(
                "mouse drag  orbit      wheel  zoom\n"
                "W/A/S/D Q/E fly (shift: faster)   R  reset camera\n"
                "1-4 pipeline   Tab pass view   B backend\n"
                "O blend op   [ ] blend radius   U brick update\n"
                "Space pause   N step   = / - add/remove instance\n"
                "V vsync   H overlay   Esc quit");
        }
        ImGui::End();
    }

    void buildSwitches() {
        ImGui::PushItemWidth(150);
        if (ImGui::BeginCombo("pipeline", toString(pipeline_))) {
            for (PipelineKind p : kPipelines) {
                if (ImGui::Selectable(toString(p), p == pipeline_)) selectPipeline(p);
            }
            ImGui::EndCombo();
        }
        int pass = int(pass_);
        ImGui::Text("pass");
        for (PassView v : kPassViews) {
            ImGui::SameLine();
            ImGui::RadioButton(toString(v), &pass, int(v));
        }
        pass_ = PassView(pass);

        ImGui::Text("backend");
        for (BackendKind b : {BackendKind::RayTracing, BackendKind::Compute}) {
            ImGui::SameLine();
            bool available = std::find(backends_.begin(), backends_.end(), b) != backends_.end();
            ImGui::BeginDisabled(!available || backends_.size() < 2);
            if (ImGui::RadioButton(toString(b), session_.ctx->backend() == b)) selectBackend(b);
            ImGui::EndDisabled();
        }

        int op = scene_.blend.op == BlendOperator::Lse ? 1 : 0;
        ImGui::Text("blend");
        ImGui::SameLine();
        ImGui::RadioButton("quadratic", &op, 0);
        ImGui::SameLine();
        ImGui::RadioButton("lse", &op, 1);
        scene_.blend.op = op ? BlendOperator::Lse : BlendOperator::Quadratic; // per-frame constant
        if (!radiusEdit_ || !ImGui::IsAnyItemActive()) radiusEdit_ = scene_.blend.radius;
        ImGui::SliderFloat("blend radius", &*radiusEdit_, 0.01f, 1.0f, "%.3f", ImGuiSliderFlags_Logarithmic);
        // The renderer is rebuilt once the slider is released, not on every drag step.
        if (ImGui::IsItemDeactivatedAfterEdit()) setBlendRadius(*radiusEdit_);

        // Thresholds are per-frame constants: edit the scene in place.
        float lower = compositionLower(scene_), upper = compositionUpper(scene_);
        if (ImGui::SliderFloat("comp. lower", &lower, 0.0f, 0.5f, "%.4f", ImGuiSliderFlags_Logarithmic)) {
            scene_.composition.lower = lower;
            if (upper < lower) scene_.composition.upper = lower;
        }
        if (ImGui::SliderFloat("comp. upper", &upper, 0.0f, 0.5f, "%.4f", ImGuiSliderFlags_Logarithmic)) {
            scene_.composition.upper = std::max(upper, lower);
        }
        if (ImGui::Button("scene/default thresholds")) scene_.composition = savedComposition_;

        int brick = brickUpdate_ == BrickUpdate::Full ? 1 : 0;
        ImGui::Text("bricks (hybrid-b)");
        ImGui::SameLine();
        ImGui::RadioButton("incremental", &brick, 0);
        ImGui::SameLine();
        ImGui::RadioButton("full", &brick, 1);
        brickUpdate_ = brick ? BrickUpdate::Full : BrickUpdate::Incremental;

        ImGui::Checkbox("pause", &paused_);
        ImGui::SameLine();
        if (ImGui::Button("step")) paused_ = true, stepOnce_ = true;
        ImGui::SameLine();
        ImGui::SetNextItemWidth(100);
        ImGui::SliderFloat("speed", &speed_, 0.0f, 4.0f, "%.2f");

        if (ImGui::Button("add instance")) addInstance();
        ImGui::SameLine();
        if (ImGui::Button("remove last")) removeInstance();
        ImGui::SameLine();
        if (ImGui::Button("reset camera")) camera_.reset();

        bool vsync = vsync_;
        if (ImGui::Checkbox("vsync", &vsync)) pendingVsync_ = vsync_ = vsync;
        ImGui::SameLine();
        int scale = renderScale_;
        ImGui::Text("render 1/");
        for (int s : {1, 2, 4}) {
            ImGui::SameLine();
            ImGui::RadioButton(std::to_string(s).c_str(), &scale, s);
        }
        renderScale_ = uint32_t(scale);
        ImGui::PopItemWidth();
    }

    const DemoOptions opt_;
    Scene scene_;
    Composition savedComposition_ = scene_.composition;
    CameraControl camera_;
    GLFWwindow* window_ = nullptr;
    GpuSession session_;
    std::vector<BackendKind> backends_;
    uint32_t validationMessages_ = 0; // of every context this run created

    PipelineKind pipeline_ = PipelineKind::Triangle;
    PassView pass_ = PassView::Composite;
    BrickUpdate brickUpdate_ = BrickUpdate::Incremental;
    bool overlay_ = true, vsync_ = true, paused_ = false, stepOnce_ = false;
    double timeS_ = 0.0;
    float speed_ = 1.0f;
    uint32_t renderScale_ = 1;
    uint32_t width_ = 0, height_ = 0;
    std::optional<float> radiusEdit_;
    std::string status_;

    std::optional<BackendKind> pendingBackend_;
    std::optional<bool> pendingVsync_;
    std::vector<std::function<void(Scene&)>> pendingEdits_;

    double cursorX_ = 0, cursorY_ = 0;
    bool wasDragging_ = false;
    uint64_t presented_ = 0;
    double frameMsSum_ = 0.0;
    uint64_t frameMsCount_ = 0;
    History frameMs_, renderCpuMs_, traceMs_, tlasMs_, brickMs_, proximityMs_, instanceBvhMs_, bricks_;
    uint32_t bricksTotal_ = 0;
};

} // namespace

int runDemoCommand(int argc, char** argv) {
    DemoOptions opt = parseDemoOptions(argc, argv);
    if (opt.help) {
        std::fputs(kDemoHelp, stdout);
        return 0;
    }
    DemoApp app(opt); // loads the scene first: a bad scene fails before any window opens
    return app.run();
}

} // namespace meldrt
