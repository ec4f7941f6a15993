#include "frame/frame_setup.h"

#include "core/error.h"
#include "core/parallel.h"
#include "frame/blend_regions.h"
#include "sdf/brick_set.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/composition.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace meldrt {

namespace {

Aabb paddedCube(float pad) {
    Aabb b;
    b.lo = glm::vec3(-gpu::MODEL_HALF_EXTENT - pad);
    b.hi = glm::vec3(gpu::MODEL_HALF_EXTENT + pad);
    return b;
}

gpu::GpuBox emptyGpuBox() { return toGpuBox(Aabb{}); }

bool seesFields(PipelineKind p) { return p != PipelineKind::Triangle; }

uint32_t smallestCoarseResolution(const Scene& scene) {
    uint32_t res = 0;
    for (const Object& o : scene.objects)
        if (o.type == ObjectType::Hybrid && o.primitive == Primitive::None)
            res = res == 0 ? o.sdf.resolution : std::min(res, o.sdf.resolution);
    return res == 0 ? 64 : res;
}

uint32_t pipelineCode(PipelineKind p) {
    switch (p) {
    case PipelineKind::Triangle: return gpu::PIPELINE_TRIANGLE;
    case PipelineKind::HybridA: return gpu::PIPELINE_HYBRID_A;
    case PipelineKind::HybridB: return gpu::PIPELINE_HYBRID_B;
    default: return gpu::PIPELINE_SDF;
    }
}

} // namespace

const char* toString(PassKind pass) {
    switch (pass) {
    case PassKind::Composite: return "composite";
    case PassKind::Triangle: return "triangle";
    case PassKind::Sdf: return "sdf";
    case PassKind::All: return "all";
    }
    return "?";
}

const char* toString(BrickUpdate mode) { return mode == BrickUpdate::Full ? "full" : "incremental"; }

const char* toString(HybridScheme scheme) { return scheme == HybridScheme::Thesis ? "thesis" : "selective"; }

bool usesBlendRegions(const FrameDesc& desc) {
    return (desc.pipeline == PipelineKind::HybridA || desc.pipeline == PipelineKind::HybridB) &&
           desc.scheme == HybridScheme::Selective;
}

FrameDesc passFrame(const FrameDesc& base, PassKind pass) {
    FrameDesc d = base;
    switch (pass) {
    case PassKind::Composite: return d;
    case PassKind::Triangle: d.pipeline = PipelineKind::Triangle; return d;
    case PassKind::Sdf:
        if (base.pipeline == PipelineKind::HybridB) {
            d.brickSdfOnly = true;
            return d;
        }
        d.pipeline = PipelineKind::SdfOnly;
        d.fineGrids = base.pipeline == PipelineKind::SdfOnly || base.pipeline == PipelineKind::Triangle;
        return d;
    case PassKind::All: break;
    }
    throw Error("passFrame: --pass all is several frames, not one");
}

bool needsFineGrids(const FrameDesc& desc) { return desc.pipeline == PipelineKind::SdfOnly && desc.fineGrids; }

bool needsCoarseGrids(const FrameDesc& desc) {
    return desc.pipeline == PipelineKind::HybridA || desc.pipeline == PipelineKind::HybridB ||
           (desc.pipeline == PipelineKind::SdfOnly && !desc.fineGrids);
}

float compositionLower(const Scene& scene) {
    return scene.composition.lower.value_or(gpu::defaultCompositionLower(smallestCoarseResolution(scene)));
}

float compositionUpper(const Scene& scene) {
    float lower = compositionLower(scene);
    return scene.composition.upper.value_or(std::max(lower, gpu::defaultCompositionUpper(smallestCoarseResolution(scene))));
}

