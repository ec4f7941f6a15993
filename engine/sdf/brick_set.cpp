#include "sdf/brick_set.h"

#include "core/error.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/brick_layout.h"
#include "shared/brick_update.h"

#include <algorithm>
#include <cmath>

namespace meldrt {

namespace {

thread_local const CpuBrickData* tlBricks = nullptr;

const CpuBrickData& boundBricks() {
    if (!tlBricks || !tlBricks->set) throw Error("brick data read outside CpuBrickData::Bind");
    return *tlBricks;
}

template <class T> const T& at(const std::vector<T>& v, uint32_t i, const char* what) {
    if (i >= v.size()) throw Error(std::string("brick fetch out of range: ") + what);
    return v[i];
}

struct Lattice {
    gpu::GpuBrickObject layout{};
    uint32_t texelsPerAxis = 0; // 9 * dims + 1
};

Lattice makeLattice(uint32_t resolution, float pad) {
    Lattice l;
    float voxel = 1.0f / float(resolution);
    float h = gpu::MODEL_HALF_EXTENT + pad;
    float c0 = -0.5f + 0.5f * voxel; // first sample of the coarse grid
    float k = std::ceil((c0 + h) / voxel);
    float origin = c0 - k * voxel;
    uint32_t dims = uint32_t(std::ceil((h - origin) / (gpu::BRICK_VOXELS * voxel)));
    l.layout.origin = glm::vec3(origin);
    l.layout.voxelSize = voxel;
    l.layout.dims = glm::uvec3(dims);
    l.texelsPerAxis = gpu::BRICK_VOXELS * dims + 1;
    return l;
}

} // namespace

float brickPadding(const Scene& scene, uint32_t objectIndex) {
    float pad = 0.0f;
    for (const Instance& in : scene.instances)
        if (in.objectIndex == objectIndex) pad = std::max(pad, sceneBlendPadding(scene) / in.scale);
    return pad;
}

BrickSetData buildBrickSet(const Scene& scene, const std::vector<gpu::GpuSdfObject>& objects,
                           const std::vector<float>& gridValues) {
    if (objects.size() != scene.objects.size()) throw Error("buildBrickSet: one GpuSdfObject per scene object expected");
    BrickSetData set;
    CpuSdfData fields{gridValues, objects, {}, {}};
    CpuSdfData::Bind bind(fields);
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        const Object& obj = scene.objects[o];
        gpu::GpuBrickObject layout{};
        layout.firstBrick = uint32_t(set.bricks.size());
        layout.nodeOffset = uint32_t(set.nodes.size());
        layout.indexOffset = uint32_t(set.indices.size());
        layout.ddaMaxSteps = uint32_t(gpu::BRICK_DDA_MAX_STEPS);
        bool used = std::any_of(scene.instances.begin(), scene.instances.end(),
                                [&](const Instance& in) { return in.objectIndex == o; });
        if (obj.type != ObjectType::Hybrid || !used) {
            set.objects.push_back(layout);
            set.objectBounds.push_back(Aabb{});
            continue;
        }
        float pad = brickPadding(scene, o);
        Lattice lat = makeLattice(obj.sdf.resolution, pad);
        layout.origin = lat.layout.origin;
        layout.voxelSize = lat.layout.voxelSize;
        layout.dims = lat.layout.dims;
        uint32_t n = lat.texelsPerAxis;
        // The own field at every lattice texel (texels shared by neighbouring bricks once).
        std::vector<float> values(size_t(n) * n * n);
        for (uint32_t z = 0; z < n; ++z)
            for (uint32_t y = 0; y < n; ++y)
                for (uint32_t x = 0; x < n; ++x)
                    values[(size_t(z) * n + y) * n + x] =
                        gpu::objectFieldDistance(objects[o], layout.origin + layout.voxelSize * glm::vec3(x, y, z), false);
        // Bricks overlapped by a triangle's box.
        uint32_t dims = layout.dims.x;
        std::vector<uint8_t> triangles(size_t(dims) * dims * dims, 0);
        const Mesh& mesh = scene.meshes[obj.meshIndex];
        float brickSize = gpu::BRICK_VOXELS * layout.voxelSize;
        auto brickOf = [&](float c) { return int(std::floor((c - layout.origin.x) / brickSize)); };
        for (const glm::uvec3& t : mesh.triangles) {
            Aabb box;
            box.expand(mesh.positions[t.x]);
            box.expand(mesh.positions[t.y]);
            box.expand(mesh.positions[t.z]);
            glm::ivec3 lo(brickOf(box.lo.x), brickOf(box.lo.y), brickOf(box.lo.z));
            glm::ivec3 hi(brickOf(box.hi.x), brickOf(box.hi.y), brickOf(box.hi.z));
            lo = glm::clamp(lo, glm::ivec3(0), glm::ivec3(int(dims) - 1));
            hi = glm::clamp(hi, glm::ivec3(0), glm::ivec3(int(dims) - 1));
            for (int z = lo.z; z <= hi.z; ++z)
                for (int y = lo.y; y <= hi.y; ++y)
                    for (int x = lo.x; x <= hi.x; ++x) triangles[(size_t(z) * dims + y) * dims + x] = 1;
        }
        std::vector<Aabb> boxes;
        Aabb bounds;
        for (uint32_t bz = 0; bz < dims; ++bz)
            for (uint32_t by = 0; by < dims; ++by)
                for (uint32_t bx = 0; bx < dims; ++bx) {
                    ++set.latticeCandidates;
                    float vmin = INFINITY, vmax = -INFINITY;
                    for (uint32_t z = 0; z <= gpu::BRICK_VOXELS; ++z)
                        for (uint32_t y = 0; y <= gpu::BRICK_VOXELS; ++y)
                            for (uint32_t x = 0; x <= gpu::BRICK_VOXELS; ++x) {
                                size_t gx = bx * gpu::BRICK_VOXELS + x, gy = by * gpu::BRICK_VOXELS + y,
                                       gz = bz * gpu::BRICK_VOXELS + z;
                                float v = values[(gz * n + gy) * n + gx];
                                vmin = std::min(vmin, v);
                                vmax = std::max(vmax, v);
                            }
                    bool holdsTriangles = triangles[(size_t(bz) * dims + by) * dims + bx] != 0;
                    if (!((vmin <= pad && vmax >= 0.0f) || holdsTriangles)) continue;
                    gpu::GpuBrick b{};
                    b.lo = layout.origin + brickSize * glm::vec3(bx, by, bz);
                    b.hi = b.lo + glm::vec3(brickSize);
                    b.coord = bx | (by << 10) | (bz << 20);
                    b.flags = holdsTriangles ? gpu::BRICK_FLAG_TRIANGLES : 0u;
                    set.bricks.push_back(b);
                    Aabb box;
                    box.lo = b.lo;
                    box.hi = b.hi;
                    boxes.push_back(box);
                    bounds.expand(b.lo);
                    bounds.expand(b.hi);
                }
        layout.brickCount = uint32_t(boxes.size());
        InstanceBvh bvh = buildInstanceBvh(boxes);
        set.nodes.insert(set.nodes.end(), bvh.nodes.begin(), bvh.nodes.end());
        set.indices.insert(set.indices.end(), bvh.indices.begin(), bvh.indices.end());
        set.objects.push_back(layout);
        set.objectBounds.push_back(bounds);
    }
    // Keep every array bindable.
    if (set.nodes.empty()) set.nodes.push_back(gpu::BvhNode{});
    if (set.indices.empty()) set.indices.push_back(0);
    if (set.bricks.empty()) set.bricks.push_back(gpu::GpuBrick{});
    return set;
}

