#include "frame/blend_regions.h"

#include "accel/cpu_scene_bvh.h"

#include "core/error.h"
#include "core/parallel.h"
#include "shared/blend_regions.h"
#include "shared/sdf_field.h"
#include "shared/shading.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <numeric>
#include <thread>
#include <unordered_map>

namespace meldrt {

// Cell masks are bytes (GpuBlendRegion): one bit per contributor.
static_assert(gpu::MAX_BLEND_CONTRIBUTORS <= 8u);

namespace {

// Per voxel (the cell between 8 centres): the norm of the three partial-derivative bounds.
template <class F> void forEachVoxelBound(const float* v, uint32_t n, F&& f) {
    auto at = [&](uint32_t x, uint32_t y, uint32_t z) { return v[(size_t(z) * n + y) * n + x]; };
    for (uint32_t z = 0; z + 1 < n; ++z)
        for (uint32_t y = 0; y + 1 < n; ++y)
            for (uint32_t x = 0; x + 1 < n; ++x) {
                float gx = 0.0f, gy = 0.0f, gz = 0.0f;
                for (uint32_t a = 0; a < 2; ++a)
                    for (uint32_t b = 0; b < 2; ++b) {
                        gx = std::max(gx, std::abs(at(x + 1, y + a, z + b) - at(x, y + a, z + b)));
                        gy = std::max(gy, std::abs(at(x + a, y + 1, z + b) - at(x + a, y, z + b)));
                        gz = std::max(gz, std::abs(at(x + a, y + b, z + 1) - at(x + a, y + b, z)));
                    }
                float l = std::sqrt(gx * gx + gy * gy + gz * gz) * float(n); // per object unit
                if (!std::isfinite(l)) throw Error("blend regions: a grid holds non-finite values");
                f(x, y, z, l);
            }
}

} // namespace

float gridLipschitz(const float* v, uint32_t n) {
    float best = 1.0f;
    forEachVoxelBound(v, n, [&](uint32_t, uint32_t, uint32_t, float l) { best = std::max(best, l); });
    return best;
}

GridLipschitzBlocks::GridLipschitzBlocks(const float* v, uint32_t n) : n_(n) {
    blocks_ = n < 2 ? 1 : (n - 2) / kBlockVoxels + 1; // voxels 0 .. n - 2 per axis
    values_.assign(size_t(blocks_) * blocks_ * blocks_, 1.0f);
    if (n < 2) return;
    forEachVoxelBound(v, n, [&](uint32_t x, uint32_t y, uint32_t z, float l) {
        float& b = values_[(size_t(z / kBlockVoxels) * blocks_ + y / kBlockVoxels) * blocks_ + x / kBlockVoxels];
        b = std::max(b, l);
    });
    // Separable: maxima along x, then of those along y, then along z.
    const size_t count = size_t(blocks_) * blocks_ * blocks_;
    auto at = [&](uint32_t x, uint32_t y, uint32_t z) { return (size_t(z) * blocks_ + y) * blocks_ + x; };
    auto slide = [&](const float* in, float* out, uint32_t span, uint32_t axis) {
        for (uint32_t z = 0; z < blocks_; ++z)
            for (uint32_t y = 0; y < blocks_; ++y)
                for (uint32_t x = 0; x < blocks_; ++x) {
                    glm::uvec3 p(x, y, z);
                    float m = in[at(x, y, z)];
                    for (uint32_t k = 1; k < span && p[axis] + k < blocks_; ++k) {
                        glm::uvec3 q = p;
                        q[axis] += k;
                        m = std::max(m, in[at(q.x, q.y, q.z)]);
                    }
                    out[at(x, y, z)] = m;
                }
    };
    std::vector<float> alongX(kWindow * count), alongXY(kWindow * kWindow * count);
    for (uint32_t sx = 0; sx < kWindow; ++sx) slide(values_.data(), &alongX[sx * count], sx + 1, 0);
    for (uint32_t sy = 0; sy < kWindow; ++sy)
        for (uint32_t sx = 0; sx < kWindow; ++sx)
            slide(&alongX[sx * count], &alongXY[(sy * kWindow + sx) * count], sy + 1, 1);
    windows_.resize(kWindow * kWindow * kWindow * count);
    for (uint32_t sz = 0; sz < kWindow; ++sz)
        for (uint32_t sxy = 0; sxy < kWindow * kWindow; ++sxy)
            slide(&alongXY[sxy * count], &windows_[(sz * kWindow * kWindow + sxy) * count], sz + 1, 2);
}

float GridLipschitzBlocks::over(const glm::vec3& lo, const glm::vec3& hi) const {
    if (n_ < 2) return 1.0f;
    // Voxel g spans centres g .. g + 1, i.e. object coordinates -0.5 + (g + 0.5) / n onwards.
    // floor, clamped to 0 .. n - 2: truncation equals the floor on the positive side, which is
    // all the clamp leaves (floor is a library call on baseline x86-64, and this runs per cell
    // and contributor). NaN goes to 0.
    auto voxel = [&](float c) {
        float g = (c + 0.5f) * float(n_) - 0.5f;
        return g >= float(n_ - 2) ? n_ - 2 : g > 0.0f ? uint32_t(g) : 0u;
    };
    glm::uvec3 a(voxel(lo.x), voxel(lo.y), voxel(lo.z)), b(voxel(hi.x), voxel(hi.y), voxel(hi.z));
    a /= kBlockVoxels;
    b /= kBlockVoxels;
    glm::uvec3 span = b - a; // blocks - 1 per axis
    if (span.x < kWindow && span.y < kWindow && span.z < kWindow) {
        size_t count = size_t(blocks_) * blocks_ * blocks_;
        size_t table = (size_t(span.z) * kWindow + span.y) * kWindow + span.x;
        return windows_[table * count + (size_t(a.z) * blocks_ + a.y) * blocks_ + a.x];
    }
    float best = 1.0f;
    for (uint32_t z = a.z; z <= b.z; ++z)
        for (uint32_t y = a.y; y <= b.y; ++y)
            for (uint32_t x = a.x; x <= b.x; ++x) best = std::max(best, values_[(size_t(z) * blocks_ + y) * blocks_ + x]);
    return best;
}

BlendRegionFinder::BlendRegionFinder(const std::vector<gpu::GpuSdfObject>& objects,
                                     const std::vector<float>& gridValues) {
    data_.objects = objects;
    lipschitz_.assign(objects.size(), 1.0f);
    blocks_.resize(objects.size());
    for (size_t o = 0; o < objects.size(); ++o) {
        gpu::GpuSdfObject& obj = data_.objects[o];
        obj.fineOffset = 0;
        obj.fineResolution = 0;
        if (obj.kind != gpu::SDF_KIND_GRID) continue;
        uint64_t n = obj.coarseResolution;
        uint64_t count = n * n * n;
        if (n == 0 || uint64_t(obj.coarseOffset) + count > gridValues.size())
            throw Error("blend regions: object " + std::to_string(o) + " has no coarse grid in the SDF data");
        uint32_t offset = uint32_t(data_.gridValues.size());
        data_.gridValues.insert(data_.gridValues.end(), gridValues.begin() + obj.coarseOffset,
                                gridValues.begin() + obj.coarseOffset + count);
        obj.coarseOffset = offset;
        blocks_[o] = GridLipschitzBlocks(data_.gridValues.data() + offset, uint32_t(n));
        lipschitz_[o] = blocks_[o].max();
    }
}

namespace {

struct Contributor {
    gpu::GpuInstance instance;
    gpu::GpuSdfObject object;
    const GridLipschitzBlocks* blocks; // grids; primitives (exact distances) have none: 1
};

std::vector<Contributor> contributorsOf(const FrameData& frame, const gpu::ContributorList& list, const CpuSdfData& data,
                                        const std::vector<GridLipschitzBlocks>& blocks) {
    std::vector<Contributor> contributors;
    for (uint32_t k = 0; k < list.count; ++k) {
        const gpu::GpuInstance& inst = frame.entries[list.ids[k]];
        if (inst.objectIndex >= data.objects.size()) throw Error("blend regions: entry without a scene object");
        const gpu::GpuSdfObject& obj = data.objects[inst.objectIndex];
        contributors.push_back({inst, obj, obj.kind == gpu::SDF_KIND_GRID ? &blocks[inst.objectIndex] : nullptr});
    }
    return contributors;
}

struct CellKey {
    uint32_t x, y, z;
    uint32_t mask; // contributors that matter in the cell
    bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z && mask == o.mask; }
};

struct CellKeyHash {
    size_t operator()(const CellKey& k) const {
        return (size_t(k.x) * 73856093u) ^ (size_t(k.y) * 19349663u) ^ (size_t(k.z) * 83492791u) ^ (size_t(k.mask) << 40);
    }
};

struct Search {
    const std::vector<Contributor>* contributors;
    uint32_t op;
    float radius;
    float band;
    uint32_t depth;
    glm::vec3 rootLo;
    glm::vec3 leafSize;
    std::vector<CellKey> kept;
    uint64_t tested = 0;
    std::vector<float> lo, hi; // per contributor: bounds of its distance over the cell

