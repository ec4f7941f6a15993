// Hybrid-B on the GPU: the update pass against the C++ update on every texel, incremental
// against full updates after animated frames, static frames that refresh nothing, and the
// memory of the brick storage in its categories.
#include "gpu_test_util.h"

#include "frame/brick_schedule.h"
#include "frame/sdf_scene.h"
#include "render/renderer.h"
#include "sdf/cpu_sdf_data.h"
#include "sdf/sdf_cache.h"
#include "shared/brick_layout.h"

#include "../common/brick_test_util.h"

#include <catch2/generators/catch_generators.hpp>

#include <algorithm>
#include <cmath>
#include <map>

using namespace meldrt;
using namespace meldrt::test;

namespace {

// The default scene with a second mover, so instances enter and leave each other's reach.
Scene animatedScene() {
    Scene scene = loadScene(sourceDir() / "scenes/default.json");
    scene.render.width = 64;
    scene.render.height = 36;
    scene.instances[1].animation.amplitude = 0.3f;
    scene.instances[3].animation = scene.instances[1].animation;
    scene.instances[3].animation.axis = glm::vec3(0, 0, 1);
    scene.instances[3].animation.phase = 0.3f;
    return scene;
}

const std::vector<float> kTimes{0.0f, 0.7f, 0.7f, 1.9f, 3.1f};

// The thesis's scheme unless asked: every brick has a slot (the selective scheme gives slots to
// blend-region bricks only).
FrameDesc frameAt(const Scene& scene, float t, BrickUpdate mode, HybridScheme scheme = HybridScheme::Thesis) {
    FrameDesc desc{scene.render.width, scene.render.height, t, PipelineKind::HybridB};
    desc.brickUpdate = mode;
    desc.scheme = scheme;
    return desc;
}


} // namespace

TEST_CASE("the GPU brick update equals the C++ update on every stored distance", "[gpu][hybrid-b]") {
    Scene scene = animatedScene();
    BrickUpdate mode = GENERATE(BrickUpdate::Incremental, BrickUpdate::Full);
    HybridScheme scheme = GENERATE(HybridScheme::Thesis, HybridScheme::Selective);
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        Renderer renderer(ctx, scene);
        for (float t : kTimes) renderer.renderFrame(frameAt(scene, t, mode, scheme));
        CHECK(ctx.validationMessageCount() == 0);
        BrickSnapshot gpuState = renderer.brickSnapshot();

        // The same frames on the CPU, with the renderer's own brick set.
        SdfSceneData fields = buildSdfSceneData(scene, {true, false}, defaultSdfCacheDir());
        BrickScheduler scheduler(*gpuState.set);
        CpuBrickData cpu;
        cpu.set = gpuState.set;
        BrickPlan plan;
        for (float t : kTimes) plan = runCpuBrickFrame(scene, fields, *gpuState.set, scheduler, cpu, frameAt(scene, t, mode, scheme));
        // Same schedule (same code on the same inputs), so the slot tables match exactly.
        REQUIRE(gpuState.slots.size() >= plan.slotTable.size());
        for (size_t i = 0; i < plan.slotTable.size(); ++i) REQUIRE(gpuState.slots[i] == plan.slotTable[i]);
        int worstValue = 0;
        uint32_t activeMismatch = 0, boxMismatch = 0, nearZero = 0, checkedSlots = 0, storedTexels = 0, capacityShort = 0;
        std::vector<bool> seen(plan.slotCount, false);
        uint32_t noSlot = 0; // selective: bricks outside the blend regions
        for (uint32_t slot : plan.slotTable) {
            if (slot == gpu::NO_BLEND_REGION) {
                ++noSlot;
                continue;
            }
            if (seen[slot]) continue;
            seen[slot] = true;
            ++checkedSlots;
            std::vector<int> g = slotTexels(gpuState.words, gpuState.pool, slot), c = slotTexels(cpu.words, cpu.pool, slot);
            SlotDifference diff = compareSlotTexels(g, c);
            worstValue = std::max(worstValue, diff.worst);
            bool ambiguous = false;
            for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) {
                ambiguous = ambiguous || (c[i] != kBrickTexelNotStored && std::abs(c[i]) <= 1);
                storedTexels += c[i] != kBrickTexelNotStored;
            }
            // A sign may flip between GPU and CPU only for a texel within rounding of zero.
            if (gpuState.active[slot] != cpu.active[slot]) ++(ambiguous ? nearZero : activeMismatch);
            // So may the surface box and the stored blocks, which the same values decide.
            const uint32_t* hg = &gpuState.words[size_t(slot) * gpu::BRICK_SLOT_WORDS];
            const uint32_t* hc = &cpu.words[size_t(slot) * gpu::BRICK_SLOT_WORDS];
            // Where the blocks lie and how many the slot owns there follow the pool's history
            // (the renderer compacts a full pool; the C++ one grows as it needs): not compared,
            // but each must own at least the blocks it stores.
            bool sameHeader = diff.storedInOneOnly == 0;
            for (uint32_t w = 0; w < gpu::BRICK_SLOT_WORDS; ++w)
                if (w != gpu::BRICK_POOL_OFFSET_WORD && w != gpu::BRICK_BLOCK_CAPACITY_WORD) sameHeader = sameHeader && hg[w] == hc[w];
            for (const uint32_t* h : {hg, hc}) {
                uint32_t stored = 0;
                for (uint32_t w = 0; w < 4; ++w) stored += uint32_t(__builtin_popcount(h[w]));
                if (h[gpu::BRICK_BLOCK_CAPACITY_WORD] < stored) ++capacityShort;
            }
            if (!sameHeader) ++(ambiguous ? nearZero : boxMismatch);
        }
        INFO(toString(backend) << " " << toString(mode) << " " << toString(scheme) << ": " << checkedSlots
                               << " slots, " << noSlot << " bricks without one, " << storedTexels
                               << " stored texels, worst difference " << worstValue << " 8-bit steps");
        CHECK(storedTexels > checkedSlots * 50);
        CHECK(checkedSlots > (scheme == HybridScheme::Thesis ? 500u : 200u));
        CHECK((noSlot > 0) == (scheme == HybridScheme::Selective));
        CHECK(worstValue <= 1); // float rounding may differ by an ulp, so a value by one step
        CHECK(activeMismatch == 0);
        CHECK(boxMismatch == 0);
        CHECK(nearZero <= 4);
        CHECK(capacityShort == 0);
    }
}

