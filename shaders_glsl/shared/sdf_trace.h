// Ray/SDF intersection of one procedural entry: clip the ray to the entry's padded box, gather
// the blend contributors once from the proximity BVH, sphere-trace the blended field. The same
// function serves the rt backend's intersection shader, the compute backend's BVH walk and the
// C++ reference, so "where does this ray hit the blended surface" has one answer.
//
// Needs everything sdf_field.h / proximity.h read (fetchInstance, fetchGridValue, fetchSdfObject,
// fetchProximityNode, fetchProximityIndex, fetchInstanceBounds) and the frame constants passed in.
#ifndef MELDRT_SHARED_SDF_TRACE_H
#define MELDRT_SHARED_SDF_TRACE_H

#include "bvh_traversal.h"
#include "proximity.h"
#include "sdf_field.h"
#include "shading.h"
#include "sphere_trace.h"

MELDRT_NAMESPACE_BEGIN

// The entry's volume in object space: the model cube padded by the blend radius (world units
// scaled into the object), so every surface the blend can create lies inside it.
SHARED_INLINE float sdfEntryPadding(IN(GpuInstance) inst, float blendRadius) {
    return blendRadius / max(inst.scale, 1e-12f);
}

// Clips a world ray to the entry's padded object-space box. The object-space direction is not
// renormalised, so the returned interval is in world t.
SHARED_INLINE bool clipToSdfEntry(IN(GpuInstance) inst, float blendRadius, IN(Ray) worldRay, float tMin, float tMax,
                                  OUT(float) tEnter, OUT(float) tExit) {
    float h = MODEL_HALF_EXTENT + sdfEntryPadding(inst, blendRadius);
    Ray objectRay = transformRay(inst.objectFromWorld, worldRay);
    vec3 invDir = bvhSafeInverse(objectRay.direction);
    vec3 t0 = (vec3(-h) - objectRay.origin) * invDir;
    vec3 t1 = (vec3(h) - objectRay.origin) * invDir;
    vec3 tNear = min(t0, t1);
    vec3 tFar = max(t0, t1);
    tEnter = max(max(tNear.x, tNear.y), max(tNear.z, tMin));
    tExit = min(min(tFar.x, tFar.y), min(tFar.z, tMax));
    return tEnter <= tExit;
}

// On a hit, list is the entry's contributors (MELDRT_ENTRY_CONTRIBUTORS), for the shading.
SHARED_INLINE bool intersectSdfEntryList(IN(FrameConstants) fc, uint entry, IN(Ray) worldRay, float tMin, float tMax,
                                         OUT(float) tHit, OUT(ContributorList) list) {
    tHit = tMax;
    list.count = 0u;
    list.overflow = 0u;
    GpuInstance inst = fetchInstance(entry);
    float tEnter;
    float tExit;
    if (!clipToSdfEntry(inst, fc.blendRadius, worldRay, tMin, tMax, tEnter, tExit)) return false;
    list = MELDRT_ENTRY_CONTRIBUTORS(entry);
    return sphereTrace(worldRay, tEnter, tExit, list, fc.blendOperator, fc.blendRadius, (fc.flags & FRAME_FLAG_FINE_GRID) != 0u, tHit);
}

SHARED_INLINE bool intersectSdfEntry(IN(FrameConstants) fc, uint entry, IN(Ray) worldRay, float tMin, float tMax,
                                     OUT(float) tHit) {
    ContributorList list;
    return intersectSdfEntryList(fc, entry, worldRay, tMin, tMax, tHit, list);
}

// The shaded surface at an SDF hit: blended normal and colour of the entry's contributors
// (list = gatherContributors(hit.instanceIndex)).
SHARED_INLINE SurfacePoint sdfSurfaceList(IN(FrameConstants) fc, IN(Ray) ray, IN(TriangleHit) hit,
                                          IN(ContributorList) list) {
    SurfacePoint sp;
    sp.position = ray.origin + hit.t * ray.direction;
    FieldSample s = evalBlendedField(sp.position, list, fc.blendOperator, fc.blendRadius, (fc.flags & FRAME_FLAG_FINE_GRID) != 0u);
    sp.geometricNormal = s.normal;
    sp.shadingNormal = s.normal;
    sp.albedo = s.color;
    return sp;
}

SHARED_INLINE SurfacePoint sdfSurface(IN(FrameConstants) fc, IN(Ray) ray, IN(TriangleHit) hit) {
    return sdfSurfaceList(fc, ray, hit, MELDRT_ENTRY_CONTRIBUTORS(hit.instanceIndex));
}

MELDRT_NAMESPACE_END

#endif