    // Whether the cell (centre c, world half-diagonal h) can hold a point where the blend differs
    // from the union and lies within band of 0. Each distance is bounded over the cell by its
    // Lipschitz constant; the blend is then evaluated on those intervals (see blend_regions.h
    // for why each step holds).
    // Returns 0 when it cannot; otherwise the contributors (bit k: list entry k) that can change
    // the blend in the cell. The others are exact no-ops there: a hard fold that keeps the
    // running value returns it bit for bit (smoothMinQuadratic's term is 0, its weights 1 and 0),
    // and an LSE term the reach or more above the minimum weighs exactly 0. The entry (bit 0) is kept.
    // active: the contributors to consider (bit k: list entry k), the mask of an enclosing cell
    // or all of them. The others are exact no-ops over that cell, so over this one too: the
    // blend over the active ones is the blend, and their union the union (a no-op is never the
    // strict minimum). Leaving them out changes no answer and saves their samples.
    [[gnu::flatten]] uint32_t mayBlend(const glm::vec3& c, float h, uint32_t active = ~0u) {
        ++tested;
        if (!(radius > 0.0f)) return 0; // both operators are the hard minimum
        const auto& ks = *contributors;
        lo.resize(ks.size());
        hi.resize(ks.size());
        active |= 1u; // the entry itself
        auto on = [&](size_t j) { return (active >> j) & 1u; };
        float unionLo = 1e30f, unionHi = 1e30f;
        for (size_t j = 0; j < ks.size(); ++j) {
            if (!on(j)) continue;
            const Contributor& k = ks[j];
            glm::vec3 p = gpu::instanceObjectPoint(k.instance, c);
            float d = gpu::contributorDistance(k.instance, k.object, p, false);
            float r = h / k.instance.scale; // the cell's ball in object units
            float l = k.blocks ? k.blocks->over(p - glm::vec3(r), p + glm::vec3(r)) : 1.0f;
            lo[j] = d - l * h;
            hi[j] = d + l * h;
            // The blend is at most each of its inputs, so deep inside the entry's own solid it
            // stays below -band whatever the others are: the cell is dropped without them.
            if (j == 0 && hi[0] < -band) return 0;
            unionLo = std::min(unionLo, lo[j]);
            unionHi = std::min(unionHi, hi[j]);
        }
        // Both operators are non-decreasing in every input (their weights are >= 0), so the
        // blend of the lower bounds bounds the blend from below, that of the upper ones above.
        gpu::DistanceBlend accLoB = gpu::distanceBlendInit(), accHiB = gpu::distanceBlendInit();
        for (size_t j = 0; j < ks.size(); ++j) {
            if (!on(j)) continue;
            gpu::distanceBlendAdd(accLoB, lo[j], op, radius);
            gpu::distanceBlendAdd(accHiB, hi[j], op, radius);
        }
        float blendLo = gpu::distanceBlendFinish(accLoB, op, radius);
        float blendHi = gpu::distanceBlendFinish(accHiB, op, radius);
        if (!(blendLo <= band && blendHi >= -band)) return 0;
        uint32_t mask = 1u;
        if (op == gpu::BLEND_LSE) {
            // Terms the reach or more above the smallest distance weigh exactly 0 (sdf_blend.h).
            uint32_t matter = 0;
            for (size_t j = 0; j < ks.size(); ++j)
                if (on(j) && lo[j] < unionHi + gpu::lseReach(radius)) {
                    ++matter;
                    mask |= 1u << j;
                }
            if (matter < 2) return 0;
        } else {
            // The pairwise fold in list order: a fold is a hard minimum when the running value
            // and the new distance are at least the radius apart over the whole cell.
            float accLo = lo[0], accHi = hi[0];
            uint32_t soft = 0;
            for (size_t j = 1; j < ks.size(); ++j) {
                if (!on(j)) continue; // a no-op fold: the running value stays, bit for bit
                bool keeps = lo[j] - accHi >= radius;         // hard, the running value stays
                bool hard = keeps || accLo - hi[j] >= radius; // or hard, the new distance wins
                if (!keeps) mask |= 1u << j;
                accLo = std::min(accLo, lo[j]) - (hard ? 0.0f : 0.25f * radius); // one fold's dip
                accHi = std::min(accHi, hi[j]);
                soft += hard ? 0 : 1;
            }
            if (soft == 0) return 0; // every fold hard: the blend is the union here
        }
        return mask;
    }

