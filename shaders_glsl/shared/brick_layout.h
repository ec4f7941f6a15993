// Hybrid-B brick addressing and the per-texel update (see brick_trace.h for the storage scheme),
// shared by the update pass, the traversal and the C++ scheduler/reference.
#ifndef MELDRT_SHARED_BRICK_LAYOUT_H
#define MELDRT_SHARED_BRICK_LAYOUT_H

#include "gpu_types.h"
#include "proximity.h"
#include "sdf_field.h"
#include "voxel_cubic.h"

MELDRT_NAMESPACE_BEGIN

#ifdef __cplusplus
GpuBrickObject fetchBrickObject(uint objectIndex);
GpuBrick fetchBrick(uint brick);
uint fetchBrickWord(uint i);     // word i of the slot headers (brick_trace.h)
uint fetchBrickPoolWord(uint i); // word i of the brick pool (the slots' stored texel blocks)
#endif

// A DDA through 9^3 voxels visits at most 9 + 9 + 9 - 2 cells; the loop bound leaves a margin.
SHARED_CONST int BRICK_DDA_MAX_STEPS = 28;

// Active word of a slot (see brick_trace.h).
SHARED_CONST uint BRICK_ACTIVE_BIT = 1u;
SHARED_CONST uint BRICK_CONTRIBUTOR_SHIFT = 8u;

SHARED_INLINE uvec3 brickCoord(IN(GpuBrick) b) {
    return uvec3(b.coord & 1023u, (b.coord >> 10u) & 1023u, (b.coord >> 20u) & 1023u);
}

// Object-space position of texel `local` (0..9 per axis) of brick b.
SHARED_INLINE vec3 brickTexelPoint(IN(GpuBrickObject) bo, IN(GpuBrick) b, IN(uvec3) local) {
    vec3 g = vec3(brickCoord(b) * BRICK_VOXELS + local);
    return bo.origin + bo.voxelSize * g;
}

SHARED_INLINE uint brickTexelIndex(uint slot, uint x, uint y, uint z) {
    return slot * BRICK_TEXELS + (z * BRICK_TEXELS_PER_AXIS + y) * BRICK_TEXELS_PER_AXIS + x;
}

// 8-bit fixed point of a distance in voxel units (round half up, exact in float on every
// backend: no packSnorm4x8, whose rounding GLSL leaves to the implementation; 127 / 4 is exact).
SHARED_INLINE int brickQuantize(float voxels) {
    float q = clamp(voxels, -BRICK_DISTANCE_RANGE, BRICK_DISTANCE_RANGE) * (float(BRICK_DISTANCE_STEPS) / BRICK_DISTANCE_RANGE);
    return int(floor(q + 0.5f));
}

// Word of texels 4i .. 4i + 3 (lowest byte first), in brickTexelIndex order.
SHARED_INLINE uint brickPackTexels(int t0, int t1, int t2, int t3) {
    return (uint(t0) & 0xffu) | ((uint(t1) & 0xffu) << 8u) | ((uint(t2) & 0xffu) << 16u) | (uint(t3) << 24u);
}

SHARED_INLINE float brickDequantize(int q) {
    return float(q) * (BRICK_DISTANCE_RANGE / float(BRICK_DISTANCE_STEPS));
}

// The quantized value in byte k (0..3) of a slot word.
SHARED_INLINE int brickWordTexel(uint word, uint k) {
    return int(word << (24u - 8u * k)) >> 24;
}

// Whether a voxel whose corners' quantized values span [qmin, qmax] can hold a root: the trace's
// test (traceBrickSlot) on the same values, since a step (1/31.75 voxel) is far above
// VOXEL_CUBIC_ZERO_EPS.
SHARED_INLINE bool brickVoxelHoldsZero(int qmin, int qmax) {
    return qmin <= 0 && qmax >= 0;
}

// Surface box of a slot: the smallest box of voxels (inclusive voxel indices 0..8 per axis) that
// holds every voxel where brickVoxelHoldsZero, 4 bits per bound; BRICK_BOX_EMPTY if none does.
SHARED_INLINE uint brickPackBox(IN(uvec3) lo, IN(uvec3) hi) {
    return lo.x | (lo.y << 4u) | (lo.z << 8u) | (hi.x << 12u) | (hi.y << 16u) | (hi.z << 20u);
}

