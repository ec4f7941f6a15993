// Ray/box and ray/triangle tests and the two-level BVH traversal, shared by the compute backend
// (GLSL) and the CPU reference (C++), so both walk the same trees with the same arithmetic.
//
// Data-access contract. The traversal never touches buffers itself; it calls
//   BvhNode     fetchInstanceNode(uint i); // node i of the instance BVH (root = 0)
//   uint        fetchInstanceIndex(uint i); // slot i of the instance BVH's leaf array -> instance id
//   GpuInstance fetchInstance(uint i);      // instance i
//   GpuBlendRegion fetchBlendRegion(uint i); // blend region i (leaf slots with ENTRY_REGION_BIT)
//   uint fetchBlendCellWord(uint i);         // word i of the regions' cell bits (GpuBlendRegion)
//   GpuMesh     fetchMesh(uint i);          // mesh i
//   BvhNode     fetchMeshNode(uint i);      // global index into the concatenated mesh-node buffer
//   uvec3       fetchTriangle(uint i);      // global index into the reordered triangle buffer
//   vec3        fetchPosition(uint i);      // global vertex index (uvec3 entries are global)
// GLSL: the including shader defines these (over SSBOs) before including this file.
// C++: this file declares them in namespace meldrt::gpu; exactly one translation unit defines
// them (engine/accel/cpu_scene_bvh.cpp), so C++ callers go through CpuTraceScene.
//
// Mesh BVH indices are local to the mesh: node `first` is relative to GpuMesh::nodeOffset and
// leaf primitives are relative to GpuMesh::triangleOffset. The empty BVH is a single node with
// count == 0 and first == 0 (an interior node cannot name itself as child), and every ray misses it.
#ifndef MELDRT_SHARED_BVH_TRAVERSAL_H
#define MELDRT_SHARED_BVH_TRAVERSAL_H

#include "gpu_types.h"

// Keeps the GPU compiler from contracting the edge functions into FMAs: watertightness needs
// the edge shared by two triangles to evaluate to exactly opposite values (C++ does not contract).
#ifdef __cplusplus
#define BVH_PRECISE
#else
#define BVH_PRECISE precise
#endif

MELDRT_NAMESPACE_BEGIN

// Longest root-to-leaf path (in edges; a single-leaf BVH has depth 0) the builders may produce.
SHARED_CONST uint BVH_MAX_DEPTH = 48u;
// Traversal pushes at most one far child per level, so depth + 1 entries can never overflow.
SHARED_CONST uint BVH_STACK_SIZE = BVH_MAX_DEPTH + 1u;
SHARED_CONST uint BVH_INVALID_INDEX = 0xFFFFFFFFu;
// TriangleHit::triangleIndex of a hit on an SDF (procedural) entry rather than a triangle.
SHARED_CONST uint HIT_PROCEDURAL = 0xFFFFFFFEu;

struct Ray {
    vec3 origin;
    vec3 direction; // need not be unit length; t is measured in units of |direction|
};

struct TriangleHit {
    float t;            // ray parameter of the hit (tMax on a miss)
    uint instanceIndex; // BVH_INVALID_INDEX on a miss
    uint triangleIndex; // global index into the reordered triangle buffer
    vec2 barycentrics;  // weights of vertices 1 and 2, like hitAttributeEXT vec2
};

#ifdef __cplusplus
BvhNode fetchInstanceNode(uint i);
uint fetchInstanceIndex(uint i);
GpuInstance fetchInstance(uint i);
GpuBlendRegion fetchBlendRegion(uint i);
uint fetchBlendCellWord(uint i);
GpuMesh fetchMesh(uint i);
BvhNode fetchMeshNode(uint i);
uvec3 fetchTriangle(uint i);
vec3 fetchPosition(uint i);
#endif

// Below this magnitude a direction component counts as parallel to the slab planes.
SHARED_CONST float BVH_PARALLEL_EPS = 1e-37f;
// Stands in for infinity in slab intervals (finite, so no inf - inf or 0 * inf can arise).
SHARED_CONST float BVH_HUGE = 3.0e38f;

