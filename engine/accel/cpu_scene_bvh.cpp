// Buffer assembly for both backends and the C++ side of the shared traversal's fetch contract.
#include "accel/cpu_scene_bvh.h"

#include "core/error.h"

#include <cassert>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace meldrt {
namespace {

// Scene being traced by this thread; set only inside CpuTraceScene::trace* calls.
thread_local const CpuTraceScene* tlScene = nullptr;
thread_local CpuTraceScene::Counters tlCounters;

class SceneScope {
public:
    explicit SceneScope(const CpuTraceScene* scene) : previous_(tlScene) { tlScene = scene; }
    ~SceneScope() { tlScene = previous_; }
    SceneScope(const SceneScope&) = delete;
    SceneScope& operator=(const SceneScope&) = delete;

private:
    const CpuTraceScene* previous_;
};

uint32_t checkedU32(size_t n, const char* what) {
    if (n > std::numeric_limits<uint32_t>::max()) throw Error(std::string("geometry buffers: too many ") + what);
    return uint32_t(n);
}

Aabb rootBounds(const TriangleBvh& bvh) {
    if (isEmptyBvh(bvh.nodes)) return Aabb{};
    return Aabb{bvh.nodes[0].lo, bvh.nodes[0].hi};
}

void appendMesh(GeometryBuffers& out, const Mesh& mesh, size_t meshIndex) {
    if (mesh.normals.size() != mesh.positions.size())
        throw Error("geometry buffers: mesh " + std::to_string(meshIndex) + " has " +
                    std::to_string(mesh.normals.size()) + " normals for " + std::to_string(mesh.positions.size()) +
                    " positions");
    TriangleBvh bvh = buildTriangleBvh(mesh);
    gpu::GpuMesh record{};
    record.nodeOffset = checkedU32(out.meshNodes.size(), "BVH nodes");
    record.triangleOffset = checkedU32(out.triangles.size(), "triangles");
    record.triangleCount = checkedU32(mesh.triangles.size(), "triangles");
    record.vertexCount = checkedU32(mesh.positions.size(), "vertices");
    checkedU32(out.positions.size() + mesh.positions.size(), "vertices");
    uint32_t vertexBase = uint32_t(out.positions.size());
    out.meshNodes.insert(out.meshNodes.end(), bvh.nodes.begin(), bvh.nodes.end());
    for (uint32_t original : bvh.triangleOrder) out.triangles.push_back(mesh.triangles[original] + vertexBase);
    out.positions.insert(out.positions.end(), mesh.positions.begin(), mesh.positions.end());
    out.normals.insert(out.normals.end(), mesh.normals.begin(), mesh.normals.end());
    out.meshes.push_back(record);
    out.meshBounds.push_back(rootBounds(bvh));
}

float maxAbsComponent(const glm::vec3& v) {
    return std::max(std::fabs(v.x), std::max(std::fabs(v.y), std::fabs(v.z)));
}

} // namespace

GeometryBuffers buildGeometryBuffers(const std::vector<Mesh>& meshes) {
    GeometryBuffers out;
    for (size_t i = 0; i < meshes.size(); ++i) appendMesh(out, meshes[i], i);
    return out;
}

gpu::GpuInstance makeGpuInstance(const glm::mat4& worldFromObject, uint32_t meshIndex, uint32_t mask,
                                 const glm::vec3& color, uint32_t objectIndex) {
    gpu::GpuInstance instance{};
    instance.worldFromObject = worldFromObject;
    instance.objectFromWorld = glm::inverse(worldFromObject);
    instance.color = color;
    instance.meshIndex = meshIndex;
    instance.mask = mask;
    instance.scale = std::cbrt(std::fabs(glm::determinant(glm::mat3(worldFromObject))));
    instance.objectIndex = objectIndex;
    instance.brickSlotOffset = 0;
    return instance;
}

Aabb instanceWorldBounds(const glm::mat4& worldFromObject, const Aabb& objectBounds) {
    if (objectBounds.empty()) return Aabb{};
    Aabb box = transformAabb(worldFromObject, objectBounds);
    // 1e-5 relative to the coordinates' magnitude is far above the few ulps of rounding in
    // either transform and far below anything that would cost traversal time.
    float magnitude = std::max(maxAbsComponent(box.lo), maxAbsComponent(box.hi));
    float pad = 1e-5f * magnitude + std::numeric_limits<float>::min();
    box.lo -= glm::vec3(pad);
    box.hi += glm::vec3(pad);
    return box;
}

