// Blend regions (engine/frame/blend_regions.*): conservative on random scenes, exact where they
// prune contributors, empty where nothing blends, and Lipschitz bounds that hold.
#include "accel/cpu_scene_bvh.h"
#include "frame/blend_regions.h"
#include "frame/brick_schedule.h"
#include "frame/frame_setup.h"
#include "frame/sdf_scene.h"
#include "scene/scene.h"
#include "sdf/brick_set.h"
#include "sdf/sdf_cache.h"
#include "shared/blend_regions.h"
#include "shared/sdf_field.h"

#include <catch2/catch_test_macros.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

using namespace meldrt;

namespace {

Scene loadTestScene(const char* relative) { return loadScene(std::string(MELDRT_SOURCE_DIR) + "/" + relative); }

bool insideBox(const gpu::GpuBlendRegion& r, const glm::vec3& p) {
    return p.x >= r.lo.x && p.x <= r.hi.x && p.y >= r.lo.y && p.y <= r.hi.y && p.z >= r.lo.z && p.z <= r.hi.z;
}

// The trace's view of p (a ray from p, at t = 0): the walk over the region's cell grid. Needs
// the CpuTraceScene of the frame bound (its cell masks).
gpu::BlendRegionCellWalk cellWalkAt(const gpu::GpuBlendRegion& r, const glm::vec3& p) {
    gpu::Ray ray;
    ray.origin = p;
    ray.direction = glm::vec3(1.0f, 0.0f, 0.0f);
    return gpu::blendRegionCellWalk(r, true, ray, 0.0f, 0.0f);
}

// Whether p lies in the region's box and in one of its kept cells (a cell with a mask): where
// the trace does SDF work. A point within a sliver of a cell face counts for both cells, as the
// trace's run margin does.
bool inside(const gpu::GpuBlendRegion& r, const glm::vec3& p) {
    if (!insideBox(r, p)) return false;
    if (r.cellDims == 0u) return true;
    gpu::BlendRegionCellWalk w = cellWalkAt(r, p);
    glm::vec3 eps = 1e-5f * w.size;
    for (int i = 0; i < 8; ++i) {
        glm::vec3 q = w.origin + glm::vec3(i & 1 ? eps.x : -eps.x, i & 2 ? eps.y : -eps.y, i & 4 ? eps.z : -eps.z);
        glm::ivec3 c = glm::ivec3(glm::floor(q / w.size));
        if (glm::any(glm::lessThan(c, glm::ivec3(0))) || glm::any(glm::greaterThanEqual(c, w.dims))) continue;
        if (gpu::blendRegionCellMask(w.bits, w.dims, c) != 0u) return true;
    }
    return false;
}

// A few hybrid instances of the default scene's objects (Suzanne's grid and the four
// primitives), clustered so that they reach each other, rotated and scaled at random.
Scene randomScene(const Scene& base, std::mt19937& rng) {
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Scene s = base;
    s.instances.clear();
    std::vector<uint32_t> hybrids;
    for (uint32_t o = 0; o < base.objects.size(); ++o)
        if (base.objects[o].type == ObjectType::Hybrid) hybrids.push_back(o);
    uint32_t n = 2 + uint32_t(u(rng) * 3.0f); // 2..4
    for (uint32_t i = 0; i < n; ++i) {
        Instance in;
        in.objectIndex = hybrids[size_t(u(rng) * float(hybrids.size())) % hybrids.size()];
        in.position = glm::vec3(u(rng), u(rng), u(rng)) * 0.9f - 0.45f;
        in.rotationDeg = glm::vec3(u(rng), u(rng), u(rng)) * 360.0f;
        in.scale = 0.5f + u(rng);
        s.instances.push_back(in);
    }
    s.blend.op = u(rng) < 0.5f ? BlendOperator::Quadratic : BlendOperator::Lse;
    s.blend.radius = 0.03f + 0.27f * u(rng);
    return s;
}

} // namespace

