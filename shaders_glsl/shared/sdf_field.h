// Object fields (dense grids and primitives) and the blended world-space field of a contributor
// list (thesis 3.2.1), shared by GLSL and C++.
//
// Data-access contract. Nothing here touches buffers; it calls
//   float        fetchGridValue(uint i);          // value i of the concatenated grid buffer
//   GpuSdfObject fetchSdfObject(uint objectIndex); // field description of a scene object
//   GpuInstance  fetchInstance(uint i);           // instance i (same function as bvh_traversal.h)
// plus those of proximity.h (included for ContributorList). GLSL: the including shader defines
// them first. C++: declared here in namespace meldrt::gpu; fetchInstance is defined in
// engine/accel/cpu_scene_bvh.cpp (CpuTraceScene::Bind), the others in engine/sdf/cpu_sdf_data.cpp
// (CpuSdfData::Bind); both scopes must be active while these functions run.
#ifndef MELDRT_SHARED_SDF_FIELD_H
#define MELDRT_SHARED_SDF_FIELD_H

#include "gpu_types.h"
#include "proximity.h"
#include "sdf_blend.h"
#include "sdf_primitives.h"

MELDRT_NAMESPACE_BEGIN

#ifdef __cplusplus
float fetchGridValue(uint i);
GpuSdfObject fetchSdfObject(uint objectIndex);
GpuInstance fetchInstance(uint i);
#endif

SHARED_INLINE float gridValueAt(uint offset, uint n, uint x, uint y, uint z) {
    return fetchGridValue(offset + (z * n + y) * n + x);
}

// Trilinear interpolation between voxel centres; q must lie within the span of the centres.
SHARED_INLINE float sampleGridInside(uint offset, uint n, IN(vec3) q) {
    if (n == 1u) return fetchGridValue(offset);
    // Voxel coordinates: centre i (at -0.5 + (i + 0.5) / n) maps to g = i.
    vec3 g = clamp((q + 0.5f) * float(n) - 0.5f, vec3(0.0f), vec3(float(n - 1u)));
    // g >= 0 after the clamp, where truncation is the floor (which baseline x86-64 C++ calls
    // out of line: this runs at every sample of the CPU forms too).
    uint x = min(uint(g.x), n - 2u);
    uint y = min(uint(g.y), n - 2u);
    uint z = min(uint(g.z), n - 2u);
    vec3 f = g - vec3(float(x), float(y), float(z));
    // Straight-line reads: this runs at every sphere-tracing step, and a loop of reads here cost
    // run time without making llvmpipe's compile measurably shorter.
    float c00 = mix(gridValueAt(offset, n, x, y, z), gridValueAt(offset, n, x + 1u, y, z), f.x);
    float c10 = mix(gridValueAt(offset, n, x, y + 1u, z), gridValueAt(offset, n, x + 1u, y + 1u, z), f.x);
    float c01 = mix(gridValueAt(offset, n, x, y, z + 1u), gridValueAt(offset, n, x + 1u, y, z + 1u), f.x);
    float c11 = mix(gridValueAt(offset, n, x, y + 1u, z + 1u), gridValueAt(offset, n, x + 1u, y + 1u, z + 1u), f.x);
    return mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
}

// Grid of resolution n whose values start at `offset` (layout: GpuSdfObject), at object-space p.
// Inside the span of voxel centres: trilinear interpolation. Outside it, with q = p clamped to
// the span: max(distance from p to the cube [-0.4, 0.4]^3, value(q) - |p - q|). Both terms are
// lower bounds of the true distance: the surface lies inside that cube, and distance is
// 1-Lipschitz. Both are continuous in p, and at the span boundary (p = q) the result equals the
// interpolated value whenever that is >= the cube distance, which holds for true distances
// (they exceed the cube distance outside it, and trilinear interpolation of the convex cube
// distance lies above it); so for such grids the field is continuous across the boundary.
// n == 0 (no grid): SDF_FAR_DISTANCE.
SHARED_INLINE float sampleGrid(uint offset, uint n, IN(vec3) p) {
    if (n == 0u) return SDF_FAR_DISTANCE;
    float hi = 0.5f - 0.5f / float(n);
    vec3 q = clamp(p, vec3(-hi), vec3(hi));
    float v = sampleGridInside(offset, n, q);
    if (q == p) return v;
    return max(sdfBoxDistance(p, vec3(MODEL_HALF_EXTENT)), v - length(p - q));
}

