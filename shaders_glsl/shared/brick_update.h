// Hybrid-B update, per texel: the blended distance at a texel of a work item's brick, shared by
// the update pass (compute/brick_update.comp) and the C++ update (runBrickWorkCpu).
//
// Why poses. A texel lies at a fixed point of the entry's object space, so its value depends on
// where each contributor's field lies relative to the entry, not on where the pair is in the
// world. The CPU gives each (entry, contributor) pair a pose per frame (brickPose in
// engine/frame/brick_schedule.cpp), snapped to a grid, and the update reads only that: a pair
// that moves rigidly keeps its pose bit for bit, so the scheduler can keep its bricks' values
// (they equal what a refresh would compute), and only bricks with a pair that moved relative to
// the other are refreshed.
//
// The arithmetic is evalBlendedDistance's (sdf_field.h) in the entry's object units: the
// contributors in work-item order (the entry first), those without a field skipped, the same
// exact skips (blendSkips on the model-cube bound), radius divided by the entry's scale. Both
// blends are homogeneous (scaling every distance and the radius scales the result), so this is
// the world-space blend divided by the scale, up to rounding and the snap.
#ifndef MELDRT_SHARED_BRICK_UPDATE_H
#define MELDRT_SHARED_BRICK_UPDATE_H

#include "brick_layout.h"

MELDRT_NAMESPACE_BEGIN

#ifdef __cplusplus
uint fetchBrickPoseId(uint entry, uint k);          // ids[k] of the entry's GpuBrickPoses
GpuBrickPose fetchBrickPose(uint entry, uint k);    // poses[k] of the entry's GpuBrickPoses
#endif

// The contributor's object point for the entry's object point p.
SHARED_INLINE vec3 brickPosePoint(IN(GpuBrickPose) pose, IN(vec3) p) {
    return (pose.c0 * p.x + pose.c1 * p.y) + (pose.c2 * p.z + pose.c3);
}

// Contributor k's (< work.count) distance in the entry's units at the entry's object point p,
// into d: its object point through its pose (j: its position in the entry's list, searched from
// the last one; work ids follow list order, the entry first at 0). False when it has no field,
// or when it is an exact no-op for a blend whose running value, nearest distance and count are
// those given (blendSkips on the model-cube bound), as evalBlendedDistance skips it.
SHARED_INLINE bool brickContributorDistance(IN(GpuBrickWork) work, uint k, IN(vec3) p, INOUT(uint) j, float running,
                                            float nearest, uint count, uint op, float radius, OUT(float) d) {
    vec3 q = p;
    float scale = 1.0f;
    if (k > 0u) {
        uint id = work.ids[k];
        while (j + 1u < MAX_BLEND_CONTRIBUTORS && fetchBrickPoseId(work.entry, j) != id) ++j;
        GpuBrickPose pose = fetchBrickPose(work.entry, j);
        q = brickPosePoint(pose, p);
        scale = pose.distanceScale;
    }
    d = SDF_FAR_DISTANCE;
    GpuSdfObject obj = fetchSdfObject(fetchInstance(work.ids[k]).objectIndex);
    if (obj.kind == SDF_KIND_NONE) return false;
    if (blendSkips(sdfBoxDistance(q, vec3(MODEL_HALF_EXTENT)) * scale, running, nearest, count, op, radius)) return false;
    d = objectFieldDistance(obj, q, false) * scale;
    return true;
}

// Blended distance (object units of the work item's entry) of the work item's contributors at
// texel `local` of its brick. Distances only: a normal per contributor would cost several times
// more. Quadratic (and the hard minimum): folded as they come, in scalars, as
// evalFoldedDistance; LSE: the terms kept for the finish, as evalBlendedDistance.
SHARED_INLINE float brickUpdateDistance(IN(FrameConstants) fc, IN(GpuBrickWork) work, IN(uvec3) local) {
    GpuInstance inst = fetchInstance(work.entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    GpuBrick b = fetchBrick(work.brick);
    vec3 p = brickTexelPoint(bo, b, local);
    uint op = fc.blendOperator;
    float radius = fc.blendRadius / max(inst.scale, 1e-12f);
    float nearest = SDF_FAR_DISTANCE;
    uint j = 1u;
    float d;
    if (op != BLEND_LSE) {
        float dist = SDF_FAR_DISTANCE;
        uint count = 0u;
        for (uint k = 0u; k < work.count; ++k) {
            if (!brickContributorDistance(work, k, p, j, dist, nearest, count, op, radius, d)) continue;
            nearest = count == 0u ? d : min(nearest, d);
            dist = count == 0u ? d : smoothMinQuadratic(dist, d, radius);
            count += 1u;
        }
        return dist;
    }
    DistanceBlend acc = distanceBlendInit();
    for (uint k = 0u; k < work.count; ++k) {
        if (!brickContributorDistance(work, k, p, j, acc.distance, nearest, acc.count, op, radius, d)) continue;
        nearest = acc.count == 0u ? d : min(nearest, d);
        distanceBlendAdd(acc, d, op, radius);
    }
    return distanceBlendFinish(acc, op, radius);
}

MELDRT_NAMESPACE_END

#endif
