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

// The update pass evaluates the blended distance on the brick's texels plus a one-texel ring
// around them (BRICK_RING_POINTS lattice points, see gpu_types.h), so every texel's normal is a
// central difference, the same on both sides of a brick face. Ring point r (0..11 per axis) is
// lattice offset r - 1 from the brick's first texel; texel t is ring point t + 1.
SHARED_INLINE uint brickRingIndex(IN(ivec3) r) {
    return (uint(r.z) * BRICK_RING_PER_AXIS + uint(r.y)) * BRICK_RING_PER_AXIS + uint(r.x);
}

// 16-bit fixed point of a distance in voxel units (round half up, exact in float on every
// backend: no packSnorm2x16, whose rounding GLSL leaves to the implementation).
SHARED_INLINE int brickQuantize(float voxels) {
    float q = clamp(voxels, -BRICK_DISTANCE_RANGE, BRICK_DISTANCE_RANGE) * (32767.0f / BRICK_DISTANCE_RANGE);
    return int(floor(q + 0.5f));
}

// Word of ring points 2i (low half) and 2i + 1 (high half).
SHARED_INLINE uint brickPackPair(int lo, int hi) {
    return (uint(lo) & 0xffffu) | (uint(hi) << 16u);
}

SHARED_INLINE float brickDequantize(int q) {
    return float(q) * (BRICK_DISTANCE_RANGE / 32767.0f);
}

// The quantized value of one half of a slot word (upper 0: the low half).
SHARED_INLINE int brickWordHalf(uint word, uint upper) {
    return upper == 0u ? (int(word << 16u) >> 16) : (int(word) >> 16);
}

SHARED_INLINE ivec3 brickRingPoint(uint i) {
    return ivec3(int(i % BRICK_RING_PER_AXIS), int((i / BRICK_RING_PER_AXIS) % BRICK_RING_PER_AXIS),
                 int(i / (BRICK_RING_PER_AXIS * BRICK_RING_PER_AXIS)));
}

// Blended distance (object units of the work item's instance) of the work item's contributors at
// ring point r. Distances only: a normal per contributor would cost several times more.
SHARED_INLINE float brickUpdateDistance(IN(FrameConstants) fc, IN(GpuBrickWork) work, IN(ivec3) r) {
    GpuInstance inst = fetchInstance(work.entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    GpuBrick b = fetchBrick(work.brick);
    vec3 g = vec3(ivec3(brickCoord(b) * BRICK_VOXELS) + r - ivec3(1));
    vec3 pWorld = vec3(inst.worldFromObject * vec4(bo.origin + bo.voxelSize * g, 1.0f));
    ContributorList list;
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) list.ids[k] = k < work.count ? work.ids[k] : work.entry;
    list.count = work.count;
    list.overflow = 0u;
    return evalBlendedDistance(pWorld, list, fc.blendOperator, fc.blendRadius, false) / max(inst.scale, 1e-12f);
}

// Object-space unit normal from the six neighbours' distances (central differences).
SHARED_INLINE vec3 brickNormalFromDifferences(float xm, float xp, float ym, float yp, float zm, float zp) {
    return sdfSafeNormalize(vec3(xp - xm, yp - ym, zp - zm), vec3(0.0f, 1.0f, 0.0f));
}

// Distance (voxel units) a slot stores at ring point r (brick_layout.h).
SHARED_INLINE float brickRingDistance(uint slot, IN(ivec3) r) {
    uint i = brickRingIndex(r);
    return brickDequantize(brickWordHalf(fetchBrickWord(slot * BRICK_SLOT_WORDS + (i >> 1u)), i & 1u));
}

// Distance (voxel units) of texel corner k of voxel `cell`: (x + (k & 1), y + (k >> 1 & 1),
// z + (k >> 2)), voxel_cubic.h's order.
SHARED_INLINE float brickCornerDistance(uint slot, IN(uvec3) cell, uint k) {
    ivec3 t = ivec3(cell) + ivec3(int(k & 1u), int((k >> 1u) & 1u), int(k >> 2u));
    return brickRingDistance(slot, t + ivec3(1));
}

// The 8 corner distances of voxel `cell` of a slot, in voxel units, in voxel_cubic.h's order.
// Straight-line reads: this runs at every DDA step (a loop here cost run time, not compile time).
SHARED_INLINE void brickVoxelCorners(uint slot, IN(uvec3) cell, OUT(vec4) lo, OUT(vec4) hi) {
    lo = vec4(brickCornerDistance(slot, cell, 0u), brickCornerDistance(slot, cell, 1u), brickCornerDistance(slot, cell, 2u),
              brickCornerDistance(slot, cell, 3u));
    hi = vec4(brickCornerDistance(slot, cell, 4u), brickCornerDistance(slot, cell, 5u), brickCornerDistance(slot, cell, 6u),
              brickCornerDistance(slot, cell, 7u));
}

// Object-space unit normal at texel corner k of voxel `cell`: the central difference of the
// ring distances around it (what the update pass used to store per texel).
SHARED_INLINE vec3 brickCornerNormal(uint slot, IN(uvec3) cell, uint k) {
    ivec3 r = ivec3(cell) + ivec3(int(k & 1u), int((k >> 1u) & 1u), int(k >> 2u)) + ivec3(1);
    return brickNormalFromDifferences(brickRingDistance(slot, r - ivec3(1, 0, 0)), brickRingDistance(slot, r + ivec3(1, 0, 0)),
                                      brickRingDistance(slot, r - ivec3(0, 1, 0)), brickRingDistance(slot, r + ivec3(0, 1, 0)),
                                      brickRingDistance(slot, r - ivec3(0, 0, 1)), brickRingDistance(slot, r + ivec3(0, 0, 1)));
}

// World-space normal of a slot's field at object point pObject: the trilinear interpolation of
// the corner normals (central differences) of the voxel containing it.
SHARED_INLINE vec3 brickNormal(IN(GpuInstance) inst, IN(GpuBrickObject) bo, IN(GpuBrick) b, uint slot, IN(vec3) pObject) {
    vec3 q = (pObject - b.lo) / bo.voxelSize;
    uvec3 cell = uvec3(clamp(ivec3(floor(q)), ivec3(0), ivec3(int(BRICK_VOXELS) - 1)));
    vec3 f = clamp(q - vec3(cell), vec3(0.0f), vec3(1.0f));
    vec4 w = voxelBilinearWeights(f.x, f.y);
    vec3 c[8];
    SHARED_DONT_UNROLL for (uint k = 0u; k < 8u; ++k) c[k] = brickCornerNormal(slot, cell, k);
    vec3 n0 = w.x * c[0] + w.y * c[1] + w.z * c[2] + w.w * c[3];
    vec3 n1 = w.x * c[4] + w.y * c[5] + w.z * c[6] + w.w * c[7];
    vec3 n = mix(n0, n1, f.z);
    return sdfSafeNormalize(mat3(inst.worldFromObject) * n, vec3(0.0f, 1.0f, 0.0f));
}

MELDRT_NAMESPACE_END

#endif
