// Hybrid-B on the CPU: brick-set extraction (coverage of the zero crossing and the padded band),
// the scheduler (incremental refreshes equal a full update after animated frames, static frames
// refresh nothing) and the C++ reference render of the brick pipeline.
#include "accel/cpu_scene_bvh.h"
#include "frame/brick_schedule.h"
#include "frame/cpu_reference.h"
#include "frame/sdf_scene.h"
#include "scene/grid_scene.h"
#include "sdf/cpu_sdf_data.h"
#include "sdf/sdf_cache.h"
#include "shared/brick_layout.h"
#include "shared/brick_update.h"

#include <stdexcept>

// brick_trace.h's composite needs the backend's triangle lookup; the gradient tested here never
// reaches it.
namespace meldrt::gpu {
namespace {
bool backendHybridTriangle(const Ray&, float, float, TriangleHit&) {
    throw std::logic_error("backendHybridTriangle: not available in the brick unit tests");
}
} // namespace
} // namespace meldrt::gpu

#include "shared/brick_trace.h"

#include "../common/brick_test_util.h"

#include <catch2/catch_test_macros.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <filesystem>
#include <map>
#include <iostream>
#include <random>
#include <set>

using namespace meldrt;

namespace {

Scene loadTestScene(const char* relative) { return loadScene(std::string(MELDRT_SOURCE_DIR) + "/" + relative); }

// The bench's grid scene, small: 4 instances at 256x144.
GridSceneOptions smallGrid() {
    GridSceneOptions grid;
    grid.model = std::filesystem::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb";
    grid.count = 4;
    grid.width = 256;
    grid.height = 144;
    return grid;
}

SdfSceneData coarseFields(const Scene& scene) { return buildSdfSceneData(scene, {true, false}, defaultSdfCacheDir()); }

// The value a (procedural entry, brick) reads after a frame: its slot's 8-bit texel distances.
struct BrickValues {
    std::vector<int> texels; // BRICK_TEXELS quantized distances (voxel units / step)
    uint32_t active;
};

// Runs Hybrid-B frames at the given times with one scheduler, evaluating every work item on the
// CPU, and returns per (scene instance, object brick) the values read after the last frame,
// plus the number of refreshed bricks per frame.
struct FrameRun {
    std::map<std::pair<uint32_t, uint32_t>, BrickValues> values;
    std::vector<size_t> refreshed;
};

FrameRun runFrames(const Scene& scene, const SdfSceneData& fields, const BrickSetData& set, BrickUpdate mode,
                   const std::vector<float>& times) {
    BrickScheduler scheduler(set);
    CpuBrickData data;
    data.set = &set;
    FrameRun run;
    for (float t : times) {
        FrameDesc desc{scene.render.width, scene.render.height, t, PipelineKind::HybridB};
        desc.brickUpdate = mode;
        desc.scheme = HybridScheme::Thesis; // every brick: the scheduling of the thesis's scheme
        FrameData frame;
        BrickPlan plan = test::runCpuBrickFrame(scene, fields, set, scheduler, data, desc, &frame);
        run.refreshed.push_back(plan.work.size());
        if (t != times.back()) continue;
        for (uint32_t e = 0; e < frame.entries.size(); ++e) {
            const gpu::GpuInstance& inst = frame.entries[e];
            if (inst.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            const gpu::GpuBrickObject& bo = set.objects[inst.objectIndex];
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                uint32_t slot = plan.slotTable[inst.brickSlotOffset + b];
                BrickValues v;
                v.texels = test::slotTexels(data.words, data.pool, slot);
                v.active = data.active[slot];
                run.values[{frame.entryInstance[e], b}] = v;
            }
        }
    }
    return run;
}

// A scene's coarse fields and brick set, with a scheduler and its CPU slot storage: selective
// Hybrid-B frames through frame() (not copyable: the scheduler and storage point at the set).
struct SelectiveBricks {
    explicit SelectiveBricks(const Scene& scene)
        : fields(coarseFields(scene)), set(buildBrickSet(scene, fields.objects, fields.gridValues)), scheduler(set),
          desc{scene.render.width, scene.render.height, 0.0f, PipelineKind::HybridB} {
        data.set = &set;
    }
    SelectiveBricks(const SelectiveBricks&) = delete;
    SelectiveBricks& operator=(const SelectiveBricks&) = delete;
    BrickPlan frame(const Scene& scene, BrickScheduler& sch, CpuBrickData& d, FrameData* out = nullptr) {
        return test::runCpuBrickFrame(scene, fields, set, sch, d, desc, out);
    }
    BrickPlan frame(const Scene& scene, FrameData* out = nullptr) { return frame(scene, scheduler, data, out); }

    SdfSceneData fields;
    BrickSetData set;
    BrickScheduler scheduler;
    CpuBrickData data;
    FrameDesc desc;
};

// One brick of 9^3 voxels of 1/64 at `lo`, placed by `worldFromObject` (uniform `scale`), with
// CPU slot storage for `slots` slots, for the trace tests that write a slot's texels by hand.
struct HandBrick {
    static constexpr float voxel = 1.0f / 64.0f;
    HandBrick(const glm::vec3& lo, const glm::mat4& worldFromObject, float scale, uint32_t slots) {
        bo.voxelSize = voxel;
        bo.ddaMaxSteps = uint32_t(gpu::BRICK_DDA_MAX_STEPS);
        b.lo = lo;
        b.hi = lo + glm::vec3(voxel * float(gpu::BRICK_VOXELS));
        inst.scale = scale;
        inst.worldFromObject = worldFromObject;
        inst.objectFromWorld = glm::inverse(worldFromObject);
        data.set = &set;
        data.words.assign(size_t(slots) * gpu::BRICK_SLOT_WORDS, 0u);
    }
    HandBrick(const HandBrick&) = delete;
    HandBrick& operator=(const HandBrick&) = delete;
    glm::vec3 centre() const { return 0.5f * (b.lo + b.hi); }
    // The quantized texels of a sphere (object space).
    std::vector<int> sphereTexels(const glm::vec3& c, float r) const {
        std::vector<int> texels(gpu::BRICK_TEXELS);
        for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i)
            texels[i] = gpu::brickQuantize((glm::length(b.lo + voxel * glm::vec3(gpu::brickTexelLocal(i)) - c) - r) / voxel);
        return texels;
    }
    // Writes texels to a slot as the update pass does, with the given box word.
    void writeSlot(uint32_t slot, const std::vector<int>& texels, uint32_t boxWord) {
        uint32_t* w = &data.words[size_t(slot) * gpu::BRICK_SLOT_WORDS];
        encodeBrickSlot(texels, w, data.pool);
        w[gpu::BRICK_BOX_WORD] = boxWord;
    }

    gpu::GpuBrickObject bo{};
    gpu::GpuBrick b{};
    gpu::GpuInstance inst{};
    BrickSetData set;
    CpuBrickData data;
};

// A hand-written brick at the origin (unit transform), bound for the shared code, with uniform
// random numbers in [0, 1) for the fields drawn through it.
struct RandomHandBrick {
    RandomHandBrick(uint32_t slots, unsigned seed)
        : fx(glm::vec3(0.0f), glm::mat4(1.0f), 1.0f, slots), bind(fx.data), rng(seed) {}
    float next() { return u(rng); }
    HandBrick fx;
    CpuBrickData::Bind bind;
    std::mt19937 rng;
    std::uniform_real_distribution<float> u{0.0f, 1.0f};
};

} // namespace

