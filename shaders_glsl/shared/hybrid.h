// Hybrid-A for one SDF entry (thesis 3.3): clip the ray to the entry's padded box, find the
// nearest hybrid triangle on that segment, sphere-trace the blended coarse field, and let the
// composition policy (composition.h) decide. Shared by the rt intersection shader, the compute
// BVH walk and the C++ reference.
//
// The includer defines, besides the fetch functions of sdf_trace.h:
//   bool backendHybridTriangle(Ray ray, float tMin, float tMax, out TriangleHit hit);
// the nearest triangle of mask MASK_HYBRID_TRIANGLES on (tMin, tMax): a ray query on rt, the
// triangle-only BVH walk on compute.
#ifndef MELDRT_SHARED_HYBRID_H
#define MELDRT_SHARED_HYBRID_H

#include "blend_regions.h"
#include "composition.h"
#include "sdf_trace.h"

MELDRT_NAMESPACE_BEGIN

// What the shading needs of a hybrid entry's result. alpha == 0: exactly the triangle hit
// (shaded as such); alpha == 1: exactly the SDF surface at tSdf; between: both, mixed.
// alpha == HYBRID_DEFERRED: an SDF hit of the selective scheme (a region's or a brick's, on a
// primary ray) whose composition waits until it is the ray's closest hit (resolveDeferredRoot);
// bary.x then holds the blend influence there.
struct HybridHit {
    float t;       // composite distance
    float alpha;   // composition weight of the SDF (the `source` channel)
    float tSdf;    // SDF hit distance (when alpha > 0)
    uint triEntry; // entry of the triangle candidate, BVH_INVALID_INDEX if none
    uint triIndex;
    vec2 bary;
    uint brick;    // Hybrid-B: the brick whose field gave tSdf (32 bytes in all: the hit-attribute limit)
};

SHARED_CONST float HYBRID_DEFERRED = -1.0f;

// Closest-hit traces of a primary ray (render_pixel.h): each deferred SDF hit that composes to
// nothing starts the next past it, and the last sees the instances as their triangles alone.
SHARED_CONST uint HYBRID_PRIMARY_TRIES = 4u;

SHARED_INLINE bool hybridDeferred(IN(HybridHit) h) {
    return h.alpha < 0.0f;
}

// How much blending moved the surface at a point of field sample s: the plain union of the
// contributors (their smallest distance) minus the blend, >= 0 for both operators. It is the same
// for every entry of the blend, so an entry whose field reaches a neighbour's surface sees that
// surface as unmoved (0) wherever the blend equals the union, exactly as the neighbour's own
// entry does; measured against the entry's own field instead it would count the neighbour's
// whole surface as "moved" and show its coarse silhouette as an outline. With the entry as its
// only contributor it is exactly 0.
SHARED_INLINE float blendInfluence(IN(FieldSample) s) {
    return s.nearest - s.distance;
}

SHARED_INLINE Candidate triangleCandidate(IN(Ray) ray, bool valid, IN(TriangleHit) tri) {
    Candidate c;
    c.valid = valid;
    c.t = tri.t;
    c.normal = vec3(0.0f);
    c.color = vec3(0.0f);
    if (valid) {
        SurfacePoint sp = triangleSurface(ray, tri);
        c.normal = sp.shadingNormal;
        c.color = sp.albedo;
    }
    return c;
}

// Whether shadow rays see the hybrid triangles directly: MASK_HYBRID_TRIANGLES is in the shadow
// mask (the selective scheme of both hybrids, frame_setup.cpp). Then a hybrid entry's shadow ray
// needs no triangle lookup: a triangle that counts (shadowTriangleCounts) occludes by itself, hit
// directly on the same segment, so only the SDF hit is the entry's to report; the ray's
// occlusion is the same.
SHARED_INLINE bool shadowSeesHybridTriangles(IN(FrameConstants) fc) {
    return (fc.shadowMask & MASK_HYBRID_TRIANGLES) != 0u;
}

// A hybrid result with nothing found yet.
SHARED_INLINE HybridHit emptyHybridHit(float tMax) {
    HybridHit h;
    h.t = tMax;
    h.alpha = 0.0f;
    h.tSdf = tMax;
    h.triEntry = BVH_INVALID_INDEX;
    h.triIndex = BVH_INVALID_INDEX;
    h.bary = vec2(0.0f);
    h.brick = BVH_INVALID_INDEX;
    return h;
}

