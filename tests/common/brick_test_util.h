// One Hybrid-B frame on the CPU, for the brick tests: prepare the frame, schedule its bricks and
// run the update pass's C++ form into `data`.
#pragma once

#include "accel/cpu_scene_bvh.h"
#include "frame/blend_regions.h"
#include "frame/brick_schedule.h"
#include "frame/sdf_scene.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/brick_layout.h"

#include <memory>
#include <vector>

namespace meldrt::test {

inline BrickPlan runCpuBrickFrame(const Scene& scene, const SdfSceneData& fields, const BrickSetData& set,
                                  BrickScheduler& scheduler, CpuBrickData& data, const FrameDesc& desc,
                                  FrameData* frameOut = nullptr) {
    std::unique_ptr<BlendRegionFinder> finder;
    if (usesBlendRegions(desc)) finder = std::make_unique<BlendRegionFinder>(fields.objects, fields.gridValues);
    FrameData frame = prepareFrame(scene, buildGeometryBuffers(scene.meshes), desc, &set.objectBounds, finder.get());
    BrickPlan plan = scheduler.plan(scene, frame, desc.brickUpdate, UINT64_MAX, "the slot limit", finder.get());
    CpuTraceScene trace = CpuTraceScene::fromBuffers(buildGeometryBuffers(scene.meshes), frame.entries, frame.entryBvh);
    CpuSdfData sdf{fields.gridValues, fields.objects, frame.proximity, frame.entryBounds};
    CpuTraceScene::Bind bt(trace);
    CpuSdfData::Bind bs(sdf);
    CpuBrickData::Bind bb(data);
    runBrickWorkCpu(frame.constants, plan, data);
    if (frameOut) *frameOut = std::move(frame);
    return plan;
}

// The 8-bit texel distances (in steps) that slot `slot` of a slot-word array stores.
inline std::vector<int> slotTexels(const std::vector<uint32_t>& words, uint32_t slot) {
    std::vector<int> texels(gpu::BRICK_TEXELS);
    for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i)
        texels[i] = gpu::brickWordTexel(words[size_t(slot) * gpu::BRICK_SLOT_WORDS + i / 4], i & 3u);
    return texels;
}

} // namespace meldrt::test
