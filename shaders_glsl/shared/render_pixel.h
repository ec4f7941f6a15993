// One pixel of any pipeline: primary ray, closest surface (triangle or SDF), shadow ray,
// shading. The backends differ only in how they answer two questions, which the including file
// defines before this header:
//   bool backendTraceClosest(Ray ray, float tMin, float tMax, uint mask, out TriangleHit hit);
//   bool backendOccluded(Ray ray, float tMin, float tMax, uint mask);
//   HybridHit backendHybridHit(); // hybrid pipelines: the composition of the last closest SDF-entry hit
// A hit with triangleIndex == HIT_PROCEDURAL is an SDF entry's surface (see sdf_trace.h, hybrid.h).
#ifndef MELDRT_SHARED_RENDER_PIXEL_H
#define MELDRT_SHARED_RENDER_PIXEL_H

#include "brick_trace.h"
#include "sdf_trace.h"
#include "shading.h"

MELDRT_NAMESPACE_BEGIN

SHARED_INLINE PixelAov renderPixel(IN(FrameConstants) fc, uvec2 pixel) {
    Ray ray = primaryRay(fc, pixel);
    TriangleHit hit;
    if (!backendTraceClosest(ray, 0.0f, RAY_TMAX, fc.cullMask, hit)) return missAov(fc);
    float source = hit.triangleIndex == HIT_PROCEDURAL ? 1.0f : 0.0f;
    SurfacePoint sp;
    if (source == 0.0f) {
        sp = triangleSurface(ray, hit);
    } else if (fc.pipeline == PIPELINE_SDF) {
        sp = sdfSurface(fc, ray, hit);
    } else {
        HybridHit h = backendHybridHit();
        source = h.alpha;
        // All triangle: shade exactly as the triangle pass does (isolated instances match it).
        if (source == 0.0f) hit = hybridTriangleHit(h);
        if (source == 0.0f) sp = triangleSurface(ray, hit);
#ifndef MELDRT_NO_BRICK_SHADING
        else if (fc.pipeline != PIPELINE_HYBRID_A) sp = brickSurface(fc, ray, hit.instanceIndex, h);
#endif
        else sp = hybridSurface(fc, ray, hit.instanceIndex, h);
    }
    bool lit = facesLight(fc, sp);
    // SDF surfaces need a larger offset: the shadow ray must start outside the hit tolerance.
    float offset = source > 0.0f ? 8.0f * SPHERE_TRACE_EPSILON : 0.0f;
    if (lit && fc.shadows != 0u) lit = !backendOccluded(shadowRay(fc, sp, offset), 0.0f, RAY_TMAX, fc.shadowMask);
    return shadeSurface(fc, hit.t, sp, lit, source);
}

MELDRT_NAMESPACE_END

#endif