// The hybrid result of an accepted composite of SDF hit tS and triangle candidate tri.
SHARED_INLINE void setHybridHit(IN(Composite) c, float tS, bool triValid, IN(TriangleHit) tri, INOUT(HybridHit) h) {
    h.t = c.t;
    h.alpha = c.source;
    h.tSdf = tS;
    if (triValid) {
        h.triEntry = tri.instanceIndex;
        h.triIndex = tri.triangleIndex;
        h.bary = tri.barycentrics;
    }
}

// How far along a primary ray a hybrid must look for the triangle candidate, given its
// SDF hit tS with blend influence `influence` on an entry segment ending at t1. With the gate fully open
// (compositionGate = 1) a triangle more than compositionUpper past tS gives alpha = 1, the SDF
// copied exactly, just as no triangle does; so the lookup may stop a little past tS + upper (the
// margin keeps float rounding of the distance from reaching the ramp). Otherwise: all of t1.
SHARED_INLINE float hybridTriangleReach(IN(FrameConstants) fc, float tS, float influence, float t1) {
    if (compositionGate(influence, fc.compositionLower) < 1.0f) return t1;
    return min(t1, tS + fc.compositionUpper * 1.001f + 1e-5f * abs(tS));
}

// Reports SDF hit tS (blend influence `influence`) of a selective-scheme primary ray as it is,
// for resolveDeferredRoot to compose if it is the ray's closest hit: one triangle lookup per ray
// instead of one per region or brick with an SDF hit. The hybrid triangles are seen directly
// in this scheme, and a composite lies between its SDF hit and its triangle, so the closest
// hit of the two orders is the same (a triangle before the SDF hit is hit directly); only a
// second SDF hit within the composition's reach behind the first, from another region or
// brick, could have composed nearer, and the ray now takes the nearer one. With the gate shut
// the hit would compose to its triangle (seen directly) or to nothing: it is not reported.
SHARED_INLINE bool deferRoot(IN(FrameConstants) fc, float tS, float influence, float tMin, float tMax, OUT(float) tHit,
                             INOUT(HybridHit) h) {
    tHit = tMax;
    if (!(compositionGate(influence, fc.compositionLower) > 0.0f) || !(tS < tMax) || !(tS >= tMin)) return false;
    tHit = tS;
    h.t = tS;
    h.alpha = HYBRID_DEFERRED;
    h.tSdf = tS;
    h.bary = vec2(influence, 0.0f);
    return true;
}

// Composes a deferred SDF hit h (hybridDeferred) of entry `entry` that is the closest hit of
// primary ray worldRay (from t = 0) as the region or brick would have: the nearest hybrid
// triangle on the entry's segment (clipToSdfEntry), up to hybridTriangleReach, composed with
// the SDF hit (composeHit). False when that is nothing (a gate under one half and no triangle):
// the ray then goes on past the hit.
SHARED_INLINE bool resolveDeferredRoot(IN(FrameConstants) fc, uint entry, IN(Ray) worldRay, INOUT(HybridHit) h,
                                       OUT(float) tHit) {
    tHit = h.tSdf;
    GpuInstance inst = fetchInstance(entry);
    float t0;
    float t1;
    if (!clipToSdfEntry(inst, fc.blendRadius, worldRay, 0.0f, RAY_TMAX, t0, t1)) return false;
    float tS = h.tSdf;
    float influence = h.bary.x;
    TriangleHit tri;
    tri.t = RAY_TMAX;
    bool triValid = backendHybridTriangle(worldRay, t0, hybridTriangleReach(fc, tS, influence, t1), tri);
    Candidate sdf;
    sdf.valid = true;
    sdf.t = tS;
    sdf.normal = vec3(0.0f);
    sdf.color = vec3(0.0f);
    Composite c = composeHit(triangleCandidate(worldRay, triValid, tri), sdf, influence, fc.compositionLower,
                             fc.compositionUpper);
    if (!c.valid) return false;
    uint brick = h.brick;
    h = emptyHybridHit(c.t);
    h.brick = brick;
    setHybridHit(c, tS, triValid, tri, h);
    tHit = c.t;
    return true;
}