InstanceBvh buildInstanceBvh(const GeometryBuffers& geometry, const std::vector<gpu::GpuInstance>& instances) {
    std::vector<Aabb> boxes;
    boxes.reserve(instances.size());
    for (size_t i = 0; i < instances.size(); ++i) {
        const gpu::GpuInstance& instance = instances[i];
        if (instance.meshIndex >= geometry.meshes.size())
            throw Error("instance " + std::to_string(i) + " names mesh " + std::to_string(instance.meshIndex) +
                        " of " + std::to_string(geometry.meshes.size()));
        boxes.push_back(instanceWorldBounds(instance.worldFromObject, geometry.meshBounds[instance.meshIndex]));
    }
    return buildInstanceBvh(boxes);
}

CpuTraceScene::CpuTraceScene(const std::vector<Mesh>& meshes, std::vector<gpu::GpuInstance> instances)
    : geometry_(buildGeometryBuffers(meshes)), instances_(std::move(instances)),
      instanceBvh_(buildInstanceBvh(geometry_, instances_)) {}

CpuTraceScene CpuTraceScene::fromBuffers(GeometryBuffers geometry, std::vector<gpu::GpuInstance> instances) {
    CpuTraceScene scene;
    scene.geometry_ = std::move(geometry);
    scene.instances_ = std::move(instances);
    scene.instanceBvh_ = buildInstanceBvh(scene.geometry_, scene.instances_);
    return scene;
}

CpuTraceScene CpuTraceScene::fromBuffers(GeometryBuffers geometry, std::vector<gpu::GpuInstance> instances,
                                         InstanceBvh instanceBvh, std::vector<gpu::GpuBlendRegion> regions,
                                         std::vector<uint32_t> regionCells) {
    CpuTraceScene scene;
    scene.geometry_ = std::move(geometry);
    scene.instances_ = std::move(instances);
    scene.instanceBvh_ = std::move(instanceBvh);
    scene.regions_ = std::move(regions);
    scene.regionCells_ = std::move(regionCells);
    return scene;
}

bool CpuTraceScene::traceClosest(const gpu::Ray& ray, float tMin, float tMax, uint32_t cullMask,
                                 gpu::TriangleHit& hit) const {
    SceneScope scope(this);
    return gpu::traceClosest(ray, tMin, tMax, cullMask, hit);
}

bool CpuTraceScene::traceAny(const gpu::Ray& ray, float tMin, float tMax, uint32_t cullMask) const {
    SceneScope scope(this);
    return gpu::traceAny(ray, tMin, tMax, cullMask);
}

CpuTraceScene::Bind::Bind(const CpuTraceScene& scene) : previous_(tlScene) { tlScene = &scene; }
CpuTraceScene::Bind::~Bind() { tlScene = previous_; }

CpuTraceScene::Counters& CpuTraceScene::threadCounters() { return tlCounters; }

} // namespace meldrt

// The fetch functions declared by bvh_traversal.h, reading the scene of the current trace call.
namespace meldrt::gpu {

BvhNode fetchInstanceNode(uint i) {
    const auto& nodes = tlScene->instanceBvh().nodes;
    assert(i < nodes.size());
    ++tlCounters.instanceNodes;
    return nodes[i];
}

uint fetchInstanceIndex(uint i) {
    const auto& indices = tlScene->instanceBvh().indices;
    assert(i < indices.size());
    return indices[i];
}

GpuInstance fetchInstance(uint i) {
    const auto& instances = tlScene->instances();
    assert(i < instances.size());
    return instances[i];
}

GpuBlendRegion fetchBlendRegion(uint i) {
    const auto& regions = tlScene->regions();
    assert(i < regions.size());
    return regions[i];
}

uint fetchBlendCellWord(uint i) {
    const auto& cells = tlScene->regionCells();
    assert(i < cells.size());
    return cells[i];
}

GpuMesh fetchMesh(uint i) {
    const auto& meshes = tlScene->geometry().meshes;
    assert(i < meshes.size());
    return meshes[i];
}

BvhNode fetchMeshNode(uint i) {
    const auto& nodes = tlScene->geometry().meshNodes;
    assert(i < nodes.size());
    ++tlCounters.meshNodes;
    return nodes[i];
}

uvec3 fetchTriangle(uint i) {
    const auto& triangles = tlScene->geometry().triangles;
    assert(i < triangles.size());
    ++tlCounters.triangles;
    return triangles[i];
}

vec3 fetchNormal(uint i) {
    const auto& normals = tlScene->geometry().normals;
    assert(i < normals.size());
    return normals[i];
}

vec3 fetchPosition(uint i) {
    const auto& positions = tlScene->geometry().positions;
    assert(i < positions.size());
    return positions[i];
}

} // namespace meldrt::gpu
