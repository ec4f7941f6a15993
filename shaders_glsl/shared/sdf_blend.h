// Smooth blending of several signed distances (thesis 2.1.3, 3.2.1), shared by GLSL and C++.
// Callers add contributors one at a time to an accumulator and finish it; the distance-only
// accumulator (DistanceBlend) does exactly the distance arithmetic of the full one, so a
// marching loop and the final shading sample see the same field.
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
// BLEND_LSE: d = -ln(sum_i exp(-s d_i)) / s in one pass over all contributors, order independent
//   (up to rounding). Sharpness s = 4 ln 2 / radius, so two equal distances dip by radius / 4,
//   like the quadratic form. Evaluated relative to the running minimum m,
//   d = m - ln(sum_i exp(-s (d_i - m))) / s, so nothing overflows or underflows to a wrong result
//   for any distance magnitude. Softmax weights exp(-s d_i) / sum mix normals and colours; they
//   are again the partial derivatives, so LSE is 1-Lipschitz too. A single contributor returns
//   its distance exactly (ln 1 = 0).
// radius <= 0 degenerates both operators to the hard minimum (the first of equal inputs wins).
//
// No data is read here, so there is no fetch contract.
#ifndef MELDRT_SHARED_SDF_BLEND_H
#define MELDRT_SHARED_SDF_BLEND_H

#include "sdf_primitives.h"

MELDRT_NAMESPACE_BEGIN

SHARED_CONST float LSE_SHARPNESS_TIMES_RADIUS = 2.7725887222f; // 4 ln 2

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

// Running distance of a blend.
struct DistanceBlend {
    float distance;  // quadratic: the blend so far; LSE: the minimum so far (m)
    float weightSum; // sum of the contributors' weights relative to `distance`'s scale (LSE),
                     // 1 for the quadratic form (its weights are convex)
    uint count;
};

SHARED_INLINE DistanceBlend distanceBlendInit() {
    DistanceBlend acc;
    acc.distance = SDF_FAR_DISTANCE;
    acc.weightSum = 0.0f;
    acc.count = 0u;
    return acc;
}

// Folds distance d into acc. Returns how every weighted sum S of the blend changes:
// S' = S * f.x + value * f.y (f.x rescales the old sum, f.y is the new contributor's weight).
SHARED_INLINE vec2 distanceBlendAdd(INOUT(DistanceBlend) acc, float d, uint op, float radius) {
    vec2 f = vec2(0.0f, 1.0f);
    if (acc.count == 0u) {
        acc.distance = d;
    } else if (op == BLEND_LSE) {
        if (!(radius > 0.0f)) {
            f = d < acc.distance ? vec2(0.0f, 1.0f) : vec2(1.0f, 0.0f);
        } else if (d < acc.distance) { // new minimum: rescale the old terms to it
            f = vec2(exp(-lseSharpness(radius) * (acc.distance - d)), 1.0f);
        } else {
            f = vec2(1.0f, exp(-lseSharpness(radius) * (d - acc.distance)));
        }
        acc.distance = min(acc.distance, d);
    } else {
        float wa = smoothMinQuadraticWeight(acc.distance, d, radius);
        f = vec2(wa, 1.0f - wa);
        acc.distance = smoothMinQuadratic(acc.distance, d, radius);
    }
    acc.weightSum = acc.weightSum * f.x + f.y;
    acc.count += 1u;
    return f;
}

SHARED_INLINE float distanceBlendFinish(IN(DistanceBlend) acc, uint op, float radius) {
    if (acc.count == 0u || op != BLEND_LSE || !(radius > 0.0f)) return acc.distance;
    return acc.distance - log(acc.weightSum) / lseSharpness(radius);
}

// Full blend: distance plus weighted normals and colours.
struct BlendAccumulator {
    DistanceBlend dist;
    vec3 normal;        // weighted sum of contributor normals
    vec3 color;         // weighted sum of contributor colours
    vec3 nearestNormal; // normal of the smallest distance: fallback when the sum cancels out
    float nearest;
};

SHARED_INLINE BlendAccumulator blendInit() {
    BlendAccumulator acc;
    acc.dist = distanceBlendInit();
    acc.normal = vec3(0.0f);
    acc.color = vec3(0.0f);
    acc.nearestNormal = vec3(0.0f, 1.0f, 0.0f);
    acc.nearest = SDF_FAR_DISTANCE;
    return acc;
}

// Adds one contributor: world distance d, unit world normal n, colour c.
SHARED_INLINE void blendAdd(INOUT(BlendAccumulator) acc, float d, IN(vec3) n, IN(vec3) c, uint op, float radius) {
    if (acc.dist.count == 0u || d < acc.nearest) {
        acc.nearest = d;
        acc.nearestNormal = n;
    }
    vec2 f = distanceBlendAdd(acc.dist, d, op, radius);
    acc.normal = acc.normal * f.x + n * f.y;
    acc.color = acc.color * f.x + c * f.y;
}

// Distance, normalised normal and colour of the blend. No contributors: SDF_FAR_DISTANCE,
// normal +Y, colour 0.
SHARED_INLINE FieldSample blendFinish(IN(BlendAccumulator) acc, uint op, float radius) {
    FieldSample s;
    s.distance = distanceBlendFinish(acc.dist, op, radius);
    s.normal = sdfSafeNormalize(acc.normal, acc.nearestNormal);
    s.color = acc.dist.count == 0u ? vec3(0.0f) : acc.color / acc.dist.weightSum;
    s.nearest = acc.nearest;
    return s;
}

MELDRT_NAMESPACE_END

#endif
