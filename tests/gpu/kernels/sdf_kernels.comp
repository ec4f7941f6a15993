#version 460
// Evaluates the shared SDF functions (sdf_primitives.h, sdf_blend.h, proximity.h, sdf_field.h,
// sphere_trace.h) on the GPU, one test input per invocation, for comparison with their C++
// build in tests/gpu/test_sdf_kernels.cpp. Inputs and outputs are 32-bit words: floats travel
// as their bit patterns, so uints and floats share one buffer and nothing is converted.
#extension GL_EXT_scalar_block_layout : require
#extension GL_GOOGLE_include_directive : require

#include "gpu_types.h"

layout(local_size_x = 64) in;

// Bindings of this kernel only (tests/gpu/test_sdf_kernels.cpp, KernelBinding).
layout(set = 0, binding = 0, scalar) readonly buffer InputWords { uint inWords[]; };
layout(set = 0, binding = 1, scalar) writeonly buffer OutputWords { uint outWords[]; };
layout(set = 0, binding = 2, scalar) readonly buffer GridValueBuffer { float gridValues[]; };
layout(set = 0, binding = 3, scalar) readonly buffer SdfObjectBuffer { GpuSdfObject sdfObjects[]; };
layout(set = 0, binding = 4, scalar) readonly buffer ProximityNodeBuffer { BvhNode proximityNodes[]; };
layout(set = 0, binding = 5, scalar) readonly buffer ProximityIndexBuffer { uint proximityIndices[]; };
layout(set = 0, binding = 6, scalar) readonly buffer InstanceBoundsBuffer { GpuBox instanceBounds[]; };
layout(set = 0, binding = 7, scalar) readonly buffer InstanceBuffer { GpuInstance instances[]; };

// Which function this pipeline evaluates (KERNEL_* below). A specialisation constant rather than
// a push constant, so each pipeline compiles only its own mode: the shader compiler inlines
// everything, and one pipeline holding all modes took llvmpipe over twice as long to build.
layout(constant_id = 0) const uint KERNEL_MODE = 0u;

layout(push_constant, scalar) uniform KernelParams {
    uint pad1;
    uint count;     // test inputs
    uint inStride;  // words per input
    uint outStride; // words per output
    uint op;        // BLEND_* for the field modes
    uint fine;      // 1: fine grids
    float radius;   // blend radius for the field modes
    uint pad0;
} params;

const uint KERNEL_PRIMITIVE = 0u;
const uint KERNEL_SMOOTH_MIN = 1u;
const uint KERNEL_BLEND = 2u;
const uint KERNEL_GATHER = 3u;
const uint KERNEL_GRID = 4u;
const uint KERNEL_OBJECT = 5u;
const uint KERNEL_FIELD = 6u;
const uint KERNEL_TRACE = 7u;

float fetchGridValue(uint i) { return gridValues[i]; }
GpuSdfObject fetchSdfObject(uint objectIndex) { return sdfObjects[objectIndex]; }
BvhNode fetchProximityNode(uint i) { return proximityNodes[i]; }
uint fetchProximityIndex(uint i) { return proximityIndices[i]; }
GpuBox fetchInstanceBounds(uint instanceIndex) { return instanceBounds[instanceIndex]; }
GpuInstance fetchInstance(uint i) { return instances[i]; }

// bvh_traversal.h (included by sphere_trace.h for Ray) needs its fetch functions declared; this
// kernel never traces triangles, so they return empty records.
BvhNode fetchInstanceNode(uint i) { BvhNode n; n.lo = vec3(0.0f); n.hi = vec3(0.0f); n.first = 0u; n.count = 0u; return n; }
uint fetchInstanceIndex(uint i) { return 0u; }
GpuBlendRegion fetchBlendRegion(uint i) { GpuBlendRegion r; r.lo = vec3(0.0f); r.hi = vec3(0.0f); r.entry = 0u; r.count = 0u; for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) r.ids[k] = 0u; r.cellOrigin = vec3(0.0f); r.cellMasks = 0u; r.cellSize = vec3(1.0f); r.cellDims = 0u; return r; }
uint fetchBlendCellWord(uint i) { return 0u; }
GpuMesh fetchMesh(uint i) { GpuMesh m; m.nodeOffset = 0u; m.triangleOffset = 0u; m.triangleCount = 0u; m.vertexCount = 0u; return m; }
BvhNode fetchMeshNode(uint i) { return fetchInstanceNode(i); }
uvec3 fetchTriangle(uint i) { return uvec3(0u); }
vec3 fetchPosition(uint i) { return vec3(0.0f); }

#include "sphere_trace.h"

uint inBase = 0u;
uint outBase = 0u;

