// The single producer of the ray-tracing buffers both backends use (concatenated, BVH-ordered
// mesh geometry, GpuMesh records, GpuInstances and the instance BVH), plus a CPU tracer that
// walks them with the shared GLSL/C++ traversal (shaders_glsl/shared/bvh_traversal.h).
#pragma once

#include "accel/bvh.h"

#include <cstdint>
#include <vector>

namespace meldrt {

// All meshes' geometry, concatenated. Per mesh: its vertices (positions/normals share global
// indices), its triangles in BVH order with global vertex indices, its BVH nodes with mesh-local
// indices (see bvh_traversal.h), and one GpuMesh with the offsets.
struct GeometryBuffers {
    std::vector<glm::vec3> positions, normals;
    std::vector<glm::uvec3> triangles;
    std::vector<gpu::BvhNode> meshNodes;
    std::vector<gpu::GpuMesh> meshes;
    std::vector<Aabb> meshBounds; // object-space bounds of each mesh's triangles; empty: none
};

// Throws Error when a mesh's normals do not match its positions one to one, or on what
// buildTriangleBvh rejects.
GeometryBuffers buildGeometryBuffers(const std::vector<Mesh>& meshes);

// Fills objectFromWorld (the inverse) and scale (cube root of |det|, i.e. the uniform scale).
gpu::GpuInstance makeGpuInstance(const glm::mat4& worldFromObject, uint32_t meshIndex, uint32_t mask,
                                 const glm::vec3& color = glm::vec3(0.8f), uint32_t objectIndex = 0);

// World box of an instance, padded by a small relative margin: the traversal transforms the ray,
// not the mesh, so a hit on the mesh's boundary may land an ulp outside the rounded corners.
Aabb instanceWorldBounds(const glm::mat4& worldFromObject, const Aabb& objectBounds);

// Instance BVH over instanceWorldBounds of every instance. Throws Error on a bad meshIndex.
InstanceBvh buildInstanceBvh(const GeometryBuffers& geometry, const std::vector<gpu::GpuInstance>& instances);

// CPU reference tracer over exactly the arrays the GPU backend uploads. The shared traversal
// reads them through the fetch functions, which follow a thread_local pointer set for the
// duration of each trace call; so a scene may be traced from several threads at once.
class CpuTraceScene {
public:
    CpuTraceScene(const std::vector<Mesh>& meshes, std::vector<gpu::GpuInstance> instances);
    // Over buffers built elsewhere (a factory, not a constructor, so that brace-initialised
    // mesh lists stay unambiguous).
    static CpuTraceScene fromBuffers(GeometryBuffers geometry, std::vector<gpu::GpuInstance> instances);
    // With a given instance BVH (entries whose boxes are not their mesh bounds, e.g. SDF volumes).
    // regions: the blend regions that instance-BVH slots with ENTRY_REGION_BIT name, and
    // regionCells their cell bits (FrameData::regionCells).
    static CpuTraceScene fromBuffers(GeometryBuffers geometry, std::vector<gpu::GpuInstance> instances,
                                     InstanceBvh instanceBvh, std::vector<gpu::GpuBlendRegion> regions = {},
                                     std::vector<uint32_t> regionCells = {});

    bool traceClosest(const gpu::Ray& ray, float tMin, float tMax, uint32_t cullMask, gpu::TriangleHit& hit) const;
    bool traceAny(const gpu::Ray& ray, float tMin, float tMax, uint32_t cullMask) const;

    const GeometryBuffers& geometry() const { return geometry_; }
    const std::vector<gpu::GpuInstance>& instances() const { return instances_; }
    const InstanceBvh& instanceBvh() const { return instanceBvh_; }
    const std::vector<gpu::GpuBlendRegion>& regions() const { return regions_; }
    const std::vector<uint32_t>& regionCells() const { return regionCells_; }

    // Makes this scene the one the shared fetch functions read for the scope's lifetime, so
    // shared shading code (which fetches instances, triangles and normals) can run on the CPU.
    class Bind {
    public:
        explicit Bind(const CpuTraceScene& scene);
        ~Bind();
        Bind(const Bind&) = delete;
        Bind& operator=(const Bind&) = delete;

    private:
        const CpuTraceScene* previous_;
    };

    // Fetch counts of the calling thread (all scenes), for traversal-quality checks.
    struct Counters {
        uint64_t instanceNodes = 0, meshNodes = 0, triangles = 0;
    };
    static Counters& threadCounters();

private:
    CpuTraceScene() = default;

    GeometryBuffers geometry_;
    std::vector<gpu::GpuInstance> instances_;
    InstanceBvh instanceBvh_;
    std::vector<gpu::GpuBlendRegion> regions_;
    std::vector<uint32_t> regionCells_;
};

} // namespace meldrt