    void visit(uint32_t level, uint32_t x, uint32_t y, uint32_t z, uint32_t active = ~0u) {
        uint32_t span = 1u << (depth - level); // leaves per axis under this cell
        glm::vec3 lo = rootLo + leafSize * glm::vec3(float(x), float(y), float(z));
        glm::vec3 size = leafSize * float(span);
        float h = 0.5f * glm::length(size);
        uint32_t mask = mayBlend(lo + 0.5f * size, h, active);
        if (mask == 0) return;
        if (level == depth) {
            kept.push_back({x, y, z, mask});
            return;
        }
        uint32_t half = span / 2;
        for (uint32_t i = 0; i < 8; ++i)
            visit(level + 1, x + ((i & 1) ? half : 0), y + ((i & 2) ? half : 0), z + ((i & 4) ? half : 0), mask);
    }

    // Whether the object-space box [lo, hi] of an instance (worldFromObject, uniform scale) holds
    // a cell that mayBlend keeps, `levels` octree levels below it. The cell's world ball is the
    // transformed centre with the half-diagonal times the scale (tighter than a world AABB of a
    // rotated box).
    bool boxMayBlend(const glm::mat4& worldFromObject, float scale, const glm::vec3& lo, const glm::vec3& hi,
                     uint32_t levels, uint32_t active = ~0u) {
        glm::vec3 size = hi - lo;
        glm::vec3 c = glm::vec3(worldFromObject * glm::vec4(lo + 0.5f * size, 1.0f));
        uint32_t mask = mayBlend(c, 0.5f * glm::length(size) * scale, active);
        if (mask == 0) return false;
        if (levels == 0) return true;
        glm::vec3 half = 0.5f * size;
        for (uint32_t i = 0; i < 8; ++i) {
            glm::vec3 childLo = lo + half * glm::vec3(float(i & 1), float((i >> 1) & 1), float(i >> 2));
            if (boxMayBlend(worldFromObject, scale, childLo, childLo + half, levels - 1, mask)) return true;
        }
        return false;
    }
};

// Connected groups (26-neighbourhood) of kept cells with the same mask, as boxes of cell
// coordinates; side: cells per axis of the octree's finest level.
std::vector<std::pair<CellKey, CellKey>> groupCells(const std::vector<CellKey>& cells, uint32_t side) {
    // Cell index + 1 by position: a dense grid up to 64^3 cells (the octree's usual depths), a
    // hash map past it.
    const bool dense = side <= 64;
    std::vector<uint32_t> grid;
    std::unordered_map<CellKey, uint32_t, CellKeyHash> index;
    if (dense) {
        grid.assign(size_t(side) * side * side, 0u);
        for (uint32_t i = 0; i < cells.size(); ++i) grid[(size_t(cells[i].z) * side + cells[i].y) * side + cells[i].x] = i + 1;
    } else {
        for (uint32_t i = 0; i < cells.size(); ++i) index.emplace(cells[i], i);
    }
    auto lookup = [&](const CellKey& n) -> uint32_t { // index + 1 of the cell n (same mask), 0 if none
        if (!dense) {
            auto it = index.find(n);
            return it == index.end() ? 0u : it->second + 1;
        }
        if (n.x >= side || n.y >= side || n.z >= side) return 0u; // off the grid (also -1 wrapped)
        uint32_t i = grid[(size_t(n.z) * side + n.y) * side + n.x];
        return i != 0 && cells[i - 1].mask == n.mask ? i : 0u;
    };
    std::vector<uint32_t> parent(cells.size());
    std::iota(parent.begin(), parent.end(), 0u);
    auto find = [&](uint32_t a) {
        while (parent[a] != a) a = parent[a] = parent[parent[a]];
        return a;
    };
    // Each neighbouring pair once: the 13 neighbours before the cell in z, y, x order.
    for (uint32_t i = 0; i < cells.size(); ++i)
        for (int dz = -1; dz <= 0; ++dz)
            for (int dy = -1; dy <= (dz < 0 ? 1 : 0); ++dy)
                for (int dx = -1; dx <= (dz < 0 || dy < 0 ? 1 : -1); ++dx) {
                    CellKey n{uint32_t(int(cells[i].x) + dx), uint32_t(int(cells[i].y) + dy), uint32_t(int(cells[i].z) + dz),
                              cells[i].mask};
                    if (uint32_t j = lookup(n)) {
                        // The lower index becomes the root: each root is its group's first
                        // cell, and chains stay short.
                        uint32_t a = find(i), b = find(j - 1);
                        parent[std::max(a, b)] = std::min(a, b);
                    }
                }
    std::vector<int32_t> boxOf(cells.size(), -1); // per root
    std::vector<std::pair<CellKey, CellKey>> out;
    for (uint32_t i = 0; i < cells.size(); ++i) {
        uint32_t root = find(i);
        if (boxOf[root] < 0) {
            boxOf[root] = int32_t(out.size());
            out.emplace_back(cells[i], cells[i]);
            continue;
        }
        CellKey& lo = out[size_t(boxOf[root])].first;
        CellKey& hi = out[size_t(boxOf[root])].second;
        lo = {std::min(lo.x, cells[i].x), std::min(lo.y, cells[i].y), std::min(lo.z, cells[i].z), lo.mask};
        hi = {std::max(hi.x, cells[i].x), std::max(hi.y, cells[i].y), std::max(hi.z, cells[i].z), hi.mask};
    }
    // The same order as before the dense index (the octree's visit order is deterministic, but
    // the boxes' order names the regions: keep it independent of how they were found).
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
        return std::tie(a.first.z, a.first.y, a.first.x, a.first.mask, a.second.z, a.second.y, a.second.x) <
               std::tie(b.first.z, b.first.y, b.first.x, b.first.mask, b.second.z, b.second.y, b.second.x);
    });
    return out;
}

