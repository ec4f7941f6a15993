// CPU construction of the proximity BVH (thesis 3.1.3) walked by shaders_glsl/shared/proximity.h:
// a hierarchy over padded world boxes of the blendable instances, independent of the
// visibility BVHs, rebuilt whenever instances move.
#pragma once

#include "core/math.h"
#include "shared/gpu_types.h"

#include <cstdint>
#include <vector>

namespace meldrt {

// Same flat layout as the other BVHs (gpu::BvhNode): root nodes[0], siblings adjacent, leaves
// cover [first, first + count) of indices, which holds instance ids; here every leaf holds
// exactly one instance. depth: edges on the longest root-to-leaf path, ceil(log2(leaves)).
// No instance (or only empty boxes) yields the empty BVH: one node, count == 0, first == 0.
struct ProximityBvh {
    std::vector<gpu::BvhNode> nodes;
    std::vector<uint32_t> indices;
    uint32_t depth = 0;
};

// paddedBoxes[id] is the padded world box of instance id (the same array is uploaded as the
// GpuBox per instance); ids names the instances to put in the tree (e.g. only hybrid ones).
// Top-down: each node's subset is split at the median along the longest axis of the node's
// bounds (ids ordered by box centroid on that axis, ties by id, then halved), down to one
// instance per leaf. Instances with empty boxes are left out: they overlap nothing.
// Throws Error on an id out of range, a repeated id, or a non-empty box that is not finite.
ProximityBvh buildProximityBvh(const std::vector<Aabb>& paddedBoxes, const std::vector<uint32_t>& ids);

// The GPU form of a box (empty boxes keep lo > hi, so they overlap nothing there either).
gpu::GpuBox toGpuBox(const Aabb& box);
std::vector<gpu::GpuBox> toGpuBoxes(const std::vector<Aabb>& boxes);

} // namespace meldrt
