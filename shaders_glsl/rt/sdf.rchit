#version 460
// Closest hit on an SDF entry: report it in the backend-independent form (HIT_PROCEDURAL),
// with the Hybrid-A composition the intersection shader passed along.
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_ray_query : require
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "rt_common.glsl"

layout(location = 0) rayPayloadInEXT HitPayload payload;
hitAttributeEXT HybridHit attribs;

void main() {
    payload.found = 1u;
    payload.hit.t = gl_HitTEXT;
    // Blend regions (the selective scheme) name their entry; SDF entries are their TLAS instance.
    payload.hit.instanceIndex = (frame.flags & FRAME_FLAG_BLEND_REGIONS) != 0u ? fetchBlendRegion(uint(gl_PrimitiveID)).entry
                                                                             : gl_InstanceCustomIndexEXT;
    payload.hit.triangleIndex = HIT_PROCEDURAL;
    payload.hit.barycentrics = vec2(0.0);
    payload.hybrid = attribs;
}