bool overlaps(const Aabb& a, const Aabb& b) {
    return a.lo.x <= b.hi.x && b.lo.x <= a.hi.x && a.lo.y <= b.hi.y && b.lo.y <= a.hi.y && a.lo.z <= b.hi.z &&
           b.lo.z <= a.hi.z;
}

struct MaskedBox {
    Aabb box;
    uint32_t mask;
    glm::uvec3 cellLo, cellHi; // its finest cells, inclusive
};

// Overlapping boxes of one entry would trace the same space twice: merge them, with the union
// of their contributors (a contributor that leaves the blend unchanged somewhere changes
// nothing there by being evaluated).
void mergeOverlapping(std::vector<MaskedBox>& boxes) {
    bool merged = true;
    while (merged) {
        merged = false;
        for (size_t i = 0; i < boxes.size() && !merged; ++i)
            for (size_t j = i + 1; j < boxes.size(); ++j)
                if (overlaps(boxes[i].box, boxes[j].box)) {
                    boxes[i].box.expand(boxes[j].box);
                    boxes[i].mask |= boxes[j].mask;
                    boxes[i].cellLo = glm::min(boxes[i].cellLo, boxes[j].cellLo);
                    boxes[i].cellHi = glm::max(boxes[i].cellHi, boxes[j].cellHi);
                    boxes.erase(boxes.begin() + long(j));
                    merged = true;
                    break;
                }
    }
}

} // namespace

