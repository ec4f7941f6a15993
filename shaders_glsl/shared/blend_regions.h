// Blend regions (the selective hybrid scheme), shared by GLSL and C++: how far blending reaches,
// and the clip of a ray to a region. The regions themselves are found per frame on the CPU
// (engine/frame/blend_regions.cpp) and read by the shaders from a buffer of GpuBlendRegion.
//
// What a region promises. For a hybrid entry e with contributor list L (proximity.h) and
// blended field B = blend over L, union U = min over L of the contributor distances: every point
// p of e's padded box where B(p) != U(p) and |B(p)| <= band lies in one of e's regions. There
// the blend can have moved e's composed surface; everywhere else the composition of e is
// exactly its triangle candidate (the gate is closed where B = U, see composition.h), so e is
// its triangles.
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

MELDRT_NAMESPACE_END

#endif
