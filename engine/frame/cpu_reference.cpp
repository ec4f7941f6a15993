#include "frame/cpu_reference.h"

#include "accel/cpu_scene_bvh.h"
#include "core/error.h"
#include "frame/blend_regions.h"
#include "frame/brick_schedule.h"
#include "frame/sdf_scene.h"
#include "sdf/cpu_sdf_data.h"
#include "sdf/sdf_cache.h"

#include <algorithm>
#include <memory>
#include <thread>

namespace meldrt::gpu {
namespace {

// Frame constants of the calling thread's reference render (GLSL reads them as push constants).
thread_local const FrameConstants* tlFrame = nullptr;

// The two backend questions of render_pixel.h, answered by the shared BVH walk over the scene
// bound with CpuTraceScene::Bind.
// Whether the walk under way is a shadow ray (as g_shadowRay in resources.glsl).
thread_local bool tlShadowRay = false;

bool backendTraceClosest(const Ray& ray, float tMin, float tMax, uint mask, TriangleHit& hit) {
    tlShadowRay = false;
    return traceClosest(ray, tMin, tMax, mask, hit);
}

bool backendOccluded(const Ray& ray, float tMin, float tMax, uint mask) {
    tlShadowRay = true;
    bool occluded = traceAny(ray, tMin, tMax, mask);
    tlShadowRay = false;
    return occluded;
}

// Hybrid triangle lookups of the calling thread's pixel under way (ReferenceStats).
thread_local uint32_t tlPixelLookups = 0;

bool backendHybridTriangle(const Ray& ray, float tMin, float tMax, TriangleHit& hit) {
    ++tlPixelLookups;
    return traceTrianglesClosest(ray, tMin, tMax, MASK_HYBRID_TRIANGLES, hit);
}

} // namespace

// As g_hybridHit in resources.glsl: the composition of the closest SDF entry accepted so far.
struct HybridHit;
namespace {
thread_local HybridHit* tlHybridHit = nullptr;
} // namespace
} // namespace meldrt::gpu

#include "shared/brick_trace.h"

namespace meldrt::gpu {
namespace {
HybridHit backendHybridHit() { return *tlHybridHit; }
} // namespace
} // namespace meldrt::gpu

#include "shared/render_pixel.h"

namespace meldrt::gpu {

// The C++ definition every traversal needs (declared in bvh_traversal.h). Outside a reference
// render there are no SDF entries to reach, so no frame is bound there.
bool intersectProceduralEntry(uint entry, uint region, const Ray& worldRay, float tMin, float tMax, float& tHit) {
    if (!tlFrame) throw meldrt::Error("intersectProceduralEntry: no frame bound (SDF entries need frame constants)");
    if (tlFrame->pipeline == PIPELINE_SDF) return intersectSdfEntry(*tlFrame, entry, worldRay, tMin, tMax, tHit);
    HybridHit h;
    bool found = tlFrame->pipeline == PIPELINE_HYBRID_A ? intersectHybridEntry(*tlFrame, entry, region, worldRay, tMin, tMax, tlShadowRay, tHit, h)
                                                        : intersectBrickEntry(*tlFrame, entry, worldRay, tMin, tMax, tlShadowRay, tHit, h);
    if (found) *tlHybridHit = h;
    return found;
}

} // namespace meldrt::gpu