// Entries whose mask has MASK_HYBRID_PROCEDURAL are SDF volumes, not meshes: the traversal asks
// this function (defined once by every includer, see sdf_trace.h) for the first surface hit
// inside (tMin, tMax) and records it with triangleIndex = HIT_PROCEDURAL. A leaf slot with
// ENTRY_REGION_BIT is blend region `region` (fetchBlendRegion) of procedural entry `entry`: the
// same question, with the SDF work confined to the region's kept cells; otherwise region is
// NO_BLEND_REGION.
bool intersectProceduralEntry(uint entry, uint region, IN(Ray) worldRay, float tMin, float tMax, OUT(float) tHit);

// 1/d, except that parallel components map to +-1e37: 1/d would overflow to inf, and then
// 0 * inf = NaN in the slab test. Their slabs are decided separately (bvhParallelSlab).
SHARED_INLINE float bvhSafeRcp(float d) {
    if (abs(d) >= BVH_PARALLEL_EPS) return 1.0f / d;
    return d >= 0.0f ? 1e37f : -1e37f;
}

SHARED_INLINE vec3 bvhSafeInverse(IN(vec3) d) {
    return vec3(bvhSafeRcp(d.x), bvhSafeRcp(d.y), bvhSafeRcp(d.z));
}

// Widens a slab exit distance by 1 + 2*gamma(3) (Ize, "Robust BVH Ray Traversal") so that
// rounding in the box test never culls a box the triangle test would hit.
SHARED_INLINE float bvhWidenFar(float t) {
    return max(t, t * 1.0000004f);
}

// A ray parallel to a slab is inside it for all t or for none. The finite stand-in for 1/d
// cannot express that when the origin lies exactly on a slab plane ((hi - o) * 1e37 = 0 would
// end the interval at t = 0), yet such rays graze edges that the triangle test counts as hits.
SHARED_INLINE void bvhParallelSlab(float d, float o, float lo, float hi, INOUT(float) tNear, INOUT(float) tFar) {
    if (abs(d) >= BVH_PARALLEL_EPS) return;
    bool inside = o >= lo && o <= hi;
    tNear = inside ? -BVH_HUGE : BVH_HUGE;
    tFar = inside ? BVH_HUGE : -BVH_HUGE;
}

// Slab test, NaN-free for any direction (see bvhSafeRcp and bvhParallelSlab); boxes are closed,
// so a ray along a box face hits the box. tEnter = max(entry distance, tMin), used for
// near-first ordering.
SHARED_INLINE bool intersectAabb(IN(Ray) ray, IN(vec3) invDir, IN(vec3) lo, IN(vec3) hi, float tMin,
                                 float tMax, OUT(float) tEnter) {
    vec3 t0 = (lo - ray.origin) * invDir;
    vec3 t1 = (hi - ray.origin) * invDir;
    vec3 tNear = min(t0, t1);
    vec3 tFar = max(t0, t1);
    bvhParallelSlab(ray.direction.x, ray.origin.x, lo.x, hi.x, tNear.x, tFar.x);
    bvhParallelSlab(ray.direction.y, ray.origin.y, lo.y, hi.y, tNear.y, tFar.y);
    bvhParallelSlab(ray.direction.z, ray.origin.z, lo.z, hi.z, tNear.z, tFar.z);
    float tIn = max(max(tNear.x, tNear.y), max(tNear.z, tMin));
    float tOut = min(min(tFar.x, tFar.y), min(tFar.z, tMax));
    tEnter = tIn;
    return tIn <= bvhWidenFar(tOut);
}

// Per-ray constants of the box test and of the watertight triangle test (Woop, Benthin, Wald,
// "Watertight Ray/Triangle Intersection", JCGT 2013): kz is the dominant direction axis, kx/ky
// the other two (swapped for a negative kz component to keep the winding), shear = (Sx, Sy, Sz).
struct RayPrecomp {
    vec3 invDir;
    vec3 shear;
    int kx;
    int ky;
    int kz;
    bool valid; // false for a zero direction, which hits nothing
};

