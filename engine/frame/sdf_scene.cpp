#include "frame/sdf_scene.h"

#include "core/error.h"
#include "sdf/sdf_cache.h"

#include <map>
#include <tuple>

namespace meldrt {

uint32_t sdfPrimitiveKind(Primitive p) {
    switch (p) {
    case Primitive::Sphere: return gpu::SDF_KIND_SPHERE;
    case Primitive::Box: return gpu::SDF_KIND_BOX;
    case Primitive::Capsule: return gpu::SDF_KIND_CAPSULE;
    case Primitive::Torus: return gpu::SDF_KIND_TORUS;
    case Primitive::None: break;
    }
    return gpu::SDF_KIND_GRID;
}

float sdfGridBand(uint32_t resolution) { return 0.1f + 3.0f / float(resolution); }

SdfSceneData buildSdfSceneData(const Scene& scene, const SdfGridNeeds& needs, const std::filesystem::path& cacheDir) {
    SdfSceneData data;
    // Grids are per (mesh, resolution, sign): objects sharing a mesh share its grids.
    std::map<std::tuple<uint32_t, uint32_t, SdfSign>, uint32_t> offsets;
    auto grid = [&](uint32_t meshIndex, uint32_t resolution, SdfSign sign, uint64_t& bytes) {
        auto key = std::make_tuple(meshIndex, resolution, sign);
        auto it = offsets.find(key);
        if (it != offsets.end()) return it->second;
        DenseGrid g = loadOrBuildMeshSdf(scene.meshes[meshIndex], resolution, sdfGridBand(resolution), cacheDir,
                                         nullptr, sign);
        if (data.gridValues.size() + g.values.size() > 0xFFFFFFFFull) throw Error("SDF grids exceed 2^32 values");
        uint32_t offset = uint32_t(data.gridValues.size());
        data.gridValues.insert(data.gridValues.end(), g.values.begin(), g.values.end());
        bytes += g.values.size() * sizeof(float);
        offsets.emplace(key, offset);
        return offset;
    };
    for (const Object& obj : scene.objects) {
        gpu::GpuSdfObject o{};
        o.kind = obj.type == ObjectType::Triangle ? gpu::SDF_KIND_NONE : sdfPrimitiveKind(obj.primitive);
        if (o.kind == gpu::SDF_KIND_GRID) {
            if (needs.coarse) {
                o.coarseResolution = obj.sdf.resolution;
                o.coarseOffset = grid(obj.meshIndex, obj.sdf.resolution, obj.sdf.sign, data.coarseBytes);
            }
            if (needs.fine) {
                o.fineResolution = kFineGridResolution;
                o.fineOffset = grid(obj.meshIndex, kFineGridResolution, obj.sdf.sign, data.fineBytes);
            }
        }
        data.objects.push_back(o);
    }
    if (data.gridValues.empty()) data.gridValues.push_back(0.0f); // keeps the buffer bindable
    return data;
}

} // namespace meldrt