TEST_CASE("blend regions hold every point near the blended surface where the blend differs from the union",
          "[regions]") {
    const Scene base = loadTestScene("scenes/default.json");
    const SdfSceneData fields = buildSdfSceneData(base, {true, false}, defaultSdfCacheDir());
    const BlendRegionFinder finder(fields.objects, fields.gridValues);
    const GeometryBuffers geometry = buildGeometryBuffers(base.meshes);
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const int kScenes = 1000, kSamples = 1000;
    size_t moved = 0, outside = 0, listMismatch = 0, cellListMismatch = 0, quadraticMoved = 0, lseMoved = 0;
    size_t cellContributors = 0, regionContributors = 0; // evaluated per sample: cell lists against region lists
    size_t outsideShrunk = 0; // against regions shrunk by 20 %: shows the check can fail
    std::set<uint32_t> depthsSeen;
    for (int sc = 0; sc < kScenes; ++sc) {
        Scene s = randomScene(base, rng);
        FrameDesc desc;
        desc.width = desc.height = 8;
        desc.pipeline = PipelineKind::HybridA;
        desc.regionDepth = 2 + uint32_t(sc % 4); // every depth the automatic choice can make
        FrameData frame = prepareFrame(s, geometry, desc, nullptr, &finder);
        REQUIRE(frame.regionStats.depthMax <= desc.regionDepth);
        depthsSeen.insert(frame.regionStats.depthMax);
        const float band = frame.constants.compositionLower;
        CpuTraceScene trace = CpuTraceScene::fromBuffers(geometry, frame.entries, frame.entryBvh, frame.regions, frame.regionCells);
        CpuSdfData sdf{fields.gridValues, fields.objects, frame.proximity, frame.entryBounds};
        CpuTraceScene::Bind bindTrace(trace);
        CpuSdfData::Bind bindSdf(sdf);
        for (uint32_t e = 0; e < frame.entries.size(); ++e) {
            if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            gpu::ContributorList list = gpu::gatherContributors(e);
            const gpu::GpuBox box = frame.entryBounds[e];
            for (int k = 0; k < kSamples; ++k) {
                glm::vec3 p = box.lo + (box.hi - box.lo) * glm::vec3(u(rng), u(rng), u(rng));
                float b = gpu::evalBlendedDistance(p, list, frame.constants.blendOperator, frame.constants.blendRadius, false);
                gpu::FieldSample f = gpu::evalBlendedField(p, list, frame.constants.blendOperator, frame.constants.blendRadius, false);
                if (!(std::abs(b - f.nearest) > 1e-6f) || !(std::abs(b) <= band)) continue;
                ++moved;
                (s.blend.op == BlendOperator::Lse ? lseMoved : quadraticMoved) += 1;
                const gpu::GpuBlendRegion* in = nullptr;
                for (const gpu::GpuBlendRegion& r : frame.regions)
                    if (r.entry == e && inside(r, p)) in = &r;
                bool inShrunk = false;
                for (const gpu::GpuBlendRegion& r : frame.regions) {
                    gpu::GpuBlendRegion shrunk = r;
                    glm::vec3 c = 0.5f * (r.lo + r.hi), h = 0.4f * (r.hi - r.lo);
                    shrunk.lo = c - h;
                    shrunk.hi = c + h;
                    inShrunk = inShrunk || (r.entry == e && insideBox(shrunk, p));
                }
                outsideShrunk += inShrunk ? 0 : 1;
                if (!in) {
                    ++outside;
                    continue;
                }
                // The region's pruned list gives the same blend there, and so does the part of it
                // that the trace evaluates in p's cell.
                gpu::ContributorList regionList = gpu::blendRegionContributors(*in);
                float br = gpu::evalBlendedDistance(p, regionList, frame.constants.blendOperator,
                                                    frame.constants.blendRadius, false);
                gpu::ContributorList cellList = gpu::blendRegionCellList(cellWalkAt(*in, p), regionList, 0.0f);
                float bc = gpu::evalBlendedDistance(p, cellList, frame.constants.blendOperator,
                                                    frame.constants.blendRadius, false);
                if (!(std::abs(br - b) <= 1e-6f * std::max(1.0f, std::abs(b)))) ++listMismatch;
                if (!(std::abs(bc - b) <= 1e-6f * std::max(1.0f, std::abs(b)))) ++cellListMismatch;
                cellContributors += cellList.count;
                regionContributors += regionList.count;
            }
        }
    }
    INFO("points where the blend moved the field near its surface: " << moved << " (quadratic " << quadraticMoved
                                                                       << ", LSE " << lseMoved << ")");
    CHECK(quadraticMoved > 5000); // the test exercises both operators, often
    CHECK(lseMoved > 5000);
    CHECK(outsideShrunk > 100);
    INFO("contributors evaluated at those points: " << cellContributors << " with cell lists, " << regionContributors
                                                    << " with region lists");
    CHECK(outside == 0);
    CHECK(listMismatch == 0);
    CHECK(cellListMismatch == 0);
    CHECK(cellContributors < regionContributors); // the cell lists do prune
    depthsSeen.erase(0u); // scenes where nothing blends
    CHECK(depthsSeen == std::set<uint32_t>{2u, 3u, 4u, 5u});
}

