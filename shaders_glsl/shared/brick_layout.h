// Hybrid-B brick addressing and the per-texel update (see brick_trace.h for the storage scheme),
// shared by the update pass, the traversal and the C++ scheduler/reference.
#ifndef MELDRT_SHARED_BRICK_LAYOUT_H
#define MELDRT_SHARED_BRICK_LAYOUT_H

#include "gpu_types.h"
#include "proximity.h"
#include "sdf_field.h"

MELDRT_NAMESPACE_BEGIN

#ifdef __cplusplus
GpuBrickObject fetchBrickObject(uint objectIndex);
GpuBrick fetchBrick(uint brick);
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
// around them (12^3 lattice points), so every texel's normal is a central difference, the same
// on both sides of a brick face. Ring point r (0..11 per axis) is lattice offset r - 1 from the
// brick's first texel.
SHARED_CONST uint BRICK_RING_PER_AXIS = 12u;
SHARED_CONST uint BRICK_RING_POINTS = 1728u;

SHARED_INLINE uint brickRingIndex(IN(ivec3) r) {
    return (uint(r.z) * BRICK_RING_PER_AXIS + uint(r.y)) * BRICK_RING_PER_AXIS + uint(r.x);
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

MELDRT_NAMESPACE_END

#endif