TEST_CASE("brick set covers every voxel with a zero crossing and the padded band", "[bricks]") {
    Scene scene = loadTestScene("scenes/default.json"); // Suzanne (grid) and four primitives
    SdfSceneData fields = coarseFields(scene);
    BrickSetData set = buildBrickSet(scene, fields.objects, fields.gridValues);
    CpuSdfData data{fields.gridValues, fields.objects, {}, {}};
    CpuSdfData::Bind bind(data);
    uint32_t checkedVoxels = 0;
    for (uint32_t o = 0; o < scene.objects.size(); ++o) {
        const gpu::GpuBrickObject& bo = set.objects[o];
        if (scene.objects[o].type != ObjectType::Hybrid) {
            CHECK(bo.brickCount == 0);
            continue;
        }
        REQUIRE(bo.brickCount > 0);
        float pad = brickPadding(scene, o);
        // Which lattice bricks were kept.
        std::vector<bool> kept(size_t(bo.dims.x) * bo.dims.y * bo.dims.z, false);
        for (uint32_t b = 0; b < bo.brickCount; ++b) {
            glm::uvec3 c = gpu::brickCoord(set.bricks[bo.firstBrick + b]);
            kept[(size_t(c.z) * bo.dims.y + c.y) * bo.dims.x + c.x] = true;
            // Brick boxes are their 9^3 voxels, and lie in the object's bounds.
            glm::vec3 size = set.bricks[bo.firstBrick + b].hi - set.bricks[bo.firstBrick + b].lo;
            CHECK(std::abs(size.x - 9.0f * bo.voxelSize) < 1e-5f);
        }
        // Every voxel of the lattice whose corners change sign or reach into [0, pad] must lie
        // in a kept brick.
        uint32_t n = bo.dims.x * gpu::BRICK_VOXELS;
        for (uint32_t z = 0; z < n; ++z)
            for (uint32_t y = 0; y < n; ++y)
                for (uint32_t x = 0; x < n; ++x) {
                    float vmin = INFINITY, vmax = -INFINITY;
                    for (uint32_t c = 0; c < 8; ++c) {
                        glm::vec3 g(x + (c & 1), y + ((c >> 1) & 1), z + ((c >> 2) & 1));
                        float v = gpu::objectFieldDistance(fields.objects[o], bo.origin + bo.voxelSize * g, false);
                        vmin = std::min(vmin, v);
                        vmax = std::max(vmax, v);
                    }
                    bool needed = vmin <= pad && vmax >= 0.0f;
                    if (!needed) continue;
                    ++checkedVoxels;
                    glm::uvec3 bc(x / gpu::BRICK_VOXELS, y / gpu::BRICK_VOXELS, z / gpu::BRICK_VOXELS);
                    bool inKept = kept[(size_t(bc.z) * bo.dims.y + bc.y) * bo.dims.x + bc.x];
                    if (!inKept) FAIL("object " << o << " voxel " << x << "," << y << "," << z << " not covered");
                }
        // The lattice covers the padded model cube.
        CHECK(bo.origin.x <= -(gpu::MODEL_HALF_EXTENT + pad));
        CHECK(bo.origin.x + bo.dims.x * 9.0f * bo.voxelSize >= gpu::MODEL_HALF_EXTENT + pad);
        // Candidates are sparse: well under the whole lattice.
        CHECK(bo.brickCount < bo.dims.x * bo.dims.y * bo.dims.z);
    }
    CHECK(checkedVoxels > 100000);
    // Triangles: every vertex of Suzanne lies in a brick flagged as holding triangles.
    const Object& monkey = scene.objects[0];
    const gpu::GpuBrickObject& bo = set.objects[0];
    for (const glm::vec3& p : scene.meshes[monkey.meshIndex].positions) {
        glm::ivec3 c = glm::ivec3(glm::floor((p - bo.origin) / (9.0f * bo.voxelSize)));
        bool found = false;
        for (uint32_t b = 0; b < bo.brickCount && !found; ++b) {
            const gpu::GpuBrick& brick = set.bricks[bo.firstBrick + b];
            found = glm::ivec3(gpu::brickCoord(brick)) == c && (brick.flags & gpu::BRICK_FLAG_TRIANGLES) != 0;
        }
        REQUIRE(found);
    }
}

TEST_CASE("incremental brick updates equal a full update after animated frames", "[bricks]") {
    // The default scene's ball oscillates into and out of reach of the monkey and the pill.
    Scene scene = loadTestScene("scenes/default.json");
    scene.instances[1].animation.amplitude = 0.3f;
    scene.instances[3].animation = scene.instances[1].animation;
    scene.instances[3].animation.axis = glm::vec3(0, 0, 1);
    scene.instances[3].animation.phase = 0.3f;
    SdfSceneData fields = coarseFields(scene);
    BrickSetData set = buildBrickSet(scene, fields.objects, fields.gridValues);
    // Four frames: a move, a repeat (no refresh), a second move; each frame is costly under ASan.
    std::vector<float> times{0.0f, 0.7f, 0.7f, 1.9f};
    FrameRun full = runFrames(scene, fields, set, BrickUpdate::Full, times);
    FrameRun incremental = runFrames(scene, fields, set, BrickUpdate::Incremental, times);
    REQUIRE(full.values.size() == incremental.values.size());
    int worst = 0;
    uint32_t activeMismatch = 0;
    for (const auto& [key, f] : full.values) {
        const BrickValues& inc = incremental.values.at(key);
        // The update reads only the object point and the poses: a base slot (the own field, its
        // pose the identity) is the same for every instance, and a kept value is the refresh's.
        for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) worst = std::max(worst, std::abs(f.texels[i] - inc.texels[i]));
        if (f.active != inc.active && activeMismatch < 5)
            UNSCOPED_INFO("instance " << key.first << " brick " << key.second << " active " << f.active << " vs " << inc.active);
        activeMismatch += f.active != inc.active;
    }
    INFO("worst difference in 8-bit steps " << worst);
    CHECK(worst == 0);
    CHECK(activeMismatch == 0);
    // Full refreshes every brick every frame; incremental far fewer, and none on the repeated time.
    for (size_t f = 0; f < times.size(); ++f) CHECK(incremental.refreshed[f] <= full.refreshed[f]);
    CHECK(incremental.refreshed[2] == 0);
    CHECK(incremental.refreshed[1] < full.refreshed[1]);
}

TEST_CASE("a group of instances that moves rigidly refreshes almost no brick, and keeps exact values", "[bricks]") {
    // Every instance of the default scene (rotated, scaled, grids and primitives) swings with
    // one oscillation: nothing moves relative to anything else, so the bricks' inputs, the poses
    // (brickPose), keep their bits, except where float rounding of a world translation crosses
    // a snap step (kBrickPoseSnap; rare).
    Scene scene = loadTestScene("scenes/default.json");
    for (Instance& inst : scene.instances) {
        inst.animation.type = Animation::Type::Oscillate;
        inst.animation.axis = glm::normalize(glm::vec3(1.0f, 0.2f, 0.3f));
        inst.animation.amplitude = 0.4f;
        inst.animation.periodS = 2.0f;
        inst.animation.phase = 0.0f;
    }
    SdfSceneData fields = coarseFields(scene);
    BrickSetData set = buildBrickSet(scene, fields.objects, fields.gridValues);
    std::vector<float> times{0.0f, 0.3f, 0.7f};
    FrameRun full = runFrames(scene, fields, set, BrickUpdate::Full, times);
    FrameRun incremental = runFrames(scene, fields, set, BrickUpdate::Incremental, times);
    INFO("refreshed per frame: " << incremental.refreshed[0] << ", " << incremental.refreshed[1] << ", "
                                 << incremental.refreshed[2] << " (full: " << full.refreshed[0] << ")");
    // Before poses, every reached brick was refreshed whenever its instance moved.
    CHECK(incremental.refreshed[0] > 100);
    CHECK(incremental.refreshed[1] * 10 <= incremental.refreshed[0]);
    CHECK(incremental.refreshed[2] * 10 <= incremental.refreshed[0]);
    // The values kept are those a refresh computes, bit for bit: the update reads the poses alone.
    REQUIRE(full.values.size() == incremental.values.size());
    int worst = 0;
    for (const auto& [key, f] : full.values) {
        const BrickValues& inc = incremental.values.at(key);
        for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) worst = std::max(worst, std::abs(f.texels[i] - inc.texels[i]));
        REQUIRE(f.active == inc.active);
    }
    CHECK(worst == 0);
}