TEST_CASE("incremental brick updates on the GPU equal full ones; static frames refresh none", "[gpu][hybrid-b]") {
    Scene scene = animatedScene();
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        Renderer incremental(ctx, scene), full(ctx, scene);
        std::vector<uint32_t> incUpdated, fullUpdated;
        AovImage incImage, fullImage;
        for (float t : kTimes) {
            incImage = incremental.render(frameAt(scene, t, BrickUpdate::Incremental));
            incUpdated.push_back(incremental.lastStats().bricksUpdated);
            fullImage = full.render(frameAt(scene, t, BrickUpdate::Full));
            fullUpdated.push_back(full.lastStats().bricksUpdated);
            CHECK(full.lastStats().bricksUpdated == full.lastStats().bricksTotal);
        }
        CHECK(ctx.validationMessageCount() == 0);
        INFO(toString(backend) << ": bricks updated per frame, incremental " << incUpdated[0] << "," << incUpdated[1]
                               << "," << incUpdated[2] << "," << incUpdated[3] << "," << incUpdated[4] << "; full "
                               << fullUpdated[0]);
        CHECK(incUpdated[2] == 0); // the repeated time: nothing moved
        for (size_t f = 1; f < kTimes.size(); ++f) CHECK(incUpdated[f] < fullUpdated[f]);

        // Every (instance, brick) reads the same values either way.
        BrickSnapshot a = incremental.brickSnapshot(), b = full.brickSnapshot();
        GeometryBuffers geometry = buildGeometryBuffers(scene.meshes);
        FrameData frame = prepareFrame(scene, geometry, frameAt(scene, kTimes.back(), BrickUpdate::Full), &a.set->objectBounds);
        // Slot-table offsets follow entry order and object brick counts, the same in both.
        int worst = 0;
        uint32_t offset = 0, compared = 0, storedInOneOnly = 0;
        for (const gpu::GpuInstance& e : frame.entries) {
            if (e.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            uint32_t count = a.set->objects[e.objectIndex].brickCount;
            for (uint32_t k = 0; k < count; ++k, ++compared) {
                std::vector<int> ta = slotTexels(a.words, a.pool, a.slots[offset + k]);
                std::vector<int> tb = slotTexels(b.words, b.pool, b.slots[offset + k]);
                SlotDifference diff = compareSlotTexels(ta, tb);
                worst = std::max(worst, diff.worst);
                storedInOneOnly += diff.storedInOneOnly;
                CHECK((a.active[a.slots[offset + k]] & gpu::BRICK_ACTIVE_BIT) ==
                      (b.active[b.slots[offset + k]] & gpu::BRICK_ACTIVE_BIT));
            }
            offset += count;
        }
        INFO("worst difference " << worst << " 8-bit steps over " << compared << " bricks, " << storedInOneOnly
                                  << " texels stored by one only");
        CHECK(compared > 1000);
        CHECK(worst <= 1);
        CHECK(storedInOneOnly <= 64); // a texel one step either side of zero can change a voxel's root test
        CompareTolerance tol;
        requireSimilar(incImage, fullImage, std::string("incremental-vs-full-") + toString(backend), tol);
    }
}