TEST_CASE("the automatic region depth follows the instance's size in the image", "[regions]") {
    Scene s = loadTestScene("scenes/default.json");
    const GeometryBuffers geometry = buildGeometryBuffers(s.meshes);
    FrameDesc desc;
    desc.pipeline = PipelineKind::HybridA;
    desc.scheme = HybridScheme::Thesis; // padded boxes only, no search
    auto depths = [&](uint32_t w, uint32_t h) {
        desc.width = w;
        desc.height = h;
        FrameData frame = prepareFrame(s, geometry, desc);
        std::vector<uint32_t> out;
        for (uint32_t e = 0; e < frame.entries.size(); ++e)
            if (frame.entries[e].mask == gpu::MASK_HYBRID_PROCEDURAL)
                out.push_back(BlendRegionFinder::autoDepth(frame.constants, frame.entryBounds[e]));
        return out;
    };
    std::vector<uint32_t> tiny = depths(8, 8), small = depths(96, 54), large = depths(960, 540), huge = depths(7680, 4320);
    REQUIRE(!tiny.empty());
    for (size_t e = 0; e < tiny.size(); ++e) {
        CHECK(tiny[e] == BlendRegionFinder::kMinAutoDepth);
        CHECK(tiny[e] <= small[e]);
        CHECK(small[e] <= large[e]);
        CHECK(large[e] <= huge[e]);
        CHECK(huge[e] == BlendRegionFinder::kMaxAutoDepth);
    }
    CHECK(small != large); // the default scene's instances change depth between these sizes

    desc.width = 960;
    desc.height = 540;
    FrameData frame = prepareFrame(s, geometry, desc);
    gpu::FrameConstants fc = frame.constants;
    gpu::GpuBox around{fc.cameraPosition - 0.5f, 0.0f, fc.cameraPosition + 0.5f, 0.0f}; // holds the camera
    CHECK(BlendRegionFinder::autoDepth(fc, around) == BlendRegionFinder::kMaxAutoDepth);
    glm::vec3 behind = fc.cameraPosition - 10.0f * fc.cameraForward;
    gpu::GpuBox back{behind - 0.5f, 0.0f, behind + 0.5f, 0.0f}; // wholly behind: reaches behind the camera too
    CHECK(BlendRegionFinder::autoDepth(fc, back) == BlendRegionFinder::kMaxAutoDepth);
    glm::vec3 aside = fc.cameraPosition + 10.0f * fc.cameraForward + 100.0f * fc.cameraRight;
    gpu::GpuBox off{aside - 0.5f, 0.0f, aside + 0.5f, 0.0f}; // in front, far outside the image
    CHECK(BlendRegionFinder::autoDepth(fc, off) == BlendRegionFinder::kMinAutoDepth);
}