namespace meldrt {

BrickEntryHit referenceBrickEntryHit(const gpu::FrameConstants& fc, uint32_t entry, const glm::vec3& origin,
                                     const glm::vec3& direction, bool shadow) {
    gpu::Ray ray;
    ray.origin = origin;
    ray.direction = direction;
    BrickEntryHit out;
    gpu::HybridHit h;
    out.found = gpu::intersectBrickEntry(fc, entry, ray, 0.0f, gpu::RAY_TMAX, shadow, out.t, h);
    out.tSdf = h.tSdf;
    out.alpha = h.alpha;
    out.brick = h.brick;
    return out;
}

AovImage renderReference(const Scene& scene, const FrameDesc& desc, ReferenceStats* stats) {
    GeometryBuffers geometry = buildGeometryBuffers(scene.meshes);
    SdfSceneData fields = buildSdfSceneData(scene, {needsCoarseGrids(desc), needsFineGrids(desc)}, defaultSdfCacheDir());
    bool bricks = desc.pipeline == PipelineKind::HybridB;
    BrickSetData brickSet;
    if (bricks) brickSet = buildBrickSet(scene, fields.objects, fields.gridValues);
    std::unique_ptr<BlendRegionFinder> finder;
    if (usesBlendRegions(desc)) finder = std::make_unique<BlendRegionFinder>(fields.objects, fields.gridValues);
    FrameData frame = prepareFrame(scene, geometry, desc, bricks ? &brickSet.objectBounds : nullptr, finder.get());
    BrickPlan plan;
    CpuBrickData brickData;
    brickData.set = &brickSet;
    if (bricks) {
        BrickScheduler scheduler(brickSet);
        plan = scheduler.plan(scene, frame, desc.brickUpdate, UINT64_MAX, "the slot limit", finder.get()); // writes the entries' slot offsets
    }
    CpuTraceScene trace = CpuTraceScene::fromBuffers(std::move(geometry), frame.entries, frame.entryBvh, frame.regions, frame.regionCells);
    CpuSdfData sdf{fields.gridValues, fields.objects, frame.proximity, frame.entryBounds};
    if (bricks) {
        CpuTraceScene::Bind bindTrace(trace);
        CpuSdfData::Bind bindSdf(sdf);
        CpuBrickData::Bind bindBricks(brickData);
        runBrickWorkCpu(frame.constants, plan, brickData);
    }
    AovImage image;
    image.width = desc.width;
    image.height = desc.height;
    image.pixels.resize(size_t(desc.width) * desc.height);
    // Rows are independent: split them over the hardware threads.
    unsigned workers = std::max(1u, std::thread::hardware_concurrency());
    std::vector<std::thread> threads;
    std::vector<ReferenceStats> workerStats(workers);
    for (unsigned w = 0; w < workers; ++w) {
        threads.emplace_back([&, w] {
            ReferenceStats& ws = workerStats[w];
            CpuTraceScene::Bind bindTrace(trace);
            CpuSdfData::Bind bindSdf(sdf);
            CpuBrickData::Bind bindBricks(brickData);
            gpu::tlFrame = &frame.constants;
            gpu::HybridHit hybrid{};
            gpu::tlHybridHit = &hybrid;
            for (uint32_t y = w; y < desc.height; y += workers)
                for (uint32_t x = 0; x < desc.width; ++x) {
                    gpu::tlPixelLookups = 0;
                    CpuSdfReads reads;
                    {
                        CountSdfReads count(reads);
                        image.at(x, y) = gpu::renderPixel(frame.constants, glm::uvec2(x, y));
                    }
                    ws.fieldReads += reads.field;
                    ws.pixelsWithFieldReads += reads.field > 0 ? 1 : 0;
                    ws.proximityReads += reads.proximity;
                    ws.triangleLookups += gpu::tlPixelLookups;
                    ws.maxPixelLookups = std::max(ws.maxPixelLookups, gpu::tlPixelLookups);
                    ws.pixelsWithLookups += gpu::tlPixelLookups > 0 ? 1 : 0;
                }
            gpu::tlFrame = nullptr;
            gpu::tlHybridHit = nullptr;
        });
    }
    for (auto& t : threads) t.join();
    if (stats) {
        *stats = ReferenceStats{};
        for (const ReferenceStats& ws : workerStats) {
            stats->triangleLookups += ws.triangleLookups;
            stats->maxPixelLookups = std::max(stats->maxPixelLookups, ws.maxPixelLookups);
            stats->pixelsWithLookups += ws.pixelsWithLookups;
            stats->fieldReads += ws.fieldReads;
            stats->pixelsWithFieldReads += ws.pixelsWithFieldReads;
            stats->proximityReads += ws.proximityReads;
        }
    }
    return image;
}

} // namespace meldrt
