// Smooth blending of several signed distances (thesis 2.1.3, 3.2.1), shared by GLSL and C++.
// Callers add contributors one at a time to an accumulator and finish it; the distance-only
// accumulator (DistanceBlend) does exactly the distance arithmetic of the full one, so a
// marching loop and the final shading sample see the same field (LSE: both sum the weights of
// distanceBlendWeight in term order and finish through distanceBlendFinishLse).
//
// BLEND_QUADRATIC: the quadratic smooth minimum with radius k,
//     h = max(k - |a - b|, 0) / k,   d = min(a, b) - h^2 k / 4,
//     w_a = clamp(0.5 + 0.5 (b - a) / k, 0, 1)  (weight of a; 1 - w_a is b's).
//   w_a is exactly the partial derivative dd/da, so grad d = w_a grad a + (1 - w_a) grad b is a
//   convex combination and d is 1-Lipschitz whenever a and b are: a distance bound that sphere
//   tracing may step by. The same w_a mixes normals and colours. The thesis's Listing 3 instead
//   subtracts h^2 / r with h = max(r - |a - b|, 0) unnormalised, four times our term. Its
//   partial derivatives, 1 - 2h/r and 2h/r, reach -1 and 2 as |a - b| -> 0 and swap across
//   a = b: the gradient jumps there (a crease rather than a smooth blend), and |grad d| exceeds 1
//   wherever the input gradients are not parallel (sqrt 5 for orthogonal, 3 for opposed ones).
//   That is not a distance bound, and a sphere tracer stepping by it can tunnel. Its dip at
//   a = b is r; ours is k / 4.
//   The operator is binary and applied pairwise in contributor-list order, so with three or more
//   inputs the result depends on that order (which is why proximity.h fixes the order).
// BLEND_LSE: a compactly supported log-sum-exp. With m = min_j d_j over all contributors at the
//   point and u_j = d_j - m >= 0,
//     w_j = exp(-s u_j) phi(u_j / R),   d = m - ln(sum_j w_j) / s,
//   sharpness s = 4 ln 2 / radius (two equal distances dip by ln(2) / s = radius / 4, like the
//   quadratic form), reach R = LSE_REACH_RADII * radius, and the fade
//     phi(t) = 1 for t <= LSE_FADE_START, 1 - smoothstep(LSE_FADE_START, 1, t) between, 0 for t >= 1.
//   Why the fade: plain LSE never equals the minimum, so any cut-off of far contributors (the
//   proximity lists, the skips) was a jump in the field; with phi a contributor's weight reaches
//   exactly 0 at u = R, continuously and with a continuous derivative, so cutting it there changes
//   nothing. Near the minimum (u <= LSE_FADE_START R) phi = 1 and the blend is the plain LSE.
//   The minimum's own weight is exactly 1, so sum_j w_j is in [1, n]: nothing overflows or
//   underflows for any distance magnitude, the dip is at most ln(n) / s, and a single contributor
//   returns its distance exactly (ln 1 = 0). Terms are summed in list order: order independent up
//   to rounding. The weights w_j / sum mix colours. Normals are mixed by the partial
//   derivatives below (the exact gradient direction, as the quadratic form's weights are): w_j
//   alone would no longer be the gradient inside the fade band (measured: 21 % of random points
//   of tests/unit/test_sdf_math.cpp's distance-bound test off the finite-difference normal by
//   more than 1e-2).
//   Lipschitz: with g(u) = exp(-s u) phi(u / R), S = sum_j g(u_j) and k the argmin,
//     dd/dd_j = -g'(u_j) / (s S) = exp(-s u_j) (phi - phi' / (s R)) / S >= 0   (j != k, phi' <= 0),
//     dd/dd_k = 1 - sum_{j != k} dd/dd_j = (1 - sum_{j != k} h(u_j)) / S,
//   h(u) = exp(-s u) |phi'(u / R)| / (s R). So the partials sum to 1, and dd/dd_k >= 0 iff
//   sum_{j != k} h(u_j) <= 1. With R = 1.25 radius (s R = 5 ln 2) and LSE_FADE_START = 0.5,
//   max h = 0.0766 (at t ~ 0.66), so even MAX_BLEND_CONTRIBUTORS - 1 = 7 other terms all at
//   that worst t give 7 h = 0.536 <= 1 (dd/dd_k >= 0.30 there): d is non-decreasing in every
//   input with partials summing to 1, i.e. 1-Lipschitz, for every list (tested numerically in
//   tests/unit/test_lse_fade.cpp). (R = 1 radius fails: for any fade start, 7 max h >= 1.057
//   with this phi, so 8 contributors could make dd/dd_k < 0.) Where two inputs tie for the
//   minimum while a third is inside the fade band, m = min switches and the partials jump (d
//   stays continuous, both sides' partials are >= 0 and sum to 1); elsewhere d is C1. The
//   fade start 0.5 minimises max h for R = 1.25 (0.45..0.6 are within 2 %) and keeps the close
//   range (u <= 0.625 radius, weights >= 0.18) exactly the plain LSE.
//   Evaluated in two passes, because m is the minimum over all terms: DistanceBlend stores the
//   distances (up to MAX_BLEND_CONTRIBUTORS) and the finish computes the weights.
// radius <= 0 degenerates both operators to the hard minimum (the first of equal inputs wins).
//
// No data is read here, so there is no fetch contract.
#ifndef MELDRT_SHARED_SDF_BLEND_H
#define MELDRT_SHARED_SDF_BLEND_H

