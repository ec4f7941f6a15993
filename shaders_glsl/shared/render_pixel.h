// One pixel of any pipeline: primary ray, closest surface (triangle or SDF), shadow ray,
// shading. The backends differ only in how they answer two questions, which the including file
// defines before this header:
//   bool backendTraceClosest(Ray ray, float tMin, float tMax, uint mask, out TriangleHit hit);
//   bool backendOccluded(Ray ray, float tMin, float tMax, uint mask);
//   (or, with MELDRT_ONE_TRACE_SITE, both through one backendTrace: see below)
//   HybridHit backendHybridHit(); // hybrid pipelines: the composition of the last closest SDF-entry hit
//                                 // (or a deferred SDF hit, composed here: renderClosestHybrid)
// A hit with triangleIndex == HIT_PROCEDURAL is an SDF entry's surface (see sdf_trace.h, hybrid.h).
#ifndef MELDRT_SHARED_RENDER_PIXEL_H
#define MELDRT_SHARED_RENDER_PIXEL_H

#include "brick_trace.h"
#include "sdf_trace.h"
#include "shading.h"

// The contributors of SDF entry `entry` for shading its closest hit. A backend whose walk
// already gathered them for that hit may define this first (compute: the list kept with
// g_hybridHit), saving a second inlined proximity walk; rt reads its entry records.
#ifndef MELDRT_SHADING_CONTRIBUTORS
#define MELDRT_SHADING_CONTRIBUTORS(entry) MELDRT_ENTRY_CONTRIBUTORS(entry)
#endif

MELDRT_NAMESPACE_BEGIN

// The surface at a closest hit (see renderPixel); source: 0 triangle, 1 SDF, between: composed.
// shadowT: where along the ray the shadow ray starts. A composite that mixes in its triangle lies
// between the SDF surface and the mesh, under the outer of the two, where a shadow ray would meet
// that surface just above it; it starts from the nearer candidate along the ray instead (the
// triangle's t follows from the mix: t = triT + alpha (tSdf - triT)).
// h: the hybrid result of the hit (renderClosestHybrid).
SHARED_INLINE SurfacePoint renderSurface(IN(FrameConstants) fc, IN(Ray) ray, INOUT(TriangleHit) hit, IN(HybridHit) h,
                                         OUT(float) source, OUT(float) shadowT) {
    source = hit.triangleIndex == HIT_PROCEDURAL ? 1.0f : 0.0f;
    bool hybrid = source != 0.0f && MELDRT_PIPELINE_OF(fc) != PIPELINE_SDF;
    shadowT = hit.t;
    if (hybrid) {
        source = h.alpha;
        // All triangle: shade exactly as the triangle pass does (isolated instances match it).
        if (source == 0.0f) hit = hybridTriangleHit(h);
        else if (hybridMixesTriangle(h)) shadowT = min((h.t - h.alpha * h.tSdf) / (1.0f - h.alpha), h.tSdf);
    }
    // One call site per surface kind (each is inlined code in a shader): the triangle surface
    // serves a triangle hit and the triangle part of a mixed hybrid result alike.
    SurfacePoint tri;
    tri.position = vec3(0.0f);
    tri.geometricNormal = vec3(0.0f);
    tri.shadingNormal = vec3(0.0f);
    tri.albedo = vec3(0.0f);
    if (source == 0.0f || (hybrid && hybridMixesTriangle(h)))
        tri = triangleSurface(ray, source == 0.0f ? hit : hybridTriangleHit(h));
    SurfacePoint sp;
    if (source == 0.0f) sp = tri;
    else if (MELDRT_PIPELINE_OF(fc) == PIPELINE_SDF)
        sp = sdfSurfaceList(fc, ray, hit, MELDRT_SHADING_CONTRIBUTORS(hit.instanceIndex));
    else if (MELDRT_PIPELINE_OF(fc) != PIPELINE_HYBRID_A) sp = brickSurface(fc, ray, hit.instanceIndex, h, tri, MELDRT_SHADING_CONTRIBUTORS(hit.instanceIndex));
    else sp = hybridSurface(fc, ray, hit.instanceIndex, h, tri, MELDRT_SHADING_CONTRIBUTORS(hit.instanceIndex));
    return sp;
}

// The cull mask of primary-ray try i: past the deferred SDF hits that composed to nothing, the
// last try sees the instances as their triangles, which they are outside the blend (no brick
// entries, no blend regions), so it defers nothing.
SHARED_INLINE uint renderPrimaryMask(IN(FrameConstants) fc, uint i) {
    return i + 1u < HYBRID_PRIMARY_TRIES ? fc.cullMask : (fc.cullMask & ~(MASK_HYBRID_PROCEDURAL | MASK_BLEND_REGION));
}

