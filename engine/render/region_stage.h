// The selective scheme's blend regions on the device (Hybrid-A; frame/blend_regions.h finds
// them on the CPU each frame): the region records and their cell masks, which the shaders read,
// and on rt the world-space BLAS of the region boxes, placed once in the TLAS (primitive i =
// region i, mask MASK_BLEND_REGION).
#pragma once

#include "frame/frame_setup.h"
#include "gpu/buffer.h"
#include "gpu/context.h"
#include "render/accel_structure.h"

#include <vector>

namespace meldrt {

class RegionStage {
public:
    // Placeholder buffers (one element each, tagged "other"), so that the bindings are valid
    // before the first selective frame.
    RegionStage(Context& ctx, bool rt);

    // Uploads the frame's regions and (rt) builds their BLAS; returns that build's wall-clock
    // milliseconds (0 without one). A frame without regions leaves the last ones bound, which
    // no ray of it reads.
    double upload(const FrameData& frame);
    // Whether the frame's TLAS places the region BLAS, and its address.
    bool placed(const FrameData& frame) const;
    VkDeviceAddress blasAddress() const { return blas_.address(); }
    // Sets gpu::BINDING_BLEND_REGIONS and BINDING_BLEND_CELLS of the descriptor table.
    void bind(const Buffer* buffers[]) const;

    // The last frame's regions and cell masks, for views of them (the demo).
    void keep(const FrameData& frame);
    const std::vector<gpu::GpuBlendRegion>& last() const { return last_; }
    const std::vector<uint32_t>& lastCells() const { return lastCells_; }

private:
    Context& ctx_;
    bool rt_;
    Buffer regions_, cells_;
    AccelerationStructure blas_;
    std::vector<gpu::GpuBlendRegion> last_;
    std::vector<uint32_t> lastCells_;
};

} // namespace meldrt
