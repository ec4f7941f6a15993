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
// Blend regions (blend_regions.h): the procedural geometry of the selective hybrid scheme.
SHARED_CONST uint MASK_BLEND_REGION = 0x08u;

// FrameConstants::flags.
SHARED_CONST uint FRAME_FLAG_FINE_GRID = 1u;     // mesh fields sample the fine grid (SDF-only baseline)
SHARED_CONST uint FRAME_FLAG_BLEND_REGIONS = 2u; // selective Hybrid-A: procedural hits are blend regions
SHARED_CONST uint FRAME_FLAG_BLEND_BRICKS = 4u;  // selective Hybrid-B: bricks without a slot are not there
SHARED_CONST uint FRAME_FLAG_ENTRY_BRICK_TREES = 8u; // compute, selective Hybrid-B: entry records name trees of slotted bricks

// An instance-BVH leaf slot with this bit set holds blend region (slot & ~bit), not an entry.
// A brick slot-table value of NO_BLEND_REGION: the brick is outside every blend region.
SHARED_CONST uint ENTRY_REGION_BIT = 0x80000000u;
SHARED_CONST uint NO_BLEND_REGION = 0xFFFFFFFFu;

// What the procedural (SDF) entries of a frame do (FrameConstants::pipeline).
SHARED_CONST uint PIPELINE_TRIANGLE = 0u; // no SDF entries
SHARED_CONST uint PIPELINE_SDF = 1u;      // sphere-trace the blended field (SDF-only, or a hybrid's sdf pass)
SHARED_CONST uint PIPELINE_HYBRID_A = 2u; // sphere-trace, look up the hybrid triangle, compose
SHARED_CONST uint PIPELINE_HYBRID_B = 3u;     // brick DDA + cubic solve, look up the triangle, compose
SHARED_CONST uint PIPELINE_HYBRID_B_SDF = 4u; // brick DDA + cubic solve alone (Hybrid-B's sdf pass)

// Blend operators (FrameConstants::blendOperator).
SHARED_CONST uint BLEND_QUADRATIC = 0u;
SHARED_CONST uint BLEND_LSE = 1u;

// What a hybrid object's field is (GpuSdfObject::kind).
SHARED_CONST uint SDF_KIND_NONE = 0u;    // triangle object: no field
SHARED_CONST uint SDF_KIND_GRID = 1u;    // dense grids sampled from the mesh
SHARED_CONST uint SDF_KIND_SPHERE = 2u;  // radius 0.4
SHARED_CONST uint SDF_KIND_BOX = 3u;     // half-extent 0.4
SHARED_CONST uint SDF_KIND_CAPSULE = 4u; // radius 0.2, segment half-length 0.2 along Y
SHARED_CONST uint SDF_KIND_TORUS = 5u;   // major radius 0.28 in XZ, minor radius 0.12

// Half-extent of the model cube that normalised meshes and primitives fit in (object space).
SHARED_CONST float MODEL_HALF_EXTENT = 0.4f;

// Most blend contributors gathered for one query (see proximity.h for what happens past it).
SHARED_CONST uint MAX_BLEND_CONTRIBUTORS = 8u;

// The field of one scene object, in object space. Grids cover the model cube [-0.5, 0.5]^3;
// value (x, y, z) of a grid of resolution n sits at the voxel centre -0.5 + (i + 0.5) / n and
// is stored at offset + (z * n + y) * n + x of the grid-value buffer.
struct GpuSdfObject {
    uint kind;             // SDF_KIND_*
    uint coarseOffset;     // coarse grid (hybrid pipelines), SDF_KIND_GRID only
    uint coarseResolution;
    uint fineOffset;       // fine grid (SDF-only baseline), SDF_KIND_GRID only
    uint fineResolution;
    uint pad0;
    uint pad1;
    uint pad2;
};

// A world-space box (padded instance bounds for the proximity query).
struct GpuBox {
    vec3 lo;
    float pad0;
    vec3 hi;
    float pad1;
};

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
    uint brickSlotOffset; // Hybrid-B procedural entries: first of its object's bricks in the slot table
};