gpu::FrameConstants makeFrameConstants(const Scene& scene, const FrameDesc& desc) {
    const Camera& cam = desc.camera ? *desc.camera : scene.camera;
    gpu::FrameConstants fc{};
    glm::vec3 forward = glm::normalize(cam.target - cam.position);
    glm::vec3 right = glm::normalize(glm::cross(forward, cam.up));
    fc.cameraPosition = cam.position;
    fc.cameraForward = forward;
    fc.cameraRight = right;
    fc.cameraUp = glm::cross(right, forward);
    fc.tanHalfFovY = std::tan(glm::radians(cam.fovYDeg) * 0.5f);
    fc.aspect = float(desc.width) / float(desc.height);
    fc.width = desc.width;
    fc.height = desc.height;
    fc.lightDirection = glm::normalize(scene.light.direction);
    fc.ambient = scene.light.ambient;
    fc.background = scene.render.background;
    fc.shadows = scene.light.shadows ? 1u : 0u;
    fc.blendOperator = scene.blend.op == BlendOperator::Lse ? gpu::BLEND_LSE : gpu::BLEND_QUADRATIC;
    fc.blendRadius = scene.blend.radius;
    // Triangle pipeline: hybrid objects through their triangles. SDF-only: through their fields.
    uint32_t mask = seesFields(desc.pipeline) ? gpu::MASK_TRIANGLE_OBJECT | gpu::MASK_HYBRID_PROCEDURAL
                                              : gpu::MASK_TRIANGLE_OBJECT | gpu::MASK_HYBRID_TRIANGLES;
    // Shadow rays see what primary rays see. In the composing pipelines that is the composed
    // surface: the SDF entries answer shadow rays by composition.h's shadow rule (the blended
    // surface where the gate is open, the instance's triangles elsewhere), so blend bridges cast
    // shadows and isolated instances shadow exactly as in the triangle pass.
    fc.cullMask = mask;
    fc.shadowMask = mask;
    fc.flags = needsFineGrids(desc) ? gpu::FRAME_FLAG_FINE_GRID : 0u;
    fc.pipeline = pipelineCode(desc.pipeline);
    if (desc.pipeline == PipelineKind::HybridB && desc.brickSdfOnly) fc.pipeline = gpu::PIPELINE_HYBRID_B_SDF;
    fc.compositionLower = compositionLower(scene);
    fc.compositionUpper = compositionUpper(scene);
    return fc;
}

Aabb proceduralObjectBox(const Scene& scene, uint32_t objectIndex) {
    return paddedCube(brickPadding(scene, objectIndex));
}