SHARED_INLINE RayPrecomp makeRayPrecomp(IN(Ray) ray) {
    RayPrecomp pre;
    vec3 d = ray.direction;
    vec3 ad = abs(d);
    pre.invDir = bvhSafeInverse(d);
    pre.kz = (ad.x >= ad.y && ad.x >= ad.z) ? 0 : (ad.y >= ad.z ? 1 : 2);
    pre.kx = pre.kz == 2 ? 0 : pre.kz + 1;
    pre.ky = pre.kx == 2 ? 0 : pre.kx + 1;
    if (d[pre.kz] < 0.0f) {
        int tmp = pre.kx;
        pre.kx = pre.ky;
        pre.ky = tmp;
    }
    pre.valid = d[pre.kz] != 0.0f;
    float dz = pre.valid ? d[pre.kz] : 1.0f;
    pre.shear = vec3(d[pre.kx] / dz, d[pre.ky] / dz, 1.0f / dz);
    return pre;
}

// Watertight, two-sided ray/triangle test accepting t strictly inside (tMin, tMax).
// Edge behaviour: a ray through an edge or vertex (an edge function exactly 0) counts as a hit
// for every triangle sharing it, so no ray slips between triangles that share vertices. A ray
// parallel to the triangle's plane (det == 0) and a zero-area triangle seen edge-on miss.
// No double-precision fallback for the all-zero case, so GLSL needs no shaderFloat64.
SHARED_INLINE bool intersectTrianglePre(IN(Ray) ray, IN(RayPrecomp) pre, IN(vec3) p0, IN(vec3) p1,
                                        IN(vec3) p2, float tMin, float tMax, OUT(float) t,
                                        OUT(vec2) bary) {
    t = 0.0f;
    bary = vec2(0.0f);
    if (!pre.valid) return false;
    vec3 a = p0 - ray.origin;
    vec3 b = p1 - ray.origin;
    vec3 c = p2 - ray.origin;
    // Shear and scale so the ray becomes the +z axis; then the hit test is 2D.
    BVH_PRECISE float ax = a[pre.kx] - pre.shear.x * a[pre.kz];
    BVH_PRECISE float ay = a[pre.ky] - pre.shear.y * a[pre.kz];
    BVH_PRECISE float bx = b[pre.kx] - pre.shear.x * b[pre.kz];
    BVH_PRECISE float by = b[pre.ky] - pre.shear.y * b[pre.kz];
    BVH_PRECISE float cx = c[pre.kx] - pre.shear.x * c[pre.kz];
    BVH_PRECISE float cy = c[pre.ky] - pre.shear.y * c[pre.kz];
    BVH_PRECISE float u = cx * by - cy * bx;
    BVH_PRECISE float v = ax * cy - ay * cx;
    BVH_PRECISE float w = bx * ay - by * ax;
    if ((u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f)) return false;
    float det = u + v + w;
    if (det == 0.0f) return false;
    float az = pre.shear.z * a[pre.kz];
    float bz = pre.shear.z * b[pre.kz];
    float cz = pre.shear.z * c[pre.kz];
    float tHit = (u * az + v * bz + w * cz) / det;
    if (!(tHit > tMin && tHit < tMax)) return false;
    t = tHit;
    bary = vec2(v / det, w / det);
    return true;
}

SHARED_INLINE bool intersectTriangle(IN(Ray) ray, IN(vec3) p0, IN(vec3) p1, IN(vec3) p2, float tMin,
                                     float tMax, OUT(float) t, OUT(vec2) bary) {
    return intersectTrianglePre(ray, makeRayPrecomp(ray), p0, p1, p2, tMin, tMax, t, bary);
}

// Object-space ray of an instance. The direction is deliberately not renormalised, so t means
// the same point in both spaces (as in hardware ray tracing).
SHARED_INLINE Ray transformRay(IN(mat4) objectFromWorld, IN(Ray) worldRay) {
    Ray r;
    r.origin = vec3(objectFromWorld * vec4(worldRay.origin, 1.0f));
    r.direction = vec3(objectFromWorld * vec4(worldRay.direction, 0.0f));
    return r;
}