TEST_CASE("Hybrid-B keeps every brick that holds a point of the blended surface where the blend differs from the union",
          "[regions][bricks]") {
    const Scene base = loadTestScene("scenes/default.json");
    const SdfSceneData fields = buildSdfSceneData(base, {true, false}, defaultSdfCacheDir());
    const BlendRegionFinder finder(fields.objects, fields.gridValues);
    const GeometryBuffers geometry = buildGeometryBuffers(base.meshes);
    std::mt19937 rng(23);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    const int kScenes = 150, kSamples = 400;
    size_t moved = 0, outside = 0, movedCentreRule = 0, outsideCentreRule = 0;
    uint64_t bricks = 0, kept = 0, keptWideBand = 0, maskMismatch = 0, prunedContributors = 0, fullContributors = 0;
    for (int sc = 0; sc < kScenes; ++sc) {
        Scene s = randomScene(base, rng);
        FrameDesc desc;
        desc.width = desc.height = 8;
        desc.pipeline = PipelineKind::HybridB;
        BrickSetData set = buildBrickSet(s, fields.objects, fields.gridValues);
        FrameData frame = prepareFrame(s, geometry, desc, &set.objectBounds);
        CpuTraceScene trace = CpuTraceScene::fromBuffers(geometry, frame.entries, frame.entryBvh, frame.regions, frame.regionCells);
        CpuSdfData sdf{fields.gridValues, fields.objects, frame.proximity, frame.entryBounds};
        CpuTraceScene::Bind bindTrace(trace);
        CpuSdfData::Bind bindSdf(sdf);
        const uint32_t op = frame.constants.blendOperator;
        const float radius = frame.constants.blendRadius;
        for (uint32_t e = 0; e < frame.entries.size(); ++e) {
            const gpu::GpuInstance& inst = frame.entries[e];
            if (inst.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            gpu::ContributorList list = gpu::gatherContributors(e);
            const gpu::GpuBrickObject& bo = set.objects[inst.objectIndex];
            const float band = brickRootBand(bo, inst.scale); // what the scheduler passes
            std::vector<Aabb> boxes(bo.brickCount);
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                boxes[b].lo = set.bricks[bo.firstBrick + b].lo;
                boxes[b].hi = set.bricks[bo.firstBrick + b].hi;
            }
            std::vector<uint8_t> keep(bo.brickCount, 1), masks, wide(bo.brickCount, 1), wideMasks;
            BlendRegionStats stats;
            // As the scheduler: the poses and reaches of the entry's contributors.
            frame.contributors[e] = list;
            gpu::GpuBrickPoses poses = entryBrickPoses(frame, e);
            std::vector<uint8_t> reach = entryBrickReaches(set, frame, e);
            finder.findBricks(frame, e, list, poses, band, boxes, reach, BlendRegionFinder::kBrickLevels, stats, keep, masks);
            // The band the scheme used before (the composition's): the surface band keeps fewer.
            finder.findBricks(frame, e, list, poses, frame.constants.compositionLower, boxes, reach,
                              BlendRegionFinder::kBrickLevels, stats, wide, wideMasks);
            bricks += bo.brickCount;
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                kept += keep[b];
                keptWideBand += wide[b];
            }
            // A kept brick's texels and ring see the same blend from its mask's contributors as
            // from all that reach it (those the update blends: a contributor whose padded box
            // misses the brick stays more than the radius away, where it can move the blend only
            // far from 0). The mask names only reaching ones.
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                if (!keep[b]) continue;
                gpu::ContributorList pruned = list, reaching = list;
                pruned.count = reaching.count = 0;
                for (uint32_t k = 0; k < list.count; ++k) {
                    if (masks[b] & (1u << k)) pruned.ids[pruned.count++] = list.ids[k];
                    if (reach[b] & (1u << k)) reaching.ids[reaching.count++] = list.ids[k];
                }
                maskMismatch += (masks[b] & ~reach[b]) != 0 ? 1 : 0;
                prunedContributors += pruned.count;
                fullContributors += reaching.count;
                glm::vec3 ring = (boxes[b].hi - boxes[b].lo) / float(gpu::BRICK_VOXELS);
                for (int k = 0; k < 8; ++k) {
                    glm::vec3 q = boxes[b].lo - ring + (boxes[b].hi - boxes[b].lo + 2.0f * ring) * glm::vec3(u(rng), u(rng), u(rng));
                    glm::vec3 p = glm::vec3(inst.worldFromObject * glm::vec4(q, 1.0f));
                    float full = gpu::evalBlendedDistance(p, reaching, op, radius, false);
                    float part = gpu::evalBlendedDistance(p, pruned, op, radius, false);
                    maskMismatch += std::abs(full - part) <= 1e-6f * std::max(1.0f, std::abs(full)) ? 0 : 1;
                }
            }
            // A control rule that must be caught: keep a brick only where the blend moves the
            // field at its centre.
            std::vector<uint8_t> centreRule(bo.brickCount, 0);
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                glm::vec3 c = glm::vec3(inst.worldFromObject * glm::vec4(0.5f * (boxes[b].lo + boxes[b].hi), 1.0f));
                gpu::FieldSample f = gpu::evalBlendedField(c, list, op, radius, false);
                centreRule[b] = std::abs(f.distance - f.nearest) > 1e-6f ? 1 : 0;
            }
            // Points of the blended surface: random points of a brick moved onto it along the
            // field's gradient (a few Newton steps), kept where they still lie in that brick.
            for (int k = 0; k < kSamples && bo.brickCount > 0; ++k) {
                uint32_t b = std::min(bo.brickCount - 1, uint32_t(u(rng) * float(bo.brickCount)));
                glm::vec3 q = boxes[b].lo + (boxes[b].hi - boxes[b].lo) * glm::vec3(u(rng), u(rng), u(rng));
                glm::vec3 p = glm::vec3(inst.worldFromObject * glm::vec4(q, 1.0f));
                gpu::FieldSample f = gpu::evalBlendedField(p, list, op, radius, false);
                for (int n = 0; n < 4; ++n) {
                    p -= f.distance * f.normal;
                    f = gpu::evalBlendedField(p, list, op, radius, false);
                }
                q = glm::vec3(inst.objectFromWorld * glm::vec4(p, 1.0f));
                if (glm::any(glm::lessThan(q, boxes[b].lo)) || glm::any(glm::greaterThan(q, boxes[b].hi))) continue;
                if (!(std::abs(f.distance - f.nearest) > 1e-6f) || !(std::abs(f.distance) <= 0.5f * band)) continue;
                ++moved;
                outside += keep[b] ? 0 : 1;
                ++movedCentreRule;
                outsideCentreRule += centreRule[b] ? 0 : 1;
            }
        }
    }
    INFO("bricks kept " << kept << " of " << bricks << " (" << keptWideBand << " with the composition band); surface "
                        << "points where the blend moved the field: " << moved << ", in dropped bricks: " << outside
                        << " (centre rule: " << outsideCentreRule << ")");
    CHECK(moved > 2000);
    CHECK(kept < bricks / 2);      // the test drops bricks, so it could miss some
    CHECK(kept < keptWideBand);    // and the surface band drops more than the composition band
    CHECK(outsideCentreRule > 20); // and a too-eager rule is caught
    CHECK(outside == 0);
    INFO("contributors of kept bricks: " << prunedContributors << " after the masks, " << fullContributors << " reaching");
    CHECK(maskMismatch == 0);
    CHECK(prunedContributors < fullContributors);
}

