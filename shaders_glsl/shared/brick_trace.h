// Hybrid-B (thesis 3.4, after Soederlund, Evans and Akenine-Moeller 2022): the blended field of
// each instance is stored in bricks of 10^3 texels (9^3 voxels) near its surface; a ray entering
// a brick walks its voxels with a 3D DDA and solves the trilinear cubic (voxel_cubic.h) in the
// first voxel whose corners change sign. Shared by the update pass (brick_update.comp), the rt
// intersection shader, the compute backend's brick-BVH walk and the C++ reference.
//
// Storage. Bricks are per object (GpuBrick, object space, shared by its instances); the values
// are per (instance, brick) through one indirection, the slot table: entry e's brick b reads
// slot fetchBrickSlot(inst.brickSlotOffset + b - firstBrick). A slot holds the 8-bit distances
// (voxel units) of the texels that the trace reads, the corners of its voxels that can hold a
// root, in blocks of the brick pool, and the box of those voxels (gpu_types.h), plus one active
// word.
// Normals are computed at the hit (brickSurface).
// Thesis scheme: bricks that no other instance reaches share their object's "base" slot (the
// unblended field). Selective scheme: only bricks of the blend regions have a slot at all (see
// engine/frame/brick_schedule.h).
//
// Active word of a slot: bit 0 = its texels hold both signs; bits 8.. = number of blend
// contributors the texels were computed from (1: the unblended field, so the blend cannot have
// moved the surface there).
//
// The includer defines, besides what sdf_trace.h and hybrid.h need:
//   GpuBrickObject fetchBrickObject(uint objectIndex);
//   GpuBrick fetchBrick(uint brick);
//   uint fetchBrickSlot(uint i);
//   uint fetchBrickWord(uint i);     // word i of the slot headers
//   uint fetchBrickPoolWord(uint i); // word i of the brick pool
//   uint fetchBrickActive(uint slot);
//   BvhNode fetchBrickNode(uint i);   // compute backend / C++ only
//   uint fetchBrickIndex(uint i);
#ifndef MELDRT_SHARED_BRICK_TRACE_H
#define MELDRT_SHARED_BRICK_TRACE_H

#include "brick_layout.h"
#include "hybrid.h"
#include "voxel_cubic.h"

MELDRT_NAMESPACE_BEGIN

#ifdef __cplusplus
GpuBrickObject fetchBrickObject(uint objectIndex);
GpuBrick fetchBrick(uint brick);
uint fetchBrickSlot(uint i);
uint fetchBrickActive(uint slot);
BvhNode fetchBrickNode(uint i);
uint fetchBrickIndex(uint i);
#endif

// Brick-BVH walk stack (median/SAH trees over <= 2^20 bricks stay far below this depth).
SHARED_CONST uint BRICK_BVH_STACK_SIZE = 32u;

// Slot of entry `entry`'s brick `brick`.
SHARED_INLINE uint brickSlotOf(IN(GpuInstance) inst, IN(GpuBrickObject) bo, uint brick) {
    return fetchBrickSlot(inst.brickSlotOffset + brick - bo.firstBrick);
}

// Clips [tIn, tOut] to the part of the ray o + t d inside the box [lo, hi] (brick-voxel space);
// false if none is left.
SHARED_INLINE bool clipToVoxelBox(IN(vec3) o, IN(vec3) d, IN(vec3) lo, IN(vec3) hi, INOUT(float) tIn,
                                  INOUT(float) tOut) {
    vec3 invDir = bvhSafeInverse(d);
    vec3 ta = (lo - o) * invDir;
    vec3 tb = (hi - o) * invDir;
    vec3 tNear = min(ta, tb);
    vec3 tFar = max(ta, tb);
    bvhParallelSlab(d.x, o.x, lo.x, hi.x, tNear.x, tFar.x);
    bvhParallelSlab(d.y, o.y, lo.y, hi.y, tNear.y, tFar.y);
    bvhParallelSlab(d.z, o.z, lo.z, hi.z, tNear.z, tFar.z);
    tIn = max(max(tNear.x, tNear.y), max(tNear.z, tIn));
    tOut = min(min(tFar.x, tFar.y), min(tFar.z, tOut));
    return tIn <= tOut;
}

