#version 460
// Hybrid-B update pass: one workgroup per (instance, brick) work item, one thread per texel.
// The group evaluates the blended distance on the brick's texels and a one-texel ring around
// them into shared memory; each thread then writes its texel's distance and central-difference
// normal, and the group records whether the brick holds both signs (its active bit) and how
// many contributors it blends.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "resources.glsl"

layout(local_size_x = 10, local_size_y = 10, local_size_z = 10) in;

shared float s_ring[BRICK_RING_POINTS];
shared uint s_anyNegative;
shared uint s_anyNonNegative;

float ringAt(ivec3 r) { return s_ring[brickRingIndex(r)]; }

void main() {
    // Work items run on a 2D grid of rows of 65535 (the renderer pads the last row).
    GpuBrickWork work = brickWork[gl_WorkGroupID.y * 65535u + gl_WorkGroupID.x];
    uint tid = gl_LocalInvocationIndex;
    if (tid == 0u) {
        s_anyNegative = 0u;
        s_anyNonNegative = 0u;
    }
    for (uint i = tid; i < BRICK_RING_POINTS; i += BRICK_TEXELS) s_ring[i] = brickUpdateDistance(frame, work, brickRingPoint(i));
    barrier();
    uvec3 local = gl_LocalInvocationID;
    ivec3 r = ivec3(local) + ivec3(1);
    float v = ringAt(r);
    vec3 n = brickNormalFromDifferences(ringAt(r - ivec3(1, 0, 0)), ringAt(r + ivec3(1, 0, 0)), ringAt(r - ivec3(0, 1, 0)),
                                        ringAt(r + ivec3(0, 1, 0)), ringAt(r - ivec3(0, 0, 1)), ringAt(r + ivec3(0, 0, 1)));
    brickTexels[brickTexelIndex(work.slot, local.x, local.y, local.z)] = vec4(n, v);
    if (v < 0.0) atomicOr(s_anyNegative, 1u);
    else atomicOr(s_anyNonNegative, 1u);
    barrier();
    if (tid == 0u) {
        uint activeWord = (s_anyNegative != 0u && s_anyNonNegative != 0u) ? BRICK_ACTIVE_BIT : 0u;
        brickActive[work.slot] = activeWord | (work.count << BRICK_CONTRIBUTOR_SHIFT);
    }
}
