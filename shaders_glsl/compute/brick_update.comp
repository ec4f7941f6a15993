#version 460
// Hybrid-B update pass: one workgroup per (instance, brick) work item, one thread per texel.
// Each thread evaluates the blended distance at its texel, and the group writes them to the slot
// as 8-bit voxel distances, four a word (brick_layout.h), and the box of the voxels whose corners
// straddle zero (the trace walks no voxel outside it), and records whether the brick's texels
// hold both signs (its active bit) and how many contributors it blends.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "resources.glsl"

layout(local_size_x = 10, local_size_y = 10, local_size_z = 10) in;

shared int s_texel[BRICK_TEXELS];
shared uint s_anyNegative;
shared uint s_anyNonNegative;
shared uint s_boxLo[3];
shared uint s_boxHi[3];

void main() {
    // Work items run on a 2D grid of rows of 65535 (the renderer pads the last row).
    GpuBrickWork work = brickWork[gl_WorkGroupID.y * 65535u + gl_WorkGroupID.x];
    uint tid = gl_LocalInvocationIndex;
    if (tid == 0u) {
        s_anyNegative = 0u;
        s_anyNonNegative = 0u;
        for (uint k = 0u; k < 3u; ++k) {
            s_boxLo[k] = BRICK_VOXELS;
            s_boxHi[k] = 0u;
        }
    }
    float invVoxel = 1.0 / fetchBrickObject(fetchInstance(work.entry).objectIndex).voxelSize;
    // gl_LocalInvocationIndex is x + 10 (y + 10 z): brickTexelIndex's order.
    int v = brickQuantize(brickUpdateDistance(frame, work, gl_LocalInvocationID) * invVoxel);
    s_texel[tid] = v;
    // The active bit from the stored values, so it agrees with what the trace reads.
    if (v < 0) atomicOr(s_anyNegative, 1u);
    else atomicOr(s_anyNonNegative, 1u);
    barrier();
    if (tid < BRICK_TEXEL_WORDS)
        brickWords[work.slot * BRICK_SLOT_WORDS + tid] =
            brickPackTexels(s_texel[4u * tid], s_texel[4u * tid + 1u], s_texel[4u * tid + 2u], s_texel[4u * tid + 3u]);
    // Threads of the first 9^3 texels judge the voxel whose lowest corner they are.
    uvec3 cell = gl_LocalInvocationID;
    if (all(lessThan(cell, uvec3(BRICK_VOXELS)))) {
        int qmin = v;
        int qmax = v;
        for (uint k = 1u; k < 8u; ++k) {
            uint c = brickTexelIndex(0u, cell.x + (k & 1u), cell.y + ((k >> 1u) & 1u), cell.z + (k >> 2u));
            qmin = min(qmin, s_texel[c]);
            qmax = max(qmax, s_texel[c]);
        }
        if (brickVoxelHoldsZero(qmin, qmax)) {
            for (uint k = 0u; k < 3u; ++k) {
                atomicMin(s_boxLo[k], cell[k]);
                atomicMax(s_boxHi[k], cell[k]);
            }
        }
    }
    barrier();
    if (tid == 0u) {
        bool empty = s_boxLo[0] > s_boxHi[0];
        brickWords[work.slot * BRICK_SLOT_WORDS + BRICK_BOX_WORD] =
            empty ? BRICK_BOX_EMPTY : brickPackBox(uvec3(s_boxLo[0], s_boxLo[1], s_boxLo[2]), uvec3(s_boxHi[0], s_boxHi[1], s_boxHi[2]));
        uint activeWord = (s_anyNegative != 0u && s_anyNonNegative != 0u) ? BRICK_ACTIVE_BIT : 0u;
        brickActive[work.slot] = activeWord | (work.count << BRICK_CONTRIBUTOR_SHIFT);
    }
}