std::vector<float> brickOwnValues(const BrickSetData& set, uint32_t objectIndex, uint32_t brick,
                                  const std::vector<gpu::GpuSdfObject>& objects, const std::vector<float>& gridValues) {
    CpuSdfData fields{gridValues, objects, {}, {}};
    CpuSdfData::Bind bind(fields);
    const gpu::GpuBrickObject& bo = set.objects.at(objectIndex);
    const gpu::GpuBrick& b = set.bricks.at(brick);
    std::vector<float> out(gpu::BRICK_TEXELS);
    for (uint32_t z = 0; z < gpu::BRICK_TEXELS_PER_AXIS; ++z)
        for (uint32_t y = 0; y < gpu::BRICK_TEXELS_PER_AXIS; ++y)
            for (uint32_t x = 0; x < gpu::BRICK_TEXELS_PER_AXIS; ++x)
                out[gpu::brickTexelIndex(0, x, y, z)] =
                    gpu::objectFieldDistance(objects[objectIndex], gpu::brickTexelPoint(bo, b, glm::uvec3(x, y, z)), false);
    return out;
}

CpuBrickData::Bind::Bind(const CpuBrickData& data) : previous_(tlBricks) { tlBricks = &data; }
CpuBrickData::Bind::~Bind() { tlBricks = previous_; }

} // namespace meldrt

namespace meldrt::gpu {
GpuBrickObject fetchBrickObject(uint i) { return at(boundBricks().set->objects, i, "brick object"); }
GpuBrick fetchBrick(uint i) { return at(boundBricks().set->bricks, i, "brick"); }
uint fetchBrickSlot(uint i) { return at(boundBricks().slots, i, "slot table"); }
uint fetchBrickWord(uint i) { return at(boundBricks().words, i, "slot word"); }
uint fetchBrickActive(uint i) { return at(boundBricks().active, i, "active"); }
uint fetchBrickPoolWord(uint i) {
    if (CpuSdfReads* reads = countedSdfReads()) ++reads->field;
    return at(boundBricks().pool, i, "brick pool word");
}
BvhNode fetchBrickNode(uint i) { return at(boundBricks().set->nodes, i, "brick node"); }
uint fetchBrickIndex(uint i) { return at(boundBricks().set->indices, i, "brick index"); }
uint fetchBlendBrick(uint i) { return at(boundBricks().records, i, "entry record"); }
uint fetchBrickPoseId(uint entry, uint k) {
    if (k >= MAX_BLEND_CONTRIBUTORS) throw Error("brick pose " + std::to_string(k) + " of an entry's list is out of range");
    return at(boundBricks().poses, entry, "brick poses").ids[k];
}
GpuBrickPose fetchBrickPose(uint entry, uint k) {
    if (k >= MAX_BLEND_CONTRIBUTORS) throw Error("brick pose " + std::to_string(k) + " of an entry's list is out of range");
    return at(boundBricks().poses, entry, "brick poses").poses[k];
}
} // namespace meldrt::gpu