// Hybrid-B bricks (brick_trace.h). An object's brick lattice has texels at
// origin + voxelSize * g (g integer, >= 0); brick (bx, by, bz) holds the texels
// g = 9 * (bx, by, bz) + (0..9)^3, i.e. 9^3 voxels with shared border texels duplicated, so
// each brick is self-contained.
SHARED_CONST uint BRICK_VOXELS = 9u;
SHARED_CONST uint BRICK_TEXELS_PER_AXIS = 10u;
SHARED_CONST uint BRICK_TEXELS = 1000u;
// A slot stores the blended distance on the brick's 10^3 texels as 8-bit signed fixed point in
// voxel units, sparsely: the trace reads only the corners of voxels that change sign (a root, and
// the normal there), so only those are kept. The texels are grouped in 5^3 blocks of 2^3 texels;
// a block is stored when it holds a corner of such a voxel. A slot is a header of
// BRICK_SLOT_WORDS words (brick_layout.h): a 125-bit mask of the stored blocks (words 0-3), the
// number of stored blocks before each mask word (BRICK_PREFIX_WORD, a byte each), the first word
// of its blocks in the brick pool (BRICK_POOL_OFFSET_WORD), the box of the voxels that can hold a
// root (BRICK_BOX_WORD) and the blocks the slot owns at that offset (BRICK_BLOCK_CAPACITY_WORD, at
// least the stored ones). The blocks lie in the pool (BINDING_BRICK_POOL), BRICK_BLOCK_WORDS
// words each in mask order, texel (x, y, z) of a block in byte (x & 1) | (y & 1) << 1 |
// (z & 1) << 2. The update pass allocates them there (brick_update.comp): pool word 0 counts the
// words in use, word 1 is the pool's size in words. A refresh whose blocks fit the slot's
// capacity rewrites them in place; only a slot that needs more appends (and keeps the new
// capacity), so frames that refresh some slots leave few blocks behind. A frame that rewrites
// every slot starts the pool afresh, its headers cleared first (capacity 0).
// Normals are not stored: the trace takes the geometric normal from the trilinear gradient of the
// hit voxel's corners and shades with the blended field's own normal there (brick_trace.h).
// Distances are clamped to +-BRICK_DISTANCE_RANGE voxels, in steps of 1/31.75 voxel. Only the
// corners of a voxel that changes sign are read, and those lie within sqrt(3) L voxels of 0 for a
// field of Lipschitz constant L (1 for an exact distance; the bench's Suzanne grid reaches 1.83):
// the clamp keeps every sign and leaves those corners exact up to the step.
SHARED_CONST uint BRICK_BLOCKS_PER_AXIS = 5u;
SHARED_CONST uint BRICK_BLOCKS = 125u;
SHARED_CONST uint BRICK_BLOCK_WORDS = 2u;
SHARED_CONST uint BRICK_PREFIX_WORD = 4u;
SHARED_CONST uint BRICK_POOL_OFFSET_WORD = 5u;
SHARED_CONST uint BRICK_BOX_WORD = 6u; // brickPackBox of the voxels that can hold a root
SHARED_CONST uint BRICK_BLOCK_CAPACITY_WORD = 7u;
SHARED_CONST uint BRICK_SLOT_WORDS = 8u;
SHARED_CONST uint BRICK_POOL_FIRST_WORD = 2u; // pool words 0 and 1: words in use, size
// The most pool words one slot takes (every block stored).
SHARED_CONST uint BRICK_MAX_POOL_WORDS = 250u;
// The box word of a slot with no voxel whose corners straddle zero (brickVoxelHoldsZero).
SHARED_CONST uint BRICK_BOX_EMPTY = 0xFFFFFFFFu;
SHARED_CONST float BRICK_DISTANCE_RANGE = 4.0f;
SHARED_CONST int BRICK_DISTANCE_STEPS = 127; // quantized values are -127..127
SHARED_CONST uint BRICK_FLAG_TRIANGLES = 1u; // some triangle of the object's mesh overlaps the brick
SHARED_CONST uint BRICK_MAX_CONTRIBUTORS = MAX_BLEND_CONTRIBUTORS;

struct GpuBrickObject {
    vec3 origin;     // object-space position of lattice texel (0, 0, 0)
    float voxelSize; // object units (1 / coarse resolution)
    uvec3 dims;      // bricks per axis of the lattice
    uint firstBrick; // first of the object's candidate bricks in the brick array
    uint brickCount; // candidate bricks
    uint nodeOffset; // compute backend: root of the object's brick BVH in the brick-node buffer
    uint indexOffset;// ... and the first of its leaf slots in the brick-index buffer
    uint ddaMaxSteps;// BRICK_DDA_MAX_STEPS, read from data so shader compilers keep the DDA a loop
};

// One candidate brick (object space).
struct GpuBrick {
    vec3 lo;    // box of its 9^3 voxels
    uint coord; // brick coordinates bx | by << 10 | bz << 20
    vec3 hi;
    uint flags; // BRICK_FLAG_*
};

// One (instance, brick) refresh of the update pass: the brick's texels are the blend of these
// contributors (ids[0] is the instance's entry) written to `slot`.
struct GpuBrickWork {
    uint entry;  // procedural entry of the instance
    uint brick;  // index into the brick array
    uint slot;   // destination slot of the texel / active buffers
    uint count;  // contributors in ids
    uint ids[BRICK_MAX_CONTRIBUTORS];
};

