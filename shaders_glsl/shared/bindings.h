// Descriptor binding numbers of set 0, shared by both backends and the C++ side.
#ifndef MELDRT_SHARED_BINDINGS_H
#define MELDRT_SHARED_BINDINGS_H

#include "common.h"

MELDRT_NAMESPACE_BEGIN
SHARED_CONST uint BINDING_OUTPUT = 0;          // PixelAov[width * height]
SHARED_CONST uint BINDING_POSITIONS = 1;       // vec3 per vertex
SHARED_CONST uint BINDING_NORMALS = 2;         // vec3 per vertex
SHARED_CONST uint BINDING_TRIANGLES = 3;       // uvec3 per triangle, BVH order, global vertex indices
SHARED_CONST uint BINDING_MESHES = 4;          // GpuMesh per mesh
SHARED_CONST uint BINDING_MESH_NODES = 5;      // BvhNode, all meshes' BVHs concatenated
SHARED_CONST uint BINDING_INSTANCES = 6;       // GpuInstance per instance
SHARED_CONST uint BINDING_INSTANCE_NODES = 7;  // BvhNode of the instance BVH (compute backend)
SHARED_CONST uint BINDING_INSTANCE_INDICES = 8;// instance ids referenced by instance BVH leaves
SHARED_CONST uint BINDING_TLAS = 9;            // top-level acceleration structure (rt backend)
SHARED_CONST uint BINDING_GRID_VALUES = 10;      // float: all objects' dense grids
SHARED_CONST uint BINDING_SDF_OBJECTS = 11;      // GpuSdfObject per scene object
SHARED_CONST uint BINDING_PROXIMITY_NODES = 12;  // BvhNode of the proximity BVH
SHARED_CONST uint BINDING_PROXIMITY_INDICES = 13;// instance ids referenced by its leaves
SHARED_CONST uint BINDING_INSTANCE_BOUNDS = 14;  // GpuBox per instance: padded world bounds
SHARED_CONST uint BINDING_BRICK_OBJECTS = 15;   // GpuBrickObject per scene object (Hybrid-B)
SHARED_CONST uint BINDING_BRICKS = 16;          // GpuBrick: all objects' candidate bricks
SHARED_CONST uint BINDING_BRICK_SLOTS = 17;     // uint slot per (procedural entry, brick), see GpuInstance
SHARED_CONST uint BINDING_BRICK_TEXELS = 18;    // BRICK_SLOT_WORDS words a slot: the header of its sparse texels (gpu_types.h)
SHARED_CONST uint BINDING_BRICK_ACTIVE = 19;    // uint per slot: 1 when its texels change sign
SHARED_CONST uint BINDING_BRICK_NODES = 20;     // BvhNode: per-object brick BVHs (compute backend)
SHARED_CONST uint BINDING_BRICK_INDICES = 21;   // brick indices referenced by their leaves
SHARED_CONST uint BINDING_BRICK_WORK = 22;      // GpuBrickWork per refreshed brick this frame
SHARED_CONST uint BINDING_BLEND_REGIONS = 23;  // GpuBlendRegion per blend region (selective scheme)
SHARED_CONST uint BINDING_BLEND_BRICKS = 24;  // the entry records (proximity.h), per entry the offset of its record,
                                               // then the records: its contributors, then for selective Hybrid-B on rt the
                                               // brick (within its object) of each primitive of its BLAS, on compute
                                               // the root and first leaf of its tree of slotted bricks
SHARED_CONST uint BINDING_BLEND_CELLS = 25;   // uint: the blend regions' cell masks (GpuBlendRegion::cellMasks)
SHARED_CONST uint BINDING_BRICK_BOX_JOBS = 26; // rt, selective Hybrid-B: [count, then (entry, brick within its object) per
                                               // BLAS primitive rebuilt this frame] (compute/brick_boxes.comp)
// Seen only by C++ and the box pass: glslang emits every global constant (26 was there already,
// BINDING_COUNT's old value), and new values in the other shaders' SPIR-V would make lavapipe
// recompile them all (minutes for the compute trace).
#if defined(__cplusplus) || defined(MELDRT_BRICK_BOXES_PASS)
SHARED_CONST uint BINDING_BRICK_AABBS = 27;    // ... and its output: one VkAabbPositionsKHR (6 floats) per job
#endif
SHARED_CONST uint BINDING_BRICK_POOL = 28;     // uint: the stored texel blocks of every slot (gpu_types.h)
// Seen only by C++ and the update pass, for the same reason.
#if defined(__cplusplus) || defined(MELDRT_BRICK_UPDATE_PASS)
SHARED_CONST uint BINDING_BRICK_POSES = 29;    // GpuBrickPoses per entry: its contributors' poses (brick_update.h)
#endif
#ifdef __cplusplus
SHARED_CONST uint BINDING_COUNT = 30;
#endif

// Far end of every primary and shadow ray (finite: both backends treat it the same way).
SHARED_CONST float RAY_TMAX = 1.0e30f;
MELDRT_NAMESPACE_END

#endif
