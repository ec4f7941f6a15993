// GLSL only: the descriptor set and push constants of every MeldRT shader, plus the fetch
// functions that the shared headers (bvh_traversal.h, shading.h, sdf_field.h, proximity.h) read
// data through, and the one definition of intersectProceduralEntry every stage needs.
#ifndef MELDRT_RESOURCES_GLSL
#define MELDRT_RESOURCES_GLSL

#include "bindings.h"
#include "gpu_types.h"

layout(set = 0, binding = BINDING_OUTPUT, scalar) writeonly buffer OutputBuffer { PixelAov outPixels[]; };
layout(set = 0, binding = BINDING_POSITIONS, scalar) readonly buffer PositionBuffer { vec3 positions[]; };
layout(set = 0, binding = BINDING_NORMALS, scalar) readonly buffer NormalBuffer { vec3 normals[]; };
layout(set = 0, binding = BINDING_TRIANGLES, scalar) readonly buffer TriangleBuffer { uvec3 triangles[]; };
layout(set = 0, binding = BINDING_MESHES, scalar) readonly buffer MeshBuffer { GpuMesh meshes[]; };
layout(set = 0, binding = BINDING_MESH_NODES, scalar) readonly buffer MeshNodeBuffer { BvhNode meshNodes[]; };
layout(set = 0, binding = BINDING_INSTANCES, scalar) readonly buffer InstanceBuffer { GpuInstance instances[]; };
layout(set = 0, binding = BINDING_INSTANCE_NODES, scalar) readonly buffer InstanceNodeBuffer { BvhNode instanceNodes[]; };
layout(set = 0, binding = BINDING_INSTANCE_INDICES, scalar) readonly buffer InstanceIndexBuffer { uint instanceIndices[]; };

layout(set = 0, binding = BINDING_GRID_VALUES, scalar) readonly buffer GridValueBuffer { float gridValues[]; };
layout(set = 0, binding = BINDING_SDF_OBJECTS, scalar) readonly buffer SdfObjectBuffer { GpuSdfObject sdfObjects[]; };
layout(set = 0, binding = BINDING_PROXIMITY_NODES, scalar) readonly buffer ProximityNodeBuffer { BvhNode proximityNodes[]; };
layout(set = 0, binding = BINDING_PROXIMITY_INDICES, scalar) readonly buffer ProximityIndexBuffer { uint proximityIndices[]; };
layout(set = 0, binding = BINDING_INSTANCE_BOUNDS, scalar) readonly buffer InstanceBoundsBuffer { GpuBox instanceBounds[]; };

layout(set = 0, binding = BINDING_BRICK_OBJECTS, scalar) readonly buffer BrickObjectBuffer { GpuBrickObject brickObjects[]; };
layout(set = 0, binding = BINDING_BRICKS, scalar) readonly buffer BrickBuffer { GpuBrick bricks[]; };
layout(set = 0, binding = BINDING_BRICK_SLOTS, scalar) readonly buffer BrickSlotBuffer { uint brickSlots[]; };
// Written by the update pass (brick_update.comp), read by the trace.
layout(set = 0, binding = BINDING_BRICK_TEXELS, scalar) buffer BrickTexelBuffer { vec4 brickTexels[]; };
layout(set = 0, binding = BINDING_BRICK_ACTIVE, scalar) buffer BrickActiveBuffer { uint brickActive[]; };
layout(set = 0, binding = BINDING_BRICK_NODES, scalar) readonly buffer BrickNodeBuffer { BvhNode brickNodes[]; };
layout(set = 0, binding = BINDING_BRICK_INDICES, scalar) readonly buffer BrickIndexBuffer { uint brickIndices[]; };
layout(set = 0, binding = BINDING_BRICK_WORK, scalar) readonly buffer BrickWorkBuffer { GpuBrickWork brickWork[]; };

layout(push_constant, scalar) uniform PushConstants { FrameConstants frame; };