// The ray in brick-voxel space ([0, 9]^3 is the brick), not renormalised, so its t is the world
// ray's t; and the segment of [tMin, tMax] inside the brick.
SHARED_INLINE bool brickSegment(IN(GpuInstance) inst, IN(GpuBrickObject) bo, IN(GpuBrick) b, IN(Ray) worldRay,
                                float tMin, float tMax, OUT(vec3) o, OUT(vec3) d, OUT(float) tIn, OUT(float) tOut) {
    Ray objectRay = transformRay(inst.objectFromWorld, worldRay);
    float invVoxel = 1.0f / bo.voxelSize;
    o = (objectRay.origin - b.lo) * invVoxel;
    d = objectRay.direction * invVoxel;
    tIn = tMin;
    tOut = tMax;
    return clipToVoxelBox(o, d, vec3(0.0f), vec3(float(BRICK_VOXELS)), tIn, tOut);
}

// First surface point of a slot's trilinear field along the ray on [tMin, tMax] (world t).
// entering: only roots where the ray enters the solid count (a shadow ray leaving the solid it
// starts in, see composition.h); a voxel whose first root is an exit is passed over.
SHARED_INLINE bool traceBrickSlot(IN(GpuInstance) inst, IN(GpuBrickObject) bo, IN(GpuBrick) b, uint slot,
                                  IN(Ray) worldRay, float tMin, float tMax, bool entering, OUT(float) tHit) {
    tHit = tMax;
    vec3 o;
    vec3 d;
    float tIn;
    float tOut;
    if (!brickSegment(inst, bo, b, worldRay, tMin, tMax, o, d, tIn, tOut)) return false;
    // Only voxels of the surface box can hold a root (the update pass applies the per-voxel test
    // below to the same stored values): clip the walk to it, or skip the brick.
    uint boxWord = fetchBrickWord(slot * BRICK_SLOT_WORDS + BRICK_BOX_WORD);
    if (boxWord == BRICK_BOX_EMPTY) return false;
    uvec3 boxLo;
    uvec3 boxHi;
    brickUnpackBox(boxWord, boxLo, boxHi);
    if (!clipToVoxelBox(o, d, vec3(boxLo), vec3(boxHi + uvec3(1u)), tIn, tOut)) return false;
    BrickSlotView view = brickSlotView(slot);
    vec3 invDir = bvhSafeInverse(d);
    ivec3 cellLo = ivec3(boxLo);
    ivec3 cellHi = ivec3(boxHi);
    // DDA over the box's voxels, starting in the one holding the entry point.
    vec3 pIn = o + tIn * d;
    ivec3 cell = clamp(ivec3(floor(pIn)), cellLo, cellHi);
    ivec3 stepDir = ivec3(d.x > 0.0f ? 1 : -1, d.y > 0.0f ? 1 : -1, d.z > 0.0f ? 1 : -1);
    vec3 tDelta = abs(invDir);
    vec3 nextBoundary = vec3(cell) + max(vec3(stepDir), vec3(0.0f));
    vec3 tNext = (nextBoundary - o) * invDir;
    if (abs(d.x) < BVH_PARALLEL_EPS) tNext.x = BVH_HUGE;
    if (abs(d.y) < BVH_PARALLEL_EPS) tNext.y = BVH_HUGE;
    if (abs(d.z) < BVH_PARALLEL_EPS) tNext.z = BVH_HUGE;
    float tCell = tIn;
    // The bound comes from the buffer: with the constant, llvmpipe unrolls the DDA with the
    // cubic solve inside it and compiles for minutes.
    int maxSteps = min(int(bo.ddaMaxSteps), BRICK_DDA_MAX_STEPS);
    for (int i = 0; i < maxSteps; ++i) {
        float tCellOut = min(min(min(tNext.x, tNext.y), tNext.z), tOut);
        vec4 lo = vec4(1.0f);
        vec4 hi = vec4(1.0f);
        // A voxel without all its corners stored cannot hold a root (brickVoxelStored).
        bool stored = brickVoxelStored(view, uvec3(cell));
        if (stored) brickVoxelCorners(view, uvec3(cell), lo, hi);
        float vmin = min(min(min(lo.x, lo.y), min(lo.z, lo.w)), min(min(hi.x, hi.y), min(hi.z, hi.w)));
        float vmax = max(max(max(lo.x, lo.y), max(lo.z, lo.w)), max(max(hi.x, hi.y), max(hi.z, hi.w)));
        if (stored && vmin <= VOXEL_CUBIC_ZERO_EPS && vmax >= -VOXEL_CUBIC_ZERO_EPS) {
            // Re-centre the cubic on the cell entry: the weights stay convex inside the voxel.
            vec3 local = o + tCell * d - vec3(cell);
            vec4 c = voxelCubicCoefficients(lo, hi, local, d);
            float tr;
            if (voxelFirstRoot(c, 0.0f, tCellOut - tCell, tr) && !(entering && voxelCubicSlope(c, tr) > 0.0f)) {
                tHit = tCell + tr;
                return true;
            }
        }
        if (tCellOut >= tOut) break;
        // Step across the nearest cell boundary.
        if (tNext.x <= tNext.y && tNext.x <= tNext.z) {
            cell.x += stepDir.x;
            tNext.x += tDelta.x;
        } else if (tNext.y <= tNext.z) {
            cell.y += stepDir.y;
            tNext.y += tDelta.y;
        } else {
            cell.z += stepDir.z;
            tNext.z += tDelta.z;
        }
        if (any(lessThan(cell, cellLo)) || any(greaterThan(cell, cellHi))) break;
        tCell = tCellOut;
    }
    return false;
}