TEST_CASE("the brick update through poses is the blended field of the world, in the entry's units", "[bricks]") {
    // Random pairs and triples of rotated, scaled instances (a grid and primitives), both
    // operators: brickUpdateDistance (poses) against evalBlendedDistance (world) divided by the
    // entry's scale, at every texel of a few bricks per entry.
    Scene base = loadTestScene("scenes/default.json");
    SdfSceneData fields = coarseFields(base);
    BrickSetData set = buildBrickSet(base, fields.objects, fields.gridValues);
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    uint64_t texels = 0;
    float worst = 0.0f;
    for (int trial = 0; trial < 12; ++trial) {
        Scene scene = base;
        for (Instance& inst : scene.instances) {
            inst.rotationDeg = glm::vec3(180.0f * u(rng), 180.0f * u(rng), 180.0f * u(rng));
            inst.scale = std::exp2(0.6f * u(rng));
            inst.position = 0.35f * glm::vec3(u(rng), u(rng), u(rng));
            inst.animation = {};
        }
        scene.blend.op = trial % 2 ? BlendOperator::Lse : BlendOperator::Quadratic;
        BrickScheduler scheduler(set);
        CpuBrickData data;
        data.set = &set;
        FrameDesc desc{64, 36, 0.0f, PipelineKind::HybridB};
        desc.scheme = HybridScheme::Thesis;
        FrameData frame;
        BrickPlan plan = test::runCpuBrickFrame(scene, fields, set, scheduler, data, desc, &frame);
        CpuTraceScene trace = CpuTraceScene::fromBuffers(buildGeometryBuffers(scene.meshes), frame.entries, frame.entryBvh);
        CpuSdfData sdf{fields.gridValues, fields.objects, frame.proximity, frame.entryBounds};
        CpuTraceScene::Bind bt(trace);
        CpuSdfData::Bind bs(sdf);
        CpuBrickData::Bind bb(data);
        uint32_t checkedItems = 0;
        for (const gpu::GpuBrickWork& w : plan.work) {
            if (w.count < 2 || (checkedItems++ % 7) != 0) continue;
            const gpu::GpuInstance& inst = frame.entries[w.entry];
            const gpu::GpuBrickObject& bo = set.objects[inst.objectIndex];
            const gpu::GpuBrick& b = set.bricks[w.brick];
            gpu::ContributorList list{};
            for (uint32_t k = 0; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) list.ids[k] = k < w.count ? w.ids[k] : w.entry;
            list.count = w.count;
            for (uint32_t i = 0; i < gpu::BRICK_TEXELS; i += 3) {
                glm::uvec3 local = gpu::brickTexelLocal(i);
                glm::vec3 pWorld = glm::vec3(inst.worldFromObject * glm::vec4(gpu::brickTexelPoint(bo, b, local), 1.0f));
                float world = gpu::evalBlendedDistance(pWorld, list, frame.constants.blendOperator, frame.constants.blendRadius, false) / inst.scale;
                float posed = gpu::brickUpdateDistance(frame.constants, w, local);
                // Only what the texels keep matters: distances within the clamp, in voxels.
                if (std::abs(world) > gpu::BRICK_DISTANCE_RANGE * bo.voxelSize) continue;
                // A grid's field jumps where its sample span ends (sampleGrid: trilinear inside,
                // the cube bound outside, equal only for exact distances), and the lattice's
                // texels lie on that boundary: the world round trip puts a point on either side.
                bool onSpanEdge = false;
                for (uint32_t k = 0; k < w.count; ++k) {
                    const gpu::GpuInstance& c = frame.entries[w.ids[k]];
                    const gpu::GpuSdfObject& obj = fields.objects[c.objectIndex];
                    if (obj.kind != gpu::SDF_KIND_GRID) continue;
                    float edge = 0.5f - 0.5f / float(obj.coarseResolution);
                    glm::vec3 q = glm::abs(gpu::instanceObjectPoint(c, pWorld));
                    onSpanEdge = onSpanEdge || glm::any(glm::lessThan(glm::abs(q - glm::vec3(edge)), glm::vec3(1e-4f)));
                }
                if (onSpanEdge) continue;
                worst = std::max(worst, std::abs(world - posed) / bo.voxelSize);
                ++texels;
            }
        }
    }
    INFO(texels << " texels, worst difference " << worst << " voxels");
    CHECK(texels > 20000);
    // The snap (kBrickPoseSnap) moves a contributor's point by about 1e-3 voxel at most; the rest is
    // float rounding. A quantization step is 1 / 31.75 voxel.
    CHECK(worst < 3e-3f);
}

TEST_CASE("a static frame refreshes no brick; moving one instance refreshes only bricks it reaches", "[bricks]") {
    Scene scene = loadTestScene("scenes/default.json");
    SdfSceneData fields = coarseFields(scene);
    BrickSetData set = buildBrickSet(scene, fields.objects, fields.gridValues);
    FrameRun run = runFrames(scene, fields, set, BrickUpdate::Incremental, {0.0f, 0.0f, 0.0f, 1.0f});
    CHECK(run.refreshed[0] > 0);
    CHECK(run.refreshed[1] == 0);
    CHECK(run.refreshed[2] == 0);
    // The ball moved: only bricks of the ball and of instances within its reach refresh, which
    // excludes the crate and the ring (out of every mover's reach) — fewer than the first frame.
    CHECK(run.refreshed[3] > 0);
    CHECK(run.refreshed[3] < run.refreshed[0]);
}

TEST_CASE("the active word says whether a brick's texels change sign", "[bricks]") {
    Scene scene = loadTestScene("scenes/default.json");
    SdfSceneData fields = coarseFields(scene);
    BrickSetData set = buildBrickSet(scene, fields.objects, fields.gridValues);
    FrameRun run = runFrames(scene, fields, set, BrickUpdate::Incremental, {0.0f});
    uint32_t active = 0;
    for (const auto& [key, v] : run.values) {
        bool neg = false, nonNeg = false;
        for (uint32_t t = 0; t < gpu::BRICK_TEXELS; ++t) (v.texels[t] < 0 ? neg : nonNeg) = true;
        REQUIRE(((v.active & gpu::BRICK_ACTIVE_BIT) != 0) == (neg && nonNeg));
        REQUIRE((v.active >> gpu::BRICK_CONTRIBUTOR_SHIFT) >= 1u);
        active += (v.active & gpu::BRICK_ACTIVE_BIT) != 0;
    }
    CHECK(active > 0);
    CHECK(active < run.values.size());
}