namespace {

// 0: the pixel's primary ray crosses no kept cell of a region before its hit (no SDF work);
// 1: it does; 2: its hit lies in one.
template <class F> void forEachRegionPixel(const AovImage& image, const gpu::FrameConstants& fc,
                                           const std::vector<gpu::GpuBlendRegion>& regions,
                                           const std::vector<uint32_t>& cells, F&& f) {
    // The cell walk reads the cell masks through the trace scene's fetch functions.
    CpuTraceScene scene = CpuTraceScene::fromBuffers(GeometryBuffers{}, {}, InstanceBvh{}, regions, cells);
    CpuTraceScene::Bind bind(scene);
    for (uint32_t y = 0; y < image.height; ++y)
        for (uint32_t x = 0; x < image.width; ++x) {
            const gpu::PixelAov& px = image.at(x, y);
            gpu::Ray ray = gpu::primaryRay(fc, glm::uvec2(x, y));
            float tHit = std::isfinite(px.depth) ? px.depth : 1e30f;
            int kind = 0;
            for (const gpu::GpuBlendRegion& r : regions) {
                float t0, t1;
                if (!gpu::clipToBlendRegion(r, ray, 0.0f, tHit, t0, t1)) continue;
                gpu::BlendRegionCellWalk walk = gpu::blendRegionCellWalk(r, true, ray, t0, t1);
                float a, b;
                while (kind < 2 && gpu::blendRegionCellRun(walk, a, b))
                    kind = std::max(kind, std::isfinite(px.depth) && b >= tHit * (1.0f - 1e-5f) ? 2 : 1);
            }
            f(x, y, kind);
        }
}

} // namespace

void tintBlendRegions(AovImage& image, const gpu::FrameConstants& fc, const std::vector<gpu::GpuBlendRegion>& regions,
                      const std::vector<uint32_t>& cells) {
    const glm::vec3 orange(1.0f, 0.45f, 0.05f);
    forEachRegionPixel(image, fc, regions, cells, [&](uint32_t x, uint32_t y, int kind) {
        if (kind == 0) return;
        gpu::PixelAov& px = image.at(x, y);
        px.color = glm::vec4(glm::mix(glm::vec3(px.color), orange, kind == 2 ? 0.6f : 0.3f), px.color.w);
    });
}

double regionPixelShare(const AovImage& image, const gpu::FrameConstants& fc, const std::vector<gpu::GpuBlendRegion>& regions,
                        const std::vector<uint32_t>& cells) {
    uint64_t crossing = 0;
    forEachRegionPixel(image, fc, regions, cells, [&](uint32_t, uint32_t, int kind) { crossing += kind != 0 ? 1 : 0; });
    return image.pixels.empty() ? 0.0 : double(crossing) / double(image.pixels.size());
}

uint32_t BlendRegionFinder::autoDepth(const gpu::FrameConstants& fc, const gpu::GpuBox& box) {
    // The box's corners in normalised image coordinates ([-1, 1] across the image).
    glm::vec2 lo(1e30f), hi(-1e30f);
    for (uint32_t i = 0; i < 8; ++i) {
        glm::vec3 p((i & 1) ? box.hi.x : box.lo.x, (i & 2) ? box.hi.y : box.lo.y, (i & 4) ? box.hi.z : box.lo.z);
        glm::vec3 v = p - fc.cameraPosition;
        float z = glm::dot(v, fc.cameraForward);
        if (!(z > 1e-6f)) return kMaxAutoDepth; // reaches behind the camera: it can fill the image
        glm::vec2 q(glm::dot(v, fc.cameraRight) / (z * fc.tanHalfFovY * fc.aspect), glm::dot(v, fc.cameraUp) / (z * fc.tanHalfFovY));
        lo = glm::min(lo, q);
        hi = glm::max(hi, q);
    }
    lo = glm::clamp(lo, glm::vec2(-1.0f), glm::vec2(1.0f));
    hi = glm::clamp(hi, glm::vec2(-1.0f), glm::vec2(1.0f));
    glm::vec2 pixels = (hi - lo) * 0.5f * glm::vec2(float(fc.width), float(fc.height));
    float extent = pixels.x > 0.0f && pixels.y > 0.0f ? std::max(pixels.x, pixels.y) : 0.0f; // 0: off the image
    uint32_t depth = kMinAutoDepth;
    while (depth < kMaxAutoDepth && extent / float(1u << (depth + 1)) >= kCellPixels) ++depth;
    return depth;
}

