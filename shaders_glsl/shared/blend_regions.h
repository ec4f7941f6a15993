// Blend regions (the selective hybrid scheme), shared by GLSL and C++: how far blending reaches,
// and the clip of a ray to a region. The regions themselves are found per frame on the CPU
// (engine/frame/blend_regions.cpp) and read by the shaders from a buffer of GpuBlendRegion.
//
// What a region promises. For a hybrid entry e with contributor list L (proximity.h) and
// blended field B = blend over L, union U = min over L of the contributor distances: every point
// p of e's padded box where B(p) != U(p) and |B(p)| <= band lies in a kept cell of one of e's
// regions (a cell of the finder's octree whose mask is not 0, GpuBlendRegion). There the blend
// can have moved e's composed surface; everywhere else the composition of e is exactly its
// triangle candidate (the gate is closed where B = U, see composition.h), so e is its triangles.
// A cell's mask names the region contributors that can change B in it; the others are exact
// no-ops there (see the finder's mayBlend), so the trace evaluates only the masked ones.
//
// Why that is enough to bound them (per point p, n = |L| >= 2 contributors, radius k):
//   - B never exceeds U and lies at most blendMaxDip(n) below it;
//   - B = U exactly unless some contributor other than the nearest lies within
//     blendReachGap(n) of the nearest distance.
// So near the blended surface (|B| <= band) the nearest distance is at most band + dip, and
// B != U needs two contributors within blendRegionReach = band + dip + gap of p. The finder
// tests that on cells with Lipschitz bounds of each field.
//
// Quadratic smooth minimum (sdf_blend.h), folded pairwise in list order: one fold changes its
//   running value only when |acc - d| < k, and lowers it by at most k / 4 below min(acc, d), so
//   j folds stay within j k / 4 below the minimum of their inputs and the dip is at most
//   (n - 1) k / 4. If every other contributor is at least gap = k (1 + (n - 2) / 4) beyond the
//   nearest c: whatever the others folded before c made of themselves lies at least
//   gap - (n - 2) k / 4 = k above c, so c's fold is a hard minimum, and so is every fold after
//   it: B = U.
// LSE (sdf_blend.h): a term's weight is exactly 0 once it lies the reach R = lseReach(k) =
//   LSE_REACH_RADII k or more above the minimum (the fade phi), so with every other contributor
//   at least gap = R beyond the nearest the weight sum is exactly 1 and B = U. The dip is at
//   most ln(n) / s (the fade only shrinks weights). Past the reach normals and colours get
//   exactly no weight either. (Before the fade, plain LSE needed 6.5 k to round to the minimum.)
#ifndef MELDRT_SHARED_BLEND_REGIONS_H
#define MELDRT_SHARED_BLEND_REGIONS_H

#include "bvh_traversal.h"
#include "proximity.h"
#include "sdf_blend.h"

MELDRT_NAMESPACE_BEGIN

// Most the blend of n contributors lies below their plain union.
SHARED_INLINE float blendMaxDip(uint op, float radius, uint n) {
    if (!(radius > 0.0f) || n < 2u) return 0.0f;
    if (op == BLEND_LSE) return log(float(n)) / lseSharpness(radius);
    return float(n - 1u) * radius * 0.25f;
}

// When every contributor but the nearest is at least this much further, the blend of n is their
// union.
SHARED_INLINE float blendReachGap(uint op, float radius, uint n) {
    if (!(radius > 0.0f) || n < 2u) return 0.0f;
    if (op == BLEND_LSE) return lseReach(radius);
    return radius * (1.0f + 0.25f * float(n - 2u));
}

// Two contributors nearer than this to p are needed for the blend to differ from the union at
// a point whose blended distance is within `band` of 0.
SHARED_INLINE float blendRegionReach(uint op, float radius, uint n, float band) {
    return band + blendMaxDip(op, radius, n) + blendReachGap(op, radius, n);
}

// The contributors a region's blend is evaluated over (a ContributorList, proximity.h).
SHARED_INLINE ContributorList blendRegionContributors(IN(GpuBlendRegion) region) {
    ContributorList list;
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) list.ids[k] = region.ids[k];
    list.count = region.count;
    list.overflow = 0u;
    return list;
}

// The part of (tMin, tMax) of a world ray inside a region's box; false when empty.
SHARED_INLINE bool clipToBlendRegion(IN(GpuBlendRegion) region, IN(Ray) worldRay, float tMin, float tMax,
                                     OUT(float) tEnter, OUT(float) tExit) {
    vec3 invDir = bvhSafeInverse(worldRay.direction);
    vec3 t0 = (region.lo - worldRay.origin) * invDir;
    vec3 t1 = (region.hi - worldRay.origin) * invDir;
    vec3 tNear = min(t0, t1);
    vec3 tFar = max(t0, t1);
    tEnter = max(max(tNear.x, tNear.y), max(tNear.z, tMin));
    tExit = min(min(tFar.x, tFar.y), min(tFar.z, tMax));
    return tEnter <= tExit;
}

// The contributor mask of cell c of a region's cell grid (GpuBlendRegion::cellMasks; dims
// unpacked from cellDims): 0 where the region does no SDF work.
SHARED_INLINE uint blendRegionCellMask(uint masks, ivec3 dims, ivec3 c) {
    uint i = uint((c.z * dims.y + c.y) * dims.x + c.x);
    return (fetchBlendCellWord(masks + i / 4u) >> (8u * (i % 4u))) & 0xFFu;
}