// The selective scheme slots only blend-region bricks; when the regions shrink, the storage
// follows (a compaction renumbers the slots from 0 and refreshes every slot in use), and the
// values read afterwards equal a fresh scheduler's.
TEST_CASE("a plan says whether it refreshes every slot it names, and refreshAll makes it so", "[bricks]") {
    // Four instances of one object: the thesis's incremental scheme shares base slots among them.
    Scene scene = makeGridScene(smallGrid());
    SdfSceneData fields = coarseFields(scene);
    BrickSetData set = buildBrickSet(scene, fields.objects, fields.gridValues);
    GeometryBuffers geometry = buildGeometryBuffers(scene.meshes);
    for (HybridScheme scheme : {HybridScheme::Thesis, HybridScheme::Selective})
        for (BrickUpdate mode : {BrickUpdate::Incremental, BrickUpdate::Full}) {
            INFO(toString(scheme) << " " << toString(mode));
            FrameDesc desc{scene.render.width, scene.render.height, 0.5f, PipelineKind::HybridB};
            desc.brickUpdate = mode;
            desc.scheme = scheme;
            std::unique_ptr<BlendRegionFinder> finder;
            if (usesBlendRegions(desc)) finder = std::make_unique<BlendRegionFinder>(fields.objects, fields.gridValues);
            FrameData frame = prepareFrame(scene, geometry, desc, &set.objectBounds, finder.get());
            BrickScheduler scheduler(set);
            auto plan = [&](bool all) { return scheduler.plan(scene, frame, mode, UINT64_MAX, "the slot limit", finder.get(), all); };
            auto everyNamedRefreshed = [](const BrickPlan& p) {
                std::set<uint32_t> named, refreshed;
                for (uint32_t s : p.slotTable)
                    if (s != gpu::NO_BLEND_REGION) named.insert(s);
                for (const gpu::GpuBrickWork& w : p.work) refreshed.insert(w.slot);
                return std::includes(refreshed.begin(), refreshed.end(), named.begin(), named.end());
            };
            BrickPlan first = plan(false);
            REQUIRE(!first.work.empty());
            CHECK(first.allRefreshed);
            CHECK(everyNamedRefreshed(first));
            BrickPlan again = plan(false); // the same frame: nothing moved
            CHECK(again.allRefreshed == (mode == BrickUpdate::Full));
            CHECK(again.allRefreshed == everyNamedRefreshed(again));
            if (mode == BrickUpdate::Incremental) CHECK(again.work.empty());
            BrickPlan all = plan(true);
            CHECK(all.allRefreshed);
            CHECK(everyNamedRefreshed(all));
            // The same bricks have slots (released base slots may come back renumbered).
            REQUIRE(all.slotTable.size() == first.slotTable.size());
            for (size_t k = 0; k < all.slotTable.size(); ++k)
                CHECK((all.slotTable[k] == gpu::NO_BLEND_REGION) == (first.slotTable[k] == gpu::NO_BLEND_REGION));
        }
}

TEST_CASE("selective brick storage shrinks with the blend regions, and stays exact", "[bricks][regions]") {
    Scene together = loadTestScene("scenes/default.json");
    Scene apart = together;
    for (size_t i = 0; i < apart.instances.size(); ++i) apart.instances[i].position.x += 3.0f * float(i);
    SelectiveBricks bricks(together);
    BrickPlan first = bricks.frame(together);
    INFO("slots together " << first.slotCount << ", bricks " << first.bricksTotal);
    REQUIRE(first.slotCount >= BrickScheduler::kCompactMinSlots);
    CHECK(first.ownSlots < first.bricksTotal); // only region bricks have slots
    BrickPlan second = bricks.frame(apart);
    CHECK(second.ownSlots == 0); // nothing blends: no brick exists
    CHECK(!second.compacted);
    BrickPlan third = bricks.frame(apart);
    CHECK(third.compacted);
    CHECK(third.slotCount <= 1);
    // Together again, after the compaction: every (instance, brick) reads what a fresh scheduler computes.
    FrameData frameA, frameB;
    BrickPlan again = bricks.frame(together, &frameA);
    BrickScheduler fresh(bricks.set);
    CpuBrickData freshData;
    freshData.set = &bricks.set;
    BrickPlan ref = bricks.frame(together, fresh, freshData, &frameB);
    REQUIRE(again.slotTable.size() == ref.slotTable.size());
    uint32_t compared = 0;
    for (size_t k = 0; k < ref.slotTable.size(); ++k) {
        bool none = ref.slotTable[k] == gpu::NO_BLEND_REGION;
        REQUIRE((again.slotTable[k] == gpu::NO_BLEND_REGION) == none);
        if (none) continue;
        ++compared;
        // The same texels and header; only where the blocks lie in the pool may differ.
        const uint32_t* ha = &bricks.data.words[size_t(again.slotTable[k]) * gpu::BRICK_SLOT_WORDS];
        const uint32_t* hb = &freshData.words[size_t(ref.slotTable[k]) * gpu::BRICK_SLOT_WORDS];
        for (uint32_t w = 0; w < gpu::BRICK_SLOT_WORDS; ++w)
            if (w != gpu::BRICK_POOL_OFFSET_WORD) REQUIRE(ha[w] == hb[w]);
        REQUIRE(decodeBrickSlot(ha, bricks.data.pool) == decodeBrickSlot(hb, freshData.pool));
    }
    CHECK(compared == ref.ownSlots);
}

TEST_CASE("an entry record carries the entry's contributors as the shaders gather them", "[bricks]") {
    Scene scene = loadTestScene("scenes/default.json");
    SelectiveBricks fixture(scene);
    FrameData frame;
    fixture.frame(scene, &frame);
    REQUIRE(frame.contributors.size() == frame.entries.size());
    CpuSdfData proximity{{}, {}, frame.proximity, frame.entryBounds};
    CpuSdfData::Bind bind(proximity);
    std::vector<uint32_t> buffer(frame.entries.size(), 0u);
    std::vector<std::vector<uint32_t>> bricks(frame.entries.size());
    uint32_t procedural = 0, blending = 0;
    for (uint32_t e = 0; e < frame.entries.size(); ++e) {
        if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL) {
            CHECK(frame.contributors[e].count == 0);
            continue;
        }
        ++procedural;
        gpu::ContributorList gathered = gpu::gatherContributors(e);
        const gpu::ContributorList& kept = frame.contributors[e];
        REQUIRE(kept.count == gathered.count);
        CHECK(kept.overflow == gathered.overflow);
        for (uint32_t k = 0; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) CHECK(kept.ids[k] == gathered.ids[k]);
        blending += gathered.count > 1 ? 1 : 0;
        for (uint32_t b = 0; b < e + 3; ++b) bricks[e].push_back(1000u * e + b);
        buffer[e] = uint32_t(buffer.size());
        appendEntryRecord(buffer, kept, bricks[e]);
    }
    REQUIRE(procedural > 0);
    CHECK(blending > 0); // the default scene blends: lists longer than the entry itself
    CpuBrickData records; // entryRecordContributors reads them through CpuBrickData
    records.set = &fixture.set;
    records.records = buffer;
    CpuBrickData::Bind bindRecords(records);
    for (uint32_t e = 0; e < frame.entries.size(); ++e) {
        if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
        gpu::ContributorList read = gpu::entryRecordContributors(buffer[e]);
        CHECK(read.count == frame.contributors[e].count);
        CHECK(read.overflow == frame.contributors[e].overflow);
        for (uint32_t k = 0; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) CHECK(read.ids[k] == frame.contributors[e].ids[k]);
        for (uint32_t p = 0; p < bricks[e].size(); ++p)
            CHECK(buffer.at(buffer[e] + gpu::ENTRY_RECORD_LIST_WORDS + p) == bricks[e][p]);
    }
}