FrameData prepareFrame(const Scene& scene, const GeometryBuffers& geometry, const FrameDesc& desc,
                       const std::vector<Aabb>* proceduralBoxes, const BlendRegionFinder* regions) {
    bool bricks = desc.pipeline == PipelineKind::HybridB;
    if (bricks && (!proceduralBoxes || proceduralBoxes->size() != scene.objects.size()))
        throw Error("prepareFrame: Hybrid-B needs the brick bounds of every object");
    FrameData frame;
    frame.constants = makeFrameConstants(scene, desc);
    bool fields = seesFields(desc.pipeline);
    std::vector<Aabb> entryBoxes, paddedBoxes; // per entry; paddedBoxes empty except for SDF entries
    std::vector<uint32_t> proceduralIds;
    for (size_t i = 0; i < scene.instances.size(); ++i) {
        const Object& obj = scene.objects[scene.instances[i].objectIndex];
        glm::mat4 world = scene.worldFromObject(i, desc.timeS);
        bool hybrid = obj.type == ObjectType::Hybrid;
        uint32_t mask = !hybrid ? gpu::MASK_TRIANGLE_OBJECT
                                : (fields ? gpu::MASK_HYBRID_PROCEDURAL : gpu::MASK_HYBRID_TRIANGLES);
        // Hybrid-A: a hybrid instance is two entries, its triangles (for the lookup) and its field.
        bool composes = desc.pipeline == PipelineKind::HybridA || (bricks && !desc.brickSdfOnly);
        if (hybrid && composes) {
            frame.entries.push_back(makeGpuInstance(world, obj.meshIndex, gpu::MASK_HYBRID_TRIANGLES, obj.color,
                                                    scene.instances[i].objectIndex));
            entryBoxes.push_back(instanceWorldBounds(world, geometry.meshBounds[obj.meshIndex]));
            frame.entryBounds.push_back(emptyGpuBox());
            paddedBoxes.push_back(Aabb{});
            frame.entryInstance.push_back(uint32_t(i));
        }
        frame.entryInstance.push_back(uint32_t(i));
        uint32_t entry = uint32_t(frame.entries.size());
        frame.entries.push_back(makeGpuInstance(world, obj.meshIndex, mask, obj.color, scene.instances[i].objectIndex));
        if (mask == gpu::MASK_HYBRID_PROCEDURAL) {
            float pad = sceneBlendPadding(scene) / frame.entries.back().scale;
            entryBoxes.push_back(instanceWorldBounds(world, bricks ? (*proceduralBoxes)[scene.instances[i].objectIndex]
                                                                   : paddedCube(pad)));
            Aabb padded = paddedFieldBounds(world, sceneBlendPadding(scene));
            frame.entryBounds.push_back(toGpuBox(padded));
            paddedBoxes.push_back(padded);
            proceduralIds.push_back(entry);
        } else {
            entryBoxes.push_back(instanceWorldBounds(world, geometry.meshBounds[obj.meshIndex]));
            frame.entryBounds.push_back(emptyGpuBox());
            paddedBoxes.push_back(Aabb{});
        }
    }
    auto t0 = std::chrono::steady_clock::now();
    frame.proximity = buildProximityBvh(paddedBoxes, proceduralIds);
    frame.contributors = entryContributorLists(frame);
    auto t1 = std::chrono::steady_clock::now();
    frame.proximityMs = std::chrono::duration<double, std::milli>(t1 - t0).count();
    std::vector<uint32_t> slots; // instance-BVH primitive -> entry, or region | ENTRY_REGION_BIT
    if (usesBlendRegions(desc) && bricks) {
        // Hybrid-B: the regions decide which bricks exist (a slot, a refresh: BrickScheduler
        // searches them entry by entry); the bricks stay the procedural geometry, and the hybrid
        // triangles are seen directly everywhere else.
        frame.constants.flags |= gpu::FRAME_FLAG_BLEND_BRICKS;
        if (!desc.brickSdfOnly) {
            frame.constants.cullMask |= gpu::MASK_HYBRID_TRIANGLES;
            frame.constants.shadowMask |= gpu::MASK_HYBRID_TRIANGLES;
        }
    } else if (usesBlendRegions(desc)) {
        if (!regions) throw Error("prepareFrame: the selective scheme needs the blend-region finder");
        frame.regions = regions->find(frame, frame.constants.compositionLower, frame.regionCells,
                                      desc.regionDepth, &frame.regionStats);
        std::vector<Aabb> boxes;
        for (uint32_t e = 0; e < frame.entries.size(); ++e) {
            if (frame.entries[e].mask == gpu::MASK_HYBRID_PROCEDURAL) continue; // fields only: not traced
            boxes.push_back(entryBoxes[e]);
            slots.push_back(e);
        }
        for (uint32_t r = 0; r < frame.regions.size(); ++r) {
            Aabb b;
            b.lo = frame.regions[r].lo;
            b.hi = frame.regions[r].hi;
            boxes.push_back(b);
            slots.push_back(r | gpu::ENTRY_REGION_BIT);
        }
        entryBoxes = std::move(boxes);
        // Primary and shadow rays see hybrid instances as triangles, plus the regions.
        uint32_t mask = gpu::MASK_TRIANGLE_OBJECT | gpu::MASK_HYBRID_TRIANGLES | gpu::MASK_BLEND_REGION;
        frame.constants.cullMask = mask;
        frame.constants.shadowMask = mask;
        frame.constants.flags |= gpu::FRAME_FLAG_BLEND_REGIONS;
    }
    auto t2 = std::chrono::steady_clock::now();
    frame.entryBvh = buildInstanceBvh(entryBoxes);
    if (!slots.empty())
        for (uint32_t& index : frame.entryBvh.indices) index = slots.at(index);
    auto t3 = std::chrono::steady_clock::now();
    frame.instanceBvhMs = std::chrono::duration<double, std::milli>(t3 - t2).count();
    return frame;
}

std::vector<gpu::ContributorList> entryContributorLists(const FrameData& frame) {
    std::vector<gpu::ContributorList> lists(frame.entries.size(), gpu::ContributorList{});
    // Triangle-only frames have no SDF entry: no threads to start (0.14 ms a frame).
    bool any = std::any_of(frame.entries.begin(), frame.entries.end(),
                           [](const gpu::GpuInstance& e) { return (e.mask & gpu::MASK_HYBRID_PROCEDURAL) != 0; });
    if (!any) return lists;
    CpuSdfData proximity{{}, {}, frame.proximity, frame.entryBounds};
    parallelFor(0, uint32_t(frame.entries.size()), [&](unsigned, uint32_t e) {
        if ((frame.entries[e].mask & gpu::MASK_HYBRID_PROCEDURAL) == 0) return;
        CpuSdfData::Bind bind(proximity); // per thread: the fetch functions read thread-local data
        lists[e] = gpu::gatherContributors(e);
    });
    return lists;
}

void appendEntryRecord(std::vector<uint32_t>& buffer, const gpu::ContributorList& list, const std::vector<uint32_t>& bricks) {
    buffer.push_back(list.count);
    buffer.push_back(list.overflow);
    buffer.insert(buffer.end(), std::begin(list.ids), std::end(list.ids));
    buffer.insert(buffer.end(), bricks.begin(), bricks.end());
}

} // namespace meldrt