TEST_CASE("instances out of each other's reach have no blend regions; close ones do", "[regions]") {
    Scene s = loadTestScene("tests/image/scenes/bridge_shadow.json");
    const SdfSceneData fields = buildSdfSceneData(s, {true, false}, defaultSdfCacheDir());
    const BlendRegionFinder finder(fields.objects, fields.gridValues);
    const GeometryBuffers geometry = buildGeometryBuffers(s.meshes);
    FrameDesc desc;
    desc.width = desc.height = 8;
    desc.pipeline = PipelineKind::HybridA;
    desc.regionDepth = 4; // cells of 1/16 of the box (at 8x8 pixels the automatic depth is the coarsest)
    FrameData close = prepareFrame(s, geometry, desc, nullptr, &finder);
    CHECK(close.regions.size() >= 2); // each of the two blending instances has one
    CHECK(close.regionStats.entriesBlending == 2);
    for (const gpu::GpuBlendRegion& r : close.regions) CHECK(r.count == 2);
    // Regions are smaller than the padded boxes: the far sides of the ball and the crate are theirs.
    for (const gpu::GpuBlendRegion& r : close.regions) {
        const gpu::GpuBox& b = close.entryBounds[r.entry];
        glm::vec3 re = r.hi - r.lo, be = b.hi - b.lo;
        CHECK(re.x * re.y * re.z < 0.75f * be.x * be.y * be.z);
    }
    s.instances[1].position.x += 3.0f;
    FrameData apart = prepareFrame(s, geometry, desc, nullptr, &finder);
    CHECK(apart.regions.empty());
    CHECK(apart.regionStats.entriesBlending == 0);
    // Traced: only the triangles (and no procedural entry) are in the instance BVH.
    for (uint32_t slot : apart.entryBvh.indices) {
        REQUIRE((slot & gpu::ENTRY_REGION_BIT) == 0);
        CHECK(apart.entries[slot].mask != gpu::MASK_HYBRID_PROCEDURAL);
    }
    // The thesis's scheme traces the padded boxes and has no regions.
    desc.scheme = HybridScheme::Thesis;
    FrameData thesis = prepareFrame(s, geometry, desc, nullptr, &finder);
    CHECK(thesis.regions.empty());
    CHECK((thesis.constants.flags & gpu::FRAME_FLAG_BLEND_REGIONS) == 0);
    CHECK_THROWS(prepareFrame(s, geometry, FrameDesc{8, 8, 0.0f, PipelineKind::HybridA}, nullptr, nullptr));
}

