#version 460
// Hybrid-B update pass: one workgroup per (instance, brick) work item, one thread per texel.
// The group evaluates the blended distance on the brick's texels and a one-texel ring around
// them into shared memory, writes them to the slot as 16-bit voxel distances, two a word
// (brick_layout.h), and records whether the brick's texels hold both signs (its active bit) and
// how many contributors it blends. The trace takes normals from these distances.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "resources.glsl"

layout(local_size_x = 10, local_size_y = 10, local_size_z = 10) in;

shared int s_ring[BRICK_RING_POINTS];
shared uint s_anyNegative;
shared uint s_anyNonNegative;

void main() {
    // Work items run on a 2D grid of rows of 65535 (the renderer pads the last row).
    GpuBrickWork work = brickWork[gl_WorkGroupID.y * 65535u + gl_WorkGroupID.x];
    uint tid = gl_LocalInvocationIndex;
    if (tid == 0u) {
        s_anyNegative = 0u;
        s_anyNonNegative = 0u;
    }
    float invVoxel = 1.0 / fetchBrickObject(fetchInstance(work.entry).objectIndex).voxelSize;
    for (uint i = tid; i < BRICK_RING_POINTS; i += BRICK_TEXELS)
        s_ring[i] = brickQuantize(brickUpdateDistance(frame, work, brickRingPoint(i)) * invVoxel);
    barrier();
    if (tid < BRICK_SLOT_WORDS)
        brickWords[work.slot * BRICK_SLOT_WORDS + tid] = brickPackPair(s_ring[2u * tid], s_ring[2u * tid + 1u]);
    // The active bit from the stored values, so it agrees with what the trace reads.
    int v = s_ring[brickRingIndex(ivec3(gl_LocalInvocationID) + ivec3(1))];
    if (v < 0) atomicOr(s_anyNegative, 1u);
    else atomicOr(s_anyNonNegative, 1u);
    barrier();
    if (tid == 0u) {
        uint activeWord = (s_anyNegative != 0u && s_anyNonNegative != 0u) ? BRICK_ACTIVE_BIT : 0u;
        brickActive[work.slot] = activeWord | (work.count << BRICK_CONTRIBUTOR_SHIFT);
    }
}
