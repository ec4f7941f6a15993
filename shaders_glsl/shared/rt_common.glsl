// GLSL only, ray-tracing stages: the shared resources plus the TLAS and the hit payload.
#ifndef MELDRT_RT_COMMON_GLSL
#define MELDRT_RT_COMMON_GLSL

#include "resources.glsl"

layout(set = 0, binding = BINDING_TLAS) uniform accelerationStructureEXT tlas;

struct HitPayload {
    TriangleHit hit;
    uint found;
};

#endif
