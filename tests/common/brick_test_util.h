// One Hybrid-B frame on the CPU, for the brick tests: prepare the frame, schedule its bricks and
// run the update pass's C++ form into `data`.
#pragma once

#include "accel/cpu_scene_bvh.h"
#include "frame/blend_regions.h"
#include "frame/brick_schedule.h"
#include "frame/sdf_scene.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/brick_layout.h"

#include <algorithm>
#include <cstdlib>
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

// The 8-bit texel distances (in steps) that slot `slot` stores (decodeBrickSlot: kBrickTexelNotStored
// where it stores none), from its header in `words` and its blocks in `pool`.
inline std::vector<int> slotTexels(const std::vector<uint32_t>& words, const std::vector<uint32_t>& pool, uint32_t slot) {
    return decodeBrickSlot(&words[size_t(slot) * gpu::BRICK_SLOT_WORDS], pool);
}

// Two slots' texels side by side: the largest difference where both store a texel, and the
// texels that one stores and the other does not.
struct SlotDifference {
    int worst = 0;
    uint32_t storedInOneOnly = 0;
};
inline SlotDifference compareSlotTexels(const std::vector<int>& a, const std::vector<int>& b) {
    SlotDifference d;
    for (size_t i = 0; i < a.size(); ++i) {
        bool sa = a[i] != kBrickTexelNotStored, sb = b[i] != kBrickTexelNotStored;
        if (sa != sb) ++d.storedInOneOnly;
        else if (sa) d.worst = std::max(d.worst, std::abs(a[i] - b[i]));
    }
    return d;
}

} // namespace meldrt::test