#include "sdf_primitives.h"

MELDRT_NAMESPACE_BEGIN

SHARED_CONST float LSE_SHARPNESS_TIMES_RADIUS = 2.7725887222f; // 4 ln 2
// Where an LSE weight reaches 0: u = LSE_REACH_RADII radii above the minimum (see above).
SHARED_CONST float LSE_REACH_RADII = 1.25f;
// Where its fade begins, as a fraction of the reach.
SHARED_CONST float LSE_FADE_START = 0.5f;
// Room left for the sphere tracer's hit tolerance in blendPadding, in radii.
SHARED_CONST float LSE_PADDING_BAND_RADII = 0.125f;

// What a blended field returns at a point: world distance, unit normal, linear colour.
struct FieldSample {
    float distance;
    vec3 normal;
    vec3 color;
    float nearest; // the smallest contributor distance (the plain union's); SDF_FAR_DISTANCE if none
};

SHARED_INLINE float lseSharpness(float radius) {
    return LSE_SHARPNESS_TIMES_RADIUS / radius;
}

// R: the LSE weight of a term this far above the minimum is exactly 0.
SHARED_INLINE float lseReach(float radius) {
    return LSE_REACH_RADII * radius;
}

// Weight of a term u = d - m >= 0 above the minimum m (radius > 0): exp(-s u) phi(u / R).
// Exactly 1 at u = 0, exactly 0 for u >= R (and for NaN or infinite u).
SHARED_INLINE float lseWeight(float u, float radius) {
    float reach = lseReach(radius);
    if (!(u < reach)) return 0.0f;
    float x = clamp((u / reach - LSE_FADE_START) / (1.0f - LSE_FADE_START), 0.0f, 1.0f);
    return exp(-lseSharpness(radius) * u) * (1.0f - x * x * (3.0f - 2.0f * x));
}

// The part of a term's gradient weight the fade adds, exp(-s u) |phi'(u / R)| / (s R) (h in the
// derivation above): term j's partial derivative is (lseWeight + this) / S for every term but
// the minimum's, whose partial is 1 minus theirs. 0 outside the fade band.
SHARED_INLINE float lseFadeSlope(float u, float radius) {
    float reach = lseReach(radius);
    if (!(u < reach)) return 0.0f;
    float x = clamp((u / reach - LSE_FADE_START) / (1.0f - LSE_FADE_START), 0.0f, 1.0f);
    float s = lseSharpness(radius);
    return exp(-s * u) * (6.0f * x * (1.0f - x) / (1.0f - LSE_FADE_START)) / (s * reach);
}