TEST_CASE("grid Lipschitz blocks: a box's bound is the largest of the blocks it touches, whatever its span", "[regions]") {
    // Random values: every block has its own bound. A box's answer (a window read for spans of
    // up to three blocks, a walk past that) must equal the largest single-block answer over the
    // voxels it covers.
    const uint32_t n = 64;
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<float> values(n * n * n);
    for (float& v : values) v = 0.05f * u(rng);
    const GridLipschitzBlocks blocks(values.data(), n);
    auto voxelCentre = [&](uint32_t g) { return (float(g) + 1.0f) / float(n) - 0.5f; };
    auto voxelOf = [&](float c) { return uint32_t(std::clamp(std::floor((c + 0.5f) * float(n) - 0.5f), 0.0f, float(n - 2))); };
    uint32_t mismatches = 0;
    for (int k = 0; k < 300; ++k) {
        glm::vec3 lo(u(rng), u(rng), u(rng)), size(u(rng), u(rng), u(rng));
        lo = lo * 1.2f - 0.6f;
        size *= k % 2 ? 0.02f : 0.3f; // mostly window reads, or mostly walks
        glm::vec3 hi = lo + size;
        float expected = 1.0f;
        for (uint32_t z = voxelOf(lo.z); z <= voxelOf(hi.z); ++z)
            for (uint32_t y = voxelOf(lo.y); y <= voxelOf(hi.y); ++y)
                for (uint32_t x = voxelOf(lo.x); x <= voxelOf(hi.x); ++x) {
                    glm::vec3 c(voxelCentre(x), voxelCentre(y), voxelCentre(z));
                    expected = std::max(expected, blocks.over(c, c));
                }
        mismatches += blocks.over(lo, hi) == expected ? 0 : 1;
    }
    CHECK(mismatches == 0);
    CHECK(blocks.max() > 1.0f);
}

