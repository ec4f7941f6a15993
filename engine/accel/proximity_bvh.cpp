// Median-split builder of the proximity BVH (see proximity_bvh.h).
#include "accel/proximity_bvh.h"

#include "core/error.h"
#include "shared/proximity.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace meldrt {
namespace {

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Ids of the boxes that go into the tree, validated.
std::vector<uint32_t> treeIds(const std::vector<Aabb>& boxes, const std::vector<uint32_t>& ids) {
    std::vector<uint8_t> seen(boxes.size(), 0);
    std::vector<uint32_t> out;
    out.reserve(ids.size());
    for (uint32_t id : ids) {
        if (id >= boxes.size())
            throw Error("proximity BVH: instance " + std::to_string(id) + " of " + std::to_string(boxes.size()));
        if (seen[id]) throw Error("proximity BVH: instance " + std::to_string(id) + " listed twice");
        seen[id] = 1;
        const Aabb& box = boxes[id];
        if (box.empty()) continue;
        if (!finite(box.lo) || !finite(box.hi))
            throw Error("proximity BVH: instance " + std::to_string(id) + " has a non-finite box");
        out.push_back(id);
    }
    return out;
}

class Builder {
public:
    Builder(const std::vector<Aabb>& boxes, ProximityBvh& out) : boxes_(boxes), out_(out) {}

    // Fills node `index` from slots [begin, end) of out_.indices (recursion depth <= 32).
    void build(uint32_t index, uint32_t begin, uint32_t end, uint32_t level) {
        out_.depth = std::max(out_.depth, level);
        Aabb bounds;
        for (uint32_t k = begin; k < end; ++k) bounds.expand(boxes_[out_.indices[k]]);
        gpu::BvhNode node{};
        node.lo = bounds.lo;
        node.hi = bounds.hi;
        if (end - begin == 1) {
            node.first = begin;
            node.count = 1;
            out_.nodes[index] = node;
            return;
        }
        // nth_element with a strict total order puts the same ids in each half as a full sort.
        uint32_t mid = begin + (end - begin) / 2;
        int axis = bounds.longestAxis();
        auto key = [&](uint32_t id) { return 0.5f * boxes_[id].lo[axis] + 0.5f * boxes_[id].hi[axis]; };
        auto before = [&](uint32_t a, uint32_t b) { return key(a) < key(b) || (key(a) == key(b) && a < b); };
        std::nth_element(out_.indices.begin() + begin, out_.indices.begin() + mid, out_.indices.begin() + end, before);
        node.first = uint32_t(out_.nodes.size());
        node.count = 0;
        out_.nodes[index] = node;
        out_.nodes.resize(out_.nodes.size() + 2);
        build(node.first, begin, mid, level + 1);
        build(node.first + 1, mid, end, level + 1);
    }

private:
    const std::vector<Aabb>& boxes_;
    ProximityBvh& out_;
};

} // namespace

ProximityBvh buildProximityBvh(const std::vector<Aabb>& paddedBoxes, const std::vector<uint32_t>& ids) {
    ProximityBvh out;
    out.indices = treeIds(paddedBoxes, ids);
    if (out.indices.empty()) {
        gpu::BvhNode empty{};
        empty.lo = empty.hi = glm::vec3(0.0f);
        out.nodes.push_back(empty);
        return out;
    }
    out.nodes.reserve(2 * out.indices.size() - 1);
    out.nodes.resize(1);
    Builder(paddedBoxes, out).build(0, 0, uint32_t(out.indices.size()), 0);
    if (out.depth > gpu::PROXIMITY_MAX_DEPTH) throw Error("proximity BVH: deeper than the shader's stack allows");
    return out;
}

gpu::GpuBox toGpuBox(const Aabb& box) {
    gpu::GpuBox out{};
    out.lo = box.lo;
    out.hi = box.hi;
    return out;
}

std::vector<gpu::GpuBox> toGpuBoxes(const std::vector<Aabb>& boxes) {
    std::vector<gpu::GpuBox> out;
    out.reserve(boxes.size());
    for (const Aabb& box : boxes) out.push_back(toGpuBox(box));
    return out;
}

} // namespace meldrt
