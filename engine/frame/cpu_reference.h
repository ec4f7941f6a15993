// C++ reference renderer: runs the shared shader code (shaders_glsl/shared) on the CPU over the
// same buffers the GPU backends upload. GPU tests hold both backends to it.
#pragma once

#include "frame/frame_setup.h"
#include "io/aov_image.h"

namespace meldrt {

// What a reference render did, for tests that hold the shared code to its costs.
struct ReferenceStats {
    uint64_t triangleLookups = 0;    // backendHybridTriangle calls (hybrid triangle lookups), all rays
    uint32_t maxPixelLookups = 0;    // the most of them in one pixel (its primary and shadow rays)
    uint64_t pixelsWithLookups = 0;
};

AovImage renderReference(const Scene& scene, const FrameDesc& desc, ReferenceStats* stats = nullptr);

} // namespace meldrt
