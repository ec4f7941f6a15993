// One pixel of any pipeline: primary ray, closest surface (triangle or SDF), shadow ray,
// shading. The backends differ only in how they answer two questions, which the including file
// defines before this header:
//   bool backendTraceClosest(Ray ray, float tMin, float tMax, uint mask, out TriangleHit hit);
//   bool backendOccluded(Ray ray, float tMin, float tMax, uint mask);
// A hit with triangleIndex == HIT_PROCEDURAL is an SDF surface (see sdf_trace.h).
#ifndef MELDRT_SHARED_RENDER_PIXEL_H
#define MELDRT_SHARED_RENDER_PIXEL_H

#include "sdf_trace.h"
#include "shading.h"

MELDRT_NAMESPACE_BEGIN

SHARED_INLINE PixelAov renderPixel(IN(FrameConstants) fc, uvec2 pixel) {
    Ray ray = primaryRay(fc, pixel);
    TriangleHit hit;
    if (!backendTraceClosest(ray, 0.0f, RAY_TMAX, fc.cullMask, hit)) return missAov(fc);
    bool sdf = hit.triangleIndex == HIT_PROCEDURAL;
    SurfacePoint sp = sdf ? sdfSurface(fc, ray, hit) : triangleSurface(ray, hit);
    bool lit = facesLight(fc, sp);
    // SDF surfaces need a larger offset: the shadow ray must start outside the hit tolerance.
    float offset = sdf ? 8.0f * SPHERE_TRACE_EPSILON : 0.0f;
    if (lit && fc.shadows != 0u) lit = !backendOccluded(shadowRay(fc, sp, offset), 0.0f, RAY_TMAX, fc.shadowMask);
    return shadeSurface(fc, hit.t, sp, lit, sdf ? 1.0f : 0.0f);
}

MELDRT_NAMESPACE_END

#endif