uint inU(uint k) { return inWords[inBase + k]; }
float inF(uint k) { return uintBitsToFloat(inWords[inBase + k]); }
vec3 inV(uint k) { return vec3(inF(k), inF(k + 1u), inF(k + 2u)); }
void outU(uint k, uint v) { outWords[outBase + k] = v; }
void outF(uint k, float v) { outWords[outBase + k] = floatBitsToUint(v); }
void outV(uint k, vec3 v) { outF(k, v.x); outF(k + 1u, v.y); outF(k + 2u, v.z); }

// in: p, kind. out: distance, normal.
void runPrimitive() {
    vec3 p = inV(0u);
    uint kind = inU(3u);
    outF(0u, sdfPrimitive(kind, p));
    outV(1u, sdfPrimitiveNormal(kind, p));
}

// Two-input blend of a and b with one-hot colours, so the colour channels are the weights.
FieldSample blendPair(float a, float b, uint op, float k) {
    BlendAccumulator acc = blendInit();
    blendAdd(acc, a, vec3(1.0f, 0.0f, 0.0f), vec3(1.0f, 0.0f, 0.0f), op, k);
    blendAdd(acc, b, vec3(0.0f, 1.0f, 0.0f), vec3(0.0f, 1.0f, 0.0f), op, k);
    return blendFinish(acc, op, k);
}

// in: a, b, k. out: smoothMinQuadratic, its weight, then (distance, w_a, w_b) of the quadratic
// and of the LSE accumulator.
void runSmoothMin() {
    float a = inF(0u);
    float b = inF(1u);
    float k = inF(2u);
    outF(0u, smoothMinQuadratic(a, b, k));
    outF(1u, smoothMinQuadraticWeight(a, b, k));
    FieldSample q = blendPair(a, b, BLEND_QUADRATIC, k);
    FieldSample l = blendPair(a, b, BLEND_LSE, k);
    outF(2u, q.distance);
    outF(3u, q.color.x);
    outF(4u, q.color.y);
    outF(5u, l.distance);
    outF(6u, l.color.x);
    outF(7u, l.color.y);
}

// in: count, op, radius, then MAX_BLEND_CONTRIBUTORS x (distance, normal, colour). out: the sample.
void runBlend() {
    uint n = inU(0u);
    uint op = inU(1u);
    float radius = inF(2u);
    BlendAccumulator acc = blendInit();
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) {
        if (k >= n) break;
        uint at = 3u + 7u * k;
        blendAdd(acc, inF(at), inV(at + 1u), inV(at + 4u), op, radius);
    }
    FieldSample s = blendFinish(acc, op, radius);
    outF(0u, s.distance);
    outV(1u, s.normal);
    outV(4u, s.color);
}

// in: instance. out: count, overflow, ids.
void runGather() {
    ContributorList list = gatherContributors(inU(0u));
    outU(0u, list.count);
    outU(1u, list.overflow);
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) outU(2u + k, list.ids[k]);
}

// in: p, offset, resolution. out: value.
void runGrid() {
    outF(0u, sampleGrid(inU(3u), inU(4u), inV(0u)));
}

// in: p, object. out: distance, normal (fine grids when params.fine == 1).
void runObject() {
    vec3 p = inV(0u);
    uint object = inU(3u);
    outF(0u, objectDistance(object, p, params.fine == 1u));
    outV(1u, objectNormal(object, p, params.fine == 1u));
}

// in: world point, querying instance. out: blended sample, distance-only value, contributor count.
void runField() {
    vec3 p = inV(0u);
    ContributorList list = gatherContributors(inU(3u));
    bool fine = params.fine == 1u;
    FieldSample s = evalBlendedField(p, list, params.op, params.radius, fine);
    outF(0u, s.distance);
    outV(1u, s.normal);
    outV(4u, s.color);
    outF(7u, evalBlendedDistance(p, list, params.op, params.radius, fine));
    outU(8u, list.count);
}

// in: origin, direction, tEnter, tExit, querying instance. out: hit, tHit.
void runTrace() {
    Ray ray;
    ray.origin = inV(0u);
    ray.direction = inV(3u);
    ContributorList list = gatherContributors(inU(8u));
    float tHit;
    bool hit = sphereTrace(ray, inF(6u), inF(7u), list, params.op, params.radius, params.fine == 1u, tHit);
    outU(0u, hit ? 1u : 0u);
    outF(1u, tHit);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= params.count) return;
    inBase = i * params.inStride;
    outBase = i * params.outStride;
    if (KERNEL_MODE == KERNEL_PRIMITIVE) runPrimitive();
    else if (KERNEL_MODE == KERNEL_SMOOTH_MIN) runSmoothMin();
    else if (KERNEL_MODE == KERNEL_BLEND) runBlend();
    else if (KERNEL_MODE == KERNEL_GATHER) runGather();
    else if (KERNEL_MODE == KERNEL_GRID) runGrid();
    else if (KERNEL_MODE == KERNEL_OBJECT) runObject();
    else if (KERNEL_MODE == KERNEL_FIELD) runField();
    else if (KERNEL_MODE == KERNEL_TRACE) runTrace();
}