// The grid an object is sampled on: the fine one when asked for and present, else the coarse.
SHARED_INLINE uvec2 selectGrid(IN(GpuSdfObject) obj, bool fine) {
    if (fine && obj.fineResolution > 0u) return uvec2(obj.fineOffset, obj.fineResolution);
    return uvec2(obj.coarseOffset, obj.coarseResolution);
}

SHARED_INLINE float objectFieldDistance(IN(GpuSdfObject) obj, IN(vec3) pObject, bool fine) {
    if (obj.kind != SDF_KIND_GRID) return sdfPrimitive(obj.kind, pObject); // NONE: far
    uvec2 grid = selectGrid(obj, fine);
    return sampleGrid(grid.x, grid.y, pObject);
}

// Primitives: exact normal. Grids: central differences with a one-voxel step on the selected
// grid; where they vanish (flat plateaus of band-limited grids), the direction away from the
// object centre.
SHARED_INLINE vec3 objectFieldNormal(IN(GpuSdfObject) obj, IN(vec3) pObject, bool fine) {
    if (obj.kind != SDF_KIND_GRID) return sdfPrimitiveNormal(obj.kind, pObject);
    uvec2 grid = selectGrid(obj, fine);
    vec3 fallback = sdfSafeNormalize(pObject, vec3(0.0f, 1.0f, 0.0f));
    if (grid.y == 0u) return fallback;
    float h = 1.0f / float(grid.y);
    vec3 dx = vec3(h, 0.0f, 0.0f);
    vec3 dy = vec3(0.0f, h, 0.0f);
    vec3 dz = vec3(0.0f, 0.0f, h);
    // Samples at pObject + dx, - dx, + dy, - dy, + dz, - dz, from one (inlined) call site.
    float v[6];
    SHARED_DONT_UNROLL for (uint i = 0u; i < 6u; ++i) {
        vec3 step = i < 2u ? dx : (i < 4u ? dy : dz);
        v[i] = sampleGrid(grid.x, grid.y, (i & 1u) == 0u ? pObject + step : pObject - step);
    }
    vec3 g = vec3(v[0] - v[1], v[2] - v[3], v[4] - v[5]);
    return sdfSafeNormalize(g, fallback);
}

SHARED_INLINE float objectDistance(uint objectIndex, IN(vec3) pObject, bool fine) {
    return objectFieldDistance(fetchSdfObject(objectIndex), pObject, fine);
}

SHARED_INLINE vec3 objectNormal(uint objectIndex, IN(vec3) pObject, bool fine) {
    return objectFieldNormal(fetchSdfObject(objectIndex), pObject, fine);
}

SHARED_INLINE vec3 instanceObjectPoint(IN(GpuInstance) inst, IN(vec3) pWorld) {
    return vec3(inst.objectFromWorld * vec4(pWorld, 1.0f));
}

// World distance of one contributor: object distance scaled back by the uniform scale.
SHARED_INLINE float contributorDistance(IN(GpuInstance) inst, IN(GpuSdfObject) obj, IN(vec3) pObject, bool fine) {
    return objectFieldDistance(obj, pObject, fine) * inst.scale;
}

// Whether the next contributor, whose world distance is at least lowerBound, would leave a blend
// whose running value is runningDistance (quadratic: the blend so far; LSE: the minimum so far)
// and whose nearest contributor is at `nearest` exactly as it is, so it need not be sampled:
// quadratic: a fold at least the radius above the running value is a hard minimum that keeps it
// (smoothMinQuadratic's term is 0 and its weights 1 and 0, bit for bit); LSE: a term at least
// the reach lseReach(radius) above the running minimum is at least that far above the final
// minimum too, and its weight is exactly 0 (sdf_blend.h), so leaving it out changes no bit.
// Not above the nearest distance either, so that stays too.
SHARED_INLINE bool blendSkips(float lowerBound, float runningDistance, float nearest, uint count, uint op,
                              float radius) {
    if (count == 0u || !(lowerBound >= nearest)) return false;
    float reach = max(op == BLEND_LSE ? lseReach(radius) : radius, 0.0f);
    return lowerBound - runningDistance >= reach;
}

