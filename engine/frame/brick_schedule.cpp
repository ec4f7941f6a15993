#include "frame/brick_schedule.h"

#include "accel/bvh.h"
#include "core/error.h"
#include "core/parallel.h"
#include "frame/blend_regions.h"
#include "frame/resource_budget.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/brick_layout.h"
#include "shared/brick_update.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <thread>
#include <utility>

namespace meldrt {

namespace {

bool boxesOverlap(const Aabb& a, const gpu::GpuBox& b) {
    return a.lo.x <= b.hi.x && b.lo.x <= a.hi.x && a.lo.y <= b.hi.y && b.lo.y <= a.hi.y && a.lo.z <= b.hi.z &&
           b.lo.z <= a.hi.z;
}

// brickVoxelHoldsZero on the corners of voxel (x, y, z) of a slot's quantized texels.
bool voxelHoldsZero(const std::vector<int>& texels, uint32_t x, uint32_t y, uint32_t z) {
    int qmin = texels[gpu::brickTexelIndex(0, x, y, z)], qmax = qmin;
    for (uint32_t k = 1; k < 8; ++k) {
        int q = texels[gpu::brickTexelIndex(0, x + (k & 1u), y + ((k >> 1) & 1u), z + (k >> 2))];
        qmin = std::min(qmin, q);
        qmax = std::max(qmax, q);
    }
    return gpu::brickVoxelHoldsZero(qmin, qmax);
}

bool samePose(const gpu::GpuBrickPose& a, const gpu::GpuBrickPose& b) { return std::memcmp(&a, &b, sizeof(a)) == 0; }

gpu::GpuBrickPose identityPose() {
    gpu::GpuBrickPose pose{};
    pose.c0 = {1.0f, 0.0f, 0.0f};
    pose.c1 = {0.0f, 1.0f, 0.0f};
    pose.c2 = {0.0f, 0.0f, 1.0f};
    pose.c3 = {0.0f, 0.0f, 0.0f};
    pose.distanceScale = 1.0f;
    return pose;
}

} // namespace

gpu::GpuBrickPoses entryBrickPoses(const FrameData& frame, uint32_t e) {
    gpu::GpuBrickPoses out{};
    for (uint32_t k = 0; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) out.ids[k] = 0xFFFFFFFFu;
    if (e >= frame.entries.size()) return out;
    const gpu::ContributorList& list = frame.contributors.at(e);
    if (list.count == 0 || list.count > gpu::MAX_BLEND_CONTRIBUTORS || list.ids[0] != e)
        throw Error("brick poses: a contributor list does not start with its entry");
    for (uint32_t k = 0; k < list.count; ++k) {
        out.ids[k] = list.ids[k];
        out.poses[k] = k == 0 ? identityPose() : brickPose(frame.entries[e], frame.entries.at(list.ids[k]));
    }
    return out;
}

std::vector<uint8_t> entryBrickReaches(const BrickSetData& set, const FrameData& frame, uint32_t e) {
    const gpu::GpuInstance& entry = frame.entries.at(e);
    const gpu::ContributorList& list = frame.contributors.at(e);
    const gpu::GpuBrickObject& bo = set.objects.at(entry.objectIndex);
    std::vector<uint8_t> reach(bo.brickCount, 1);
    for (uint32_t b = 0; b < bo.brickCount; ++b) {
        const gpu::GpuBrick& brick = set.bricks[bo.firstBrick + b];
        Aabb local;
        local.lo = brick.lo;
        local.hi = brick.hi;
        Aabb world = transformAabb(entry.worldFromObject, local);
        for (uint32_t k = 1; k < list.count; ++k)
            if (boxesOverlap(world, frame.entryBounds.at(list.ids[k]))) reach[b] |= uint8_t(1u << k);
    }
    return reach;
}

gpu::GpuBrickPose brickPose(const gpu::GpuInstance& entry, const gpu::GpuInstance& contributor) {
    glm::dmat4 m = glm::dmat4(contributor.objectFromWorld) * glm::dmat4(entry.worldFromObject);
    // + 0.0f: a -0 would differ in its bits from the +0 of the frame before.
    auto snap = [](double v) { return float(std::round(v / kBrickPoseSnap) * kBrickPoseSnap) + 0.0f; };
    auto column = [&](int c) { return glm::vec3(snap(m[c][0]), snap(m[c][1]), snap(m[c][2])); };
    gpu::GpuBrickPose pose{};
    pose.c0 = column(0);
    pose.c1 = column(1);
    pose.c2 = column(2);
    pose.c3 = column(3);
    pose.distanceScale = float(double(contributor.scale) / std::max(double(entry.scale), 1e-12));
    return pose;
}

uint32_t BrickScheduler::allocate() {
    if (!freeSlots_.empty()) {
        uint32_t s = freeSlots_.back();
        freeSlots_.pop_back();
        return s;
    }
    return slotCount_++;
}

void BrickScheduler::release(uint32_t slot) { freeSlots_.push_back(slot); }

void BrickScheduler::reset() {
    instances_.clear();
    baseSlot_.clear();
    freeSlots_.clear();
    slotCount_ = 0;
}

BrickPlan BrickScheduler::plan(const Scene& scene, FrameData& frame, BrickUpdate mode, uint64_t slotLimit,
                               const std::string& limitName, const BlendRegionFinder* regions, bool refreshAll) {
    if (frame.entryInstance.size() != frame.entries.size()) throw Error("BrickScheduler: frame without entry instances");
    uint32_t op = frame.constants.blendOperator;
    float radius = frame.constants.blendRadius;
    // A new mode or scheme starts from scratch; new blend parameters invalidate every value.
    const bool selective = (frame.constants.flags & gpu::FRAME_FLAG_BLEND_BRICKS) != 0;
    if (!haveMode_ || mode != mode_ || selective != selective_) reset();
    // Storage follows the regions down: when at most a quarter of the slots were in use last
    // frame, start over compactly (every slot in use is then refreshed this frame, and the
    // caller may shrink its buffers to plan.slotCount: plan.compacted).
    bool compacted = false;
    if (haveMode_ && slotCount_ >= kCompactMinSlots && (slotCount_ - uint32_t(freeSlots_.size())) * 4 <= slotCount_) {
        reset();
        compacted = true;
    }
    selective_ = selective;
    if (selective && !regions) throw Error("BrickScheduler: the selective scheme needs the blend-region finder");
    bool blendChanged = haveMode_ && (op != blendOp_ || radius != blendRadius_);
    // Base slots hold the one-contributor blend, which depends on the operator and radius too.
    if (blendChanged || refreshAll)
        for (uint32_t& s : baseSlot_)
            if (s != kNoSlot) release(std::exchange(s, kNoSlot));
    haveMode_ = true;
    mode_ = mode;
    blendOp_ = op;
    blendRadius_ = radius;
    instances_.resize(scene.instances.size());
    baseSlot_.resize(set_->bricks.size(), kNoSlot);

    // Contributor lists as the shaders gather them (prepareFrame).
    if (frame.contributors.size() != frame.entries.size()) throw Error("BrickScheduler: the frame has no contributor lists");

    BrickPlan plan;
    plan.compacted = compacted;
    bool stale = false; // some slot in the table keeps its values from an earlier frame
    std::vector<uint8_t> baseRefreshed(set_->bricks.size(), 0); // base slots computed this frame
    // Per entry, its contributors' poses (list order, the entry first), as the update reads them;
    // computed as the entries are reached, so a scene over the slot budget stops as early.
    const gpu::GpuBrickPoses noPoses = entryBrickPoses(frame, UINT32_MAX);
    auto posesUpTo = [&](size_t end) {
        while (plan.poses.size() < end) {
            uint32_t e = uint32_t(plan.poses.size());
            bool field = e < frame.entries.size() && frame.entries[e].mask == gpu::MASK_HYBRID_PROCEDURAL;
            plan.poses.push_back(field ? entryBrickPoses(frame, e) : noPoses);
        }
    };
    // Selective scheme: per entry, the bricks that another contributor's box reaches are the
    // candidates, and the region test (findBricks) keeps those where the blend can move the
    // surface. Entries are tested in batches on all hardware threads; a batch at a time, so a
    // scene over the slot budget stops soon after the first instance past it.
    // Per entry of the batch, per brick, the list entries (frame.contributors) whose padded
    // boxes reach the brick (bit k: list entry k; bit 0, the entry itself, always), computed
    // once and used by the region test and the work lists alike.
    std::vector<std::vector<uint8_t>> reaches;
    std::vector<std::vector<uint8_t>> keeps, masks; // masks: per brick, the list entries that matter
    uint32_t batchBegin = 0, batchEnd = 0;
    auto testBatch = [&](uint32_t begin, uint32_t end) {
        keeps.assign(end - begin, {});
        masks.assign(end - begin, {});
        reaches.assign(end - begin, {});
        std::vector<std::vector<Aabb>> boxes(end - begin);
        for (uint32_t e = begin; e < end; ++e) {
            const gpu::GpuInstance& entry = frame.entries[e];
            if (entry.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
            const gpu::GpuBrickObject& bo = set_->objects[entry.objectIndex];
            std::vector<uint8_t>& reach = reaches[e - begin];
            reach = entryBrickReaches(*set_, frame, e);
            std::vector<uint8_t>& keep = keeps[e - begin];
            std::vector<Aabb>& box = boxes[e - begin];
            box.resize(bo.brickCount);
            keep.assign(bo.brickCount, 0);
            for (uint32_t b = 0; b < bo.brickCount; ++b) {
                box[b].lo = set_->bricks[bo.firstBrick + b].lo;
                box[b].hi = set_->bricks[bo.firstBrick + b].hi;
                keep[b] = reach[b] > 1 ? 1 : 0; // another contributor's box reaches it
            }
        }
        regions->reserve(frame.entries.size()); // no thread resizes the finder's cache
        std::vector<BlendRegionStats> stats(parallelWorkers());
        auto start = std::chrono::steady_clock::now();
        parallelFor(begin, end, [&](unsigned w, uint32_t e) {
            const gpu::GpuInstance& entry = frame.entries[e];
            if (entry.mask != gpu::MASK_HYBRID_PROCEDURAL) return;
            float band = brickRootBand(set_->objects[entry.objectIndex], entry.scale);
            regions->findBricks(frame, e, frame.contributors[e], plan.poses[e], band, boxes[e - begin], reaches[e - begin],
                                BlendRegionFinder::kBrickLevels, stats[w], keeps[e - begin], masks[e - begin]);
        });
        for (const BlendRegionStats& w : stats) {
            plan.regionStats.entriesBlending += w.entriesBlending;
            plan.regionStats.cellsTested += w.cellsTested;
            plan.regionStats.cellsKept += w.cellsKept;
        }
        plan.regionStats.cpuMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    };
    for (uint32_t e = 0; e < frame.entries.size(); ++e) {
        gpu::GpuInstance& entry = frame.entries[e];
        if (entry.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
        uint32_t i = frame.entryInstance[e];
        const gpu::GpuBrickObject& bo = set_->objects[entry.objectIndex];
        InstanceState& st = instances_[i];
        st.bricks.resize(bo.brickCount);
        std::vector<uint32_t> pool; // this frame's st.pool
        entry.brickSlotOffset = uint32_t(plan.slotTable.size());
        posesUpTo(size_t(e) + 1);
        // List positions (bit k) whose contributor moved relative to the instance since the last
        // frame: a new pair, or new bits (the entry's own pose is the identity).
        const gpu::ContributorList& list = frame.contributors[e];
        uint32_t movedPoses = 0;
        for (uint32_t k = 1; k < list.count; ++k) {
            uint32_t ki = frame.entryInstance[list.ids[k]];
            bool same = false;
            if (st.seen)
                for (const auto& [instance, pose] : st.poses)
                    if (instance == ki) same = samePose(pose, plan.poses[e].poses[k]);
            if (!same) movedPoses |= 1u << k;
        }
        plan.bricksTotal += bo.brickCount;
        if (selective && e >= batchEnd) {
            batchBegin = e;
            batchEnd = uint32_t(std::min<size_t>(frame.entries.size(), size_t(e) + kRegionBatch));
            posesUpTo(batchEnd);
            testBatch(batchBegin, batchEnd);
        }
        // The thesis's schemes have no batch: their reaches are computed here.
        std::vector<uint8_t> ownReach;
        if (!selective) ownReach = entryBrickReaches(*set_, frame, e);
        const std::vector<uint8_t>& reach = selective ? reaches[e - batchBegin] : ownReach;
        for (uint32_t b = 0; b < bo.brickCount; ++b) {
            gpu::GpuBrickWork w{};
            w.entry = e;
            w.brick = bo.firstBrick + b;
            w.ids[0] = e;
            w.count = 1;
            // Selective: of the contributors whose boxes reach the brick, only those the region
            // test found can change the blend on its texels; the others are exact no-ops there.
            uint32_t matter = reach[b] & (selective ? masks[e - batchBegin][b] : 0xFFu) & ((1u << list.count) - 1u);
            for (uint32_t k = 1; k < list.count; ++k)
                if (matter & (1u << k)) w.ids[w.count++] = list.ids[k];
            for (uint32_t k = w.count; k < gpu::BRICK_MAX_CONTRIBUTORS; ++k) w.ids[k] = e;
            BrickState& bs = st.bricks[b];
            bool reached = w.count > 1;
            // Selective scheme: only bricks where the blend can move the surface exist; the
            // others are the instance's triangles, with no slot at all.
            if (selective && !(reached && keeps[e - batchBegin][b])) {
                if (bs.slot != kNoSlot) release(bs.slot);
                bs.slot = kNoSlot;
                plan.slotTable.push_back(gpu::NO_BLEND_REGION);
                continue;
            }
            if (mode == BrickUpdate::Incremental && !reached) {
                if (bs.slot != kNoSlot) release(bs.slot);
                bs.slot = kNoSlot;
                uint32_t& base = baseSlot_[bo.firstBrick + b];
                if (base == kNoSlot) { // the object's unblended field in this brick, computed once
                    base = allocate();
                    ++plan.newSlots;
                    w.slot = base;
                    plan.work.push_back(w);
                    baseRefreshed[bo.firstBrick + b] = 1;
                } else if (!baseRefreshed[bo.firstBrick + b]) {
                    stale = true;
                }
                plan.slotTable.push_back(base);
                continue;
            }
            // The scene instances the slot was last computed from against this frame's (w.ids are
            // entries; ids[0] is i). An offset past the pool (a frame that threw) reads as changed.
            bool sameContributors = bs.slot != kNoSlot && size_t(bs.contributors) + w.count < st.pool.size() &&
                                    st.pool[bs.contributors] == w.count;
            for (uint32_t k = 0; sameContributors && k < w.count; ++k)
                sameContributors = st.pool[bs.contributors + 1 + k] == frame.entryInstance[w.ids[k]];
            bool refresh = mode == BrickUpdate::Full || blendChanged || refreshAll || !sameContributors ||
                           (matter & movedPoses) != 0;
            if (bs.slot == kNoSlot) {
                bs.slot = allocate();
                ++plan.newSlots;
            }
            bs.contributors = uint32_t(pool.size());
            pool.push_back(w.count);
            for (uint32_t k = 0; k < w.count; ++k) pool.push_back(frame.entryInstance[w.ids[k]]);
            w.slot = bs.slot;
            if (refresh) plan.work.push_back(w);
            else stale = true;
            plan.slotTable.push_back(bs.slot);
            ++plan.ownSlots;
        }
        st.pool = std::move(pool);
        if (slotCount_ > slotLimit)
            throw ResourceError("", "instances",
                                "Hybrid-B needs more than " + std::to_string(slotLimit) + " brick slots (up to " +
                                    formatBytes(uint64_t(slotLimit) * (gpu::BRICK_SLOT_WORDS + gpu::BRICK_MAX_POOL_WORDS) * sizeof(uint32_t)) + " of slot storage) by instance " +
                                    std::to_string(i) + " of " + std::to_string(scene.instances.size()) +
                                    ", more than " + limitName + " holds");
    }
    posesUpTo(std::max<size_t>(1, frame.entries.size()));
    for (uint32_t e = 0; e < frame.entries.size(); ++e)
        if (frame.entries[e].mask == gpu::MASK_HYBRID_PROCEDURAL) {
            InstanceState& st = instances_[frame.entryInstance[e]];
            st.seen = true;
            st.poses.clear();
            const gpu::ContributorList& list = frame.contributors[e];
            for (uint32_t k = 1; k < list.count; ++k)
                st.poses.emplace_back(frame.entryInstance[list.ids[k]], plan.poses[e].poses[k]);
        }
    if (plan.slotTable.empty()) plan.slotTable.push_back(0);
    plan.slotCount = std::max(1u, slotCount_);
    plan.allRefreshed = !stale;
    return plan;
}

float brickRootBand(const gpu::GpuBrickObject& object, float scale) {
    return (gpu::BRICK_DISTANCE_RANGE / float(gpu::BRICK_DISTANCE_STEPS)) * object.voxelSize * scale;
}

uint32_t brickSurfaceBox(const std::vector<int>& texels) {
    glm::uvec3 lo(gpu::BRICK_VOXELS), hi(0u);
    for (uint32_t z = 0; z < gpu::BRICK_VOXELS; ++z)
        for (uint32_t y = 0; y < gpu::BRICK_VOXELS; ++y)
            for (uint32_t x = 0; x < gpu::BRICK_VOXELS; ++x) {
                if (!voxelHoldsZero(texels, x, y, z)) continue;
                lo = glm::min(lo, glm::uvec3(x, y, z));
                hi = glm::max(hi, glm::uvec3(x, y, z));
            }
    return lo.x > hi.x ? gpu::BRICK_BOX_EMPTY : gpu::brickPackBox(lo, hi);
}

void encodeBrickSlot(const std::vector<int>& texels, uint32_t* header, std::vector<uint32_t>& pool) {
    glm::uvec4 mask(0u);
    for (uint32_t z = 0; z < gpu::BRICK_VOXELS; ++z)
        for (uint32_t y = 0; y < gpu::BRICK_VOXELS; ++y)
            for (uint32_t x = 0; x < gpu::BRICK_VOXELS; ++x) {
                if (!voxelHoldsZero(texels, x, y, z)) continue;
                for (uint32_t k = 0; k < 8; ++k) {
                    uint32_t b = gpu::brickBlockOf(glm::uvec3(x + (k & 1u), y + ((k >> 1) & 1u), z + (k >> 2)));
                    mask[b >> 5] |= 1u << (b & 31u);
                }
            }
    if (pool.size() < gpu::BRICK_POOL_FIRST_WORD) pool.assign(gpu::BRICK_POOL_FIRST_WORD, 0u);
    uint32_t blocks = 0;
    for (uint32_t w = 0; w < 4; ++w) blocks += uint32_t(__builtin_popcount(mask[w]));
    // As the update pass: in place when the slot owns enough blocks from an earlier frame,
    // else appended after the words in use.
    uint32_t capacity = header[gpu::BRICK_BLOCK_CAPACITY_WORD];
    bool reuse = capacity > 0 && blocks <= capacity;
    uint32_t offset = gpu::BRICK_POOL_FIRST_WORD;
    if (reuse) {
        offset = header[gpu::BRICK_POOL_OFFSET_WORD];
        if (offset < gpu::BRICK_POOL_FIRST_WORD || size_t(offset) + size_t(capacity) * gpu::BRICK_BLOCK_WORDS > pool.size())
            throw Error("encodeBrickSlot: the slot's blocks lie past the end of the brick pool");
    } else if (blocks > 0) {
        capacity = gpu::brickBlockCapacity(blocks);
        offset = std::max<uint32_t>(pool[0], gpu::BRICK_POOL_FIRST_WORD);
        pool.resize(size_t(offset) + size_t(capacity) * gpu::BRICK_BLOCK_WORDS, 0u);
        pool[0] = uint32_t(pool.size());
        pool[1] = uint32_t(pool.size());
    } else {
        capacity = 0;
    }
    uint32_t at = offset;
    for (uint32_t b = 0; b < gpu::BRICK_BLOCKS; ++b) {
        if (!((mask[b >> 5] >> (b & 31u)) & 1u)) continue;
        glm::uvec3 lo(b % gpu::BRICK_BLOCKS_PER_AXIS, (b / gpu::BRICK_BLOCKS_PER_AXIS) % gpu::BRICK_BLOCKS_PER_AXIS,
                      b / (gpu::BRICK_BLOCKS_PER_AXIS * gpu::BRICK_BLOCKS_PER_AXIS));
        int t[8];
        for (uint32_t k = 0; k < 8; ++k) {
            glm::uvec3 c = 2u * lo + glm::uvec3(k & 1u, (k >> 1) & 1u, k >> 2);
            t[k] = texels[gpu::brickTexelIndex(0, c.x, c.y, c.z)];
        }
        pool[at++] = gpu::brickPackTexels(t[0], t[1], t[2], t[3]);
        pool[at++] = gpu::brickPackTexels(t[4], t[5], t[6], t[7]);
    }
    for (uint32_t k = 0; k < 4; ++k) header[k] = mask[k];
    header[gpu::BRICK_PREFIX_WORD] = gpu::brickPackPrefix(mask);
    header[gpu::BRICK_POOL_OFFSET_WORD] = offset;
    header[gpu::BRICK_BOX_WORD] = brickSurfaceBox(texels);
    header[gpu::BRICK_BLOCK_CAPACITY_WORD] = capacity;
}

std::vector<int> decodeBrickSlot(const uint32_t* header, const std::vector<uint32_t>& pool) {
    gpu::BrickSlotView v;
    v.mask = glm::uvec4(header[0], header[1], header[2], header[3]);
    v.prefix = header[gpu::BRICK_PREFIX_WORD];
    v.offset = header[gpu::BRICK_POOL_OFFSET_WORD];
    std::vector<int> texels(gpu::BRICK_TEXELS, kBrickTexelNotStored);
    for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) {
        glm::uvec3 t = gpu::brickTexelLocal(i);
        uint32_t b = gpu::brickBlockOf(t);
        if (!((v.mask[b >> 5] >> (b & 31u)) & 1u)) continue;
        uint32_t k = gpu::brickBlockByte(t);
        size_t at = size_t(gpu::brickBlockWord(v, b)) + (k >> 2);
        if (at >= pool.size()) throw Error("decodeBrickSlot: block past the end of the brick pool");
        texels[i] = gpu::brickWordTexel(pool[at], k & 3u);
    }
    return texels;
}

void runBrickWorkCpu(const gpu::FrameConstants& fc, const BrickPlan& plan, CpuBrickData& data) {
    data.slots = plan.slotTable;
    data.poses = plan.poses;
    // Every contributor of a work item has its pose in the entry's list (brickContributorDistance
    // finds it there).
    for (const gpu::GpuBrickWork& w : plan.work)
        for (uint32_t k = 1, j = 1; k < w.count; ++k) {
            while (j + 1 < gpu::MAX_BLEND_CONTRIBUTORS && plan.poses.at(w.entry).ids[j] != w.ids[k]) ++j;
            if (plan.poses.at(w.entry).ids[j] != w.ids[k]) throw Error("runBrickWorkCpu: a work item's contributor has no pose");
        }
    data.words.resize(size_t(plan.slotCount) * gpu::BRICK_SLOT_WORDS, 0u);
    data.active.resize(plan.slotCount, 0u);
    // As the renderer does: a frame that rewrites every slot in use starts the pool afresh, with
    // every header cleared (no slot owns blocks of the old pool).
    if (plan.allRefreshed || data.pool.size() < gpu::BRICK_POOL_FIRST_WORD) {
        data.pool.assign(gpu::BRICK_POOL_FIRST_WORD, 0u);
        std::fill(data.words.begin(), data.words.end(), 0u);
    }
    std::vector<int> texels(gpu::BRICK_TEXELS);
    for (const gpu::GpuBrickWork& w : plan.work) {
        float invVoxel = 1.0f / gpu::fetchBrickObject(gpu::fetchInstance(w.entry).objectIndex).voxelSize;
        bool anyNegative = false, anyNonNegative = false;
        for (uint32_t i = 0; i < gpu::BRICK_TEXELS; ++i) {
            texels[i] = gpu::brickQuantize(gpu::brickUpdateDistance(fc, w, gpu::brickTexelLocal(i)) * invVoxel);
            (texels[i] < 0 ? anyNegative : anyNonNegative) = true;
        }
        encodeBrickSlot(texels, &data.words[size_t(w.slot) * gpu::BRICK_SLOT_WORDS], data.pool);
        data.active[w.slot] = ((anyNegative && anyNonNegative) ? gpu::BRICK_ACTIVE_BIT : 0u) |
                              (w.count << gpu::BRICK_CONTRIBUTOR_SHIFT);
    }
}

std::vector<std::vector<uint32_t>> entrySlottedBricks(const BrickSetData& set, const std::vector<gpu::GpuInstance>& entries,
                                                      const std::vector<uint32_t>& slotTable) {
    std::vector<std::vector<uint32_t>> out(entries.size());
    for (size_t e = 0; e < entries.size(); ++e) {
        const gpu::GpuInstance& entry = entries[e];
        if (entry.mask != gpu::MASK_HYBRID_PROCEDURAL) continue;
        const gpu::GpuBrickObject& bo = set.objects.at(entry.objectIndex);
        for (uint32_t b = 0; b < bo.brickCount; ++b)
            if (slotTable.at(size_t(entry.brickSlotOffset) + b) != gpu::NO_BLEND_REGION) out[e].push_back(b);
    }
    return out;
}

EntryBrickTrees buildEntryBrickTrees(const BrickSetData& set, const std::vector<gpu::GpuInstance>& entries,
                                     const std::vector<std::vector<uint32_t>>& slotted) {
    EntryBrickTrees out;
    out.nodes = set.nodes;
    out.indices = set.indices;
    out.entryNode.assign(entries.size(), gpu::NO_BLEND_REGION);
    out.entryIndex.assign(entries.size(), 0u);
    std::vector<Aabb> boxes;
    for (size_t e = 0; e < entries.size() && e < slotted.size(); ++e) {
        if (slotted[e].empty()) continue;
        const gpu::GpuBrickObject& bo = set.objects.at(entries[e].objectIndex);
        boxes.clear();
        for (uint32_t b : slotted[e]) {
            const gpu::GpuBrick& brick = set.bricks.at(size_t(bo.firstBrick) + b);
            boxes.push_back(Aabb{brick.lo, brick.hi});
        }
        InstanceBvh bvh = buildInstanceBvh(boxes);
        // Slotted bricks are bounded by the slot limit, far below 2^32 nodes.
        out.entryNode[e] = uint32_t(out.nodes.size());
        out.entryIndex[e] = uint32_t(out.indices.size());
        out.nodes.insert(out.nodes.end(), bvh.nodes.begin(), bvh.nodes.end());
        for (uint32_t k : bvh.indices) out.indices.push_back(slotted[e][k]);
    }
    return out;
}

} // namespace meldrt
