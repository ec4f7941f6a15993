// GLSL only, ray-tracing stages: the shared resources plus the TLAS and the hit payload.
#ifndef MELDRT_RT_COMMON_GLSL
#define MELDRT_RT_COMMON_GLSL

#define MELDRT_RT_STAGE
// Contributors come from the frame's entry records (proximity.h), written by the CPU.
#define MELDRT_ENTRY_CONTRIBUTORS(entry) entryRecordContributors(fetchBlendBrick(entry))
#include "resources.glsl"

struct HitPayload {
    TriangleHit hit;
    uint found;
    HybridHit hybrid; // Hybrid-A: the composition of the SDF entry that was hit
};

#endif
