#version 460
// Hybrid-B on the compute backend: trace.comp with the brick intersection (see resources.glsl).
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#define MELDRT_BRICK_PIPELINE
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
