// The Renderer facade used by the CLI, the demo and the benchmark: owns the scene's GPU data
// and renders frames on the backend its Context was created for.
#pragma once

#include "frame/frame_setup.h"
#include "gpu/context.h"
#include "io/aov_image.h"
#include "scene/scene.h"

#include <memory>

namespace meldrt {

class Renderer {
public:
    Renderer(Context& ctx, const Scene& scene);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Renders one frame and reads all AOVs back. Throws NotImplementedError for pipelines
    // that do not exist yet.
    AovImage render(const FrameDesc& desc);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace meldrt
