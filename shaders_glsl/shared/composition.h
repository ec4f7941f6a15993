// Triangle/SDF composition policy (thesis 3.2.2, used by Hybrid-A 3.3 and Hybrid-B 3.4), shared
// by GLSL and C++. Per ray and hybrid entry there are up to two candidates: the nearest hybrid
// triangle hit and the SDF hit (blended normal and colour), plus the blend influence at the SDF
// hit, influence = unionDistance(p) - blendedDistance(p) (the union: the smallest contributor
// distance; see blendInfluence in hybrid.h): how far blending moved the surface there (>= 0 for
// a smooth minimum; exactly 0 for an instance with no neighbour in reach, whose contributor list
// is only itself). `lower` < `upper` are thresholds in the caller's units
// (world: the object-space defaults below times the instance's scale).
//
// ramp(a, b, x) is smoothstep: 0 for x <= a (and for NaN), 1 for x >= b, 3s^2 - 2s^3 with
//   s = (x - a) / (b - a) between. It is written out rather than calling smoothstep because
//   GLSL leaves smoothstep undefined for a >= b; here a >= b is a step that is 0 up to a and 1
//   past it, so lower == upper and lower == 0 never divide by zero.
// Gate:  g = ramp(0, lower, influence). The SDF may only win where blending changes the
//   surface. influence <= 0 gives g = 0 and the result is exactly the triangle candidate (or
//   invalid without one), so an isolated instance renders exactly like the triangle-only pass,
//   silhouettes included. lower <= 0 makes the gate a step at 0+ (any positive influence opens it).
// Cases:
//   neither valid           -> invalid.
//   only the triangle       -> the triangle (source 0), whatever the gate.
//   only the SDF            -> the SDF (source 1) if g >= 0.5, else invalid: the coarse field's
//                              slightly larger silhouette must not show where nothing blends.
//   both                    -> dt = |tri.t - sdf.t|, alpha = g * ramp(lower, upper, dt):
//     alpha == 0 (dt <= lower, or g == 0)   -> a bit-exact copy of the triangle, source 0;
//     alpha == 1 (dt >= upper and g == 1)   -> a bit-exact copy of the SDF, source 1;
//     otherwise: t, colour = mix(tri, sdf, alpha); normal = normalize(mix(tri.n, sdf.n, alpha));
//       source = alpha. Where the mixed normal (nearly) cancels, the normal of the candidate with
//       the larger weight is used instead (the triangle's on a tie at alpha = 0.5).
//   The endpoints copy instead of mixing so that isolation tests can compare with ==, and so
//   that mix() rounding (x * (1 - a) + y * a need not return x at a = 0 under FMA) cannot leak in.
// An invalid composite has t = +inf (it never wins a nearest-hit comparison), zero normal and
// colour, and source 0.
//
// No data is read here, so there is no fetch contract.
#ifndef MELDRT_SHARED_COMPOSITION_H
#define MELDRT_SHARED_COMPOSITION_H

#include "common.h"

MELDRT_NAMESPACE_BEGIN

// Default thresholds in coarse voxels. Below about half a voxel the coarse field cannot be told
// apart from the mesh (trilinear reconstruction error), so the exact triangle is kept; past two
// voxels the blend has clearly moved the surface and the SDF is shown.
SHARED_CONST float COMPOSITION_LOWER_VOXELS = 0.6f;
SHARED_CONST float COMPOSITION_UPPER_VOXELS = 2.0f;

// Below this squared length a mixed normal is treated as cancelled (well above denormals,
// which GPUs may flush to zero before normalize divides by the length).
SHARED_CONST float COMPOSITION_MIN_NORMAL_LENGTH2 = 1e-12f;

struct Candidate {
    bool valid;
    float t;
    vec3 normal;
    vec3 color;
};

struct Composite {
    bool valid;
    float t;
    vec3 normal;
    vec3 color;
    float source; // 0: triangle .. 1: SDF
};

// Object-space thresholds for a coarse grid of the given resolution over the unit model cube
// (one voxel = 1 / resolution). Resolution 0 is treated as 1 so the results stay finite.
SHARED_INLINE float defaultCompositionLower(uint coarseResolution) {
    return COMPOSITION_LOWER_VOXELS / float(coarseResolution > 0u ? coarseResolution : 1u);
}

SHARED_INLINE float defaultCompositionUpper(uint coarseResolution) {
    return COMPOSITION_UPPER_VOXELS / float(coarseResolution > 0u ? coarseResolution : 1u);
}

