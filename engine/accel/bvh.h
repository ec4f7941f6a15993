// CPU construction of the flattened BVHs walked by shaders_glsl/shared/bvh_traversal.h: one
// per mesh over its triangles and one over the scene's instances (layout: gpu::BvhNode).
#pragma once

#include "core/math.h"
#include "scene/mesh.h"
#include "shared/bvh_traversal.h"
#include "shared/gpu_types.h"

#include <cstdint>
#include <vector>

namespace meldrt {

inline constexpr uint32_t kTriangleLeafSize = 4; // most triangles per mesh-BVH leaf
inline constexpr uint32_t kInstanceLeafSize = 2; // most instances per instance-BVH leaf

// Root is nodes[0]; siblings are adjacent; leaves cover [first, first + count) of triangleOrder.
// triangleOrder[k] is the original index of the triangle stored in reordered slot k.
// depth: edges on the longest root-to-leaf path, always <= gpu::BVH_MAX_DEPTH.
// A mesh without triangles yields the empty BVH (one node, count == 0, first == 0).
struct TriangleBvh {
    std::vector<gpu::BvhNode> nodes;
    std::vector<uint32_t> triangleOrder;
    uint32_t depth = 0;
};

// Top-down binned SAH (16 bins on each axis), leaves of at most kTriangleLeafSize triangles,
// median splits where binning cannot separate the centroids or where SAH would exceed the depth
// bound. maxDepth (capped at BVH_MAX_DEPTH) lets tests force that fallback. Throws Error on
// out-of-range indices, non-finite positions, or a maxDepth too small for median splits.
TriangleBvh buildTriangleBvh(const Mesh& mesh, uint32_t maxDepth = gpu::BVH_MAX_DEPTH);

// Same layout; leaves cover [first, first + count) of indices, which holds instance ids.
// Empty boxes (instances without triangles) are left out, since no ray can hit them; with no
// non-empty box the result is the empty BVH, which every ray misses.
struct InstanceBvh {
    std::vector<gpu::BvhNode> nodes;
    std::vector<uint32_t> indices;
    uint32_t depth = 0;
};

// Binned SAH with leaves of at most kInstanceLeafSize instances. Throws Error on non-finite boxes.
InstanceBvh buildInstanceBvh(const std::vector<Aabb>& boxes, uint32_t maxDepth = gpu::BVH_MAX_DEPTH);

inline bool isEmptyBvh(const std::vector<gpu::BvhNode>& nodes) {
    return nodes.size() == 1 && gpu::isEmptyBvhRoot(nodes[0]);
}

} // namespace meldrt