// A walk along a ray through a region's cell grid that yields the runs of consecutive kept
// cells in ray order (blendRegionCellRun): the parts of the ray where the region allows SDF
// work. A region without a cell grid (cellDims 0) is one run over the whole segment.
struct BlendRegionCellWalk {
    vec3 origin; // the ray origin relative to the grid's origin
    vec3 direction;
    vec3 invDir;
    vec3 size;   // of a cell
    ivec3 dims;
    ivec3 cell;  // the current cell
    ivec3 step;
    float t;     // where the ray enters the current cell
    float tEnd;
    uint bits;
    bool whole;
    bool done;
};

// A walk without a cell grid: one run over [tEnter, tExit], every contributor everywhere.
SHARED_INLINE BlendRegionCellWalk blendRegionWholeWalk(IN(Ray) ray, float tEnter, float tExit) {
    BlendRegionCellWalk w;
    w.t = tEnter;
    w.tEnd = tExit;
    w.done = !(tEnter <= tExit);
    w.whole = true;
    w.bits = 0u;
    w.origin = vec3(0.0f);
    w.direction = ray.direction;
    w.invDir = bvhSafeInverse(ray.direction);
    w.size = vec3(1.0f);
    w.dims = ivec3(1);
    w.cell = ivec3(0);
    w.step = ivec3(1);
    return w;
}

// cells: use the region's cell grid (false: a whole walk, r is not read).
SHARED_INLINE BlendRegionCellWalk blendRegionCellWalk(IN(GpuBlendRegion) r, bool cells, IN(Ray) ray, float tEnter,
                                                      float tExit) {
    BlendRegionCellWalk w = blendRegionWholeWalk(ray, tEnter, tExit);
    if (!cells || r.cellDims == 0u) return w;
    w.whole = false;
    w.bits = r.cellMasks;
    w.origin = ray.origin - r.cellOrigin;
    w.size = r.cellSize;
    w.dims = ivec3(int(r.cellDims & 1023u), int((r.cellDims >> 10u) & 1023u), int(r.cellDims >> 20u));
    vec3 p = (w.origin + tEnter * ray.direction) / w.size;
    w.cell = clamp(ivec3(floor(p)), ivec3(0), w.dims - ivec3(1));
    w.step = ivec3(ray.direction.x >= 0.0f ? 1 : -1, ray.direction.y >= 0.0f ? 1 : -1, ray.direction.z >= 0.0f ? 1 : -1);
    return w;
}

// The contributors that matter at ray distance t: the cell's masked part of list (the region's
// list), or all of list outside the kept cells and for a whole walk. The others are exact
// no-ops in the cell, so the blend is the same, bit for bit.
SHARED_INLINE ContributorList blendRegionCellList(IN(BlendRegionCellWalk) w, IN(ContributorList) list, float t) {
    if (w.whole) return list;
    ivec3 c = ivec3(floor((w.origin + t * w.direction) / w.size));
    if (any(lessThan(c, ivec3(0))) || any(greaterThanEqual(c, w.dims))) return list;
    uint mask = blendRegionCellMask(w.bits, w.dims, c);
    if (mask == 0u) return list;
    ContributorList sub;
    sub.count = 0u;
    sub.overflow = 0u;
    for (uint k = 0u; k < MAX_BLEND_CONTRIBUTORS; ++k) {
        sub.ids[k] = list.ids[0];
        if (k < list.count && (mask & (1u << k)) != 0u) sub.ids[sub.count++] = list.ids[k];
    }
    return sub;
}

// The next run [a, b] of kept cells along the walk; false when there is none. Each iteration
// leaves one cell, so a grid of at most 1023 cells an axis ends within the bound.
SHARED_INLINE bool blendRegionCellRun(INOUT(BlendRegionCellWalk) w, OUT(float) a, OUT(float) b) {
    a = w.t;
    b = w.tEnd;
    if (w.done) return false;
    if (w.whole) {
        w.done = true;
        return true;
    }
    bool inRun = false;
    SHARED_DONT_UNROLL for (uint i = 0u; i < 3u * 1024u && !w.done; ++i) {
        bool kept = blendRegionCellMask(w.bits, w.dims, w.cell) != 0u;
        if (kept && !inRun) {
            a = w.t;
            inRun = true;
        } else if (!kept && inRun) {
            b = w.t;
            return true;
        }
        // The cell's exit planes; the nearest decides which neighbour the ray enters.
        vec3 planes = (vec3(w.cell + max(w.step, ivec3(0))) * w.size - w.origin) * w.invDir;
        float tNext = min(min(planes.x, planes.y), planes.z);
        if (!(tNext < w.tEnd)) {
            w.done = true;
        } else {
            if (planes.x == tNext) w.cell.x += w.step.x;
            else if (planes.y == tNext) w.cell.y += w.step.y;
            else w.cell.z += w.step.z;
            w.t = max(w.t, tNext);
            if (any(lessThan(w.cell, ivec3(0))) || any(greaterThanEqual(w.cell, w.dims))) {
                w.done = true;
                w.tEnd = w.t; // left the grid: nothing kept beyond
            }
        }
    }
    w.done = true;
    if (!inRun) return false;
    b = w.tEnd;
    return true;
}

MELDRT_NAMESPACE_END

#endif
