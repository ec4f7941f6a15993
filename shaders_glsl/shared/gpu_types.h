// GPU data layouts shared by C++ and GLSL. All buffers use the scalar block layout; C++ checks
// every size and offset with static_assert below.
#ifndef MELDRT_SHARED_GPU_TYPES_H
#define MELDRT_SHARED_GPU_TYPES_H

#include "common.h"

MELDRT_NAMESPACE_BEGIN

// Instance masks (DESIGN.md): triangle objects, triangles of hybrid objects, hybrid procedural.
SHARED_CONST uint MASK_TRIANGLE_OBJECT = 0x01u;
SHARED_CONST uint MASK_HYBRID_TRIANGLES = 0x02u;
SHARED_CONST uint MASK_HYBRID_PROCEDURAL = 0x04u;

// Node of a flattened BVH (per-mesh triangle BVH and the instance BVH use the same layout).
// count > 0: leaf holding primitives [first, first + count) of its primitive array.
// count == 0: interior node whose children are nodes first and first + 1.
struct BvhNode {
    vec3 lo;    // bounds minimum
    uint first; // first primitive (leaf) or left child index (interior)
    vec3 hi;    // bounds maximum
    uint count; // primitive count, 0 for interior nodes
};

// Where one mesh lives in the concatenated geometry buffers.
struct GpuMesh {
    uint nodeOffset;     // first node of this mesh's BVH in the mesh-node buffer
    uint triangleOffset; // first triangle in the index buffer (triangles stored in BVH order)
    uint triangleCount;  // number of triangles
    uint vertexCount;    // number of vertices (indices are global into the vertex buffers)
};

// One instance of an object in the scene, as seen by both backends.
struct GpuInstance {
    mat4 worldFromObject; // object-to-world transform (uniform scale only)
    mat4 objectFromWorld; // its inverse
    vec3 color;           // linear albedo
    uint meshIndex;       // index into the GpuMesh array
    uint mask;            // one of the MASK_* bits
    float scale;          // uniform scale factor of worldFromObject
    uint objectIndex;     // index of the scene object
    uint pad0;
};

// Per-frame constants (push constants on both backends).
struct FrameConstants {
    vec3 cameraPosition;
    float tanHalfFovY;  // tan(fov_y / 2)
    vec3 cameraForward; // unit
    float aspect;       // width / height
    vec3 cameraRight;   // unit
    uint width;
    vec3 cameraUp;      // unit, orthogonal to forward and right
    uint height;
    vec3 lightDirection; // unit, direction the light travels
    float ambient;
    vec3 background;
    uint shadows;    // 1: cast shadow rays
    uint cullMask;   // instance mask seen by primary rays
    uint shadowMask; // instance mask seen by shadow rays
    uint pad0;
    uint pad1;
};

// One output pixel: every AOV the EXR writer needs.
struct PixelAov {
    vec4 color;   // linear RGB + alpha (1 on hit, 0 on miss)
    float depth;  // ray distance t along the normalised primary ray, +inf on a miss
    vec3 normal;  // world-space shading normal facing the camera, 0 on a miss
    float source; // 0 triangle, 1 SDF, in between where composition interpolates
    float pad0;
    float pad1;
    float pad2;
};

MELDRT_NAMESPACE_END

#ifdef __cplusplus
#include <cstddef>
static_assert(sizeof(meldrt::gpu::BvhNode) == 32);
static_assert(offsetof(meldrt::gpu::BvhNode, first) == 12 && offsetof(meldrt::gpu::BvhNode, count) == 28);
static_assert(sizeof(meldrt::gpu::GpuMesh) == 16);
static_assert(sizeof(meldrt::gpu::GpuInstance) == 160);
static_assert(offsetof(meldrt::gpu::GpuInstance, color) == 128 && offsetof(meldrt::gpu::GpuInstance, mask) == 144);
static_assert(sizeof(meldrt::gpu::FrameConstants) == 112);
static_assert(offsetof(meldrt::gpu::FrameConstants, background) == 80 && offsetof(meldrt::gpu::FrameConstants, cullMask) == 96);
static_assert(sizeof(meldrt::gpu::PixelAov) == 48);
#endif

#endif