// A cheap lower bound of a contributor's world distance: every object surface lies in the model
// cube, so the distance to that cube bounds it from below (<= 0 inside the cube: no bound).
SHARED_INLINE float contributorLowerBound(IN(GpuInstance) inst, IN(vec3) pObject) {
    return sdfBoxDistance(pObject, vec3(MODEL_HALF_EXTENT)) * inst.scale;
}

// Blended field at world point pWorld over the contributors of `list` (in list order), with
// operator op (BLEND_*) and radius in world units. fine selects the fine grids. Contributors
// without a field (SDF_KIND_NONE) are skipped; no contributor at all gives SDF_FAR_DISTANCE.
// The loops run to list.count (<= MAX_BLEND_CONTRIBUTORS, see ContributorList) or to the
// number of terms, not to the constant: with a constant trip count the shader compiler unrolls
// the whole field evaluation MAX_BLEND_CONTRIBUTORS times (on llvmpipe that took a test kernel
// from 7 s to 67 s to compile).
// Two passes: the distances (as evalBlendedDistance), then the normals, sampled (one call site,
// which keeps the shader small) only where they count: quadratic: every term, its fold replayed
// in order with the factors of the first pass (the same arithmetic as folding as they come);
// LSE: each term whose weight is not 0 (past the reach a contributor costs no normal).
// The quadratic (and hard-minimum) blend in one pass, in scalars: the same arithmetic as
// distanceBlendAdd's fold and blendFinishFolded, without the accumulator's per-term arrays
// (LSE's two passes), which cost llvmpipe local memory in every evaluation (measured: Hybrid-A
// at 64 bench instances took 2x as long with them).
SHARED_INLINE FieldSample evalFoldedField(IN(vec3) pWorld, IN(ContributorList) list, uint op, float radius, bool fine) {
    float dist = SDF_FAR_DISTANCE;
    float weightSum = 0.0f;
    uint count = 0u;
    float nearest = SDF_FAR_DISTANCE;
    vec3 normal = vec3(0.0f);
    vec3 color = vec3(0.0f);
    vec3 nearestNormal = vec3(0.0f, 1.0f, 0.0f);
    for (uint k = 0u; k < list.count; ++k) {
        GpuInstance inst = fetchInstance(list.ids[k]);
        GpuSdfObject obj = fetchSdfObject(inst.objectIndex);
        if (obj.kind == SDF_KIND_NONE) continue;
        vec3 p = instanceObjectPoint(inst, pWorld);
        if (blendSkips(contributorLowerBound(inst, p), dist, nearest, count, op, radius)) continue;
        float d = contributorDistance(inst, obj, p, fine);
        vec3 n = sdfSafeNormalize(mat3(inst.worldFromObject) * objectFieldNormal(obj, p, fine), vec3(0.0f, 1.0f, 0.0f));
        if (count == 0u || d < nearest) {
            nearest = d;
            nearestNormal = n;
        }
        vec2 f = vec2(0.0f, 1.0f);
        if (count == 0u) {
            dist = d;
        } else {
            float wa = smoothMinQuadraticWeight(dist, d, radius);
            f = vec2(wa, 1.0f - wa);
            dist = smoothMinQuadratic(dist, d, radius);
        }
        weightSum = weightSum * f.x + f.y;
        count += 1u;
        normal = normal * f.x + n * f.y;
        color = color * f.x + inst.color * f.y;
    }
    FieldSample s;
    s.distance = dist;
    s.normal = sdfSafeNormalize(normal, nearestNormal);
    s.color = count == 0u ? vec3(0.0f) : color / weightSum;
    s.nearest = nearest;
    return s;
}

SHARED_INLINE float evalFoldedDistance(IN(vec3) pWorld, IN(ContributorList) list, uint op, float radius, bool fine) {
    float dist = SDF_FAR_DISTANCE;
    uint count = 0u;
    float nearest = SDF_FAR_DISTANCE;
    for (uint k = 0u; k < list.count; ++k) {
        GpuInstance inst = fetchInstance(list.ids[k]);
        GpuSdfObject obj = fetchSdfObject(inst.objectIndex);
        if (obj.kind == SDF_KIND_NONE) continue;
        vec3 p = instanceObjectPoint(inst, pWorld);
        if (blendSkips(contributorLowerBound(inst, p), dist, nearest, count, op, radius)) continue;
        float d = contributorDistance(inst, obj, p, fine);
        nearest = count == 0u ? d : min(nearest, d);
        dist = count == 0u ? d : smoothMinQuadratic(dist, d, radius);
        count += 1u;
    }
    return dist;
}

