#version 460
// Closest hit on triangles: report the hit in the backend-independent TriangleHit form.
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_ray_query : require
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "rt_common.glsl"

layout(location = 0) rayPayloadInEXT HitPayload payload;
hitAttributeEXT vec2 barycentrics;

void main() {
    GpuInstance inst = fetchInstance(gl_InstanceCustomIndexEXT);
    payload.found = 1u;
    payload.hit.t = gl_HitTEXT;
    payload.hit.instanceIndex = gl_InstanceCustomIndexEXT;
    payload.hit.triangleIndex = fetchMesh(inst.meshIndex).triangleOffset + gl_PrimitiveID;
    payload.hit.barycentrics = barycentrics;
}