TEST_CASE("rt: the box pass gives each slotted brick its C++ surface AABB, for exactly the entries it rebuilds",
          "[gpu][hybrid-b]") {
    std::vector<BackendKind> backends = testBackends();
    if (std::find(backends.begin(), backends.end(), BackendKind::RayTracing) == backends.end())
        SKIP("no ray-tracing backend on this device");
    Scene scene = animatedScene();
    Context ctx({BackendKind::RayTracing, true});
    Renderer renderer(ctx, scene);
    GeometryBuffers geometry = buildGeometryBuffers(scene.meshes);
    uint32_t checked = 0, inactive = 0, framesRebuilt = 0;
    std::vector<uint32_t> previousJobs;
    for (size_t f = 0; f < kTimes.size(); ++f) {
        FrameDesc desc = frameAt(scene, kTimes[f], BrickUpdate::Incremental, HybridScheme::Selective);
        renderer.renderFrame(desc);
        BrickSnapshot s = renderer.brickSnapshot();
        REQUIRE(!s.boxJobs.empty());
        REQUIRE(s.boxAabbs.size() == size_t(s.boxJobs[0]) * 6);
        if (f == 2) { // the repeated time: nothing refreshed, nothing rebuilt
            CHECK(renderer.lastStats().bricksUpdated == 0);
            CHECK(s.boxJobs == previousJobs);
        } else {
            ++framesRebuilt;
        }
        previousJobs = s.boxJobs;
        FrameData frame = prepareFrame(scene, geometry, desc, &s.set->objectBounds);
        // Slot-table offsets follow entry order and object brick counts (brick_schedule.cpp).
        std::vector<uint32_t> offsets(frame.entries.size(), 0);
        uint32_t offset = 0;
        for (size_t e = 0; e < frame.entries.size(); ++e) {
            if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            offsets[e] = offset;
            offset += s.set->objects[frame.entries[e].objectIndex].brickCount;
        }
        // Each rebuilt entry's jobs are its slotted bricks, in order (its BLAS primitives).
        std::map<uint32_t, std::vector<uint32_t>> jobsOf;
        for (uint32_t j = 0; j < s.boxJobs[0]; ++j) jobsOf[s.boxJobs[1 + 2 * j]].push_back(s.boxJobs[2 + 2 * j]);
        for (const auto& [e, locals] : jobsOf) {
            REQUIRE(e < frame.entries.size());
            const gpu::GpuBrickObject& bo = s.set->objects[frame.entries[e].objectIndex];
            std::vector<uint32_t> slotted;
            for (uint32_t b = 0; b < bo.brickCount; ++b)
                if (s.slots[offsets[e] + b] != gpu::NO_BLEND_REGION) slotted.push_back(b);
            CHECK(locals == slotted);
        }
        for (uint32_t j = 0; j < s.boxJobs[0]; ++j) {
            uint32_t e = s.boxJobs[1 + 2 * j], local = s.boxJobs[2 + 2 * j];
            const gpu::GpuBrickObject& bo = s.set->objects[frame.entries[e].objectIndex];
            const gpu::GpuBrick& b = s.set->bricks[bo.firstBrick + local];
            uint32_t slot = s.slots[offsets[e] + local];
            REQUIRE(slot != gpu::NO_BLEND_REGION);
            glm::vec3 lo, hi;
            bool hasBox = gpu::brickSurfaceAabb(bo, b, s.words[size_t(slot) * gpu::BRICK_SLOT_WORDS + gpu::BRICK_BOX_WORD],
                                                s.active[slot], lo, hi);
            const float* g = &s.boxAabbs[size_t(j) * 6];
            ++checked;
            inactive += !hasBox; // then the point b.lo
            float want[6] = {lo.x, lo.y, lo.z, hi.x, hi.y, hi.z};
            for (int k = 0; k < 6; ++k) CHECK(std::abs(g[k] - want[k]) <= 1e-6f * std::max(1.0f, std::abs(want[k])));
        }
    }
    CHECK(ctx.validationMessageCount() == 0);
    INFO(checked << " boxes checked over " << framesRebuilt << " rebuilding frames, " << inactive << " inactive");
    CHECK(checked > 500);
    CHECK(framesRebuilt == kTimes.size() - 1);
}

