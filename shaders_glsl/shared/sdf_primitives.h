// Closed-form object-space signed distances and exact normals of the SDF primitives, shared by
// GLSL and C++. Sizes match the generated meshes of engine/scene/builtin_meshes.h, so a hybrid
// primitive's field and its triangle mesh describe the same surface (up to tessellation).
//
// No data is read here, so there is no fetch contract. Normals are the exact gradient wherever
// it exists; at singular points (centres, medial planes of the box, the capsule's segment, the
// torus's core circle and axis) they are a fixed unit vector of the subgradient, never NaN.
#ifndef MELDRT_SHARED_SDF_PRIMITIVES_H
#define MELDRT_SHARED_SDF_PRIMITIVES_H

#include "gpu_types.h"

MELDRT_NAMESPACE_BEGIN

SHARED_CONST float SDF_SPHERE_RADIUS = 0.4f;
SHARED_CONST float SDF_BOX_HALF_EXTENT = 0.4f;
SHARED_CONST float SDF_CAPSULE_RADIUS = 0.2f;
SHARED_CONST float SDF_CAPSULE_HALF_LENGTH = 0.2f; // segment from y = -0.2 to y = 0.2
SHARED_CONST float SDF_TORUS_MAJOR = 0.28f;        // ring radius in the XZ plane
SHARED_CONST float SDF_TORUS_MINOR = 0.12f;        // tube radius
// Distance reported where there is no field (SDF_KIND_NONE, empty grids, no contributors):
// finite, so blending arithmetic (differences, exponentials) never meets inf - inf.
SHARED_CONST float SDF_FAR_DISTANCE = 1.0e30f;
// Below this squared length a vector counts as zero. It is a normal float: GPUs flush
// denormals, and normalising a flushed vector would give NaN.
SHARED_CONST float SDF_MIN_LENGTH_SQUARED = 1.0e-30f;

SHARED_INLINE vec3 sdfSafeNormalize(IN(vec3) v, IN(vec3) fallback) {
    float l2 = dot(v, v);
    return l2 > SDF_MIN_LENGTH_SQUARED ? v / sqrt(l2) : fallback;
}

SHARED_INLINE vec2 sdfSafeNormalize2(IN(vec2) v, IN(vec2) fallback) {
    float l2 = dot(v, v);
    return l2 > SDF_MIN_LENGTH_SQUARED ? v / sqrt(l2) : fallback;
}

// Like sign(), but 0 maps to +1, so singular points still pick a unit direction.
SHARED_INLINE float sdfSignNonZero(float x) {
    return x < 0.0f ? -1.0f : 1.0f;
}

// Exact signed distance to the axis-aligned box [-h, h]^3 (h per axis).
SHARED_INLINE float sdfBoxDistance(IN(vec3) p, IN(vec3) h) {
    vec3 q = abs(p) - h;
    return length(max(q, vec3(0.0f))) + min(max(q.x, max(q.y, q.z)), 0.0f);
}

SHARED_INLINE vec3 sdfBoxNormal(IN(vec3) p, IN(vec3) h) {
    vec3 q = abs(p) - h;
    vec3 s = vec3(sdfSignNonZero(p.x), sdfSignNonZero(p.y), sdfSignNonZero(p.z));
    // Inside or on the surface: the nearest face (ties resolved x, then y, then z).
    vec3 face = vec3(0.0f, 0.0f, s.z);
    if (q.x >= q.y && q.x >= q.z) face = vec3(s.x, 0.0f, 0.0f);
    else if (q.y >= q.z) face = vec3(0.0f, s.y, 0.0f);
    if (max(q.x, max(q.y, q.z)) <= 0.0f) return face;
    // Outside: towards the nearest surface point (the face normal if that offset underflows).
    return sdfSafeNormalize(max(q, vec3(0.0f)) * s, face);
}

// Offset of p from the nearest point of the capsule's core segment.
SHARED_INLINE vec3 sdfCapsuleOffset(IN(vec3) p) {
    return p - vec3(0.0f, clamp(p.y, -SDF_CAPSULE_HALF_LENGTH, SDF_CAPSULE_HALF_LENGTH), 0.0f);
}

// (distance from the ring in the XZ plane, height): the torus is a circle of radius MINOR here.
SHARED_INLINE vec2 sdfTorusOffset(IN(vec3) p) {
    return vec2(length(vec2(p.x, p.z)) - SDF_TORUS_MAJOR, p.y);
}

SHARED_INLINE vec3 sdfTorusNormal(IN(vec3) p) {
    vec2 radial = sdfSafeNormalize2(vec2(p.x, p.z), vec2(1.0f, 0.0f)); // on the axis: any direction
    vec2 q = sdfTorusOffset(p);
    // On the core circle every direction in the tube's plane is equally near: take the outward one.
    vec3 fallback = vec3(radial.x, 0.0f, radial.y);
    return sdfSafeNormalize(vec3(q.x * radial.x, q.y, q.x * radial.y), fallback);
}

// Signed distance of primitive `kind` (SDF_KIND_SPHERE..TORUS) at object-space point p.
// Other kinds have no closed form: SDF_FAR_DISTANCE.
SHARED_INLINE float sdfPrimitive(uint kind, IN(vec3) p) {
    if (kind == SDF_KIND_SPHERE) return length(p) - SDF_SPHERE_RADIUS;
    if (kind == SDF_KIND_BOX) return sdfBoxDistance(p, vec3(SDF_BOX_HALF_EXTENT));
    if (kind == SDF_KIND_CAPSULE) return length(sdfCapsuleOffset(p)) - SDF_CAPSULE_RADIUS;
    if (kind == SDF_KIND_TORUS) return length(sdfTorusOffset(p)) - SDF_TORUS_MINOR;
    return SDF_FAR_DISTANCE;
}

// Unit outward normal (the gradient of sdfPrimitive) at p.
SHARED_INLINE vec3 sdfPrimitiveNormal(uint kind, IN(vec3) p) {
    if (kind == SDF_KIND_SPHERE) return sdfSafeNormalize(p, vec3(0.0f, 1.0f, 0.0f));
    if (kind == SDF_KIND_BOX) return sdfBoxNormal(p, vec3(SDF_BOX_HALF_EXTENT));
    if (kind == SDF_KIND_CAPSULE) return sdfSafeNormalize(sdfCapsuleOffset(p), vec3(1.0f, 0.0f, 0.0f));
    if (kind == SDF_KIND_TORUS) return sdfTorusNormal(p);
    return vec3(0.0f, 1.0f, 0.0f);
}

MELDRT_NAMESPACE_END

#endif