SHARED_INLINE void brickUnpackBox(uint word, OUT(uvec3) lo, OUT(uvec3) hi) {
    lo = uvec3(word & 15u, (word >> 4u) & 15u, (word >> 8u) & 15u);
    hi = uvec3((word >> 12u) & 15u, (word >> 16u) & 15u, (word >> 20u) & 15u);
}

// Selective Hybrid-B on rt: the object-space box of brick b that the BLAS gives the slot, from
// its surface box and active word (both written by the update pass). A ray that misses it finds
// no root in the slot (traceBrickSlot walks only the surface box), and without a root a
// selective brick reports nothing, so culling rays to it changes no image. Padded by 1/16 voxel
// against the rounding of the two ray transforms (the traversal's and the shader's). False when
// no voxel can hold a root or the texels have one sign only (the brick never reports); lo and
// hi are then the point b.lo (see compute/brick_boxes.comp).
SHARED_INLINE bool brickSurfaceAabb(IN(GpuBrickObject) bo, IN(GpuBrick) b, uint boxWord, uint activeWord,
                                    OUT(vec3) lo, OUT(vec3) hi) {
    lo = b.lo;
    hi = b.lo;
    if (boxWord == BRICK_BOX_EMPTY || (activeWord & BRICK_ACTIVE_BIT) == 0u) return false;
    uvec3 boxLo;
    uvec3 boxHi;
    brickUnpackBox(boxWord, boxLo, boxHi);
    float pad = bo.voxelSize * (1.0f / 16.0f);
    lo = b.lo + bo.voxelSize * vec3(boxLo) - vec3(pad);
    hi = b.lo + bo.voxelSize * vec3(boxHi + uvec3(1u)) + vec3(pad);
    return true;
}

// Texel `local` (0..9 per axis) of texel i of a slot (brickTexelIndex order).
SHARED_INLINE uvec3 brickTexelLocal(uint i) {
    return uvec3(i % BRICK_TEXELS_PER_AXIS, (i / BRICK_TEXELS_PER_AXIS) % BRICK_TEXELS_PER_AXIS,
                 i / (BRICK_TEXELS_PER_AXIS * BRICK_TEXELS_PER_AXIS));
}

// The blocks a slot that must append gets room for, for `blocks` stored ones: a sixteenth more
// and one, so that the next refreshes of a surface that moves a little rewrite them in place
// (gpu_types.h). On the animated bench grid, with room for exactly the stored blocks, refreshes
// appended 21-26 pool words each (about a third of them outgrew their blocks); with this room
// 7-12, and with an eighth more 5-9, for more pool words in every slot.
SHARED_INLINE uint brickBlockCapacity(uint blocks) {
    return blocks == 0u ? 0u : min(blocks + (blocks >> 4u) + 1u, BRICK_BLOCKS);
}

// Block (gpu_types.h) of texel t (0..9 per axis).
SHARED_INLINE uint brickBlockOf(IN(uvec3) t) {
    return (t.x >> 1u) + BRICK_BLOCKS_PER_AXIS * ((t.y >> 1u) + BRICK_BLOCKS_PER_AXIS * (t.z >> 1u));
}

// Byte k (0..7) of a block holds its texel (k & 1, k >> 1 & 1, k >> 2).
SHARED_INLINE uint brickBlockByte(IN(uvec3) t) {
    return (t.x & 1u) | ((t.y & 1u) << 1u) | ((t.z & 1u) << 2u);
}

// Stored blocks before mask word w, from the blocks of each mask word (the prefix word).
SHARED_INLINE uint brickPackPrefix(IN(uvec4) mask) {
    uint a = uint(bitCount(mask.x));
    uint b = a + uint(bitCount(mask.y));
    uint c = b + uint(bitCount(mask.z));
    return (a << 8u) | (b << 16u) | (c << 24u);
}

// What the trace reads of a slot's header, once per brick.
struct BrickSlotView {
    uvec4 mask;  // stored blocks (bit b & 31 of word b >> 5)
    uint prefix; // BRICK_PREFIX_WORD
    uint offset; // pool word of the first stored block
};

SHARED_INLINE BrickSlotView brickSlotView(uint slot) {
    uint base = slot * BRICK_SLOT_WORDS;
    BrickSlotView v;
    v.mask = uvec4(fetchBrickWord(base), fetchBrickWord(base + 1u), fetchBrickWord(base + 2u), fetchBrickWord(base + 3u));
    v.prefix = fetchBrickWord(base + BRICK_PREFIX_WORD);
    v.offset = fetchBrickWord(base + BRICK_POOL_OFFSET_WORD);
    return v;
}