SHARED_INLINE bool isEmptyBvhRoot(IN(BvhNode) root) {
    return root.count == 0u && root.first == 0u;
}

// Result of testing both children of an interior node: which to visit now, which to push.
struct ChildVisit {
    uint hits;      // 0, 1 or 2 children hit
    uint nearIndex; // node index (in the BVH's own numbering) of the child to visit now
    uint farIndex;  // node index of the other child when hits == 2
    float farT;     // its entry distance, to skip it once a closer hit is known
};

// The walks below read nodes at two places only (the node visited, and both children from one
// loop): on the compute backend every buffer read is a per-lane, bounds-checked load in
// llvmpipe's generated code, and its compile time grows faster than the number of those.
SHARED_INLINE ChildVisit visitChildrenBoxes(uint leftIndex, float tl, bool hl, float tr, bool hr) {
    ChildVisit visit;
    visit.hits = (hl ? 1u : 0u) + (hr ? 1u : 0u);
    if (hr && (!hl || tr < tl)) {
        visit.nearIndex = leftIndex + 1u;
        visit.farIndex = leftIndex;
        visit.farT = tl;
    } else {
        visit.nearIndex = leftIndex;
        visit.farIndex = leftIndex + 1u;
        visit.farT = tr;
    }
    return visit;
}

// The box tests of an interior node's two children, made in one loop (one read site), kept by
// name: arrays indexed by the loop counter would be local memory in llvmpipe's code.
//
// The walks below read the visited node only for its first/count: the root's own box is not
// tested (its children's boxes lie inside it and are tested instead, one step later), so the
// read of the visited node needs no bounds and llvmpipe drops those loads (6 of 8 words).
struct BvhChildTests {
    float t0;
    float t1;
    bool hit0;
    bool hit1;
};

SHARED_INLINE void storeChildTest(INOUT(BvhChildTests) tests, uint c, bool h, float t) {
    if (c == 0u) {
        tests.hit0 = h;
        tests.t0 = t;
    } else {
        tests.hit1 = h;
        tests.t1 = t;
    }
}

// Walks one mesh BVH with an object-space ray, using hit.t as the current tMax. Records closer
// hits in `hit`; with anyHit it returns at the first one.
SHARED_INLINE bool traceMeshBvh(IN(Ray) ray, IN(GpuMesh) mesh, uint instanceIndex, float tMin, bool anyHit,
                                INOUT(TriangleHit) hit) {
    RayPrecomp pre = makeRayPrecomp(ray);
    if (!pre.valid) return false;
    uint stackNode[BVH_STACK_SIZE];
    float stackT[BVH_STACK_SIZE];
    uint sp = 0u;
    bool found = false;
    bool haveNode = true;
    bool root = true;
    uint nodeIndex = 0u;
    while (haveNode) {
        BvhNode node = fetchMeshNode(mesh.nodeOffset + nodeIndex);
        if (root) { // an empty mesh (the root box is not tested: see BvhChildTests)
            if (isEmptyBvhRoot(node)) return false;
            root = false;
        }
        if (node.count == 0u) {
            BvhChildTests tests;
            SHARED_DONT_UNROLL for (uint c = 0u; c < 2u; ++c) {
                BvhNode child = fetchMeshNode(mesh.nodeOffset + node.first + c);
                float t;
                bool h = intersectAabb(ray, pre.invDir, child.lo, child.hi, tMin, hit.t, t);
                storeChildTest(tests, c, h, t);
            }
            ChildVisit visit = visitChildrenBoxes(node.first, tests.t0, tests.hit0, tests.t1, tests.hit1);
            if (visit.hits == 2u && sp < BVH_STACK_SIZE) { // the guard never fails: depth <= BVH_MAX_DEPTH
                stackNode[sp] = visit.farIndex;
                stackT[sp] = visit.farT;
                sp++;
            }
            if (visit.hits > 0u) {
                nodeIndex = visit.nearIndex;
                continue;
            }
        } else {
            for (uint k = 0u; k < node.count; ++k) {
                uint tri = mesh.triangleOffset + node.first + k;
                uvec3 idx = fetchTriangle(tri);
                float t;
                vec2 bary;
                if (intersectTrianglePre(ray, pre, fetchPosition(idx.x), fetchPosition(idx.y), fetchPosition(idx.z),
                                         tMin, hit.t, t, bary)) {
                    hit.t = t;
                    hit.instanceIndex = instanceIndex;
                    hit.triangleIndex = tri;
                    hit.barycentrics = bary;
                    found = true;
                    if (anyHit) return true;
                }
            }
        }
        haveNode = false;
        while (!haveNode && sp > 0u) { // pop, skipping nodes that start beyond the closest hit
            sp--;
            if (stackT[sp] <= bvhWidenFar(hit.t)) {
                nodeIndex = stackNode[sp];
                haveNode = true;
            }
        }
    }
    return found;
}