TEST_CASE("an entry's own tree of slotted bricks finds what its object's tree finds", "[bricks]") {
    // The compute backend's walk (FRAME_FLAG_ENTRY_BRICK_TREES) against the C++ reference's
    // (every candidate brick, slotless ones skipped): each tree holds exactly its entry's slotted
    // bricks, and random primary and shadow rays at each blending entry get the same hit.
    for (const char* name : {"default", "grid"}) {
        Scene scene = std::string(name) == "grid" ? makeGridScene(smallGrid()) : loadTestScene("scenes/default.json");
        SelectiveBricks fx(scene);
        FrameData frame;
        BrickPlan plan = fx.frame(scene, &frame);
        std::vector<std::vector<uint32_t>> slottedOf = entrySlottedBricks(fx.set, frame.entries, plan.slotTable);
        EntryBrickTrees trees = buildEntryBrickTrees(fx.set, frame.entries, slottedOf);
        BrickSetData treeSet = fx.set;
        treeSet.nodes = trees.nodes;
        treeSet.indices = trees.indices;
        CpuBrickData treeData = fx.data;
        treeData.set = &treeSet;
        treeData.records.assign(frame.entries.size(), 0u);
        uint32_t withTree = 0;
        for (uint32_t e = 0; e < frame.entries.size(); ++e) {
            const gpu::GpuInstance& entry = frame.entries[e];
            if (entry.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            const gpu::GpuBrickObject& bo = fx.set.objects[entry.objectIndex];
            std::vector<uint32_t> slotted, leaves;
            for (uint32_t b = 0; b < bo.brickCount; ++b)
                if (plan.slotTable[entry.brickSlotOffset + b] != gpu::NO_BLEND_REGION) slotted.push_back(b);
            if (trees.entryNode[e] != gpu::NO_BLEND_REGION) {
                ++withTree;
                std::vector<uint32_t> stack{trees.entryNode[e]};
                while (!stack.empty()) {
                    gpu::BvhNode n = trees.nodes.at(stack.back());
                    stack.pop_back();
                    if (n.count == 0) {
                        stack.push_back(trees.entryNode[e] + n.first);
                        stack.push_back(trees.entryNode[e] + n.first + 1);
                        continue;
                    }
                    for (uint32_t k = 0; k < n.count; ++k) leaves.push_back(trees.indices.at(trees.entryIndex[e] + n.first + k));
                }
            }
            std::sort(leaves.begin(), leaves.end());
            CHECK(slottedOf[e] == slotted);
            CHECK(leaves == slotted);
            treeData.records[e] = uint32_t(treeData.records.size());
            appendEntryRecord(treeData.records, frame.contributors.at(e), {trees.entryNode[e], trees.entryIndex[e]});
        }
        REQUIRE(withTree > 0);
        CpuTraceScene trace = CpuTraceScene::fromBuffers(buildGeometryBuffers(scene.meshes), frame.entries, frame.entryBvh);
        CpuSdfData sdf{fx.fields.gridValues, fx.fields.objects, frame.proximity, frame.entryBounds};
        CpuTraceScene::Bind bindTrace(trace);
        CpuSdfData::Bind bindSdf(sdf);
        gpu::FrameConstants treeConstants = frame.constants;
        treeConstants.flags |= gpu::FRAME_FLAG_ENTRY_BRICK_TREES;
        std::mt19937 rng(23);
        std::uniform_real_distribution<float> u(0.0f, 1.0f);
        uint32_t rays = 0, hits = 0, brickDiffers = 0;
        for (uint32_t e = 0; e < frame.entries.size(); ++e) {
            if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            gpu::GpuBox box = frame.entryBounds[e];
            for (int k = 0; k < 300; ++k) {
                glm::vec3 target = box.lo + (box.hi - box.lo) * glm::vec3(u(rng), u(rng), u(rng));
                glm::vec3 dir = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) - 0.5f);
                gpu::Ray ray;
                ray.origin = target - dir * (2.0f * glm::length(box.hi - box.lo));
                ray.direction = dir;
                for (bool shadow : {false, true}) {
                    BrickEntryHit ha, hb;
                    {
                        CpuBrickData::Bind bind(fx.data);
                        ha = referenceBrickEntryHit(frame.constants, e, ray.origin, ray.direction, shadow);
                    }
                    {
                        CpuBrickData::Bind bind(treeData);
                        hb = referenceBrickEntryHit(treeConstants, e, ray.origin, ray.direction, shadow);
                    }
                    ++rays;
                    REQUIRE(ha.found == hb.found);
                    if (!ha.found) continue;
                    ++hits;
                    CHECK(ha.t == hb.t);
                    CHECK(ha.tSdf == hb.tSdf);
                    CHECK(ha.alpha == hb.alpha);
                    // Two bricks can give the same root where they share border texels; the
                    // walk order picks one.
                    brickDiffers += ha.brick != hb.brick;
                }
            }
        }
        INFO(name << ": " << rays << " rays, " << hits << " hits, " << brickDiffers << " from another brick");
        CHECK(hits > rays / 20);
        CHECK(brickDiffers * 100 <= hits);
    }
}

TEST_CASE("slot words hold 8-bit voxel distances: round to the nearest step, clamp, keep the sign", "[bricks]") {
    const float step = gpu::BRICK_DISTANCE_RANGE / float(gpu::BRICK_DISTANCE_STEPS);
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.5f * gpu::BRICK_DISTANCE_RANGE, 1.5f * gpu::BRICK_DISTANCE_RANGE);
    for (int i = 0; i < 100000; ++i) {
        float v[4];
        int q[4];
        for (int k = 0; k < 4; ++k) {
            v[k] = i % 3 == 0 && k > 0 ? -v[0] * 1e-3f : u(rng); // some values within a step of 0
            q[k] = gpu::brickQuantize(v[k]);
            REQUIRE(q[k] >= -gpu::BRICK_DISTANCE_STEPS);
            REQUIRE(q[k] <= gpu::BRICK_DISTANCE_STEPS);
        }
        uint32_t word = gpu::brickPackTexels(q[0], q[1], q[2], q[3]);
        for (int k = 0; k < 4; ++k) {
            REQUIRE(gpu::brickWordTexel(word, uint32_t(k)) == q[k]);
            float c = std::clamp(v[k], -gpu::BRICK_DISTANCE_RANGE, gpu::BRICK_DISTANCE_RANGE);
            float back = gpu::brickDequantize(q[k]);
            REQUIRE(std::abs(back - c) <= 0.5f * step * 1.0001f);
            // A stored value is negative exactly when the distance is below half a step.
            if (v[k] < -0.5f * step * 1.0001f) REQUIRE(back < 0.0f);
            if (v[k] >= 0.0f) REQUIRE(back >= 0.0f);
        }
    }
    CHECK(gpu::brickQuantize(1e30f) == gpu::BRICK_DISTANCE_STEPS);
    CHECK(gpu::brickQuantize(-1e30f) == -gpu::BRICK_DISTANCE_STEPS);
    CHECK(gpu::brickDequantize(gpu::brickWordTexel(gpu::brickPackTexels(-127, 127, 0, -1), 0)) == -gpu::BRICK_DISTANCE_RANGE);
    CHECK(gpu::brickWordTexel(gpu::brickPackTexels(-127, 127, 0, -1), 3) == -1);
}