// On a hit, list is the entry's contributors (gatherContributors(entry)), for the shading.
// shadow: the ray is a shadow ray (any hit), which sees the composed surface as composition.h's
// shadowSdfCounts / shadowTriangleCounts decide, point by point; h then only holds t.
// region: NO_BLEND_REGION (the thesis's scheme: the whole padded box), or one of the entry's
// blend regions (the selective scheme): the field is traced only in the region's kept cells
// (GpuBlendRegion's cell grid), where the finder could not prove that the blend equals the
// union near its surface. The triangle candidate still comes from the whole padded box, so a
// region composes exactly as the thesis's scheme does wherever its SDF hit lies in a kept cell.
// Everywhere else the thesis's composite is the triangle candidate: its first SDF crossing there
// has influence 0 (blend = union), which closes the gate. So a region reports only composites
// with an SDF hit; the instance's triangles, seen directly (MASK_HYBRID_TRIANGLES is in both ray
// masks of the selective scheme), are the rest. For the same reason a primary ray that enters a
// run of kept cells inside the blended solid stops there: it crossed the surface before, where
// the composite is that triangle (or a nearer entry's surface, when it started inside).
SHARED_INLINE bool intersectHybridEntryList(IN(FrameConstants) fc, uint entry, uint region, IN(Ray) worldRay,
                                            float tMin, float tMax, bool shadow, OUT(float) tHit, OUT(HybridHit) h,
                                            OUT(ContributorList) list) {
    tHit = tMax;
    h = emptyHybridHit(tMax);
    list.count = 0u;
    list.overflow = 0u;
    GpuInstance inst = fetchInstance(entry);
    float t0;
    float t1;
    // The candidates come from the whole clipped segment, not from (tMin, tMax): tMax is the
    // closest hit found so far, which depends on each backend's traversal order, and cutting
    // the segment there could drop a candidate and change the composition.
    if (!clipToSdfEntry(inst, fc.blendRadius, worldRay, tMin, RAY_TMAX, t0, t1)) return false;
    float s0 = t0;
    float s1 = t1;
    bool inRegion = region != NO_BLEND_REGION;
    GpuBlendRegion r;
    r.cellDims = 0u;
    if (inRegion) {
        r = fetchBlendRegion(region);
        if (!clipToBlendRegion(r, worldRay, t0, t1, s0, s1)) return false;
    }
    // A region carries its own list, gathered once per frame (and pruned: see GpuBlendRegion).
    list = inRegion ? blendRegionContributors(r) : MELDRT_ENTRY_CONTRIBUTORS(entry);
    // With itself as its only contributor the blend is the entry's own field, the influence is
    // exactly 0 and every composite is the triangle candidate: no field work can change that.
    bool blends = list.count > 1u;
    float tS = s1;
    bool sdfValid = false;
    // A region marches no further than the closest hit so far (tMax). A composite whose SDF hit
    // lies past it lies past it too, or behind this entry's triangle candidate (the composite t
    // is between the two), which the ray sees directly in this scheme: it cannot win either way,
    // so the result is the same in any traversal order. The thesis's scheme keeps the whole
    // segment (its triangles are not seen directly).
    float cut = inRegion ? min(tMax, s1) : s1;
    if (blends && s0 <= cut) {
        BlendRegionCellWalk walk = blendRegionCellWalk(r, inRegion, worldRay, s0, cut);
        float a;
        float b;
        SHARED_DONT_UNROLL for (uint run = 0u; run < 1024u && blendRegionCellRun(walk, a, b); ++run) {
            // A run can start inside the blended solid, whose surface there (outside the run) is
            // the union's: that entry point is no surface. Shadow rays leave the solid first; a
            // primary ray stops (below). Only a region's runs start past t0.
            bool later = a > t0;
            // Runs touch cells the finder kept on either side of their ends: a sliver of margin
            // keeps rounding at a cell face from shaving a surface point off both runs.
            float margin = sphereTraceTolerance(b);
            float a0 = later ? max(s0, a - margin) : a;
            float b0 = min(cut, b + margin);
            SphereTraceResult m = sphereTraceMarchCells(worldRay, a0, b0, list, fc.blendOperator, fc.blendRadius, false,
                                                        shadow, walk);
            if (m.status != SPHERE_TRACE_HIT) continue;
            if (!shadow && later && m.inside) break;
            sdfValid = true;
            tS = m.t;
            break;
        }
    }
    if (inRegion && !sdfValid) return false;
    // A region's primary ray defers its composition to the closest hit (resolveDeferredRoot).
    bool defer = inRegion && !shadow;
    // The whole segment: bounding it with hybridTriangleReach, as Hybrid-B does, needs the
    // influence before the lookup, and that order measured slower here with shadows on lavapipe.
    TriangleHit tri;
    tri.t = RAY_TMAX;
    bool triValid = !defer && !(shadow && shadowSeesHybridTriangles(fc)) && backendHybridTriangle(worldRay, t0, t1, tri);
    Candidate sdf;
    sdf.valid = sdfValid;
    sdf.t = tS;
    sdf.normal = vec3(0.0f);
    sdf.color = vec3(0.0f);
    float influence = 0.0f;
    float triInfluence = 0.0f;
    // The blend at the SDF hit (k = 0) and, for shadow rays, at the triangle (k = 1): one call
    // site of the field, since shaders inline every call.
    SHARED_DONT_UNROLL for (uint k = 0u; k < (shadow ? 2u : 1u); ++k) {
        if (!(k == 0u ? sdfValid : (triValid && blends))) continue;
        vec3 p = worldRay.origin + (k == 0u ? tS : tri.t) * worldRay.direction;
        FieldSample s = evalBlendedField(p, list, fc.blendOperator, fc.blendRadius, false);
        float inf = blendInfluence(s);
        if (k == 0u) {
            sdf.normal = s.normal;
            sdf.color = s.color;
            influence = inf;
        } else {
            triInfluence = inf;
        }
    }
    if (shadow) {
        bool sdfCounts = sdfValid && shadowSdfCounts(influence, fc.compositionLower);
        bool triCounts = triValid && shadowTriangleCounts(triInfluence, fc.compositionLower, fc.compositionUpper);
        float t = triCounts && (!sdfCounts || tri.t < tS) ? tri.t : tS;
        if (!(sdfCounts || triCounts) || !(t < tMax)) return false;
        tHit = t;
        h.t = t;
        return true;
    }
    if (defer) return deferRoot(fc, tS, influence, tMin, tMax, tHit, h);
    Composite c = composeHit(triangleCandidate(worldRay, triValid, tri), sdf, influence, fc.compositionLower,
                             fc.compositionUpper);
    if (!c.valid || !(c.t < tMax)) return false;
    tHit = c.t;
    setHybridHit(c, tS, triValid, tri, h);
    return true;
}