TEST_CASE("brick storage is accounted as brick data and recalculated SDF", "[gpu][hybrid-b]") {
    Scene scene = animatedScene();
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        auto bytes = [&](MemoryCategory c) { return ctx.memoryStats().bytes[size_t(c)]; };
        Renderer renderer(ctx, scene);
        renderer.renderFrame({scene.render.width, scene.render.height, 0.0f, PipelineKind::HybridA});
        CHECK(bytes(MemoryCategory::SdfRecalculated) == 0); // no bricks before a Hybrid-B frame
        CHECK(bytes(MemoryCategory::BrickData) == 0);
        renderer.renderFrame(frameAt(scene, 0.0f, BrickUpdate::Incremental));
        uint32_t firstWork = renderer.lastStats().bricksUpdated; // the largest work list
        renderer.renderFrame(frameAt(scene, 0.7f, BrickUpdate::Incremental));
        BrickSnapshot s = renderer.brickSnapshot();
        // The slot headers and the brick pool are the recalculated SDF; everything else of the
        // bricks is brick data (the compute backend's brick BVH counts as an acceleration structure).
        CHECK(bytes(MemoryCategory::SdfRecalculated) == (s.words.size() + s.pool.size()) * sizeof(uint32_t));
        REQUIRE(s.pool.size() >= gpu::BRICK_POOL_FIRST_WORD);
        CHECK(s.pool[0] <= s.pool[1]);
        CHECK(s.pool[1] == s.pool.size());
        CHECK(renderer.lastStats().brickPoolWords == s.pool[0]);
        CHECK(s.words.size() == s.active.size() * gpu::BRICK_SLOT_WORDS);
        uint64_t brickData = s.active.size() * 4 + s.slots.size() * 4 + s.set->objects.size() * sizeof(gpu::GpuBrickObject) +
                             s.set->bricks.size() * sizeof(gpu::GpuBrick) + sizeof(gpu::GpuBrickWork) +
                             s.poses.size() * sizeof(gpu::GpuBrickPoses);
        INFO(toString(backend) << ": brick data " << bytes(MemoryCategory::BrickData) << " B, at least " << brickData);
        CHECK(bytes(MemoryCategory::BrickData) >= brickData);
        // Plus the work list, sized for the largest frame so far.
        CHECK(bytes(MemoryCategory::BrickData) <= brickData + firstWork * sizeof(gpu::GpuBrickWork));
    }
}

TEST_CASE("the brick pool: a frame that overflows it is redone, a full pool is compacted, and images stay exact",
          "[gpu][hybrid-b]") {
    Scene scene = animatedScene();
    for (BackendKind backend : testBackends()) {
        Context ctx({backend, true});
        Renderer plain(ctx, scene), squeezed(ctx, scene);
        // One pool word per refreshed slot: the first frame's pool is far too small.
        squeezed.setBrickPoolEstimate(1.0);
        uint32_t redos = 0, compactions = 0;
        for (size_t f = 0; f < kTimes.size(); ++f) {
            FrameDesc desc = frameAt(scene, kTimes[f], BrickUpdate::Incremental, HybridScheme::Selective);
            AovImage a = plain.render(desc);
            AovImage b = squeezed.render(desc);
            const FrameStats& s = squeezed.lastStats();
            if (f == 0) CHECK(s.brickPoolRedos == 1); // sized from what the first try asked for, it fits
            redos += s.brickPoolRedos + plain.lastStats().brickPoolRedos;
            compactions += s.brickPoolCompacted + plain.lastStats().brickPoolCompacted;
            // Other frames' pools are sized from the last one's figure.
            if (f > 0) CHECK(s.brickPoolRedos == 0);
            CHECK(plain.lastStats().brickPoolRedos == 0);
            // Same values wherever the blocks lie: the same image, bit for bit.
            REQUIRE(a.pixels.size() == b.pixels.size());
            size_t differing = 0;
            for (size_t i = 0; i < a.pixels.size(); ++i) {
                const gpu::PixelAov &p = a.pixels[i], &q = b.pixels[i];
                bool same = p.color == q.color && (p.depth == q.depth || (std::isinf(p.depth) && std::isinf(q.depth))) &&
                            p.normal == q.normal && p.source == q.source;
                differing += !same;
            }
            INFO(toString(backend) << " frame " << f << ": " << differing << " pixels differ");
            CHECK(differing == 0);
            BrickSnapshot snap = squeezed.brickSnapshot();
            CHECK(snap.pool[0] <= snap.pool[1]);
            CHECK(s.brickPoolWords == snap.pool[0]);
        }
        CHECK(ctx.validationMessageCount() == 0);
        INFO(toString(backend) << ": " << redos << " redone frames, " << compactions << " compactions");
        CHECK(redos == 1);
        CHECK(compactions > 0); // the frames after the first refresh some slots and append
    }
}
