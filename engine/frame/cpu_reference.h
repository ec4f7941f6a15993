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
    // SDF work of the pixels' rays (CountSdfReads, sdf/cpu_sdf_data.h): field values read (grid
    // values and Hybrid-B's stored texel words) and proximity-BVH nodes walked. Preparing the
    // frame (region search, brick update) is not counted.
    uint64_t fieldReads = 0;
    uint64_t pixelsWithFieldReads = 0;
    uint64_t proximityReads = 0;
};

AovImage renderReference(const Scene& scene, const FrameDesc& desc, ReferenceStats* stats = nullptr);

// One Hybrid-B entry's brick intersection from t = 0 as the reference runs it
// (intersectBrickEntry, brick_trace.h), for tests that compare brick walks. The caller binds
// the frame's trace scene, SDF data and brick data.
struct BrickEntryHit {
    bool found = false;
    float t = 0.0f, tSdf = 0.0f, alpha = 0.0f;
    uint32_t brick = 0;
};
BrickEntryHit referenceBrickEntryHit(const gpu::FrameConstants& fc, uint32_t entry, const glm::vec3& origin,
                                     const glm::vec3& direction, bool shadow);

} // namespace meldrt