// Smoothstep that is defined for a >= b (a step at a) and maps NaN to 0.
SHARED_INLINE float compositionRamp(float a, float b, float x) {
    if (!(x > a)) return 0.0f;
    if (x >= b) return 1.0f;
    float s = (x - a) / (b - a);
    return s * s * (3.0f - 2.0f * s);
}

SHARED_INLINE float compositionGate(float influence, float lower) {
    return compositionRamp(0.0f, lower, influence);
}

// SDF weight when both candidates are valid.
SHARED_INLINE float compositionAlpha(float triT, float sdfT, float influence, float lower, float upper) {
    return compositionGate(influence, lower) * compositionRamp(lower, upper, abs(triT - sdfT));
}

SHARED_INLINE Composite compositeInvalid() {
    Composite c;
    c.valid = false;
    c.t = SHARED_INFINITY;
    c.normal = vec3(0.0f);
    c.color = vec3(0.0f);
    c.source = 0.0f;
    return c;
}

// A bit-exact copy of one candidate.
SHARED_INLINE Composite compositeFrom(IN(Candidate) hit, float source) {
    Composite c;
    c.valid = true;
    c.t = hit.t;
    c.normal = hit.normal;
    c.color = hit.color;
    c.source = source;
    return c;
}

SHARED_INLINE Composite compositeMix(IN(Candidate) tri, IN(Candidate) sdf, float alpha) {
    Composite c;
    c.valid = true;
    c.t = mix(tri.t, sdf.t, alpha);
    vec3 n = mix(tri.normal, sdf.normal, alpha);
    if (dot(n, n) > COMPOSITION_MIN_NORMAL_LENGTH2) {
        c.normal = normalize(n);
    } else { // opposed normals cancelled: keep the dominant candidate's
        c.normal = alpha > 0.5f ? sdf.normal : tri.normal;
    }
    c.color = mix(tri.color, sdf.color, alpha);
    c.source = alpha;
    return c;
}

SHARED_INLINE Composite composeHit(IN(Candidate) tri, IN(Candidate) sdf, float influence, float lower, float upper) {
    if (!sdf.valid) return tri.valid ? compositeFrom(tri, 0.0f) : compositeInvalid();
    if (!tri.valid) return compositionGate(influence, lower) >= 0.5f ? compositeFrom(sdf, 1.0f) : compositeInvalid();
    float alpha = compositionAlpha(tri.t, sdf.t, influence, lower, upper);
    if (!(alpha > 0.0f)) return compositeFrom(tri, 0.0f); // also NaN from non-finite thresholds
    if (alpha >= 1.0f) return compositeFrom(sdf, 1.0f);
    return compositeMix(tri, sdf, alpha);
}

// Shadow rays (any hit) see the same composed surface as primary rays, decided per candidate
// point rather than per pair of candidates along one ray. At a point on the blended surface the
// influence is how far the blend moved the surface off the plain union (blended = 0 there, so
// influence = the union's distance); at a point on a mesh it is how deep the point lies inside
// the blended solid.
//   - An SDF hit counts where the gate is at least half open, as for a lone SDF candidate in
//     composeHit: the blended surface wherever blending moved it (a bridge casts its shadow).
//   - A triangle counts unless the blended surface covers it by upper or more (the weight
//     composeHit would give the SDF at that separation, shadowTriangleWeight, is 1): a shadow
//     ray leaving a composed surface never hits the mesh buried under it.
//   The ranges overlap on purpose: the SDF hit and the triangle of one ray are judged at
//   different points, and abutting ranges let light through between them.
// A shadow ray that starts inside the blended solid (from a triangle-shown point just under the
// SDF surface) must first leave it; the SDF traces skip that exit (sphereTraceFrom's fromOutside,
// traceBrickSlot's entering). An instance nothing blends with (influence exactly 0) therefore
// shadows exactly as in the triangle pass.
SHARED_INLINE float shadowTriangleWeight(float influenceAtTriangle, float lower, float upper) {
    return compositionAlpha(0.0f, influenceAtTriangle, influenceAtTriangle, lower, upper);
}

SHARED_INLINE bool shadowSdfCounts(float influenceAtSdfHit, float lower) {
    return compositionGate(influenceAtSdfHit, lower) >= 0.5f;
}

SHARED_INLINE bool shadowTriangleCounts(float influenceAtTriangle, float lower, float upper) {
    return !(shadowTriangleWeight(influenceAtTriangle, lower, upper) >= 1.0f);
}

MELDRT_NAMESPACE_END

#endif