TEST_CASE("grid Lipschitz bounds: 1 for a distance, large for a jump, and they hold on a real grid", "[regions]") {
    const uint32_t n = 16;
    std::vector<float> linear(n * n * n), jump(n * n * n);
    for (uint32_t z = 0; z < n; ++z)
        for (uint32_t y = 0; y < n; ++y)
            for (uint32_t x = 0; x < n; ++x) {
                float px = -0.5f + (float(x) + 0.5f) / float(n);
                linear[(z * n + y) * n + x] = px - 0.1f;
                jump[(z * n + y) * n + x] = x < n / 2 ? -0.2f : 0.2f;
            }
    CHECK(std::abs(gridLipschitz(linear.data(), n) - 1.0f) < 1e-4f);
    CHECK(gridLipschitz(jump.data(), n) > 6.0f); // 0.4 across one voxel of 1/16
    GridLipschitzBlocks blocks(jump.data(), n);
    CHECK(blocks.over(glm::vec3(-0.5f), glm::vec3(-0.3f)) == 1.0f); // away from the jump: flat
    CHECK(blocks.over(glm::vec3(-0.05f), glm::vec3(0.05f)) > 6.0f);

    const Scene base = loadTestScene("scenes/default.json");
    const SdfSceneData fields = buildSdfSceneData(base, {true, false}, defaultSdfCacheDir());
    const BlendRegionFinder finder(fields.objects, fields.gridValues);
    CpuSdfData::Bind bind(finder.fields());
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-0.7f, 0.7f);
    uint32_t grids = 0;
    for (uint32_t o = 0; o < fields.objects.size(); ++o) {
        const gpu::GpuSdfObject obj = finder.fields().objects[o];
        if (obj.kind != gpu::SDF_KIND_GRID) continue;
        ++grids;
        GridLipschitzBlocks b(finder.fields().gridValues.data() + obj.coarseOffset, obj.coarseResolution);
        for (int k = 0; k < 20000; ++k) {
            glm::vec3 p(u(rng), u(rng), u(rng));
            glm::vec3 q = p + 0.05f * glm::vec3(u(rng), u(rng), u(rng));
            float l = b.over(glm::min(p, q), glm::max(p, q));
            float dp = gpu::objectFieldDistance(obj, p, false), dq = gpu::objectFieldDistance(obj, q, false);
            REQUIRE(std::abs(dp - dq) <= l * glm::length(p - q) * 1.0001f + 1e-6f);
        }
    }
    CHECK(grids >= 1);
}

TEST_CASE("the blend equals the union once the others are past the reach gap", "[regions]") {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (uint32_t op : {gpu::BLEND_QUADRATIC, gpu::BLEND_LSE}) {
        for (int k = 0; k < 20000; ++k) {
            uint32_t n = 2 + uint32_t(u(rng) * 7.0f); // 2..8
            float radius = 0.01f + u(rng);
            float nearest = (u(rng) - 0.5f) * 4.0f;
            uint32_t where = uint32_t(u(rng) * float(n)) % n;
            gpu::DistanceBlend acc = gpu::distanceBlendInit();
            for (uint32_t i = 0; i < n; ++i) {
                float d = i == where ? nearest : nearest + gpu::blendReachGap(op, radius, n) * (1.0f + 2.0f * u(rng));
                gpu::distanceBlendAdd(acc, d, op, radius);
            }
            REQUIRE(gpu::distanceBlendFinish(acc, op, radius) == nearest);
        }
        // And it dips below the union by at most blendMaxDip.
        for (int k = 0; k < 20000; ++k) {
            uint32_t n = 2 + uint32_t(u(rng) * 7.0f);
            float radius = 0.01f + u(rng);
            gpu::DistanceBlend acc = gpu::distanceBlendInit();
            float lo = 1e30f;
            for (uint32_t i = 0; i < n; ++i) {
                float d = u(rng) * 2.0f * radius;
                lo = std::min(lo, d);
                gpu::distanceBlendAdd(acc, d, op, radius);
            }
            float b = gpu::distanceBlendFinish(acc, op, radius);
            REQUIRE(b <= lo + 1e-6f);
            REQUIRE(b >= lo - gpu::blendMaxDip(op, radius, n) - 1e-5f);
        }
    }
}