// The hybrid result of the closest hit `hit` of a primary ray (empty unless it is a hybrid
// entry's), with a deferred SDF hit composed (resolveDeferredRoot), which moves hit.t to the
// composite. False: the root composes to nothing; the next try starts past it, at tNext.
SHARED_INLINE bool renderClosestHybrid(IN(FrameConstants) fc, IN(Ray) ray, INOUT(TriangleHit) hit, OUT(HybridHit) h,
                                       OUT(float) tNext) {
    bool hybrid = hit.triangleIndex == HIT_PROCEDURAL && MELDRT_PIPELINE_OF(fc) != PIPELINE_SDF;
    h = hybrid ? backendHybridHit() : emptyHybridHit(hit.t);
    tNext = h.tSdf + max(1e-5f * abs(h.tSdf), 1e-6f);
    if (!hybridDeferred(h)) return true;
    float t;
    if (!resolveDeferredRoot(fc, hit.instanceIndex, ray, h, t)) return false;
    hit.t = t;
    return true;
}

// SDF surfaces need a larger offset: the shadow ray must start outside the hit tolerance.
SHARED_INLINE float renderShadowOffset(float source) {
    return source > 0.0f ? 8.0f * SPHERE_TRACE_EPSILON : 0.0f;
}

#ifndef MELDRT_ONE_TRACE_SITE
SHARED_INLINE PixelAov renderPixel(IN(FrameConstants) fc, uvec2 pixel) {
    Ray ray = primaryRay(fc, pixel);
    TriangleHit hit;
    HybridHit h;
    bool found = false;
    float tMin = 0.0f;
    SHARED_DONT_UNROLL for (uint i = 0u; i < HYBRID_PRIMARY_TRIES; ++i) {
        if (!backendTraceClosest(ray, tMin, RAY_TMAX, renderPrimaryMask(fc, i), hit)) break;
        found = renderClosestHybrid(fc, ray, hit, h, tMin);
        if (found) break;
    }
    if (!found) return missAov(fc);
    float source;
    float shadowT;
    SurfacePoint sp = renderSurface(fc, ray, hit, h, source, shadowT);
    bool lit = facesLight(fc, sp);
    if (lit && fc.shadows != 0u) {
        SurfacePoint from = sp;
        from.position = ray.origin + shadowT * ray.direction;
        lit = !backendOccluded(shadowRay(fc, from, renderShadowOffset(source)), 0.0f, RAY_TMAX, fc.shadowMask);
    }
    return shadeSurface(fc, hit.t, sp, lit, source);
}
#else
// The same pixel with one call site of the scene walk, for backends whose walk is inlined code
// (compute: GLSL has no calls, so every call site is a whole copy of the traversal with every
// intersection in it, and llvmpipe compile time grows faster than linearly in it). The includer
// defines, instead of backendTraceClosest / backendOccluded:
//   bool backendTrace(Ray ray, float tMin, float tMax, uint mask, bool anyHit, out TriangleHit hit);
// The first iterations are the primary ray's tries (closest hit), the next the shadow ray (any
// hit). The trip count comes from the frame, and the loop must not be unrolled (that would copy
// the walk again).
SHARED_INLINE PixelAov renderPixel(IN(FrameConstants) fc, uvec2 pixel) {
    Ray ray = primaryRay(fc, pixel);
    TriangleHit hit;
    hit.t = RAY_TMAX;
    hit.instanceIndex = BVH_INVALID_INDEX;
    hit.triangleIndex = BVH_INVALID_INDEX;
    hit.barycentrics = vec2(0.0f);
    SurfacePoint sp;
    float source = 0.0f;
    bool lit = false;
    bool shadow = false;
    uint tries = 0u;
    float tMin = 0.0f;
    uint steps = HYBRID_PRIMARY_TRIES + (fc.shadows != 0u ? 1u : 0u);
    SHARED_DONT_UNROLL for (uint i = 0u; i < steps; ++i) {
        TriangleHit found;
        bool any = backendTrace(ray, shadow ? 0.0f : tMin, RAY_TMAX, shadow ? fc.shadowMask : renderPrimaryMask(fc, tries),
                                shadow, found);
        if (shadow) {
            lit = !any;
            break;
        }
        if (!any) return missAov(fc);
        hit = found;
        HybridHit h;
        ++tries;
        if (!renderClosestHybrid(fc, ray, hit, h, tMin)) {
            if (tries == HYBRID_PRIMARY_TRIES) return missAov(fc); // cannot happen: the last try defers nothing
            continue;
        }
        float shadowT;
        sp = renderSurface(fc, ray, hit, h, source, shadowT);
        lit = facesLight(fc, sp);
        if (!lit || fc.shadows == 0u) break;
        SurfacePoint from = sp;
        from.position = ray.origin + shadowT * ray.direction;
        ray = shadowRay(fc, from, renderShadowOffset(source));
        shadow = true;
    }
    return shadeSurface(fc, hit.t, sp, lit, source);
}
#endif

MELDRT_NAMESPACE_END

#endif