SHARED_INLINE bool intersectHybridEntry(IN(FrameConstants) fc, uint entry, uint region, IN(Ray) worldRay, float tMin,
                                        float tMax, bool shadow, OUT(float) tHit, OUT(HybridHit) h) {
    ContributorList list;
    return intersectHybridEntryList(fc, entry, region, worldRay, tMin, tMax, shadow, tHit, h, list);
}

// The triangle hit a hybrid result stands for when it is all triangle (alpha == 0).
SHARED_INLINE TriangleHit hybridTriangleHit(IN(HybridHit) h) {
    TriangleHit tri;
    tri.t = h.t;
    tri.instanceIndex = h.triEntry;
    tri.triangleIndex = h.triIndex;
    tri.barycentrics = h.bary;
    return tri;
}

// A hybrid result whose SDF part has surface s: the triangle's surface t (triangleSurface of
// hybridTriangleHit(h)) and s mixed by alpha.
SHARED_INLINE SurfacePoint hybridMix(IN(Ray) ray, IN(HybridHit) h, IN(SurfacePoint) t, IN(SurfacePoint) s) {
    SurfacePoint m;
    m.position = ray.origin + h.t * ray.direction;
    m.shadingNormal = normalize(mix(t.shadingNormal, s.shadingNormal, h.alpha));
    m.geometricNormal = m.shadingNormal;
    m.albedo = mix(t.albedo, s.albedo, h.alpha);
    return m;
}

// Whether a hybrid result with alpha > 0 mixes in its triangle (else it is the SDF surface alone).
SHARED_INLINE bool hybridMixesTriangle(IN(HybridHit) h) {
    return !(h.alpha >= 1.0f || h.triEntry == BVH_INVALID_INDEX);
}

// Surface of a hybrid result with alpha > 0: the SDF's, or mixed by alpha with the triangle's
// surface tri (triangleSurface of hybridTriangleHit(h); read only when hybridMixesTriangle(h)).
// The caller computes tri, so a shader has one call site of triangleSurface (see render_pixel.h).
// list: the entry's contributors (gatherContributors(entry)).
SHARED_INLINE SurfacePoint hybridSurface(IN(FrameConstants) fc, IN(Ray) ray, uint entry, IN(HybridHit) h,
                                         IN(SurfacePoint) tri, IN(ContributorList) list) {
    TriangleHit sdfHit;
    sdfHit.t = h.tSdf;
    sdfHit.instanceIndex = entry;
    sdfHit.triangleIndex = HIT_PROCEDURAL;
    sdfHit.barycentrics = vec2(0.0f);
    SurfacePoint s = sdfSurfaceList(fc, ray, sdfHit, list);
    if (!hybridMixesTriangle(h)) {
        s.position = ray.origin + h.t * ray.direction;
        return s;
    }
    return hybridMix(ray, h, tri, s);
}

MELDRT_NAMESPACE_END

#endif
