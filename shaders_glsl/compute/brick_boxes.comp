#version 460
// rt, selective Hybrid-B: the AABB inputs of the per-entry brick BLASes rebuilt this frame, read
// by the BLAS builds that follow in the same command buffer. Job j (an entry and one of its
// slotted bricks) gets that brick's surface box in object space (brickSurfaceAabb), or, when the
// slot cannot hold a root, a point at the brick's corner: a ray through it runs an intersection
// that reports nothing. Not the spec's inactive AABB (min x NaN): with those among its
// primitives, lavapipe (Mesa 25.0.7) lost hits on valid ones (9 pixels of the GPU tests' bridge
// scene differed from the C++ reference).
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#define MELDRT_BRICK_BOXES_PASS
#include "resources.glsl"
#include "brick_layout.h"

layout(local_size_x = 64) in;

void main() {
    uint j = gl_GlobalInvocationID.x;
    if (j >= brickBoxJobs[0]) return;
    uint entry = brickBoxJobs[1u + 2u * j];
    uint local = brickBoxJobs[2u + 2u * j];
    GpuInstance inst = fetchInstance(entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    GpuBrick b = fetchBrick(bo.firstBrick + local);
    uint slot = fetchBrickSlot(inst.brickSlotOffset + local);
    vec3 lo = b.lo; // jobs name slotted bricks only; a point all the same
    vec3 hi = b.lo;
    if (slot != NO_BLEND_REGION)
        brickSurfaceAabb(bo, b, fetchBrickWord(slot * BRICK_SLOT_WORDS + BRICK_BOX_WORD), fetchBrickActive(slot), lo, hi);
    brickAabbs[6u * j + 0u] = lo.x;
    brickAabbs[6u * j + 1u] = lo.y;
    brickAabbs[6u * j + 2u] = lo.z;
    brickAabbs[6u * j + 3u] = hi.x;
    brickAabbs[6u * j + 4u] = hi.y;
    brickAabbs[6u * j + 5u] = hi.z;
}
