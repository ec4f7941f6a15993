// The arrays the shared SDF code (shaders_glsl/shared/sdf_field.h, proximity.h, sphere_trace.h)
// reads through its fetch functions, held on the CPU, and the C++ side of that fetch contract:
// the same arrays a GPU backend uploads, so C++ references run the very same code.
#pragma once

#include "accel/cpu_scene_bvh.h"
#include "accel/proximity_bvh.h"
#include "scene/mesh.h"
#include "shared/gpu_types.h"

#include <cstdint>
#include <vector>

namespace meldrt {

struct Scene;

struct CpuSdfData {
    std::vector<float> gridValues;             // fetchGridValue: every object's dense grids
    std::vector<gpu::GpuSdfObject> objects;    // fetchSdfObject: one per scene object
    ProximityBvh proximity;                    // fetchProximityNode / fetchProximityIndex
    std::vector<gpu::GpuBox> instanceBounds;   // fetchInstanceBounds: padded world box per instance

    // Makes this data the one the fetch functions of the calling thread read, for the scope's
    // lifetime (nesting restores the previous one). fetchInstance comes from CpuTraceScene::Bind,
    // which must be active as well wherever instances are read.
    class Bind {
    public:
        explicit Bind(const CpuSdfData& data);
        ~Bind();
        Bind(const Bind&) = delete;
        Bind& operator=(const Bind&) = delete;

    private:
        const CpuSdfData* previous_;
    };
};

// What the calling thread's shared code reads while a CountSdfReads scope is open: the C++
// measure of SDF work (the C++ reference's ReferenceStats). Field reads: grid values
// (fetchGridValue) and brick pool words (fetchBrickPoolWord, Hybrid-B's stored texels);
// proximity reads: proximity-BVH nodes (fetchProximityNode, a contributor gather). Outside a
// scope nothing is counted, so the CPU region search and brick update pay one test of a
// thread-local pointer per read, not a count.
struct CpuSdfReads {
    uint64_t field = 0;
    uint64_t proximity = 0;
};
class CountSdfReads {
public:
    explicit CountSdfReads(CpuSdfReads& into);
    ~CountSdfReads();
    CountSdfReads(const CountSdfReads&) = delete;
    CountSdfReads& operator=(const CountSdfReads&) = delete;

private:
    CpuSdfReads* previous_;
};
// The calling thread's open count, or null.
CpuSdfReads* countedSdfReads();

// The world box of an instance's object cube [-0.4, 0.4]^3 (where every object surface lies),
// padded by `pad` world units on every side.
Aabb paddedFieldBounds(const glm::mat4& worldFromObject, float pad);

// The scene's blend padding, world units: gpu::blendPadding (shaders_glsl/shared/sdf_blend.h)
// of its operator and radius, the one padding of every proximity box and every volume that must
// hold the contributors that matter (the radius for the quadratic form, 2.125 radii for LSE).
float sceneBlendPadding(const Scene& scene);

// Checks and assembles: instanceBounds from paddedBoxes (one per instance), and the proximity
// BVH over every instance whose object has a field (kind != SDF_KIND_NONE). Throws Error on
// mismatched sizes, an objectIndex out of range, or a grid range outside gridValues.
CpuSdfData makeCpuSdfData(const std::vector<gpu::GpuInstance>& instances, const std::vector<Aabb>& paddedBoxes,
                          std::vector<gpu::GpuSdfObject> objects, std::vector<float> gridValues = {});

// A trace scene (for fetchInstance) and its SDF data together: everything needed to run the
// shared SDF functions on the CPU, bound with one scope.
class CpuSdfScene {
public:
    CpuSdfScene(const std::vector<Mesh>& meshes, std::vector<gpu::GpuInstance> instances,
                const std::vector<Aabb>& paddedBoxes, std::vector<gpu::GpuSdfObject> objects,
                std::vector<float> gridValues = {});

    const CpuTraceScene& trace() const { return trace_; }
    const CpuSdfData& sdf() const { return sdf_; }

    class Bind {
    public:
        explicit Bind(const CpuSdfScene& scene) : trace_(scene.trace_), sdf_(scene.sdf_) {}

    private:
        CpuTraceScene::Bind trace_;
        CpuSdfData::Bind sdf_;
    };

private:
    CpuTraceScene trace_;
    CpuSdfData sdf_;
};

} // namespace meldrt