SHARED_INLINE bool brickBlockStored(IN(BrickSlotView) v, uint bx, uint by, uint bz) {
    uint b = bx + BRICK_BLOCKS_PER_AXIS * (by + BRICK_BLOCKS_PER_AXIS * bz);
    return ((v.mask[b >> 5u] >> (b & 31u)) & 1u) != 0u;
}

// Whether every corner of voxel `cell` is stored. Each voxel that can hold a root is (the update
// pass stores the blocks of its corners), so a voxel that is not cannot hold one: the trace
// passes over it without reading a texel.
SHARED_INLINE bool brickVoxelStored(IN(BrickSlotView) v, IN(uvec3) cell) {
    uvec3 lo = cell >> 1u;
    uvec3 hi = (cell + uvec3(1u)) >> 1u;
    return brickBlockStored(v, lo.x, lo.y, lo.z) && brickBlockStored(v, hi.x, lo.y, lo.z) &&
           brickBlockStored(v, lo.x, hi.y, lo.z) && brickBlockStored(v, hi.x, hi.y, lo.z) &&
           brickBlockStored(v, lo.x, lo.y, hi.z) && brickBlockStored(v, hi.x, lo.y, hi.z) &&
           brickBlockStored(v, lo.x, hi.y, hi.z) && brickBlockStored(v, hi.x, hi.y, hi.z);
}

// Pool word of stored block b: blocks lie in mask order, BRICK_BLOCK_WORDS words each.
SHARED_INLINE uint brickBlockWord(IN(BrickSlotView) v, uint b) {
    uint w = b >> 5u;
    uint rank = ((v.prefix >> (8u * w)) & 0xffu) + uint(bitCount(v.mask[w] & ((1u << (b & 31u)) - 1u)));
    return v.offset + rank * BRICK_BLOCK_WORDS;
}

// Quantized value of texel t of a slot; its block must be stored (brickVoxelStored).
SHARED_INLINE int brickStoredTexel(IN(BrickSlotView) v, IN(uvec3) t) {
    uint k = brickBlockByte(t);
    return brickWordTexel(fetchBrickPoolWord(brickBlockWord(v, brickBlockOf(t)) + (k >> 2u)), k & 3u);
}

// Distance (voxel units) of texel corner k of voxel `cell`: (x + (k & 1), y + (k >> 1 & 1),
// z + (k >> 2)), voxel_cubic.h's order.
SHARED_INLINE float brickCornerDistance(IN(BrickSlotView) v, IN(uvec3) cell, uint k) {
    uvec3 t = cell + uvec3(k & 1u, (k >> 1u) & 1u, k >> 2u);
    return brickDequantize(brickStoredTexel(v, t));
}

// The two corners (x and x + 1) of voxel `cell` on its row (dy, dz) of corners: one block's
// place per row, since a voxel that spans two blocks along x spans neighbours in mask order
// (both stored: the next block's place follows).
SHARED_INLINE vec2 brickRowCorners(IN(BrickSlotView) v, IN(uvec3) cell, uint dy, uint dz) {
    uvec3 t = cell + uvec3(0u, dy, dz);
    uint word = brickBlockWord(v, brickBlockOf(t));
    uint k0 = brickBlockByte(t);
    uint k1 = k0 ^ 1u;
    uint word1 = word + ((cell.x & 1u) != 0u ? BRICK_BLOCK_WORDS : 0u);
    return vec2(brickDequantize(brickWordTexel(fetchBrickPoolWord(word + (k0 >> 2u)), k0 & 3u)),
                brickDequantize(brickWordTexel(fetchBrickPoolWord(word1 + (k1 >> 2u)), k1 & 3u)));
}

// The 8 corner distances of a stored voxel `cell` of a slot, in voxel units, in voxel_cubic.h's
// order. Straight-line reads: a loop here cost run time, not compile time.
SHARED_INLINE void brickVoxelCorners(IN(BrickSlotView) v, IN(uvec3) cell, OUT(vec4) lo, OUT(vec4) hi) {
    vec2 r00 = brickRowCorners(v, cell, 0u, 0u);
    vec2 r10 = brickRowCorners(v, cell, 1u, 0u);
    vec2 r01 = brickRowCorners(v, cell, 0u, 1u);
    vec2 r11 = brickRowCorners(v, cell, 1u, 1u);
    lo = vec4(r00.x, r00.y, r10.x, r10.y);
    hi = vec4(r01.x, r01.y, r11.x, r11.y);
}

MELDRT_NAMESPACE_END

#endif