TEST_CASE("a sparse slot stores exactly the blocks of the corners of voxels that can hold a root", "[bricks]") {
    // Random spheres and planes through a brick; each slot encoded after another's blocks.
    RandomHandBrick rb(3, 5);
    HandBrick& fx = rb.fx;
    const float voxel = HandBrick::voxel;
    uint64_t storedTexels = 0, surfaceVoxels = 0, voxelsStoredWithoutRoot = 0;
    uint32_t emptySlots = 0, fields = 0;
    for (int field = 0; field < 300; ++field, ++fields) {
        std::vector<int> texels;
        if (field % 3 == 2) { // a plane
            glm::vec3 n = glm::normalize(glm::vec3(rb.next(), rb.next(), rb.next()) - 0.5f);
            float d = voxel * 9.0f * (rb.next() - 0.25f);
            texels.resize(gpu::BRICK_TEXELS);
            for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i)
                texels[i] = gpu::brickQuantize((glm::dot(voxel * glm::vec3(gpu::brickTexelLocal(i)), n) - d) / voxel);
        } else {
            glm::vec3 c = fx.centre() + voxel * 12.0f * (glm::vec3(rb.next(), rb.next(), rb.next()) - 0.5f);
            texels = fx.sphereTexels(c, voxel * (1.0f + 8.0f * rb.next()));
        }
        uint32_t slot = uint32_t(field % 2) + 1;
        fx.writeSlot(slot, texels, brickSurfaceBox(texels));
        const uint32_t* header = &fx.data.words[size_t(slot) * gpu::BRICK_SLOT_WORDS];
        REQUIRE(header[gpu::BRICK_BOX_WORD] == brickSurfaceBox(texels));
        std::vector<int> decoded = decodeBrickSlot(header, fx.data.pool);
        // Stored texels keep their values; a block is stored iff it holds a corner of a voxel
        // whose corners straddle zero.
        std::vector<bool> needed(gpu::BRICK_BLOCKS, false);
        gpu::BrickSlotView view = gpu::brickSlotView(slot);
        for (uint32_t z = 0; z < gpu::BRICK_VOXELS; ++z)
            for (uint32_t y = 0; y < gpu::BRICK_VOXELS; ++y)
                for (uint32_t x = 0; x < gpu::BRICK_VOXELS; ++x) {
                    int qmin = 1000, qmax = -1000;
                    for (uint32_t k = 0; k < 8; ++k) {
                        int q = texels[gpu::brickTexelIndex(0, x + (k & 1u), y + ((k >> 1) & 1u), z + (k >> 2))];
                        qmin = std::min(qmin, q);
                        qmax = std::max(qmax, q);
                    }
                    bool root = gpu::brickVoxelHoldsZero(qmin, qmax);
                    glm::uvec3 cell(x, y, z);
                    bool stored = gpu::brickVoxelStored(view, cell);
                    surfaceVoxels += root;
                    voxelsStoredWithoutRoot += stored && !root;
                    REQUIRE((!root || stored)); // every voxel that can hold a root is stored
                    if (root)
                        for (uint32_t k = 0; k < 8; ++k)
                            needed[gpu::brickBlockOf(cell + glm::uvec3(k & 1u, (k >> 1) & 1u, k >> 2))] = true;
                    if (!stored) continue;
                    // The trace's corner reads (by rows) equal the texels.
                    glm::vec4 lo, hi;
                    gpu::brickVoxelCorners(view, cell, lo, hi);
                    for (uint32_t k = 0; k < 8; ++k) {
                        float want = gpu::brickDequantize(texels[gpu::brickTexelIndex(0, x + (k & 1u), y + ((k >> 1) & 1u), z + (k >> 2))]);
                        REQUIRE((k < 4 ? lo[k] : hi[k - 4]) == want);
                        REQUIRE(gpu::brickCornerDistance(view, cell, k) == want);
                    }
                }
        uint32_t blocks = 0;
        for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) {
            bool want = needed[gpu::brickBlockOf(gpu::brickTexelLocal(i))];
            REQUIRE((decoded[i] != kBrickTexelNotStored) == want);
            if (want) REQUIRE(decoded[i] == texels[i]);
            storedTexels += want;
        }
        for (bool n : needed) blocks += n;
        REQUIRE(header[gpu::BRICK_BLOCK_CAPACITY_WORD] >= blocks); // blocks it owns, at least the stored ones
        emptySlots += blocks == 0;
    }
    INFO(fields << " fields: " << storedTexels << " texels stored of " << uint64_t(fields) * gpu::BRICK_TEXELS << ", "
                << surfaceVoxels << " voxels that can hold a root, " << voxelsStoredWithoutRoot
                << " stored without one, " << emptySlots << " slots with nothing stored");
    CHECK(surfaceVoxels > 10000);
    CHECK(storedTexels < uint64_t(fields) * gpu::BRICK_TEXELS * 6 / 10); // the point: most texels are not stored
    CHECK(emptySlots > 0);
    CHECK(emptySlots < fields / 4);
    // The pool grows by each slot's blocks and starts after its two head words.
    CHECK(fx.data.pool[0] == fx.data.pool.size());
    CHECK(fx.data.pool.size() > gpu::BRICK_POOL_FIRST_WORD);
}

TEST_CASE("the trace's brick gradient and corner reads follow the stored distances", "[bricks]") {
    // One brick of a sphere of radius 0.3 (object units), voxel 1/64, straddling its surface.
    const float voxel = 1.0f / 64.0f, radius = 0.3f;
    gpu::GpuBrickObject bo{};
    bo.voxelSize = voxel;
    gpu::GpuBrick b{};
    b.lo = glm::vec3(0.26f, -0.05f, -0.05f);
    b.hi = b.lo + glm::vec3(voxel * float(gpu::BRICK_VOXELS));
    gpu::GpuInstance inst{};
    inst.worldFromObject = glm::mat4(1.0f);
    inst.objectFromWorld = glm::mat4(1.0f);
    inst.scale = 1.0f;
    std::vector<int> texels(gpu::BRICK_TEXELS);
    for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) {
        glm::vec3 p = b.lo + voxel * glm::vec3(gpu::brickTexelLocal(i));
        texels[i] = gpu::brickQuantize((glm::length(p) - radius) / voxel);
    }
    BrickSetData set; // the reads below touch only the slot words
    CpuBrickData data;
    data.set = &set;
    const uint32_t slot = 1; // not slot 0, so the slot offset is exercised
    data.words.assign(size_t(2) * gpu::BRICK_SLOT_WORDS, 0u);
    data.pool.assign(gpu::BRICK_POOL_FIRST_WORD + 6, 0u); // blocks of another slot before this one's
    data.pool[0] = uint32_t(data.pool.size());
    encodeBrickSlot(texels, &data.words[slot * gpu::BRICK_SLOT_WORDS], data.pool);
    REQUIRE(data.words[slot * gpu::BRICK_SLOT_WORDS + gpu::BRICK_POOL_OFFSET_WORD] == gpu::BRICK_POOL_FIRST_WORD + 6);
    CpuBrickData::Bind bind(data);
    gpu::BrickSlotView view = gpu::brickSlotView(slot);
    uint32_t unstored = 0, points = 0;
    float worstDeg = 0.0f, worstDistance = 0.0f;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (int i = 0; i < 2000; ++i) {
        // A point of the sphere inside the brick.
        glm::vec3 dir = glm::normalize(glm::vec3(1.0f, (u(rng) - 0.5f) * 0.1f, (u(rng) - 0.5f) * 0.1f));
        glm::vec3 p = dir * radius;
        if (glm::any(glm::lessThan(p, b.lo)) || glm::any(glm::greaterThan(p, b.hi))) continue;
        glm::vec3 n = gpu::brickGradient(inst, bo, b, slot, p);
        worstDeg = std::max(worstDeg, glm::degrees(std::acos(std::clamp(glm::dot(n, dir), -1.0f, 1.0f))));
        ++points;
        glm::uvec3 cell = glm::uvec3(glm::clamp(glm::ivec3(glm::floor((p - b.lo) / voxel)), glm::ivec3(0), glm::ivec3(8)));
        if (!gpu::brickVoxelStored(view, cell)) { // the point's voxel holds no root: its corners are not stored
            ++unstored;
            continue;
        }
        for (uint32_t k = 0; k < 8; ++k) {
            glm::vec3 corner = b.lo + voxel * (glm::vec3(cell) + glm::vec3(k & 1u, (k >> 1) & 1u, k >> 2));
            worstDistance = std::max(worstDistance, std::abs(gpu::brickCornerDistance(view, cell, k) -
                                                             (glm::length(corner) - radius) / voxel));
        }
    }
    INFO("worst normal error " << worstDeg << " deg, worst corner distance error " << worstDistance << " voxels; "
                                << unstored << " of " << points << " points in a voxel not stored");
    CHECK(points > 1000);
    CHECK(unstored * 100 <= points); // a point of the surface lies in a voxel holding a root
    // The trilinear interpolant's gradient bends within a voxel by about voxel / radius (here
    // 1/19 rad) on a curved surface, and 8-bit corners add up to a step (1/32 voxel) per
    // difference: 2.1 degrees unquantized, 3.2 stored. A wrong corner order is off by tens.
    CHECK(worstDeg < 4.0f);
    CHECK(worstDistance <= 0.5f * gpu::BRICK_DISTANCE_RANGE / float(gpu::BRICK_DISTANCE_STEPS) * 1.01f);
}

