// Camera rays, surface reconstruction at a triangle hit, and Lambert + ambient shading with an
// optional shadow ray. Shared by both GPU backends and the C++ reference renderer.
//
// The including file provides fetchInstance, fetchMesh, fetchTriangle, fetchPosition and
// fetchNormal (see bvh_traversal.h for the contract).
#ifndef MELDRT_SHARED_SHADING_H
#define MELDRT_SHARED_SHADING_H

#include "bindings.h"
#include "bvh_traversal.h"
#include "gpu_types.h"

MELDRT_NAMESPACE_BEGIN

#ifdef __cplusplus
vec3 fetchNormal(uint i); // defined beside the other fetch functions (engine/accel/cpu_scene_bvh.cpp)
#endif

// Pinhole camera: pixel (x, y), row 0 at the top, through its centre; direction normalised so
// that t is the distance along the ray.
SHARED_INLINE Ray primaryRay(IN(FrameConstants) fc, uvec2 pixel) {
    vec2 uv = (vec2(pixel) + vec2(0.5f)) / vec2(float(fc.width), float(fc.height));
    float sx = (2.0f * uv.x - 1.0f) * fc.tanHalfFovY * fc.aspect;
    float sy = (1.0f - 2.0f * uv.y) * fc.tanHalfFovY;
    Ray ray;
    ray.origin = fc.cameraPosition;
    ray.direction = normalize(fc.cameraForward + sx * fc.cameraRight + sy * fc.cameraUp);
    return ray;
}

// A shaded surface point; both normals face the incoming ray.
struct SurfacePoint {
    vec3 position;
    vec3 geometricNormal;
    vec3 shadingNormal;
    vec3 albedo;
};

SHARED_INLINE SurfacePoint triangleSurface(IN(Ray) ray, IN(TriangleHit) hit) {
    GpuInstance inst = fetchInstance(hit.instanceIndex);
    uvec3 tri = fetchTriangle(hit.triangleIndex);
    vec3 p0 = fetchPosition(tri.x), p1 = fetchPosition(tri.y), p2 = fetchPosition(tri.z);
    float u = hit.barycentrics.x, v = hit.barycentrics.y;
    vec3 n = (1.0f - u - v) * fetchNormal(tri.x) + u * fetchNormal(tri.y) + v * fetchNormal(tri.z);
    mat3 linear = mat3(inst.worldFromObject); // uniform scale: normals transform like vectors
    SurfacePoint sp;
    sp.position = ray.origin + hit.t * ray.direction;
    sp.geometricNormal = normalize(linear * cross(p1 - p0, p2 - p0));
    sp.shadingNormal = normalize(linear * n);
    if (dot(sp.geometricNormal, ray.direction) > 0.0f) { // back face: shade the side we see
        sp.geometricNormal = -sp.geometricNormal;
        sp.shadingNormal = -sp.shadingNormal;
    }
    sp.albedo = inst.color;
    return sp;
}

// Shadow ray towards the light, offset along the geometric normal to avoid self-hits: by a
// relative 1e-4 for triangles, plus `extraOffset` (SDF surfaces' hit tolerance).
SHARED_INLINE Ray shadowRay(IN(FrameConstants) fc, IN(SurfacePoint) sp, float extraOffset) {
    Ray ray;
    float eps = extraOffset + 1e-4f * max(1.0f, max(abs(sp.position.x), max(abs(sp.position.y), abs(sp.position.z))));
    ray.origin = sp.position + eps * sp.geometricNormal;
    ray.direction = -fc.lightDirection;
    return ray;
}

// True when the light can reach this point at all (so a shadow ray is worth tracing).
SHARED_INLINE bool facesLight(IN(FrameConstants) fc, IN(SurfacePoint) sp) {
    return dot(sp.shadingNormal, -fc.lightDirection) > 0.0f && dot(sp.geometricNormal, -fc.lightDirection) > 0.0f;
}

SHARED_INLINE PixelAov missAov(IN(FrameConstants) fc) {
    PixelAov px;
    px.color = vec4(fc.background, 0.0f);
    px.depth = SHARED_INFINITY;
    px.normal = vec3(0.0f);
    px.source = 0.0f;
    px.pad0 = 0.0f;
    px.pad1 = 0.0f;
    px.pad2 = 0.0f;
    return px;
}

// colour = albedo * (ambient + (1 - ambient) * max(N.L, 0) * visibility)
SHARED_INLINE PixelAov shadeSurface(IN(FrameConstants) fc, float t, IN(SurfacePoint) sp, bool lit, float source) {
    float ndotl = max(dot(sp.shadingNormal, -fc.lightDirection), 0.0f);
    float direct = lit ? ndotl : 0.0f;
    PixelAov px;
    px.color = vec4(sp.albedo * (fc.ambient + (1.0f - fc.ambient) * direct), 1.0f);
    px.depth = t;
    px.normal = sp.shadingNormal;
    px.source = source;
    px.pad0 = 0.0f;
    px.pad1 = 0.0f;
    px.pad2 = 0.0f;
    return px;
}

MELDRT_NAMESPACE_END

#endif