SHARED_INLINE FieldSample evalBlendedField(IN(vec3) pWorld, IN(ContributorList) list, uint op, float radius,
                                           bool fine) {
    if (op != BLEND_LSE) return evalFoldedField(pWorld, list, op, radius, fine);
    BlendAccumulator acc = blendInit();
    bool lse = op == BLEND_LSE;
    uint slots[MAX_BLEND_CONTRIBUTORS]; // the list index of each term
    vec2 folds[MAX_BLEND_CONTRIBUTORS]; // quadratic: each term's fold factors (distanceBlendAdd)
    uint nearestTerm = 0u;
    for (uint k = 0u; k < list.count; ++k) {
        GpuInstance inst = fetchInstance(list.ids[k]);
        GpuSdfObject obj = fetchSdfObject(inst.objectIndex);
        if (obj.kind == SDF_KIND_NONE) continue;
        vec3 p = instanceObjectPoint(inst, pWorld);
        // Far contributors change nothing (blendSkips): their grids are not read.
        if (blendSkips(contributorLowerBound(inst, p), acc.dist.distance, acc.nearest, acc.dist.count, op, radius)) continue;
        float d = contributorDistance(inst, obj, p, fine);
        uint i = acc.dist.count;
        if (i >= MAX_BLEND_CONTRIBUTORS) continue; // never: lists hold at most that many
        if (i == 0u || d < acc.nearest) {
            acc.nearest = d;
            nearestTerm = i;
        }
        folds[i] = distanceBlendAdd(acc.dist, d, op, radius);
        slots[i] = k;
    }
    for (uint i = 0u; i < acc.dist.count; ++i) {
        float w = lse ? distanceBlendWeight(acc.dist, i, radius) : 1.0f;
        if (!(w > 0.0f)) continue;
        GpuInstance inst = fetchInstance(list.ids[slots[i]]);
        GpuSdfObject obj = fetchSdfObject(inst.objectIndex);
        vec3 p = instanceObjectPoint(inst, pWorld);
        vec3 n = sdfSafeNormalize(mat3(inst.worldFromObject) * objectFieldNormal(obj, p, fine), vec3(0.0f, 1.0f, 0.0f));
        if (lse) {
            blendMixLse(acc, i, w, distanceBlendSlope(acc.dist, i, radius), n, inst.color);
        } else {
            if (i == nearestTerm) acc.nearestNormal = n;
            acc.normal = acc.normal * folds[i].x + n * folds[i].y;
            acc.color = acc.color * folds[i].x + inst.color * folds[i].y;
        }
    }
    return lse ? blendFinishLse(acc, radius) : blendFinishFolded(acc, op, radius);
}

// Distance of evalBlendedField, with the same arithmetic, without normals and colours.
SHARED_INLINE float evalBlendedDistance(IN(vec3) pWorld, IN(ContributorList) list, uint op, float radius, bool fine) {
    if (op != BLEND_LSE) return evalFoldedDistance(pWorld, list, op, radius, fine);
    DistanceBlend acc = distanceBlendInit();
    float nearest = SDF_FAR_DISTANCE; // as BlendAccumulator::nearest, for the same skips
    for (uint k = 0u; k < list.count; ++k) {
        GpuInstance inst = fetchInstance(list.ids[k]);
        GpuSdfObject obj = fetchSdfObject(inst.objectIndex);
        if (obj.kind == SDF_KIND_NONE) continue;
        vec3 p = instanceObjectPoint(inst, pWorld);
        if (blendSkips(contributorLowerBound(inst, p), acc.distance, nearest, acc.count, op, radius)) continue;
        float d = contributorDistance(inst, obj, p, fine);
        nearest = acc.count == 0u ? d : min(nearest, d);
        distanceBlendAdd(acc, d, op, radius);
    }
    return distanceBlendFinish(acc, op, radius);
}

MELDRT_NAMESPACE_END

#endif