// Seen only by C++ and the update pass (compute/brick_update.comp), so the other shaders'
// SPIR-V does not change (see bindings.h).
#if defined(__cplusplus) || defined(MELDRT_BRICK_UPDATE_PASS)
// Where a contributor's field lies relative to a Hybrid-B entry (brick_update.h): its object
// point q = c0 p.x + c1 p.y + c2 p.z + c3 from the entry's object point p, and its object
// distances in the entry's object units times distanceScale. Per frame, per (entry, contributor)
// pair, snapped so that a pair that moves rigidly keeps the same bits (brickPose, CPU).
struct GpuBrickPose {
    vec3 c0;
    vec3 c1;
    vec3 c2;
    vec3 c3;
    float distanceScale;
};

// Per entry: its contributor list (the entry first) and each contributor's pose.
struct GpuBrickPoses {
    uint ids[MAX_BLEND_CONTRIBUTORS]; // entry ids; BVH_INVALID_INDEX past the list
    GpuBrickPose poses[MAX_BLEND_CONTRIBUTORS];
};
#endif

// A part of world space where blending can change the surface of one hybrid instance (built per
// frame by engine/frame/blend_regions.cpp; see blend_regions.h). Outside every region of an
// instance, the instance is exactly its triangles.
struct GpuBlendRegion {
    vec3 lo;    // world box
    uint entry; // the instance's procedural (field) entry
    vec3 hi;
    uint count; // contributors in ids (>= 2): the entry's list (gatherContributors), in its order,
                // without those that provably leave the blend unchanged anywhere in the box
    uint ids[MAX_BLEND_CONTRIBUTORS];
    // The finder's cells inside the box: a grid of cellDims cells of cellSize from cellOrigin,
    // one byte per cell (x fastest, four to a word) from word cellMasks of the cell-mask buffer:
    // bit k set when ids[k] can change the blend in the cell (the others are exact no-ops
    // there), 0 for a cell where the blend provably equals the union near its surface. SDF work
    // happens only in cells with a mask. cellDims packs x | y << 10 | z << 20; 0: no cell grid,
    // the whole box is traced with every contributor.
    vec3 cellOrigin;
    uint cellMasks;
    vec3 cellSize;
    uint cellDims;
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
    uint shadows;      // 1: cast shadow rays
    uint cullMask;     // instance mask seen by primary rays
    uint shadowMask;   // instance mask seen by shadow rays
    uint blendOperator; // BLEND_QUADRATIC or BLEND_LSE
    float blendRadius;  // world units
    uint flags;         // FRAME_FLAG_*
    float compositionLower; // triangle/SDF separation below which the triangle is kept
    float compositionUpper; // separation above which the SDF is taken
    uint pipeline;          // PIPELINE_*: what an SDF entry's intersection does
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
static_assert(sizeof(meldrt::gpu::FrameConstants) == 128); // the guaranteed push-constant size
static_assert(offsetof(meldrt::gpu::FrameConstants, background) == 80 && offsetof(meldrt::gpu::FrameConstants, cullMask) == 96);
static_assert(sizeof(meldrt::gpu::PixelAov) == 48);
static_assert(sizeof(meldrt::gpu::GpuSdfObject) == 32);
static_assert(sizeof(meldrt::gpu::GpuBrickObject) == 48 && offsetof(meldrt::gpu::GpuBrickObject, dims) == 16);
static_assert(sizeof(meldrt::gpu::GpuBrick) == 32 && offsetof(meldrt::gpu::GpuBrick, hi) == 16);
static_assert(sizeof(meldrt::gpu::GpuBrickWork) == 48);
static_assert(sizeof(meldrt::gpu::GpuBrickPose) == 52);
static_assert(sizeof(meldrt::gpu::GpuBrickPoses) == 32 + 8 * 52);
static_assert(sizeof(meldrt::gpu::GpuBox) == 32 && offsetof(meldrt::gpu::GpuBox, hi) == 16);
static_assert(offsetof(meldrt::gpu::FrameConstants, blendRadius) == 108);
static_assert(meldrt::gpu::MAX_BLEND_CONTRIBUTORS <= 8); // GpuBlendRegion's cell masks are bytes
static_assert(sizeof(meldrt::gpu::GpuBlendRegion) == 96 && offsetof(meldrt::gpu::GpuBlendRegion, hi) == 16 &&
              offsetof(meldrt::gpu::GpuBlendRegion, cellOrigin) == 64 && offsetof(meldrt::gpu::GpuBlendRegion, cellSize) == 80);
#endif

#endif