TEST_CASE("the surface box skips only voxels without a root: the trace finds the same hits", "[bricks]") {
    // Bricks of random spheres through a 9^3-voxel brick at the origin; each ray is traced with the
    // slot's surface box and again with a box of the whole brick.
    RandomHandBrick rb(2, 11);
    HandBrick& fx = rb.fx;
    const float voxel = HandBrick::voxel;
    uint32_t hits = 0, rays = 0, clipped = 0, empty = 0, mismatches = 0;
    for (int field = 0; field < 200; ++field) {
        glm::vec3 c = fx.centre() + voxel * 12.0f * (glm::vec3(rb.next(), rb.next(), rb.next()) - 0.5f);
        float r = voxel * (3.0f + 8.0f * rb.next());
        std::vector<int> texels = fx.sphereTexels(c, r);
        uint32_t box = brickSurfaceBox(texels);
        fx.writeSlot(0, texels, box);                                                   // slot 0: its box
        fx.writeSlot(1, texels, gpu::brickPackBox(glm::uvec3(0), glm::uvec3(8))); // slot 1: all
        empty += box == gpu::BRICK_BOX_EMPTY;
        clipped += box != gpu::BRICK_BOX_EMPTY && box != gpu::brickPackBox(glm::uvec3(0), glm::uvec3(8));
        for (int k = 0; k < 100; ++k) {
            glm::vec3 target = fx.b.lo + (fx.b.hi - fx.b.lo) * glm::vec3(rb.next(), rb.next(), rb.next());
            glm::vec3 dir = glm::normalize(glm::vec3(rb.next(), rb.next(), rb.next()) - 0.5f);
            gpu::Ray ray;
            ray.origin = target - dir * (voxel * 20.0f);
            ray.direction = dir;
            for (bool entering : {false, true}) {
                float tBox = 0.0f, tAll = 0.0f;
                bool hitBox = gpu::traceBrickSlot(fx.inst, fx.bo, fx.b, 0, ray, 0.0f, 1.0f, entering, tBox);
                bool hitAll = gpu::traceBrickSlot(fx.inst, fx.bo, fx.b, 1, ray, 0.0f, 1.0f, entering, tAll);
                ++rays;
                hits += hitAll;
                if (hitBox != hitAll || (hitAll && std::abs(tBox - tAll) > 1e-6f)) {
                    if (mismatches < 5) UNSCOPED_INFO("field " << field << " ray " << k << ": " << hitBox << " " << tBox << " vs " << hitAll << " " << tAll);
                    ++mismatches;
                }
            }
        }
    }
    INFO(rays << " rays, " << hits << " hits; boxes: " << clipped << " smaller than the brick, " << empty << " empty of 200");
    CHECK(mismatches == 0);
    CHECK(hits > rays / 10);
    CHECK(clipped > 50);
    CHECK(empty > 0);
}

TEST_CASE("a selective brick's BLAS box holds every root the trace finds, and culls rays that find none", "[bricks]") {
    // rt gives each slotted brick the AABB brickSurfaceAabb makes of its surface box: a ray that
    // misses it must find no root (so culling it changes no image). Random spheres through a
    // brick of an instance that is rotated, scaled and moved; rays in world space.
    const float scale = 1.7f;
    HandBrick fx(glm::vec3(0.25f, -0.5f, 0.125f),
                 glm::translate(glm::mat4(1.0f), glm::vec3(3.0f, -1.0f, 2.0f)) *
                     glm::rotate(glm::mat4(1.0f), 0.7f, glm::normalize(glm::vec3(1.0f, 2.0f, -0.5f))) *
                     glm::scale(glm::mat4(1.0f), glm::vec3(scale)),
                 scale, 1);
    const float voxel = HandBrick::voxel;
    CpuBrickData::Bind bind(fx.data);
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    uint32_t rays = 0, hits = 0, culled = 0, inactive = 0, outside = 0, missedBox = 0;
    for (int field = 0; field < 200; ++field) {
        glm::vec3 c = fx.centre() + voxel * 14.0f * (glm::vec3(u(rng), u(rng), u(rng)) - 0.5f);
        float r = voxel * (2.0f + 8.0f * u(rng));
        std::vector<int> texels = fx.sphereTexels(c, r);
        bool negative = std::any_of(texels.begin(), texels.end(), [](int t) { return t < 0; });
        bool nonNegative = std::any_of(texels.begin(), texels.end(), [](int t) { return t >= 0; });
        uint32_t box = brickSurfaceBox(texels);
        fx.writeSlot(0, texels, box);
        uint32_t activeWord = negative && nonNegative ? gpu::BRICK_ACTIVE_BIT : 0u;
        glm::vec3 lo, hi;
        bool hasBox = gpu::brickSurfaceAabb(fx.bo, fx.b, box, activeWord, lo, hi);
        inactive += !hasBox;
        for (int k = 0; k < 100; ++k) {
            glm::vec3 target = fx.b.lo + (fx.b.hi - fx.b.lo) * glm::vec3(u(rng), u(rng), u(rng));
            glm::vec3 dirObject = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) - 0.5f);
            gpu::Ray ray;
            ray.origin = glm::vec3(fx.inst.worldFromObject * glm::vec4(target - dirObject * (voxel * 20.0f), 1.0f));
            ray.direction = glm::normalize(glm::vec3(fx.inst.worldFromObject * glm::vec4(dirObject, 0.0f)));
            for (bool entering : {false, true}) {
                float t = 0.0f;
                bool hit = gpu::traceBrickSlot(fx.inst, fx.bo, fx.b, 0, ray, 0.0f, 10.0f, entering, t);
                ++rays;
                // The traversal's test: the object-space ray against the box.
                gpu::Ray objectRay = gpu::transformRay(fx.inst.objectFromWorld, ray);
                float tEnter = 0.0f;
                bool inBox = hasBox && gpu::intersectAabb(objectRay, gpu::bvhSafeInverse(objectRay.direction), lo, hi,
                                                          0.0f, 10.0f, tEnter);
                culled += !inBox;
                if (!hit) continue;
                ++hits;
                glm::vec3 p = glm::vec3(fx.inst.objectFromWorld * glm::vec4(ray.origin + t * ray.direction, 1.0f));
                missedBox += !inBox;
                outside += !hasBox || glm::any(glm::lessThan(p, lo)) || glm::any(glm::greaterThan(p, hi));
            }
        }
    }
    INFO(rays << " rays, " << hits << " hits, " << culled << " culled by the box; " << inactive << " of 200 bricks inactive");
    CHECK(missedBox == 0);
    CHECK(outside == 0);
    CHECK(hits > rays / 10);
    CHECK(inactive > 0);
    // Tighter than the brick: rays through the brick that the box spares the intersection call.
    CHECK(culled > rays / 10);
}

TEST_CASE("hybrid triangle reach: a triangle past it cannot change the composite", "[composition]") {
    // hybridTriangleReach (hybrid.h) bounds the primary-ray triangle lookup of both hybrids. The
    // composite of the SDF hit with the nearest triangle on the whole segment must equal its
    // composite with the nearest triangle up to the reach (or with none), bit for bit.
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    auto candidate = [&](float t) {
        gpu::Candidate c;
        c.valid = true;
        c.t = t;
        c.normal = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + 0.1f);
        c.color = glm::vec3(u(rng), u(rng), u(rng));
        return c;
    };
    uint32_t cut = 0, mismatches = 0;
    for (int i = 0; i < 200000; ++i) {
        gpu::FrameConstants fc{};
        fc.compositionLower = 0.001f + 0.05f * u(rng);
        fc.compositionUpper = fc.compositionLower * (1.5f + 4.0f * u(rng));
        float tS = 0.1f + 100.0f * u(rng);
        float pick = u(rng);
        float influence = pick < 0.3f ? 2.0f * fc.compositionLower * u(rng) : pick < 0.4f ? fc.compositionLower
                                                                                          : fc.compositionLower * (1.0f + u(rng));
        float t1 = tS + fc.compositionUpper * 10.0f * u(rng);
        float reach = gpu::hybridTriangleReach(fc, tS, influence, t1);
        REQUIRE(reach <= t1);
        REQUIRE(reach >= std::min(t1, tS + fc.compositionUpper));
        gpu::Candidate sdf = candidate(tS);
        gpu::Candidate nearest{}, nearestReached{};
        // Up to three triangles on [0, t1], half of them behind the SDF hit, some just past
        // tS + upper.
        int count = int(u(rng) * 4.0f);
        for (int k = 0; k < count; ++k) {
            float t = k == 0 && u(rng) < 0.5f ? std::min(t1, tS + fc.compositionUpper * (1.0f + 0.002f * u(rng))) 
                      : u(rng) < 0.5f ? t1 * u(rng) : tS + (t1 - tS) * u(rng);
            gpu::Candidate c = candidate(t);
            if (!nearest.valid || t < nearest.t) nearest = c;
            if (t <= reach && (!nearestReached.valid || t < nearestReached.t)) nearestReached = c;
        }
        if (nearest.valid && !(nearest.t <= reach)) ++cut;
        gpu::Composite a = gpu::composeHit(nearest, sdf, influence, fc.compositionLower, fc.compositionUpper);
        gpu::Composite b = gpu::composeHit(nearestReached, sdf, influence, fc.compositionLower, fc.compositionUpper);
        bool same = a.valid == b.valid && std::bit_cast<uint32_t>(a.t) == std::bit_cast<uint32_t>(b.t) &&
                    std::bit_cast<uint32_t>(a.source) == std::bit_cast<uint32_t>(b.source) && a.normal == b.normal &&
                    a.color == b.color;
        if (!same && mismatches < 5)
            UNSCOPED_INFO("case " << i << ": tS " << tS << " influence " << influence << " nearest " << nearest.t << " reach " << reach);
        mismatches += !same;
    }
    INFO(cut << " cases lost their nearest triangle to the reach");
    CHECK(mismatches == 0);
    CHECK(cut > 10000);
}