// The LSE distance from the minimum m and the weight sum (>= 1).
SHARED_INLINE float lseDistance(float m, float weightSum, float radius) {
    return m - log(weightSum) / lseSharpness(radius);
}

// How far the proximity boxes (and every other volume that must hold all contributors that
// matter) are padded around the model cube, world units. Quadratic: the radius (two
// contributors further apart than 2 radius never blend). LSE: R + ln(MAX_BLEND_CONTRIBUTORS) / s
// + band. Why that suffices: instance j is missing from instance i's list only when their padded
// boxes are disjoint, so every point p of i's box is more than pad from j's model cube and
// d_j(p) > pad (the surface lies in the cube). Where the blended surface can be (|d| <= band,
// the tracer's hit tolerance), m <= d + ln(n) / s <= band + ln(n) / s, so u_j = d_j - m > R and
// j's weight is exactly 0: the list's field equals the field over all instances there. The
// band is LSE_PADDING_BAND_RADII radius (the tracer stops at 1e-4 max(1, t), far below it).
// With R = 1.25 radius and ln(8) / s = 0.75 radius: pad = 2.125 radius.
SHARED_INLINE float blendPadding(uint op, float radius) {
    if (!(radius > 0.0f)) return 0.0f;
    if (op != BLEND_LSE) return radius;
    return lseReach(radius) + log(float(MAX_BLEND_CONTRIBUTORS)) / lseSharpness(radius) +
           LSE_PADDING_BAND_RADII * radius;
}

// Weight of a in the quadratic smooth minimum of a and b (1 - weight is b's).
SHARED_INLINE float smoothMinQuadraticWeight(float a, float b, float k) {
    if (!(k > 0.0f)) return a <= b ? 1.0f : 0.0f;
    return clamp(0.5f + 0.5f * (b - a) / k, 0.0f, 1.0f);
}

SHARED_INLINE float smoothMinQuadratic(float a, float b, float k) {
    if (!(k > 0.0f)) return min(a, b);
    float h = max(k - abs(a - b), 0.0f) / k;
    return min(a, b) - h * h * k * 0.25f;
}

// Distance of a blend. Quadratic: folded as contributors arrive. LSE: the distances are kept
// (first pass) and weighted when the blend is finished (second pass).
struct DistanceBlend {
    float distance;  // quadratic: the blend so far; LSE: the minimum so far (m once all are in)
    float weightSum; // quadratic: sum of the weights (1, they are convex); LSE: unused (0)
    uint count;
    uint nearestIndex; // LSE: the first term equal to the minimum
    float terms[MAX_BLEND_CONTRIBUTORS]; // LSE: the distances in the order added
};

SHARED_INLINE DistanceBlend distanceBlendInit() {
    DistanceBlend acc;
    acc.distance = SDF_FAR_DISTANCE;
    acc.weightSum = 0.0f;
    acc.count = 0u;
    acc.nearestIndex = 0u;
    for (uint i = 0u; i < MAX_BLEND_CONTRIBUTORS; ++i) acc.terms[i] = SDF_FAR_DISTANCE;
    return acc;
}

