#include "render/region_stage.h"

#include "shared/bindings.h"

#include <chrono>

namespace meldrt {

RegionStage::RegionStage(Context& ctx, bool rt) : ctx_(ctx), rt_(rt) {
    regions_ = makeStorageBuffer(ctx_, std::vector<gpu::GpuBlendRegion>(1), MemoryCategory::Other);
    cells_ = makeStorageBuffer(ctx_, std::vector<uint32_t>(1), MemoryCategory::Other);
}

double RegionStage::upload(const FrameData& frame) {
    if (frame.regions.empty()) return 0.0;
    refillStorageBuffer(ctx_, regions_, frame.regions, MemoryCategory::ProximityBvh);
    if (!frame.regionCells.empty()) refillStorageBuffer(ctx_, cells_, frame.regionCells, MemoryCategory::ProximityBvh);
    if (!rt_) return 0.0;
    std::vector<Aabb> boxes;
    for (const gpu::GpuBlendRegion& r : frame.regions) {
        Aabb b;
        b.lo = r.lo;
        b.hi = r.hi;
        boxes.push_back(b);
    }
    auto t0 = std::chrono::steady_clock::now();
    blas_ = buildProceduralBlas(ctx_, boxes);
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

bool RegionStage::placed(const FrameData& frame) const {
    return (frame.constants.flags & gpu::FRAME_FLAG_BLEND_REGIONS) != 0 && !frame.regions.empty();
}

void RegionStage::bind(const Buffer* buffers[]) const {
    buffers[gpu::BINDING_BLEND_REGIONS] = &regions_;
    buffers[gpu::BINDING_BLEND_CELLS] = &cells_;
}

void RegionStage::keep(const FrameData& frame) {
    last_ = frame.regions;
    lastCells_ = frame.regionCells;
}

} // namespace meldrt
