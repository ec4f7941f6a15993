#version 460
// Every pipeline on the compute backend: our own two-level BVH walk answers the queries
// (triangle entries through their mesh BVHs, SDF entries through intersectProceduralEntry).
// One SPIR-V, specialised per pipeline: the renderer creates one compute pipeline per PIPELINE_*
// value with specialization constant 0 set to it (and must bind the one matching the frame's
// `pipeline`), so llvmpipe compiles only that pipeline's intersection code.
#extension GL_EXT_scalar_block_layout : require
#extension GL_EXT_control_flow_attributes : require
#extension GL_GOOGLE_include_directive : require

layout(constant_id = 0) const uint SPEC_PIPELINE = 0u; // PIPELINE_*, equal to frame.pipeline
#define MELDRT_PIPELINE_OF(fc) SPEC_PIPELINE
#define MELDRT_LOOP_ATTRIBUTES // SHARED_DONT_UNROLL loops stay loops (common.h)
#define MELDRT_SPECIALIZED_TRACE
#define MELDRT_ONE_TRACE_SITE
// Contributors come from the frame's entry records (proximity.h), written by the CPU: a
// proximity walk per ray and entry cost a quarter of a static Hybrid-B frame.
#define MELDRT_ENTRY_CONTRIBUTORS(entry) entryRecordContributors(fetchBlendBrick(entry))
#include "resources.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

// The primary ray (closest hit) and the shadow ray (any hit) share one inlined walk.
bool backendTrace(Ray ray, float tMin, float tMax, uint mask, bool anyHit, out TriangleHit hit) {
    g_shadowRay = anyHit;
    return traceInstances(ray, tMin, tMax, mask, anyHit, hit);
}

HybridHit backendHybridHit() { return g_hybridHit; }

#include "render_pixel.h"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel.x >= frame.width || pixel.y >= frame.height) return;
    outPixels[pixel.y * frame.width + pixel.x] = renderPixel(frame, pixel);
}
