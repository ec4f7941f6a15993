#version 460
// Hybrid-B update pass: one workgroup per (instance, brick) work item, one thread per texel.
// Each thread writes the blended distance and normal of its texel; the group then records
// whether the brick holds both signs (its active bit) and how many contributors it blends.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "resources.glsl"

layout(local_size_x = 10, local_size_y = 10, local_size_z = 10) in;

shared uint s_anyNegative;
shared uint s_anyNonNegative;

void main() {
    if (gl_LocalInvocationIndex == 0u) {
        s_anyNegative = 0u;
        s_anyNonNegative = 0u;
    }
    barrier();
    GpuBrickWork work = brickWork[gl_WorkGroupID.x];
    uvec3 local = gl_LocalInvocationID;
    vec4 texel = brickUpdateTexel(frame, work, local);
    brickTexels[brickTexelIndex(work.slot, local.x, local.y, local.z)] = texel;
    if (texel.w < 0.0) atomicOr(s_anyNegative, 1u);
    else atomicOr(s_anyNonNegative, 1u);
    barrier();
    if (gl_LocalInvocationIndex == 0u) {
        uint activeWord = (s_anyNegative != 0u && s_anyNonNegative != 0u) ? BRICK_ACTIVE_BIT : 0u;
        brickActive[work.slot] = activeWord | (work.count << BRICK_CONTRIBUTOR_SHIFT);
    }
}
