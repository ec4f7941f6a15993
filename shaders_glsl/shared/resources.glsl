// GLSL only: the descriptor set and push constants of every MeldRT shader, plus the fetch
// functions that the shared headers (bvh_traversal.h, shading.h, sdf_field.h, proximity.h) read
// data through, and the one definition of intersectProceduralEntry every stage needs.
#ifndef MELDRT_RESOURCES_GLSL
#define MELDRT_RESOURCES_GLSL

#include "bindings.h"
#include "gpu_types.h"

// compute/trace.comp only writes outPixels, so its read-only buffers cannot alias a written one:
// `restrict` lets the compiler merge repeated reads of the same data (fewer per-lane load sites
// in llvmpipe's code). The other stages keep the plain declarations.
#ifdef MELDRT_SPECIALIZED_TRACE
#define MELDRT_READONLY restrict readonly
#define MELDRT_TRACE_READONLY restrict readonly // written by brick_update.comp only
#else
#define MELDRT_READONLY readonly
#define MELDRT_TRACE_READONLY
#endif

layout(set = 0, binding = BINDING_OUTPUT, scalar) writeonly buffer OutputBuffer { PixelAov outPixels[]; };
layout(set = 0, binding = BINDING_POSITIONS, scalar) MELDRT_READONLY buffer PositionBuffer { vec3 positions[]; };
layout(set = 0, binding = BINDING_NORMALS, scalar) MELDRT_READONLY buffer NormalBuffer { vec3 normals[]; };
layout(set = 0, binding = BINDING_TRIANGLES, scalar) MELDRT_READONLY buffer TriangleBuffer { uvec3 triangles[]; };
layout(set = 0, binding = BINDING_MESHES, scalar) MELDRT_READONLY buffer MeshBuffer { GpuMesh meshes[]; };
layout(set = 0, binding = BINDING_MESH_NODES, scalar) MELDRT_READONLY buffer MeshNodeBuffer { BvhNode meshNodes[]; };
layout(set = 0, binding = BINDING_INSTANCES, scalar) MELDRT_READONLY buffer InstanceBuffer { GpuInstance instances[]; };
layout(set = 0, binding = BINDING_INSTANCE_NODES, scalar) MELDRT_READONLY buffer InstanceNodeBuffer { BvhNode instanceNodes[]; };
layout(set = 0, binding = BINDING_INSTANCE_INDICES, scalar) MELDRT_READONLY buffer InstanceIndexBuffer { uint instanceIndices[]; };

layout(set = 0, binding = BINDING_GRID_VALUES, scalar) MELDRT_READONLY buffer GridValueBuffer { float gridValues[]; };
layout(set = 0, binding = BINDING_SDF_OBJECTS, scalar) MELDRT_READONLY buffer SdfObjectBuffer { GpuSdfObject sdfObjects[]; };
layout(set = 0, binding = BINDING_PROXIMITY_NODES, scalar) MELDRT_READONLY buffer ProximityNodeBuffer { BvhNode proximityNodes[]; };
layout(set = 0, binding = BINDING_PROXIMITY_INDICES, scalar) MELDRT_READONLY buffer ProximityIndexBuffer { uint proximityIndices[]; };
layout(set = 0, binding = BINDING_INSTANCE_BOUNDS, scalar) MELDRT_READONLY buffer InstanceBoundsBuffer { GpuBox instanceBounds[]; };

layout(set = 0, binding = BINDING_BRICK_OBJECTS, scalar) MELDRT_READONLY buffer BrickObjectBuffer { GpuBrickObject brickObjects[]; };
layout(set = 0, binding = BINDING_BRICKS, scalar) MELDRT_READONLY buffer BrickBuffer { GpuBrick bricks[]; };
layout(set = 0, binding = BINDING_BRICK_SLOTS, scalar) MELDRT_READONLY buffer BrickSlotBuffer { uint brickSlots[]; };
// Written by the update pass (brick_update.comp), read by the trace.
layout(set = 0, binding = BINDING_BRICK_TEXELS, scalar) MELDRT_TRACE_READONLY buffer BrickWordBuffer { uint brickWords[]; };
layout(set = 0, binding = BINDING_BRICK_ACTIVE, scalar) MELDRT_TRACE_READONLY buffer BrickActiveBuffer { uint brickActive[]; };
layout(set = 0, binding = BINDING_BRICK_POOL, scalar) MELDRT_TRACE_READONLY buffer BrickPoolBuffer { uint brickPool[]; };
layout(set = 0, binding = BINDING_BRICK_NODES, scalar) MELDRT_READONLY buffer BrickNodeBuffer { BvhNode brickNodes[]; };
layout(set = 0, binding = BINDING_BRICK_INDICES, scalar) MELDRT_READONLY buffer BrickIndexBuffer { uint brickIndices[]; };
layout(set = 0, binding = BINDING_BRICK_WORK, scalar) MELDRT_READONLY buffer BrickWorkBuffer { GpuBrickWork brickWork[]; };
layout(set = 0, binding = BINDING_BLEND_REGIONS, scalar) MELDRT_READONLY buffer BlendRegionBuffer { GpuBlendRegion blendRegions[]; };
layout(set = 0, binding = BINDING_BLEND_BRICKS, scalar) MELDRT_READONLY buffer BlendBrickBuffer { uint blendBricks[]; };
layout(set = 0, binding = BINDING_BLEND_CELLS, scalar) MELDRT_READONLY buffer BlendCellBuffer { uint blendCells[]; };