// Adds distance d (at most MAX_BLEND_CONTRIBUTORS per blend; further ones are ignored by LSE).
// Quadratic: returns how every weighted sum S of the blend changes, S' = S * f.x + value * f.y.
// LSE: returns (1, 0); its weights are known only at the finish (distanceBlendWeight).
SHARED_INLINE vec2 distanceBlendAdd(INOUT(DistanceBlend) acc, float d, uint op, float radius) {
    vec2 f = vec2(0.0f, 1.0f);
    if (op == BLEND_LSE) {
        if (acc.count < MAX_BLEND_CONTRIBUTORS) {
            acc.terms[acc.count] = d;
            if (acc.count == 0u || d < acc.distance) {
                acc.distance = d;
                acc.nearestIndex = acc.count;
            }
            acc.count += 1u;
        }
        return vec2(1.0f, 0.0f);
    }
    if (acc.count == 0u) {
        acc.distance = d;
    } else {
        float wa = smoothMinQuadraticWeight(acc.distance, d, radius);
        f = vec2(wa, 1.0f - wa);
        acc.distance = smoothMinQuadratic(acc.distance, d, radius);
    }
    acc.weightSum = acc.weightSum * f.x + f.y;
    acc.count += 1u;
    return f;
}

// LSE: weight of term i (< acc.count) once every term is in. radius <= 0: 1 for the first
// minimum, 0 for the others (the hard minimum).
SHARED_INLINE float distanceBlendWeight(IN(DistanceBlend) acc, uint i, float radius) {
    if (!(radius > 0.0f)) return i == acc.nearestIndex ? 1.0f : 0.0f;
    return lseWeight(acc.terms[i] - acc.distance, radius);
}

// The blended distance from the LSE weight sum (the sum over i of distanceBlendWeight, in
// order): both evaluators finish through here.
SHARED_INLINE float distanceBlendFinishLse(IN(DistanceBlend) acc, float weightSum, float radius) {
    if (acc.count == 0u || !(radius > 0.0f)) return acc.distance;
    return lseDistance(acc.distance, weightSum, radius);
}

SHARED_INLINE float distanceBlendFinish(IN(DistanceBlend) acc, uint op, float radius) {
    if (op != BLEND_LSE || acc.count == 0u || !(radius > 0.0f)) return acc.distance;
    float sum = 0.0f;
    for (uint i = 0u; i < acc.count; ++i) sum += distanceBlendWeight(acc, i, radius);
    return distanceBlendFinishLse(acc, sum, radius);
}

// Full blend: distance plus weighted normals and colours.
struct BlendAccumulator {
    DistanceBlend dist;
    vec3 normal;        // weighted sum of contributor normals (LSE: filled at the finish)
    vec3 color;         // weighted sum of contributor colours
    vec3 nearestNormal; // normal of the smallest distance: fallback when the sum cancels out
    float nearest;
    float lseWeightSum; // LSE: sum of the weights mixed into color
    float lseSlopeSum;  // LSE: sum of the fade slopes mixed into normal (see blendMixLse)
    vec3 normals[MAX_BLEND_CONTRIBUTORS]; // LSE (blendAdd only): the inputs, for the finish
    vec3 colors[MAX_BLEND_CONTRIBUTORS];
};

SHARED_INLINE BlendAccumulator blendInit() {
    BlendAccumulator acc;
    acc.dist = distanceBlendInit();
    acc.normal = vec3(0.0f);
    acc.color = vec3(0.0f);
    acc.nearestNormal = vec3(0.0f, 1.0f, 0.0f);
    acc.nearest = SDF_FAR_DISTANCE;
    acc.lseWeightSum = 0.0f;
    acc.lseSlopeSum = 0.0f;
    for (uint i = 0u; i < MAX_BLEND_CONTRIBUTORS; ++i) {
        acc.normals[i] = vec3(0.0f);
        acc.colors[i] = vec3(0.0f);
    }
    return acc;
}

// First pass of an LSE blend whose normals are computed later (evalBlendedField): distance d
// only. Returns the index of its term (MAX_BLEND_CONTRIBUTORS if the blend is full).
SHARED_INLINE uint blendAddLseDistance(INOUT(BlendAccumulator) acc, float d, float radius) {
    if (acc.dist.count == 0u || d < acc.nearest) acc.nearest = d;
    uint index = acc.dist.count;
    distanceBlendAdd(acc.dist, d, BLEND_LSE, radius);
    return index < acc.dist.count ? index : MAX_BLEND_CONTRIBUTORS;
}