// World-space unit gradient of a slot's trilinear field at a root at object point pObject (the
// field's true surface normal there; at a root reached from outside it faces the ray); zero if
// no stored voxel holds the point.
SHARED_INLINE vec3 brickGradient(IN(GpuInstance) inst, IN(GpuBrickObject) bo, IN(GpuBrick) b, uint slot, IN(vec3) pObject) {
    vec3 q = (pObject - b.lo) / bo.voxelSize;
    ivec3 cell = clamp(ivec3(floor(q)), ivec3(0), ivec3(int(BRICK_VOXELS) - 1));
    BrickSlotView view = brickSlotView(slot);
    if (!brickVoxelStored(view, uvec3(cell))) {
        // A root on a face between voxels can round into the neighbour of the voxel that holds
        // it; that voxel's corners are stored. Try the neighbours across the faces near q.
        vec3 f = q - vec3(cell);
        ivec3 across = ivec3(f.x < 0.5f ? -1 : 1, f.y < 0.5f ? -1 : 1, f.z < 0.5f ? -1 : 1);
        bvec3 near = lessThan(min(f, vec3(1.0f) - f), vec3(0.01f));
        bool found = false;
        for (uint k = 1u; k < 8u && !found; ++k) {
            bvec3 flip = bvec3((k & 1u) != 0u, (k & 2u) != 0u, (k & 4u) != 0u);
            if ((flip.x && !near.x) || (flip.y && !near.y) || (flip.z && !near.z)) continue;
            ivec3 c = cell + ivec3(flip.x ? across.x : 0, flip.y ? across.y : 0, flip.z ? across.z : 0);
            if (any(lessThan(c, ivec3(0))) || any(greaterThan(c, ivec3(int(BRICK_VOXELS) - 1)))) continue;
            if (brickVoxelStored(view, uvec3(c))) {
                cell = c;
                found = true;
            }
        }
        if (!found) return vec3(0.0f);
    }
    vec4 lo;
    vec4 hi;
    brickVoxelCorners(view, uvec3(cell), lo, hi);
    vec3 g = voxelTrilinearGradient(lo, hi, clamp(q - vec3(cell), vec3(0.0f), vec3(1.0f)));
    return sdfSafeNormalize(mat3(inst.worldFromObject) * g, vec3(0.0f, 1.0f, 0.0f));
}

