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
uint fetchBrickWord(uint i); // word i of the slot storage (brick_trace.h)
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

// Blended distance (object units of the work item's instance) of the work item's contributors at
// texel `local` of its brick. Distances only: a normal per contributor would cost several times
// more.
SHARED_INLINE float brickUpdateDistance(IN(FrameConstants) fc, IN(GpuBrickWork) work, IN(uvec3) local) {
    GpuInstance inst = fetchInstance(work.entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    GpuBrick b = fetchBrick(work.brick);
    vec3 pWorld = vec3(inst.worldFromObject * vec4(brickTexelPoint(bo, b, local), 1.0f));
    ContributorList list;
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) list.ids[k] = k < work.count ? work.ids[k] : work.entry;
    list.count = work.count;
    list.overflow = 0u;
    return evalBlendedDistance(pWorld, list, fc.blendOperator, fc.blendRadius, false) / max(inst.scale, 1e-12f);
}

// Distance (voxel units) a slot stores at texel t.
SHARED_INLINE float brickTexelDistance(uint slot, IN(ivec3) t) {
    uint i = brickTexelIndex(0u, uint(t.x), uint(t.y), uint(t.z));
    return brickDequantize(brickWordTexel(fetchBrickWord(slot * BRICK_SLOT_WORDS + (i >> 2u)), i & 3u));
}

// Distance (voxel units) of texel corner k of voxel `cell`: (x + (k & 1), y + (k >> 1 & 1),
// z + (k >> 2)), voxel_cubic.h's order.
SHARED_INLINE float brickCornerDistance(uint slot, IN(uvec3) cell, uint k) {
    ivec3 t = ivec3(cell) + ivec3(int(k & 1u), int((k >> 1u) & 1u), int(k >> 2u));
    return brickTexelDistance(slot, t);
}

// The 8 corner distances of voxel `cell` of a slot, in voxel units, in voxel_cubic.h's order.
// Straight-line reads: this runs at every DDA step (a loop here cost run time, not compile time).
SHARED_INLINE void brickVoxelCorners(uint slot, IN(uvec3) cell, OUT(vec4) lo, OUT(vec4) hi) {
    lo = vec4(brickCornerDistance(slot, cell, 0u), brickCornerDistance(slot, cell, 1u), brickCornerDistance(slot, cell, 2u),
              brickCornerDistance(slot, cell, 3u));
    hi = vec4(brickCornerDistance(slot, cell, 4u), brickCornerDistance(slot, cell, 5u), brickCornerDistance(slot, cell, 6u),
              brickCornerDistance(slot, cell, 7u));
}

MELDRT_NAMESPACE_END

#endif