BvhNode fetchInstanceNode(uint i) { return instanceNodes[i]; }
uint fetchInstanceIndex(uint i) { return instanceIndices[i]; }
GpuInstance fetchInstance(uint i) { return instances[i]; }
GpuMesh fetchMesh(uint i) { return meshes[i]; }
BvhNode fetchMeshNode(uint i) { return meshNodes[i]; }
uvec3 fetchTriangle(uint i) { return triangles[i]; }
vec3 fetchPosition(uint i) { return positions[i]; }
vec3 fetchNormal(uint i) { return normals[i]; }
float fetchGridValue(uint i) { return gridValues[i]; }
GpuSdfObject fetchSdfObject(uint i) { return sdfObjects[i]; }
BvhNode fetchProximityNode(uint i) { return proximityNodes[i]; }
uint fetchProximityIndex(uint i) { return proximityIndices[i]; }
GpuBox fetchInstanceBounds(uint i) { return instanceBounds[i]; }
GpuBrickObject fetchBrickObject(uint i) { return brickObjects[i]; }
GpuBrick fetchBrick(uint i) { return bricks[i]; }
uint fetchBrickSlot(uint i) { return brickSlots[i]; }
vec4 fetchBrickTexel(uint i) { return brickTexels[i]; }
uint fetchBrickActive(uint i) { return brickActive[i]; }
BvhNode fetchBrickNode(uint i) { return brickNodes[i]; }
uint fetchBrickIndex(uint i) { return brickIndices[i]; }

#include "bvh_traversal.h"

#ifdef MELDRT_RT_STAGE
layout(set = 0, binding = BINDING_TLAS) uniform accelerationStructureEXT tlas;

// Nearest hybrid triangle on (tMin, tMax): an inline ray query restricted to their mask.
bool backendHybridTriangle(Ray ray, float tMin, float tMax, out TriangleHit hit) {
    rayQueryEXT rq;
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, MASK_HYBRID_TRIANGLES, ray.origin, tMin, ray.direction, tMax);
    while (rayQueryProceedEXT(rq)) {
    }
    hit.t = tMax;
    hit.instanceIndex = BVH_INVALID_INDEX;
    hit.triangleIndex = BVH_INVALID_INDEX;
    hit.barycentrics = vec2(0.0);
    if (rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionTriangleEXT) return false;
    hit.t = rayQueryGetIntersectionTEXT(rq, true);
    hit.instanceIndex = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
    hit.triangleIndex = fetchMesh(fetchInstance(hit.instanceIndex).meshIndex).triangleOffset +
                        uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true));
    hit.barycentrics = rayQueryGetIntersectionBarycentricsEXT(rq, true);
    return true;
}
#else
// Nearest hybrid triangle on (tMin, tMax): our BVH walk over the mesh entries of that mask.
bool backendHybridTriangle(Ray ray, float tMin, float tMax, out TriangleHit hit) {
    return traceTrianglesClosest(ray, tMin, tMax, MASK_HYBRID_TRIANGLES, hit);
}
#endif

#include "brick_trace.h"

// The hybrid result of the closest SDF entry accepted so far by the BVH walk (compute backend):
// each accepted hit is closer than the ones before, so the last one written is the closest.
HybridHit g_hybridHit;

// The traversal stages come in two builds so that none holds both intersection algorithms
// (llvmpipe compiles the compute trace with both for minutes): MELDRT_BRICK_PIPELINE selects
// Hybrid-B's bricks, otherwise sphere tracing (SDF-only, Hybrid-A, a hybrid's coarse sdf pass).
#ifdef MELDRT_BRICK_PIPELINE
bool intersectProceduralEntry(uint entry, Ray worldRay, float tMin, float tMax, out float tHit) {
    HybridHit h;
    bool found = intersectBrickEntry(frame, entry, worldRay, tMin, tMax, tHit, h);
    if (found) g_hybridHit = h;
    return found;
}
#else
bool intersectProceduralEntry(uint entry, Ray worldRay, float tMin, float tMax, out float tHit) {
    if (frame.pipeline != PIPELINE_HYBRID_A) return intersectSdfEntry(frame, entry, worldRay, tMin, tMax, tHit);
    HybridHit h;
    if (!intersectHybridEntry(frame, entry, worldRay, tMin, tMax, tHit, h)) return false;
    g_hybridHit = h;
    return true;
}
#endif

#endif
