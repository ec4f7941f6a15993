#version 460
// Primary miss: nothing to record (the ray generation shader cleared `found`).
#extension GL_EXT_ray_tracing : require
#extension GL_EXT_ray_query : require
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "rt_common.glsl"

layout(location = 0) rayPayloadInEXT HitPayload payload;

void main() { payload.found = 0u; }