// A brick's composite lies between its root and the entry's nearest triangle, so with the
// triangle further on it can lie past the brick's exit. The brick must report it: the brick
// that holds it has no root of its own (or no slot, in the selective scheme) and would report
// the bare triangle, buried under the blended surface and dark in its shadow. Seen against
// Hybrid-A, which composes per entry and has no bricks, that showed as pixels where A blends
// (source >= 0.25) and B shows the bare triangle (source 0): 30 on this frame when bricks
// dropped such composites, 8 since. Those 8 lie along the edges of thin bridges, where the
// brick field (trilinear over its 8-bit texels) and A's sphere-traced blend of the coarse grids
// differ in where the surface ends.
TEST_CASE("Hybrid-B shows the blend where Hybrid-A does: no bare triangle buried under it", "[bricks][composition]") {
    GridSceneOptions grid = smallGrid();
    Scene scene = makeGridScene(grid);
    FrameDesc desc{grid.width, grid.height, 0.5f, PipelineKind::HybridA}; // closest approach, as the bench's quality frame
    AovImage a = renderReference(scene, desc);
    desc.pipeline = PipelineKind::HybridB;
    AovImage b = renderReference(scene, desc);
    size_t blended = 0, bare = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        const gpu::PixelAov &pa = a.pixels[i], &pb = b.pixels[i];
        if (!std::isfinite(pa.depth) || !std::isfinite(pb.depth) || !(pa.source >= 0.25f)) continue;
        ++blended;
        if (pb.source == 0.0f) ++bare;
    }
    INFO(bare << " of " << blended << " pixels that Hybrid-A blends show a bare triangle in Hybrid-B");
    CHECK(blended > 300);
    CHECK(bare <= 16);
}

// The selective scheme composes an SDF hit only once it is the ray's closest hit (deferRoot and
// resolveDeferredRoot, hybrid.h): a pixel looks up its hybrid triangle once per primary-ray try
// and its shadow ray never (it sees the hybrid triangles directly). Before, every region or
// brick with an SDF hit on the primary ray looked it up, and the thesis's scheme still does.
TEST_CASE("selective hybrids look up a pixel's triangle once, at its closest SDF hit", "[bricks][composition]") {
    GridSceneOptions grid = smallGrid();
    Scene scene = makeGridScene(grid);
    for (PipelineKind pipeline : {PipelineKind::HybridA, PipelineKind::HybridB}) {
        FrameDesc desc{grid.width, grid.height, 0.5f, pipeline};
        ReferenceStats selective, thesis;
        renderReference(scene, desc, &selective);
        desc.scheme = HybridScheme::Thesis;
        renderReference(scene, desc, &thesis);
        INFO(toString(pipeline) << ": selective " << selective.triangleLookups << " lookups in " << selective.pixelsWithLookups
                                << " pixels (at most " << selective.maxPixelLookups << "), thesis scheme "
                                << thesis.triangleLookups << " in " << thesis.pixelsWithLookups << " (at most "
                                << thesis.maxPixelLookups << ")");
        CHECK(selective.pixelsWithLookups > 300);
        CHECK(selective.maxPixelLookups <= gpu::HYBRID_PRIMARY_TRIES);
        CHECK(double(selective.triangleLookups) <= 1.05 * double(selective.pixelsWithLookups)); // retries past hits that compose to nothing
        CHECK(thesis.triangleLookups > 2 * selective.triangleLookups);
    }
}

// The selective scheme's promise, counted in the shared code (ReferenceStats): the pixels' rays
// do SDF work (read field values, walk the proximity BVH) only where blending can change the
// surface. Apart, every hybrid instance is its triangles: no field read and no proximity walk at
// all, and the image is the triangle pipeline's. Close, fields are read, but on fewer pixels and
// less of them than the thesis's schemes read (every padded box, every brick).
TEST_CASE("selective hybrids read fields only where instances blend", "[bricks][regions]") {
    GridSceneOptions apart = smallGrid();
    apart.animated = false;
    apart.restGapFraction = 6.0f; // surfaces 6 blend radii apart: nothing within reach
    GridSceneOptions close = smallGrid();
    Scene sceneApart = makeGridScene(apart);
    Scene sceneClose = makeGridScene(close);
    FrameDesc triangles{apart.width, apart.height, 0.0f, PipelineKind::Triangle};
    AovImage triangleImage = renderReference(sceneApart, triangles);
    for (PipelineKind pipeline : {PipelineKind::HybridA, PipelineKind::HybridB}) {
        INFO(toString(pipeline));
        FrameDesc desc{apart.width, apart.height, 0.0f, pipeline};
        ReferenceStats selective;
        AovImage image = renderReference(sceneApart, desc, &selective);
        CHECK(selective.fieldReads == 0);
        CHECK(selective.proximityReads == 0);
        size_t same = 0, hits = 0;
        for (size_t i = 0; i < image.pixels.size(); ++i) {
            const gpu::PixelAov& p = image.pixels[i];
            const gpu::PixelAov& t = triangleImage.pixels[i];
            same += p.color == t.color && (p.depth == t.depth || (std::isinf(p.depth) && std::isinf(t.depth))) ? 1 : 0;
            hits += std::isfinite(t.depth) ? 1 : 0;
        }
        CHECK(same == image.pixels.size());
        CHECK(hits > image.pixels.size() / 4); // the instances and the floor fill the view

        FrameDesc closeDesc{close.width, close.height, 0.5f, pipeline};
        ReferenceStats selectiveClose, thesisClose;
        renderReference(sceneClose, closeDesc, &selectiveClose);
        closeDesc.scheme = HybridScheme::Thesis;
        renderReference(sceneClose, closeDesc, &thesisClose);
        INFO("close: selective " << selectiveClose.fieldReads << " field reads in " << selectiveClose.pixelsWithFieldReads
                                 << " pixels, thesis scheme " << thesisClose.fieldReads << " in "
                                 << thesisClose.pixelsWithFieldReads);
        // Measured (this 4-instance grid, 256x144): Hybrid-A 6.1 M reads in 7099 pixels against
        // 13.9 M in 24394; Hybrid-B 2.0 M in 5317 against 2.6 M in 6946 (the thesis's unblended
        // bricks hold the instance's own field, which rays read wherever they cross its surface).
        CHECK(selectiveClose.pixelsWithFieldReads > 100);
        CHECK(selectiveClose.pixelsWithFieldReads < thesisClose.pixelsWithFieldReads);
        CHECK(selectiveClose.fieldReads < thesisClose.fieldReads);
        if (pipeline == PipelineKind::HybridA) CHECK(2 * selectiveClose.pixelsWithFieldReads < thesisClose.pixelsWithFieldReads);
    }
}