// Declared for the one pass that uses them, so the other shaders' SPIR-V does not change.
#ifdef MELDRT_BRICK_BOXES_PASS
layout(set = 0, binding = BINDING_BRICK_BOX_JOBS, scalar) readonly buffer BrickBoxJobBuffer { uint brickBoxJobs[]; };
layout(set = 0, binding = BINDING_BRICK_AABBS, scalar) writeonly buffer BrickAabbBuffer { float brickAabbs[]; };
#endif

layout(push_constant, scalar) uniform PushConstants { FrameConstants frame; };

BvhNode fetchInstanceNode(uint i) { return instanceNodes[i]; }
uint fetchInstanceIndex(uint i) { return instanceIndices[i]; }
GpuInstance fetchInstance(uint i) { return instances[i]; }
GpuBlendRegion fetchBlendRegion(uint i) { return blendRegions[i]; }
uint fetchBlendBrick(uint i) { return blendBricks[i]; }
uint fetchBlendCellWord(uint i) { return blendCells[i]; }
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
uint fetchBrickWord(uint i) { return brickWords[i]; }
uint fetchBrickActive(uint i) { return brickActive[i]; }
uint fetchBrickPoolWord(uint i) { return brickPool[i]; }
BvhNode fetchBrickNode(uint i) { return brickNodes[i]; }
uint fetchBrickIndex(uint i) { return brickIndices[i]; }
#ifdef MELDRT_BRICK_UPDATE_PASS
layout(set = 0, binding = BINDING_BRICK_POSES, scalar) readonly buffer BrickPoseBuffer { GpuBrickPoses brickPoses[]; };
uint fetchBrickPoseId(uint entry, uint k) { return brickPoses[entry].ids[k]; }
GpuBrickPose fetchBrickPose(uint entry, uint k) { return brickPoses[entry].poses[k]; }
#endif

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

// Whether the walk under way is a shadow ray (any hit), which sees hybrid entries through
// composition.h's shadow rule. The compute backend's single trace site sets it per ray; the rt
// intersection shaders read their ray flags instead.
bool g_shadowRay = false;

#ifdef MELDRT_SPECIALIZED_TRACE
// The contributors of the entry of g_hybridHit / of the closest SDF-only hit, gathered by its
// intersection, so the shading need not walk the proximity BVH again (render_pixel.h).
ContributorList g_contributors;
#define MELDRT_SHADING_CONTRIBUTORS(entry) g_contributors

// Compute backend (trace.comp): one shader specialised per pipeline (MELDRT_PIPELINE_OF is a
// specialization constant), so each pipeline's build holds only its own intersection: none for
// the triangle pipeline, sphere tracing for SDF-only / Hybrid-A, bricks for Hybrid-B. llvmpipe
// compiles one build holding all of them for minutes.
bool intersectProceduralEntry(uint entry, uint region, Ray worldRay, float tMin, float tMax, out float tHit) {
    tHit = tMax;
    if (MELDRT_PIPELINE_OF(frame) == PIPELINE_TRIANGLE) return false; // no SDF entries
    ContributorList list;
    if (MELDRT_PIPELINE_OF(frame) == PIPELINE_SDF) {
        if (!intersectSdfEntryList(frame, entry, worldRay, tMin, tMax, tHit, list)) return false;
        g_contributors = list;
        return true;
    }
    HybridHit h;
    bool found;
    if (MELDRT_PIPELINE_OF(frame) == PIPELINE_HYBRID_A) {
        found = intersectHybridEntryList(frame, entry, region, worldRay, tMin, tMax, g_shadowRay, tHit, h, list);
    } else {
        found = intersectBrickEntryList(frame, entry, worldRay, tMin, tMax, g_shadowRay, tHit, h, list);
    }
    if (found) {
        g_hybridHit = h;
        g_contributors = list;
    }
    return found;
}
#elif defined(MELDRT_BRICK_PIPELINE)
// The ray-tracing stages come in two builds so that none holds both intersection algorithms:
// MELDRT_BRICK_PIPELINE selects Hybrid-B's bricks (bricks.rint), otherwise sphere tracing.
bool intersectProceduralEntry(uint entry, uint region, Ray worldRay, float tMin, float tMax, out float tHit) {
    HybridHit h;
    bool found = intersectBrickEntry(frame, entry, worldRay, tMin, tMax, g_shadowRay, tHit, h);
    if (found) g_hybridHit = h;
    return found;
}
#else
bool intersectProceduralEntry(uint entry, uint region, Ray worldRay, float tMin, float tMax, out float tHit) {
    if (frame.pipeline != PIPELINE_HYBRID_A) return intersectSdfEntry(frame, entry, worldRay, tMin, tMax, tHit);
    HybridHit h;
    if (!intersectHybridEntry(frame, entry, region, worldRay, tMin, tMax, g_shadowRay, tHit, h)) return false;
    g_hybridHit = h;
    return true;
}
#endif

#endif