// LSE: the fade slope of term i (lseFadeSlope; 0 for the hard minimum).
SHARED_INLINE float distanceBlendSlope(IN(DistanceBlend) acc, uint i, float radius) {
    if (!(radius > 0.0f)) return 0.0f;
    return lseFadeSlope(acc.terms[i] - acc.distance, radius);
}

// Second pass of an LSE blend: mixes term i (weight w = distanceBlendWeight(acc.dist, i, radius),
// fade slope h = distanceBlendSlope(acc.dist, i, radius)) with normal n and colour c. Call in
// term order for every term whose weight is not 0 (the nearest term's is 1). The normal sum is
// S times the gradient: sum_j (w_j + h_j) n_j - (sum_j h_j) n_k (h_k = 0), see the derivation.
SHARED_INLINE void blendMixLse(INOUT(BlendAccumulator) acc, uint i, float w, float h, IN(vec3) n, IN(vec3) c) {
    if (i == acc.dist.nearestIndex) acc.nearestNormal = n;
    acc.normal += n * (w + h);
    acc.color += c * w;
    acc.lseWeightSum += w;
    acc.lseSlopeSum += h;
}

// Adds one contributor: world distance d, unit world normal n, colour c.
SHARED_INLINE void blendAdd(INOUT(BlendAccumulator) acc, float d, IN(vec3) n, IN(vec3) c, uint op, float radius) {
    if (op == BLEND_LSE) {
        uint i = blendAddLseDistance(acc, d, radius);
        if (i < MAX_BLEND_CONTRIBUTORS) {
            acc.normals[i] = n;
            acc.colors[i] = c;
        }
        return;
    }
    if (acc.dist.count == 0u || d < acc.nearest) {
        acc.nearest = d;
        acc.nearestNormal = n;
    }
    vec2 f = distanceBlendAdd(acc.dist, d, op, radius);
    acc.normal = acc.normal * f.x + n * f.y;
    acc.color = acc.color * f.x + c * f.y;
}

// Distance, normal and colour of an LSE blend whose second pass (blendMixLse) is done.
SHARED_INLINE FieldSample blendFinishLse(IN(BlendAccumulator) acc, float radius) {
    FieldSample s;
    s.distance = distanceBlendFinishLse(acc.dist, acc.lseWeightSum, radius);
    s.normal = sdfSafeNormalize(acc.normal - acc.nearestNormal * acc.lseSlopeSum, acc.nearestNormal);
    s.color = acc.dist.count == 0u ? vec3(0.0f) : acc.color / acc.lseWeightSum;
    s.nearest = acc.nearest;
    return s;
}

// Distance, normal and colour of a quadratic (or any non-LSE) blend, folded as it went.
SHARED_INLINE FieldSample blendFinishFolded(IN(BlendAccumulator) acc, uint op, float radius) {
    FieldSample s;
    s.distance = distanceBlendFinish(acc.dist, op, radius);
    s.normal = sdfSafeNormalize(acc.normal, acc.nearestNormal);
    s.color = acc.dist.count == 0u ? vec3(0.0f) : acc.color / acc.dist.weightSum;
    s.nearest = acc.nearest;
    return s;
}

// Distance, normalised normal and colour of the blend. No contributors: SDF_FAR_DISTANCE,
// normal +Y, colour 0.
SHARED_INLINE FieldSample blendFinish(IN(BlendAccumulator) acc, uint op, float radius) {
    if (op == BLEND_LSE) {
        BlendAccumulator mixed = acc;
        for (uint i = 0u; i < acc.dist.count; ++i) {
            float w = distanceBlendWeight(acc.dist, i, radius);
            if (w > 0.0f) blendMixLse(mixed, i, w, distanceBlendSlope(acc.dist, i, radius), acc.normals[i], acc.colors[i]);
        }
        return blendFinishLse(mixed, radius);
    }
    return blendFinishFolded(acc, op, radius);
}

MELDRT_NAMESPACE_END

#endif