bool BlendRegionFinder::EntryInputs::operator==(const EntryInputs& o) const {
    return bounds.lo == o.bounds.lo && bounds.hi == o.bounds.hi && op == o.op && depth == o.depth && radius == o.radius &&
           band == o.band && ids == o.ids && objects == o.objects && transforms == o.transforms;
}

BlendRegionFinder::EntryInputs BlendRegionFinder::inputsOf(const FrameData& frame, uint32_t e,
                                                           const gpu::ContributorList& list, float band,
                                                           uint32_t depth) const {
    EntryInputs in;
    in.bounds = frame.entryBounds[e];
    in.op = frame.constants.blendOperator;
    in.depth = depth;
    in.radius = frame.constants.blendRadius;
    in.band = band;
    for (uint32_t k = 0; k < list.count; ++k) {
        const gpu::GpuInstance& inst = frame.entries[list.ids[k]];
        in.ids.push_back(list.ids[k]);
        in.objects.push_back(inst.objectIndex);
        in.transforms.push_back(inst.worldFromObject);
    }
    return in;
}

void BlendRegionFinder::findEntry(const FrameData& frame, uint32_t e, const gpu::ContributorList& list, float band,
                                  uint32_t depth, BlendRegionStats& s, std::vector<gpu::GpuBlendRegion>& regions,
                                  std::vector<uint32_t>& cells) const {
    if (depth == kAutoDepth) depth = autoDepth(frame.constants, frame.entryBounds.at(e));
    if (depth > kMaxDepth) throw Error("blend regions: octree depth " + std::to_string(depth) + " is above " +
                                       std::to_string(kMaxDepth));
    if (frame.entryBounds.size() != frame.entries.size()) throw Error("blend regions: entry bounds do not match entries");
    if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL || list.count < 2) return;
    auto start = std::chrono::steady_clock::now();
    BlendRegionStats::widenDepths(s.depthMin, s.depthMax, depth, depth);
    ++s.entriesBlending;
    EntryInputs in = inputsOf(frame, e, list, band, depth);
    if (e >= cache_.size()) cache_.resize(frame.entries.size());
    EntryResult& result = cache_[e];
    if (!(result.valid && result.inputs == in)) {
        result = EntryResult{};
        result.inputs = in;
        search(frame, e, list, band, depth, s, result);
        result.valid = true;
    }
    uint32_t base = uint32_t(cells.size());
    for (gpu::GpuBlendRegion r : result.regions) {
        r.cellMasks += base;
        regions.push_back(r);
    }
    cells.insert(cells.end(), result.cells.begin(), result.cells.end());
    s.regions += uint32_t(result.regions.size());
    s.cpuMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

