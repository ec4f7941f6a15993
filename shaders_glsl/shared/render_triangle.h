// The triangle pipeline for one pixel. The backends differ only in how they answer two
// questions, which the including file defines before this header:
//   bool backendTraceClosest(Ray ray, float tMin, float tMax, uint mask, out TriangleHit hit);
//   bool backendOccluded(Ray ray, float tMin, float tMax, uint mask);
#ifndef MELDRT_SHARED_RENDER_TRIANGLE_H
#define MELDRT_SHARED_RENDER_TRIANGLE_H

#include "shading.h"

MELDRT_NAMESPACE_BEGIN

SHARED_INLINE PixelAov renderTrianglePixel(IN(FrameConstants) fc, uvec2 pixel) {
    Ray ray = primaryRay(fc, pixel);
    TriangleHit hit;
    if (!backendTraceClosest(ray, 0.0f, RAY_TMAX, fc.cullMask, hit)) return missAov(fc);
    SurfacePoint sp = triangleSurface(ray, hit);
    bool lit = facesLight(fc, sp);
    if (lit && fc.shadows != 0u) lit = !backendOccluded(shadowRay(fc, sp), 0.0f, RAY_TMAX, fc.shadowMask);
    return shadeSurface(fc, hit.t, sp, lit, 0.0f);
}

MELDRT_NAMESPACE_END

#endif
