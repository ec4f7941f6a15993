#version 460
// Every pipeline on the compute backend: our own two-level BVH walk answers the queries
// (triangle entries through their mesh BVHs, SDF entries through intersectProceduralEntry);
// Hybrid-B has its own build, trace_bricks.comp.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#define MELDRT_NO_BRICK_SHADING // this build never sees Hybrid-B frames
#include "resources.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

bool backendTraceClosest(Ray ray, float tMin, float tMax, uint mask, out TriangleHit hit) {
    return traceClosest(ray, tMin, tMax, mask, hit);
}

bool backendOccluded(Ray ray, float tMin, float tMax, uint mask) {
    return traceAny(ray, tMin, tMax, mask);
}

HybridHit backendHybridHit() { return g_hybridHit; }

#include "render_pixel.h"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel.x >= frame.width || pixel.y >= frame.height) return;
    outPixels[pixel.y * frame.width + pixel.x] = renderPixel(frame, pixel);
}