// Mesh entry: the ray in object space through the mesh's BVH.
SHARED_INLINE bool traceMeshEntry(IN(Ray) worldRay, uint instanceIndex, IN(GpuInstance) instance, float tMin,
                                  bool anyHit, INOUT(TriangleHit) hit) {
    Ray objectRay = transformRay(instance.objectFromWorld, worldRay);
    return traceMeshBvh(objectRay, fetchMesh(instance.meshIndex), instanceIndex, tMin, anyHit, hit);
}

// SDF entry or blend region: asks intersectProceduralEntry (see its declaration above).
SHARED_INLINE bool traceProceduralEntry(IN(Ray) worldRay, uint instanceIndex, uint region, float tMin,
                                        INOUT(TriangleHit) hit) {
    float t;
    if (!intersectProceduralEntry(instanceIndex, region, worldRay, tMin, hit.t, t)) return false;
    hit.t = t;
    hit.instanceIndex = instanceIndex;
    hit.triangleIndex = HIT_PROCEDURAL;
    hit.barycentrics = vec2(0.0f);
    return true;
}

// Tests the entries of one instance-BVH leaf: meshes and SDF volumes.
SHARED_INLINE bool traceInstanceLeaf(IN(Ray) worldRay, IN(BvhNode) leaf, float tMin, uint cullMask, bool anyHit,
                                     INOUT(TriangleHit) hit) {
    bool found = false;
    for (uint k = 0u; k < leaf.count; ++k) {
        uint slot = fetchInstanceIndex(leaf.first + k);
        uint region = (slot & ENTRY_REGION_BIT) != 0u ? slot & ~ENTRY_REGION_BIT : NO_BLEND_REGION;
        uint instanceIndex = region != NO_BLEND_REGION ? fetchBlendRegion(region).entry : slot;
        GpuInstance instance = fetchInstance(instanceIndex);
        uint mask = region != NO_BLEND_REGION ? MASK_BLEND_REGION : instance.mask;
        if ((mask & cullMask) == 0u) continue;
        bool h = region != NO_BLEND_REGION || (mask & MASK_HYBRID_PROCEDURAL) != 0u
                     ? traceProceduralEntry(worldRay, instanceIndex, region, tMin, hit)
                     : traceMeshEntry(worldRay, instanceIndex, instance, tMin, anyHit, hit);
        found = found || h;
        if (h && anyHit) return true;
    }
    return found;
}

// Tests only the mesh entries of a leaf. The hybrid pipelines look up triangles from inside an
// SDF entry's intersection, where calling back into the procedural hook would be recursion.
SHARED_INLINE bool traceTriangleLeaf(IN(Ray) worldRay, IN(BvhNode) leaf, float tMin, uint cullMask, bool anyHit,
                                     INOUT(TriangleHit) hit) {
    bool found = false;
    for (uint k = 0u; k < leaf.count; ++k) {
        uint instanceIndex = fetchInstanceIndex(leaf.first + k);
        if ((instanceIndex & ENTRY_REGION_BIT) != 0u) continue; // a blend region
        GpuInstance instance = fetchInstance(instanceIndex);
        if ((instance.mask & cullMask) == 0u || (instance.mask & MASK_HYBRID_PROCEDURAL) != 0u) continue;
        bool h = traceMeshEntry(worldRay, instanceIndex, instance, tMin, anyHit, hit);
        found = found || h;
        if (h && anyHit) return true;
    }
    return found;
}

