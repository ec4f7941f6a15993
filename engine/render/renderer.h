// The Renderer facade used by the CLI, the demo and the benchmark: owns the scene's GPU data
// and renders frames on the backend its Context was created for.
#pragma once

#include "frame/frame_setup.h"
#include "frame/resource_budget.h"
#include "gpu/context.h"
#include "io/aov_image.h"
#include "scene/scene.h"
#include "sdf/brick_set.h"

#include <memory>

namespace meldrt {

// What the last frame cost, per pass. GPU times come from timestamp queries written around
// each pass (0 where the pass did not run, e.g. no TLAS on the compute backend); CPU times
// are wall-clock on the host.
struct FrameStats {
    bool gpuTimestamps = false;     // false: the device has no timestamps, GPU times are 0
    double tlasBuildGpuMs = 0.0;    // instance-level structure: TLAS build (rt backend)
    // Hybrid-B brick update pass; on rt with the selective scheme also the box pass and the
    // device builds of the entry brick BLASes it feeds (same command buffer, timed together)
    double brickUpdateGpuMs = 0.0;
    double traceGpuMs = 0.0;        // ray tracing / compute trace of the frame
    double instanceBvhCpuMs = 0.0;  // instance BVH over the entries (both backends; compute traces it)
    double proximityCpuMs = 0.0;    // proximity BVH build over padded instance bounds
    double frameCpuMs = 0.0;        // wall-clock of the whole frame, upload to readback excluded
    uint32_t bricksUpdated = 0;     // Hybrid-B: bricks refreshed this frame
    uint32_t bricksTotal = 0;       // Hybrid-B: bricks of all instances
    uint32_t bricksSlotted = 0;     // Hybrid-B: bricks with a slot of their own (base slots excluded)
    uint32_t brickPoolWords = 0;    // Hybrid-B: brick pool words in use after the frame (stored texel blocks)
    uint32_t brickPoolRedos = 0;    // Hybrid-B: times the frame was redone because the pool overflowed
    bool brickPoolCompacted = false; // Hybrid-B: the pool was full, so every slot in use was refreshed into it afresh
    BlendRegionStats regions;       // selective scheme: the blend regions of the frame
    // selective scheme, rt: wall clock of the region BLAS build (Hybrid-A), or of preparing the
    // entry records and the brick BLASes' jobs (Hybrid-B, whose builds run on the device)
    double regionBlasMs = 0.0;
};

// Hybrid-B state on the device after the last frame, read back for tests and tools.
struct BrickSnapshot {
    const BrickSetData* set = nullptr; // owned by the renderer
    std::vector<uint32_t> slots;       // slot table of the last Hybrid-B frame (may hold a tail past it)
    std::vector<uint32_t> words;       // every slot's header (gpu_types.h)
    std::vector<uint32_t> active;      // every slot's active word
    std::vector<uint32_t> pool;        // the brick pool: [words in use, size], then the stored texel blocks
    std::vector<gpu::GpuBrickPoses> poses; // the last frame's poses, per entry (brick_update.h)
    // rt, selective scheme: the last box pass's jobs ([count, (entry, brick within its object)
    // per job]) and the AABBs it wrote (6 floats a job); empty when no frame rebuilt a BLAS.
    std::vector<uint32_t> boxJobs;
    std::vector<float> boxAabbs;
};

// The budget request for rendering these frames on ctx (every pipeline they use, the largest size).
ResourceRequest resourceRequest(const Context& ctx, const std::vector<FrameDesc>& frames);

// Checks what rendering `frames` of `scene` will need (frame/resource_budget.h) against the host
// limit and ctx's device budget, before anything large is allocated. Throws ResourceError
// (an InputError: exit 2) naming the scene file, the field and both sizes.
void checkRenderResources(const Context& ctx, const Scene& scene, const std::vector<FrameDesc>& frames);

class Renderer {
public:
    Renderer(Context& ctx, const Scene& scene);
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;

    // Renders one frame and reads all AOVs back.
    AovImage render(const FrameDesc& desc);
    // Renders one frame without reading it back (benchmark frames); readback() then fetches it.
    void renderFrame(const FrameDesc& desc);
    AovImage readback() const;

    const FrameStats& lastStats() const;
    // The blend regions of the last frame (selective scheme; empty otherwise).
    const std::vector<gpu::GpuBlendRegion>& lastRegions() const;
    const std::vector<uint32_t>& lastRegionCells() const; // their cell masks
    BrickSnapshot brickSnapshot() const;
    // Hybrid-B: the pool words per refreshed slot that the next frame's pool size assumes (the
    // last frame's figure, 80 before the first). For tests of the pool's overflow path.
    void setBrickPoolEstimate(double wordsPerRefresh);
    // Live GPU memory of this renderer's context by category (one renderer per context gives
    // that renderer's figures).
    const MemoryStats& memory() const;

private:
    void renderFrameImpl(const FrameDesc& desc);
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace meldrt