// One brick of one entry, as the intersection program sees it. pipeline PIPELINE_HYBRID_B_SDF:
// the brick field alone. PIPELINE_HYBRID_B: the brick's first root and the entry's nearest
// hybrid triangle, composed as in Hybrid-A (hybrid.h). An inactive brick that holds no
// triangles is rejected at once; one that holds triangles still reports the triangle, so thin
// mesh parts the coarse field misses are not lost.
// haveList: list holds the entry's contributors (the compute walk gathers them once per entry);
// otherwise they are fetched here where needed (MELDRT_ENTRY_CONTRIBUTORS).
// shadow: a shadow ray (any hit), which sees the composed surface point by point as in Hybrid-A
// (composition.h), inside this brick; h then only holds t.
SHARED_INLINE bool intersectBrickList(IN(FrameConstants) fc, uint entry, uint brick, IN(Ray) worldRay, float tMin,
                                      float tMax, bool shadow, OUT(float) tHit, OUT(HybridHit) h,
                                      IN(ContributorList) list, bool haveList) {
    tHit = tMax;
    h = emptyHybridHit(tMax);
    GpuInstance inst = fetchInstance(entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    GpuBrick b = fetchBrick(brick);
    uint slot = brickSlotOf(inst, bo, brick);
    // Selective scheme: a brick outside the blend regions has no slot; the triangles are there.
    if ((fc.flags & FRAME_FLAG_BLEND_BRICKS) != 0u && slot == NO_BLEND_REGION) return false;
    uint activeWord = fetchBrickActive(slot);
    bool isActive = (activeWord & BRICK_ACTIVE_BIT) != 0u;
    bool holdsTriangles = (b.flags & BRICK_FLAG_TRIANGLES) != 0u;
    h.brick = brick;
    // Bricks can reach a little past the entry's padded box (the lattice is rounded up to whole
    // bricks); like Hybrid-A, roots and triangles count only inside that box.
    float t0;
    float t1;
    if (!clipToSdfEntry(inst, fc.blendRadius, worldRay, tMin, RAY_TMAX, t0, t1)) return false;
    if (MELDRT_PIPELINE_OF(fc) == PIPELINE_HYBRID_B_SDF) {
        float tS;
        if (!isActive || !traceBrickSlot(inst, bo, b, slot, worldRay, t0, min(t1, tMax), shadow, tS)) return false;
        tHit = tS;
        h.t = tS;
        h.alpha = 1.0f;
        h.tSdf = tS;
        return true;
    }
    if (!isActive && !holdsTriangles) return false;
    // As in Hybrid-A, both candidates come from segments that do not depend on tMax (the
    // closest hit so far differs between backends' traversal orders). The selective scheme's
    // root search stops at tMax, as a Hybrid-A region's march does (hybrid.h): a composite with
    // its root past tMax lies past tMax or behind the triangle candidate, which the ray sees
    // directly, so it cannot win in any order.
    bool selective = (fc.flags & FRAME_FLAG_BLEND_BRICKS) != 0u;
    float tS = RAY_TMAX;
    bool sdfValid = isActive && (!selective || t0 <= tMax) &&
                    traceBrickSlot(inst, bo, b, slot, worldRay, t0, selective ? min(t1, tMax) : t1, shadow, tS);
    if (!sdfValid && !holdsTriangles) return false;
    // Selective scheme: the hybrid triangles are in both ray masks and seen directly, so a brick
    // without a root of its own would only report one of them again: no triangle lookup.
    if (!sdfValid && selective) return false;
    // The brick reports only results inside itself (below), so without a root of its own it
    // can only report a triangle inside it: look there alone, a much shorter query. A shadow
    // ray judges each triangle by itself, so it too looks inside the brick only.
    vec3 o;
    vec3 d;
    float tIn;
    float tOut;
    if (!brickSegment(inst, bo, b, worldRay, tMin, RAY_TMAX, o, d, tIn, tOut)) return false;
    float slack = 1e-5f * max(1.0f, abs(tOut));
    bool local = !sdfValid || shadow;
    float triFrom = local ? max(t0, tIn - slack) : t0;
    Candidate sdf;
    sdf.valid = sdfValid;
    sdf.t = tS;
    // The candidate's normal is left zero: a HybridHit keeps no normal (brickSurface shades).
    sdf.normal = vec3(0.0f);
    sdf.color = vec3(0.0f);
    float influence = 0.0f;
    float triInfluence = 0.0f;
    // Texels computed from the instance alone: the blend cannot have moved this surface.
    bool blends = (activeWord >> BRICK_CONTRIBUTOR_SHIFT) > 1u;
    ContributorList contributors = list;
    if (blends && !haveList && (sdfValid || shadow)) contributors = MELDRT_ENTRY_CONTRIBUTORS(entry);
    TriangleHit tri;
    tri.t = RAY_TMAX;
    bool triValid = false;
    // k = 0: the influence at the root; k = 1: the triangle lookup, then for shadow rays the
    // influence at the triangle. One call site each of the blended field and the lookup (each
    // call of the lookup is a whole inlined BVH walk). With the root's gate fully open, a primary
    // ray's lookup stops a little past root + compositionUpper (hybridTriangleReach).
    SHARED_DONT_UNROLL for (uint k = 0u; k < 2u; ++k) {
        if (k == 1u) {
            if (shadow && shadowSeesHybridTriangles(fc)) break; // the root alone (hybrid.h)
            // Selective scheme, primary ray: the root is composed only if it is the ray's
            // closest hit (deferRoot, hybrid.h).
            if (selective && !shadow) return deferRoot(fc, tS, influence, tMin, tMax, tHit, h);
            float triTo = local ? min(t1, tOut + slack) : hybridTriangleReach(fc, tS, influence, t1);
            triValid = backendHybridTriangle(worldRay, triFrom, triTo, tri);
            if (!shadow) break;
        }
        if (!blends || !(k == 0u ? sdfValid : triValid)) continue;
        vec3 p = worldRay.origin + (k == 0u ? tS : tri.t) * worldRay.direction;
        float inf = blendInfluence(evalBlendedField(p, contributors, fc.blendOperator, fc.blendRadius, false));
        if (k == 0u) influence = inf;
        else triInfluence = inf;
    }
    if (!sdfValid && !triValid) return false;
    if (shadow) {
        bool sdfCounts = sdfValid && shadowSdfCounts(influence, fc.compositionLower);
        bool triCounts = triValid && shadowTriangleCounts(triInfluence, fc.compositionLower, fc.compositionUpper);
        float t = triCounts && (!sdfCounts || tri.t < tS) ? tri.t : tS;
        if (!(sdfCounts || triCounts) || !(t < tMax) || !(t >= tMin)) return false;
        if (t < tIn - slack || t > tOut + slack) return false; // each brick judges its own part
        tHit = t;
        h.t = t;
        return true;
    }
    Composite c = composeHit(triangleCandidate(worldRay, triValid, tri), sdf, influence, fc.compositionLower,
                             fc.compositionUpper);
    if (!c.valid || !(c.t < tMax) || !(c.t >= tMin)) return false;
    // A brick reports what lies in it or past it, never before it. Past it: the composite lies
    // between the root and the triangle, and with the triangle further on it can lie past the
    // brick's exit, where the brick that holds it has no root of its own (or no slot) and would
    // report the bare triangle; the ray would then show that triangle buried under the blended
    // surface, dark since its shadow ray hits that surface. Before it: a traversal that has
    // found a closer hit may skip this brick, depending on its order. So the closest composite
    // m comes from a brick the ray enters at or before m, which every traversal visits (the
    // closest hit so far never drops below m): the result is the same in both backends.
    if (c.t < tIn - slack) return false;
    tHit = c.t;
    setHybridHit(c, tS, triValid, tri, h);
    return true;
}

SHARED_INLINE bool intersectBrick(IN(FrameConstants) fc, uint entry, uint brick, IN(Ray) worldRay, float tMin,
                                  float tMax, bool shadow, OUT(float) tHit, OUT(HybridHit) h) {
    ContributorList none;
    none.count = 0u;
    none.overflow = 0u;
    return intersectBrickList(fc, entry, brick, worldRay, tMin, tMax, shadow, tHit, h, none, false);
}

// Compute backend / C++: every brick of the entry's object that the ray's box test reaches,
// through the object's brick BVH (object space), keeping the closest accepted result. With
// FRAME_FLAG_ENTRY_BRICK_TREES (compute, selective scheme) the walk is the entry's own tree of
// its slotted bricks instead (EntryBrickTrees, brick_schedule.h), named by its record: the same
// bricks that have a slot, without the walk through those that have none.
// The entry's contributors are read once, at the first brick the walk meets that has a slot
// (list: for the shading too): an entry whose walk meets none, as every isolated instance's in
// the selective scheme, gathers nothing.
SHARED_INLINE bool intersectBrickEntryList(IN(FrameConstants) fc, uint entry, IN(Ray) worldRay, float tMin, float tMax,
                                           bool shadow, OUT(float) tHit, OUT(HybridHit) best, OUT(ContributorList) list) {
    tHit = tMax;
    best = emptyHybridHit(tMax);
    list.count = 0u;
    list.overflow = 0u;
    GpuInstance inst = fetchInstance(entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    if (bo.brickCount == 0u) return false;
    bool selective = (fc.flags & FRAME_FLAG_BLEND_BRICKS) != 0u;
    bool ownTree = (fc.flags & FRAME_FLAG_ENTRY_BRICK_TREES) != 0u;
    uint nodeBase = bo.nodeOffset;
    uint indexBase = bo.indexOffset;
    if (ownTree) {
        uint record = fetchBlendBrick(entry) + ENTRY_RECORD_LIST_WORDS;
        nodeBase = fetchBlendBrick(record);
        indexBase = fetchBlendBrick(record + 1u);
        if (nodeBase == NO_BLEND_REGION) return false; // no slotted brick: the entry is its triangles
    }
    Ray objectRay = transformRay(inst.objectFromWorld, worldRay);
    vec3 invDir = bvhSafeInverse(objectRay.direction);
    uint stack[BRICK_BVH_STACK_SIZE];
    uint sp = 0u;
    stack[sp++] = nodeBase;
    bool found = false;
    bool haveList = false;
    while (sp > 0u) {
        BvhNode node = fetchBrickNode(stack[--sp]);
        float tEnter;
        if (!intersectAabb(objectRay, invDir, node.lo, node.hi, tMin, bvhWidenFar(tHit), tEnter)) continue;
        if (node.count == 0u) {
            if (sp + 2u > BRICK_BVH_STACK_SIZE) continue; // cannot happen for the trees we build
            stack[sp++] = nodeBase + node.first + 1u;
            stack[sp++] = nodeBase + node.first;
            continue;
        }
        for (uint k = 0u; k < node.count; ++k) {
            uint brick = bo.firstBrick + fetchBrickIndex(indexBase + node.first + k);
            // Selective scheme: a slotless brick is the triangles' (one read, not a brick's setup);
            // an entry's own tree holds slotted bricks only.
            if (selective && !ownTree && fetchBrickSlot(inst.brickSlotOffset + brick - bo.firstBrick) == NO_BLEND_REGION)
                continue;
            if (!haveList) {
                list = MELDRT_ENTRY_CONTRIBUTORS(entry);
                haveList = true;
            }
            float t;
            HybridHit h;
            if (intersectBrickList(fc, entry, brick, worldRay, tMin, tHit, shadow, t, h, list, true)) {
                tHit = t;
                best = h;
                found = true;
            }
        }
    }
    return found;
}

SHARED_INLINE bool intersectBrickEntry(IN(FrameConstants) fc, uint entry, IN(Ray) worldRay, float tMin, float tMax,
                                       bool shadow, OUT(float) tHit, OUT(HybridHit) best) {
    ContributorList list;
    return intersectBrickEntryList(fc, entry, worldRay, tMin, tMax, shadow, tHit, best, list);
}

// Shaded surface of a Hybrid-B result at the SDF hit: the geometric normal is the trilinear
// gradient of the brick (the surface the ray hit), the shading normal and colour are the blended
// field's there (as Hybrid-A shades), mixed with the triangle's by alpha as in hybridSurface.
// The field is evaluated once here for the colour anyway, so its normal costs no brick reads.
// tri and list (the entry's contributors): as for hybridSurface.
SHARED_INLINE SurfacePoint brickSurface(IN(FrameConstants) fc, IN(Ray) ray, uint entry, IN(HybridHit) h,
                                        IN(SurfacePoint) tri, IN(ContributorList) list) {
    GpuInstance inst = fetchInstance(entry);
    GpuBrickObject bo = fetchBrickObject(inst.objectIndex);
    GpuBrick b = fetchBrick(h.brick);
    SurfacePoint s;
    s.position = ray.origin + h.tSdf * ray.direction;
    uint slot = brickSlotOf(inst, bo, h.brick);
    vec3 pObject = vec3(inst.objectFromWorld * vec4(s.position, 1.0f));
    s.geometricNormal = brickGradient(inst, bo, b, slot, pObject);
    FieldSample field = evalBlendedField(s.position, list, fc.blendOperator, fc.blendRadius, false);
    if (s.geometricNormal == vec3(0.0f)) s.geometricNormal = field.normal; // no stored voxel there
    s.shadingNormal = field.normal;
    // Where the brick's surface and the field's differ in direction (sharp edges, thin parts),
    // the field's normal can turn away from the viewer (dark dots along silhouettes); the
    // brick's own gradient cannot.
    if (dot(s.shadingNormal, ray.direction) > 0.0f) s.shadingNormal = s.geometricNormal;
    s.albedo = field.color;
    if (!hybridMixesTriangle(h)) {
        s.position = ray.origin + h.t * ray.direction;
        return s;
    }
    return hybridMix(ray, h, tri, s);
}

MELDRT_NAMESPACE_END

#endif
