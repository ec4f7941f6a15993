#version 460
// Hybrid-B update pass: one workgroup per (instance, brick) work item, one thread per texel.
// Each thread evaluates the blended distance at its texel (brick_update.h: from the poses of the
// contributors relative to the entry) as an 8-bit voxel distance (brick_layout.h). The group finds the voxels whose corners straddle zero, allocates pool words
// for the texel blocks that hold their corners (gpu_types.h: in place when the slot owns enough
// from an earlier frame) and writes those blocks and the
// slot's header: the block mask, the box of those voxels (the trace walks no voxel outside it),
// and whether the brick's texels hold both signs (its active bit) and how many contributors it
// blends. A slot whose blocks do not fit in the pool is written as holding no root, and the
// pool's count of words in use then exceeds its size: the renderer grows the pool and redoes
// the frame.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#define MELDRT_BRICK_UPDATE_PASS
#include "resources.glsl"
#include "brick_update.h"

layout(local_size_x = 10, local_size_y = 10, local_size_z = 10) in;

shared int s_texel[BRICK_TEXELS];
shared uint s_anyNegative;
shared uint s_anyNonNegative;
shared uint s_boxLo[3];
shared uint s_boxHi[3];
shared uint s_blocks[4];
shared uint s_offset;
shared uint s_fits;

void main() {
    // Work items run on a 2D grid of rows of 65535 (the renderer pads the last row).
    GpuBrickWork work = brickWork[gl_WorkGroupID.y * 65535u + gl_WorkGroupID.x];
    if (work.count == 0u) return; // the padding of the grid's last row (the whole group returns)
    uint tid = gl_LocalInvocationIndex;
    if (tid == 0u) {
        s_anyNegative = 0u;
        s_anyNonNegative = 0u;
        for (uint k = 0u; k < 3u; ++k) {
            s_boxLo[k] = BRICK_VOXELS;
            s_boxHi[k] = 0u;
        }
        for (uint k = 0u; k < 4u; ++k) s_blocks[k] = 0u;
    }
    float invVoxel = 1.0 / fetchBrickObject(fetchInstance(work.entry).objectIndex).voxelSize;
    // gl_LocalInvocationIndex is x + 10 (y + 10 z): brickTexelIndex's order.
    int v = brickQuantize(brickUpdateDistance(frame, work, gl_LocalInvocationID) * invVoxel);
    s_texel[tid] = v;
    // The active bit from the stored values, so it agrees with what the trace reads.
    if (v < 0) atomicOr(s_anyNegative, 1u);
    else atomicOr(s_anyNonNegative, 1u);
    barrier();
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
            for (uint k = 0u; k < 8u; ++k) {
                uint b = brickBlockOf(cell + uvec3(k & 1u, (k >> 1u) & 1u, k >> 2u));
                atomicOr(s_blocks[b >> 5u], 1u << (b & 31u));
            }
        }
    }
    barrier();
    uvec4 mask = uvec4(s_blocks[0], s_blocks[1], s_blocks[2], s_blocks[3]);
    uint words = BRICK_BLOCK_WORDS * uint(bitCount(mask.x) + bitCount(mask.y) + bitCount(mask.z) + bitCount(mask.w));
    if (tid == 0u) {
        uint base = work.slot * BRICK_SLOT_WORDS;
        // The slot's blocks from an earlier frame take this refresh's if there are enough of them
        // (gpu_types.h; encodeBrickSlot does the same).
        uint blocks = words / BRICK_BLOCK_WORDS;
        uint capacity = brickWords[base + BRICK_BLOCK_CAPACITY_WORD];
        bool reuse = capacity > 0u && blocks <= capacity;
        if (!reuse) capacity = brickBlockCapacity(blocks);
        uint taken = BRICK_BLOCK_WORDS * capacity;
        uint offset = reuse ? brickWords[base + BRICK_POOL_OFFSET_WORD]
                            : (words == 0u ? BRICK_POOL_FIRST_WORD : atomicAdd(brickPool[0], taken));
        uint size = brickPool[1];
        bool fits = reuse || words == 0u || (offset <= size && taken <= size - offset);
        s_offset = offset;
        s_fits = fits ? 1u : 0u;
        uvec4 stored = fits ? mask : uvec4(0u);
        for (uint k = 0u; k < 4u; ++k) brickWords[base + k] = stored[k];
        brickWords[base + BRICK_PREFIX_WORD] = brickPackPrefix(stored);
        brickWords[base + BRICK_POOL_OFFSET_WORD] = offset;
        bool empty = !fits || s_boxLo[0] > s_boxHi[0];
        brickWords[base + BRICK_BOX_WORD] =
            empty ? BRICK_BOX_EMPTY : brickPackBox(uvec3(s_boxLo[0], s_boxLo[1], s_boxLo[2]), uvec3(s_boxHi[0], s_boxHi[1], s_boxHi[2]));
        brickWords[base + BRICK_BLOCK_CAPACITY_WORD] = fits ? capacity : 0u;
        uint activeWord = (s_anyNegative != 0u && s_anyNonNegative != 0u) ? BRICK_ACTIVE_BIT : 0u;
        brickActive[work.slot] = activeWord | (work.count << BRICK_CONTRIBUTOR_SHIFT);
    }
    barrier();
    // Threads of the first 125 texels write a stored block each.
    if (tid < BRICK_BLOCKS && s_fits != 0u && ((mask[tid >> 5u] >> (tid & 31u)) & 1u) != 0u) {
        // Where the trace will look for it: brickBlockWord of the header written above.
        BrickSlotView view;
        view.mask = mask;
        view.prefix = brickPackPrefix(mask);
        view.offset = s_offset;
        uint at = brickBlockWord(view, tid);
        uvec3 b = uvec3(tid % BRICK_BLOCKS_PER_AXIS, (tid / BRICK_BLOCKS_PER_AXIS) % BRICK_BLOCKS_PER_AXIS,
                        tid / (BRICK_BLOCKS_PER_AXIS * BRICK_BLOCKS_PER_AXIS));
        int t[8];
        for (uint k = 0u; k < 8u; ++k) {
            uvec3 c = 2u * b + uvec3(k & 1u, (k >> 1u) & 1u, k >> 2u);
            t[k] = s_texel[brickTexelIndex(0u, c.x, c.y, c.z)];
        }
        brickPool[at] = brickPackTexels(t[0], t[1], t[2], t[3]);
        brickPool[at + 1u] = brickPackTexels(t[4], t[5], t[6], t[7]);
    }
}