// The instance-BVH walk, instantiated once per leaf test (GLSL has no function pointers). The
// stack guard never fails: build depth <= BVH_MAX_DEPTH. (No // comments inside the macro.)
// Walks the instance BVH in world space; hit.t starts at tMax and shrinks with each hit.
#define BVH_DEFINE_INSTANCE_WALK(WALK, LEAF) \
SHARED_INLINE bool WALK(IN(Ray) worldRay, float tMin, float tMax, uint cullMask, bool anyHit, \
                                  OUT(TriangleHit) hit) { \
    hit.t = tMax; \
    hit.instanceIndex = BVH_INVALID_INDEX; \
    hit.triangleIndex = BVH_INVALID_INDEX; \
    hit.barycentrics = vec2(0.0f); \
    vec3 invDir = bvhSafeInverse(worldRay.direction); \
    uint stackNode[BVH_STACK_SIZE]; \
    float stackT[BVH_STACK_SIZE]; \
    uint sp = 0u; \
    bool found = false; \
    bool haveNode = true; \
    bool root = true; \
    uint nodeIndex = 0u; \
    while (haveNode) { \
        BvhNode node = fetchInstanceNode(nodeIndex); \
        if (root) { \
            if (isEmptyBvhRoot(node)) return false; \
            root = false; \
        } \
        if (node.count == 0u) { \
            BvhChildTests tests; \
            SHARED_DONT_UNROLL for (uint c = 0u; c < 2u; ++c) { \
                BvhNode child = fetchInstanceNode(node.first + c); \
                float t; \
                bool h = intersectAabb(worldRay, invDir, child.lo, child.hi, tMin, hit.t, t); \
                storeChildTest(tests, c, h, t); \
            } \
            ChildVisit visit = visitChildrenBoxes(node.first, tests.t0, tests.hit0, tests.t1, tests.hit1); \
            if (visit.hits == 2u && sp < BVH_STACK_SIZE) { \
                stackNode[sp] = visit.farIndex; \
                stackT[sp] = visit.farT; \
                sp++; \
            } \
            if (visit.hits > 0u) { \
                nodeIndex = visit.nearIndex; \
                continue; \
            } \
        } else if (LEAF(worldRay, node, tMin, cullMask, anyHit, hit)) { \
            found = true; \
            if (anyHit) return true; \
        } \
        haveNode = false; \
        while (!haveNode && sp > 0u) { \
            sp--; \
            if (stackT[sp] <= bvhWidenFar(hit.t)) { \
                nodeIndex = stackNode[sp]; \
                haveNode = true; \
            } \
        } \
    } \
    return found; \
}

BVH_DEFINE_INSTANCE_WALK(traceInstances, traceInstanceLeaf)
BVH_DEFINE_INSTANCE_WALK(traceTriangleInstances, traceTriangleLeaf)

// Closest hit over all instances whose mask shares a bit with cullMask, t in (tMin, tMax).
SHARED_INLINE bool traceClosest(IN(Ray) worldRay, float tMin, float tMax, uint cullMask, OUT(TriangleHit) hit) {
    return traceInstances(worldRay, tMin, tMax, cullMask, false, hit);
}

// Closest triangle hit over the mesh entries only (SDF entries are skipped, not intersected).
SHARED_INLINE bool traceTrianglesClosest(IN(Ray) worldRay, float tMin, float tMax, uint cullMask, OUT(TriangleHit) hit) {
    return traceTriangleInstances(worldRay, tMin, tMax, cullMask, false, hit);
}

// Any hit in (tMin, tMax) (shadow rays); stops at the first triangle found.
SHARED_INLINE bool traceAny(IN(Ray) worldRay, float tMin, float tMax, uint cullMask) {
    TriangleHit ignored;
    return traceInstances(worldRay, tMin, tMax, cullMask, true, ignored);
}

MELDRT_NAMESPACE_END

#endif
