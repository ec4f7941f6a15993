// Assembly of the CPU SDF arrays and the C++ definitions of the SDF fetch functions.
#include "sdf/cpu_sdf_data.h"

#include "core/error.h"
#include "scene/scene.h"
#include "shared/proximity.h"
#include "shared/sdf_field.h"

#include <cassert>
#include <string>
#include <utility>

namespace meldrt {
namespace {

// Data read by this thread's fetch functions; set only inside CpuSdfData::Bind scopes.
thread_local const CpuSdfData* tlSdf = nullptr;
thread_local CpuSdfReads* tlReads = nullptr;

void checkGrid(const std::vector<float>& values, uint32_t offset, uint32_t n, size_t object) {
    if (n == 0) return;
    uint64_t end = uint64_t(offset) + uint64_t(n) * n * n;
    if (end > values.size())
        throw Error("SDF data: grid of object " + std::to_string(object) + " ends at value " + std::to_string(end) +
                    " of " + std::to_string(values.size()));
}

} // namespace

CountSdfReads::CountSdfReads(CpuSdfReads& into) : previous_(tlReads) { tlReads = &into; }
CountSdfReads::~CountSdfReads() { tlReads = previous_; }
CpuSdfReads* countedSdfReads() { return tlReads; }

CpuSdfData::Bind::Bind(const CpuSdfData& data) : previous_(tlSdf) { tlSdf = &data; }
CpuSdfData::Bind::~Bind() { tlSdf = previous_; }

float sceneBlendPadding(const Scene& scene) {
    uint32_t op = scene.blend.op == BlendOperator::Lse ? gpu::BLEND_LSE : gpu::BLEND_QUADRATIC;
    return gpu::blendPadding(op, scene.blend.radius);
}

Aabb paddedFieldBounds(const glm::mat4& worldFromObject, float pad) {
    const float h = gpu::MODEL_HALF_EXTENT;
    Aabb box = transformAabb(worldFromObject, Aabb{glm::vec3(-h), glm::vec3(h)});
    box.lo -= glm::vec3(pad);
    box.hi += glm::vec3(pad);
    return box;
}

CpuSdfData makeCpuSdfData(const std::vector<gpu::GpuInstance>& instances, const std::vector<Aabb>& paddedBoxes,
                          std::vector<gpu::GpuSdfObject> objects, std::vector<float> gridValues) {
    if (paddedBoxes.size() != instances.size())
        throw Error("SDF data: " + std::to_string(paddedBoxes.size()) + " boxes for " +
                    std::to_string(instances.size()) + " instances");
    for (size_t i = 0; i < objects.size(); ++i) {
        if (objects[i].kind != gpu::SDF_KIND_GRID) continue;
        checkGrid(gridValues, objects[i].coarseOffset, objects[i].coarseResolution, i);
        checkGrid(gridValues, objects[i].fineOffset, objects[i].fineResolution, i);
    }
    std::vector<uint32_t> blendable;
    for (size_t i = 0; i < instances.size(); ++i) {
        uint32_t object = instances[i].objectIndex;
        if (object >= objects.size())
            throw Error("SDF data: instance " + std::to_string(i) + " names object " + std::to_string(object) +
                        " of " + std::to_string(objects.size()));
        if (objects[object].kind != gpu::SDF_KIND_NONE) blendable.push_back(uint32_t(i));
    }
    CpuSdfData data;
    data.proximity = buildProximityBvh(paddedBoxes, blendable);
    data.instanceBounds = toGpuBoxes(paddedBoxes);
    data.objects = std::move(objects);
    data.gridValues = std::move(gridValues);
    return data;
}

CpuSdfScene::CpuSdfScene(const std::vector<Mesh>& meshes, std::vector<gpu::GpuInstance> instances,
                         const std::vector<Aabb>& paddedBoxes, std::vector<gpu::GpuSdfObject> objects,
                         std::vector<float> gridValues)
    : trace_(meshes, instances),
      sdf_(makeCpuSdfData(instances, paddedBoxes, std::move(objects), std::move(gridValues))) {}

} // namespace meldrt

// The fetch functions declared by sdf_field.h and proximity.h, reading the bound CpuSdfData.
namespace meldrt::gpu {

float fetchGridValue(uint i) {
    assert(tlSdf && i < tlSdf->gridValues.size());
    if (tlReads) ++tlReads->field;
    return tlSdf->gridValues[i];
}

GpuSdfObject fetchSdfObject(uint objectIndex) {
    assert(tlSdf && objectIndex < tlSdf->objects.size());
    return tlSdf->objects[objectIndex];
}

BvhNode fetchProximityNode(uint i) {
    assert(tlSdf && i < tlSdf->proximity.nodes.size());
    if (tlReads) ++tlReads->proximity;
    return tlSdf->proximity.nodes[i];
}

uint fetchProximityIndex(uint i) {
    assert(tlSdf && i < tlSdf->proximity.indices.size());
    return tlSdf->proximity.indices[i];
}

GpuBox fetchInstanceBounds(uint instanceIndex) {
    assert(tlSdf && instanceIndex < tlSdf->instanceBounds.size());
    return tlSdf->instanceBounds[instanceIndex];
}

} // namespace meldrt::gpu