void BlendRegionFinder::findBricks(const FrameData& frame, uint32_t e, const gpu::ContributorList& list,
                                   const gpu::GpuBrickPoses& poses, float band, const std::vector<Aabb>& brickBoxes,
                                   const std::vector<uint8_t>& reach, uint32_t levels, BlendRegionStats& s,
                                   std::vector<uint8_t>& keep, std::vector<uint8_t>& masks) const {
    if (keep.size() != brickBoxes.size() || reach.size() != brickBoxes.size())
        throw Error("blend regions: brick candidates do not match the bricks");
    if (levels > kMaxDepth) throw Error("blend regions: brick levels " + std::to_string(levels) + " above " +
                                        std::to_string(kMaxDepth));
    masks.assign(brickBoxes.size(), uint8_t(0xFF));
    if (frame.entries[e].mask != gpu::MASK_HYBRID_PROCEDURAL || list.count < 2) {
        std::fill(keep.begin(), keep.end(), uint8_t(0));
        return;
    }
    auto start = std::chrono::steady_clock::now();
    ++s.entriesBlending;
    const gpu::GpuInstance& inst = frame.entries[e];
    // The entry's object space and units: its own field as it is, the others through their
    // poses, distances, radius and band divided by its scale (as brickUpdateDistance).
    float scale = std::max(inst.scale, 1e-12f);
    float radius = frame.constants.blendRadius / scale, entryBand = band / scale;
    std::vector<uint32_t> ids(list.ids, list.ids + list.count), objects;
    std::vector<gpu::GpuBrickPose> listPoses(poses.poses, poses.poses + list.count);
    for (uint32_t k = 0; k < list.count; ++k) {
        if (poses.ids[k] != list.ids[k]) throw Error("blend regions: the brick poses do not follow the contributor list");
        objects.push_back(frame.entries[list.ids[k]].objectIndex);
    }
    if (e >= cache_.size()) cache_.resize(frame.entries.size());
    EntryResult& result = cache_[e];
    // List positions whose pose changed since the last call (every one when anything else did).
    uint32_t changed = 0xFFu;
    if (result.bricksValid && result.brickLevels == levels && result.brickOp == frame.constants.blendOperator &&
        result.brickRadius == radius && result.brickBand == entryBand && result.brickIds == ids &&
        result.brickObjects == objects && result.bricksIn.size() == keep.size()) {
        changed = 0;
        for (uint32_t k = 0; k < list.count; ++k)
            if (std::memcmp(&result.brickPoses[k], &listPoses[k], sizeof(gpu::GpuBrickPose)) != 0) changed |= 1u << k;
    } else {
        result.bricksIn.assign(keep.size(), 0);
        result.bricksReach.assign(keep.size(), 0);
        result.bricksOut.assign(keep.size(), 0);
        result.bricksMasks.assign(keep.size(), uint8_t(0xFF));
    }
    result.bricksValid = true;
    result.brickLevels = levels;
    result.brickOp = frame.constants.blendOperator;
    result.brickRadius = radius;
    result.brickBand = entryBand;
    result.brickIds = ids;
    result.brickObjects = objects;
    result.brickPoses = listPoses;
    CpuSdfData::Bind bind(data_);
    std::vector<Contributor> contributors = contributorsOf(frame, list, data_, blocks_);
    for (uint32_t k = 0; k < list.count; ++k) {
        // Entry space as the search's world: contributor k's object point is its pose times the
        // point, its distances in entry units times its distance scale.
        gpu::GpuInstance& c = contributors[k].instance;
        const gpu::GpuBrickPose& pose = listPoses[k];
        glm::mat4 m(1.0f);
        if (k > 0) {
            m[0] = glm::vec4(pose.c0, 0.0f);
            m[1] = glm::vec4(pose.c1, 0.0f);
            m[2] = glm::vec4(pose.c2, 0.0f);
            m[3] = glm::vec4(pose.c3, 1.0f);
        }
        c.objectFromWorld = m;
        c.scale = k > 0 ? pose.distanceScale : 1.0f;
    }
    Search search;
    search.contributors = &contributors;
    search.op = frame.constants.blendOperator;
    search.radius = radius;
    const glm::mat4 identity(1.0f);
    for (size_t b = 0; b < brickBoxes.size(); ++b) {
        uint32_t active = reach[b] | 1u;
        if (keep[b] == result.bricksIn[b] && active == result.bricksReach[b] && (active & changed) == 0) {
            keep[b] = result.bricksOut[b]; // its inputs are those of the last call
            masks[b] = result.bricksMasks[b];
            continue;
        }
        result.bricksIn[b] = keep[b];
        result.bricksReach[b] = uint8_t(active);
        result.bricksMasks[b] = 0xFF;
        if (keep[b]) {
            search.band = entryBand;
            keep[b] = search.boxMayBlend(identity, 1.0f, brickBoxes[b].lo, brickBoxes[b].hi, levels, active) ? 1 : 0;
            s.cellsKept += keep[b];
        }
        if (keep[b]) {
            // The update samples the brick's texels, which span its box. The mask is about
            // which contributors can change the blend there, wherever the surface lies: no band.
            glm::vec3 lo = brickBoxes[b].lo, size = brickBoxes[b].hi - brickBoxes[b].lo;
            search.band = std::numeric_limits<float>::infinity();
            uint32_t mask = search.mayBlend(lo + 0.5f * size, 0.5f * glm::length(size), active);
            if (mask != 0) result.bricksMasks[b] = uint8_t(mask);
        }
        result.bricksOut[b] = keep[b];
        masks[b] = result.bricksMasks[b];
    }
    s.cellsTested += search.tested;
    s.cpuMs += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

void BlendRegionFinder::search(const FrameData& frame, uint32_t e, const gpu::ContributorList& list, float band,
                               uint32_t depth, BlendRegionStats& s, EntryResult& out) const {
    CpuSdfData::Bind bind(data_);
    std::vector<Contributor> contributors = contributorsOf(frame, list, data_, blocks_);
    Aabb root;
    root.lo = frame.entryBounds[e].lo;
    root.hi = frame.entryBounds[e].hi;
    if (root.empty()) return;
    Search search;
    search.contributors = &contributors;
    search.op = frame.constants.blendOperator;
    search.radius = frame.constants.blendRadius;
    search.band = band;
    search.depth = depth;
    search.rootLo = root.lo;
    search.leafSize = root.extent() / float(1u << depth);
    search.visit(0, 0, 0, 0);
    s.cellsTested += search.tested;
    s.cellsKept += search.kept.size();
    std::vector<MaskedBox> boxes;
    for (const auto& [lo, hi] : groupCells(search.kept, 1u << depth)) {
        Aabb b;
        b.lo = root.lo + search.leafSize * glm::vec3(float(lo.x), float(lo.y), float(lo.z));
        b.hi = root.lo + search.leafSize * glm::vec3(float(hi.x + 1), float(hi.y + 1), float(hi.z + 1));
        // Rounding of lo + size * i must not shave a kept cell: the root box bounds it anyway.
        b.lo = glm::max(root.lo, b.lo - 1e-6f * glm::max(glm::vec3(1.0f), glm::abs(b.lo)));
        b.hi = glm::min(root.hi, b.hi + 1e-6f * glm::max(glm::vec3(1.0f), glm::abs(b.hi)));
        boxes.push_back({b, lo.mask, glm::uvec3(lo.x, lo.y, lo.z), glm::uvec3(hi.x, hi.y, hi.z)});
    }
    mergeOverlapping(boxes);
    for (const MaskedBox& b : boxes) {
        gpu::GpuBlendRegion r{};
        r.lo = b.box.lo;
        r.hi = b.box.hi;
        r.entry = e;
        for (uint32_t k = 0; k < list.count; ++k)
            if (b.mask & (1u << k)) r.ids[r.count++] = list.ids[k];
        for (uint32_t k = r.count; k < gpu::MAX_BLEND_CONTRIBUTORS; ++k) r.ids[k] = e;
        // The box's kept cells, a byte each: which of the region's contributors matter there.
        // The trace skips cells without one and evaluates only those (hybrid.h).
        glm::uvec3 dims = b.cellHi - b.cellLo + 1u;
        r.cellOrigin = root.lo + search.leafSize * glm::vec3(b.cellLo);
        r.cellSize = search.leafSize;
        r.cellDims = dims.x | dims.y << 10 | dims.z << 20;
        r.cellMasks = uint32_t(out.cells.size());
        out.cells.resize(out.cells.size() + (size_t(dims.x) * dims.y * dims.z + 3) / 4, 0u);
        // List masks to region masks: list position k is region position popcount(below k).
        uint8_t toRegion[256];
        for (uint32_t m = 0; m < 256; ++m) {
            uint32_t mask = 0;
            for (uint32_t k = 0; k < list.count; ++k)
                if (m & (1u << k)) mask |= 1u << __builtin_popcount(b.mask & ((1u << k) - 1u));
            toRegion[m] = uint8_t(mask);
        }
        for (const CellKey& c : search.kept) {
            glm::uvec3 p(c.x, c.y, c.z);
            if (glm::any(glm::lessThan(p, b.cellLo)) || glm::any(glm::greaterThan(p, b.cellHi))) continue;
            uint32_t mask = toRegion[c.mask & 0xFFu];
            glm::uvec3 q = p - b.cellLo;
            size_t i = (size_t(q.z) * dims.y + q.y) * dims.x + q.x;
            out.cells[r.cellMasks + i / 4] |= mask << (8 * (i % 4));
        }
        out.regions.push_back(r);
    }
}

std::vector<gpu::GpuBlendRegion> BlendRegionFinder::find(const FrameData& frame, float band,
                                                         std::vector<uint32_t>& cells, uint32_t depth,
                                                         BlendRegionStats* stats) const {
    auto start = std::chrono::steady_clock::now();
    // Contributor lists exactly as the shaders gather them (prepareFrame).
    const std::vector<gpu::ContributorList>& lists = frame.contributors;
    if (lists.size() != frame.entries.size()) throw Error("blend regions: the frame has no contributor lists");
    if (cache_.size() < frame.entries.size()) cache_.resize(frame.entries.size());
    // Entries are independent: split them over the hardware threads, each writing its own
    // entries' results (the cache was sized above, so no thread resizes it).
    std::vector<std::vector<gpu::GpuBlendRegion>> perEntry(frame.entries.size());
    std::vector<std::vector<uint32_t>> perEntryCells(frame.entries.size());
    std::vector<BlendRegionStats> perWorker(parallelWorkers());
    parallelFor(0, uint32_t(frame.entries.size()), [&](unsigned w, uint32_t e) {
        if (frame.entries[e].mask == gpu::MASK_HYBRID_PROCEDURAL)
            findEntry(frame, e, lists[e], band, depth, perWorker[w], perEntry[e], perEntryCells[e]);
    });
    BlendRegionStats s;
    std::vector<gpu::GpuBlendRegion> regions;
    for (const BlendRegionStats& w : perWorker) {
        BlendRegionStats::widenDepths(s.depthMin, s.depthMax, w.depthMin, w.depthMax);
        s.entriesBlending += w.entriesBlending;
        s.cellsTested += w.cellsTested;
        s.cellsKept += w.cellsKept;
    }
    cells.clear();
    for (size_t e = 0; e < perEntry.size(); ++e) {
        for (gpu::GpuBlendRegion r : perEntry[e]) {
            r.cellMasks += uint32_t(cells.size());
            regions.push_back(r);
        }
        cells.insert(cells.end(), perEntryCells[e].begin(), perEntryCells[e].end());
    }
    s.regions = uint32_t(regions.size());
    s.cpuMs = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (stats) *stats = s;
    return regions;
}

} // namespace meldrt
