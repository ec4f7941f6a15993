// Top-down binned-SAH BVH builder shared by the triangle and instance BVHs. Iterative (explicit
// task stack), deterministic, and depth-bounded: a split is taken only if median splits below it
// could still finish within gpu::BVH_MAX_DEPTH, which keeps the traversal stacks from overflowing.
#include "accel/bvh.h"

#include "core/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

namespace meldrt {
namespace {

constexpr uint32_t kBins = 16;
constexpr double kTraversalCost = 1.0; // relative to one primitive test
constexpr uint32_t kNoSplit = std::numeric_limits<uint32_t>::max();

struct BuildInput {
    std::vector<Aabb> boxes;          // per primitive
    std::vector<glm::vec3> centroids; // per primitive
    std::vector<uint32_t> order;      // primitives to include; reordered in place
    uint32_t maxLeaf = 1;
    uint32_t maxDepth = gpu::BVH_MAX_DEPTH;
};

struct BuildOutput {
    std::vector<gpu::BvhNode> nodes;
    uint32_t depth = 0;
};

struct Task {
    uint32_t node, begin, end, depth;
};

// Surface area in double: SAH costs of large scenes overflow float (areas grow with size^2).
double area(const Aabb& b) {
    if (b.empty()) return 0.0;
    glm::dvec3 e = glm::dvec3(b.hi) - glm::dvec3(b.lo);
    return 2.0 * (e.x * e.y + e.y * e.z + e.z * e.x);
}

bool finite(const glm::vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Levels needed below a node of n primitives if every split from here on is a median split.
uint32_t medianLevels(uint32_t n, uint32_t maxLeaf) {
    uint32_t levels = 0;
    while (n > maxLeaf) {
        n = n - n / 2; // the larger half
        ++levels;
    }
    return levels;
}

gpu::BvhNode emptyBvhRoot() {
    gpu::BvhNode node{};
    node.lo = glm::vec3(0.0f);
    node.hi = glm::vec3(0.0f);
    node.first = 0;
    node.count = 0;
    return node;
}

struct Bin {
    Aabb box;
    uint32_t count = 0;
};

struct Split {
    double cost = std::numeric_limits<double>::infinity(); // sum of child area * count
    int axis = -1;
    uint32_t lastLeftBin = 0;
    uint32_t leftCount = 0;
};

class BinMapper {
public:
    BinMapper(const Aabb& centroidBounds, int axis)
        : axis_(axis), lo_(centroidBounds.lo[axis]),
          scale_(float(kBins) / (centroidBounds.hi[axis] - centroidBounds.lo[axis])) {}
    uint32_t operator()(const glm::vec3& c) const {
        float x = (c[axis_] - lo_) * scale_; // >= 0; may round up to kBins at the top
        return x >= float(kBins - 1) ? kBins - 1 : uint32_t(x);
    }

private:
    int axis_;
    float lo_;
    float scale_;
};

void evaluateAxis(const BuildInput& in, const Task& task, const Aabb& centroidBounds, int axis, Split& best) {
    float extent = centroidBounds.hi[axis] - centroidBounds.lo[axis];
    // Cannot bin along this axis: identical centroids, or an extent so small or large that
    // the bin scale is not finite.
    if (!(extent > 0.0f) || !std::isfinite(float(kBins) / extent) || !std::isfinite(extent)) return;
    BinMapper binOf(centroidBounds, axis);
    std::array<Bin, kBins> bins{};
    for (uint32_t i = task.begin; i < task.end; ++i) {
        uint32_t p = in.order[i];
        Bin& bin = bins[binOf(in.centroids[p])];
        bin.box.expand(in.boxes[p]);
        ++bin.count;
    }
    // rightArea[i] * rightCount[i]: cost of bins i..kBins-1 as one child.
    std::array<double, kBins> rightCost{};
    Aabb right;
    uint32_t rightCount = 0;
    for (uint32_t i = kBins - 1; i > 0; --i) {
        right.expand(bins[i].box);
        rightCount += bins[i].count;
        rightCost[i] = area(right) * rightCount;
    }
    Aabb left;
    uint32_t leftCount = 0;
    uint32_t total = task.end - task.begin;
    for (uint32_t i = 0; i + 1 < kBins; ++i) {
        left.expand(bins[i].box);
        leftCount += bins[i].count;
        if (leftCount == 0 || leftCount == total) continue;
        double cost = area(left) * leftCount + rightCost[i + 1];
        if (cost < best.cost) best = Split{cost, axis, i, leftCount};
    }
}

void measure(const BuildInput& in, const Task& task, Aabb& bounds, Aabb& centroidBounds) {
    for (uint32_t i = task.begin; i < task.end; ++i) {
        uint32_t p = in.order[i];
        bounds.expand(in.boxes[p]);
        centroidBounds.expand(in.centroids[p]);
    }
}

// Splits at the middle slot, ordered by centroid along the longest centroid axis (ties by id
// keep it deterministic). Identical centroids leave the order as it is.
uint32_t medianSplit(BuildInput& in, const Task& task, const Aabb& centroidBounds) {
    uint32_t mid = task.begin + (task.end - task.begin) / 2;
    int axis = centroidBounds.longestAxis();
    if (centroidBounds.hi[axis] > centroidBounds.lo[axis]) {
        auto less = [&](uint32_t a, uint32_t b) {
            float ca = in.centroids[a][axis], cb = in.centroids[b][axis];
            return ca < cb || (ca == cb && a < b);
        };
        std::nth_element(in.order.begin() + task.begin, in.order.begin() + mid, in.order.begin() + task.end, less);
    }
    return mid;
}

uint32_t sahPartition(BuildInput& in, const Task& task, const Aabb& centroidBounds, const Split& split) {
    BinMapper binOf(centroidBounds, split.axis);
    auto begin = in.order.begin() + task.begin;
    auto mid = std::partition(begin, in.order.begin() + task.end,
                              [&](uint32_t p) { return binOf(in.centroids[p]) <= split.lastLeftBin; });
    return task.begin + uint32_t(mid - begin);
}

// Returns the first slot of the right child, or kNoSplit for a leaf.
uint32_t chooseSplit(BuildInput& in, const Task& task, const Aabb& bounds, const Aabb& centroidBounds) {
    uint32_t n = task.end - task.begin;
    if (n <= 1) return kNoSplit;
    Split best;
    for (int axis = 0; axis < 3; ++axis) evaluateAxis(in, task, centroidBounds, axis, best);
    bool sahValid = best.axis >= 0 &&
                    task.depth + 1 + medianLevels(std::max(best.leftCount, n - best.leftCount), in.maxLeaf) <=
                        in.maxDepth;
    if (n <= in.maxLeaf) {
        double leafCost = area(bounds) * n;
        double splitCost = kTraversalCost * area(bounds) + best.cost;
        if (!sahValid || !(splitCost < leafCost)) return kNoSplit;
    }
    if (!sahValid) return medianSplit(in, task, centroidBounds);
    uint32_t mid = sahPartition(in, task, centroidBounds, best);
    if (mid != task.begin + best.leftCount) throw Error("BVH build: inconsistent SAH partition");
    return mid;
}

void setBounds(gpu::BvhNode& node, const Aabb& bounds) {
    node.lo = bounds.lo;
    node.hi = bounds.hi;
}

BuildOutput build(BuildInput& in) {
    BuildOutput out;
    uint32_t n = uint32_t(in.order.size());
    if (n == 0) {
        out.nodes.push_back(emptyBvhRoot());
        return out;
    }
    if (medianLevels(n, in.maxLeaf) > in.maxDepth)
        throw Error("BVH build: depth bound " + std::to_string(in.maxDepth) + " too small for " + std::to_string(n) +
                    " primitives");
    out.nodes.reserve(2 * size_t(n));
    out.nodes.resize(1);
    std::vector<Task> stack{Task{0, 0, n, 0}};
    while (!stack.empty()) {
        Task task = stack.back();
        stack.pop_back();
        Aabb bounds, centroidBounds;
        measure(in, task, bounds, centroidBounds);
        uint32_t mid = chooseSplit(in, task, bounds, centroidBounds);
        gpu::BvhNode& node = out.nodes[task.node];
        setBounds(node, bounds);
        out.depth = std::max(out.depth, task.depth);
        if (mid == kNoSplit) {
            node.first = task.begin;
            node.count = task.end - task.begin;
            continue;
        }
        uint32_t left = uint32_t(out.nodes.size());
        node.first = left;
        node.count = 0;
        out.nodes.resize(out.nodes.size() + 2);
        stack.push_back(Task{left + 1, mid, task.end, task.depth + 1});
        stack.push_back(Task{left, task.begin, mid, task.depth + 1});
    }
    // Unreachable by construction (every task keeps depth + medianLevels <= maxDepth); checked
    // because the traversal stacks silently drop nodes beyond BVH_STACK_SIZE.
    if (out.depth > in.maxDepth) throw Error("BVH build: depth bound exceeded");
    return out;
}

void checkSize(size_t n, const char* what) {
    if (n >= std::numeric_limits<uint32_t>::max() / 2) throw Error(std::string("BVH build: too many ") + what);
}

} // namespace

TriangleBvh buildTriangleBvh(const Mesh& mesh, uint32_t maxDepth) {
    checkSize(mesh.triangles.size(), "triangles");
    for (const glm::vec3& p : mesh.positions)
        if (!finite(p)) throw Error("BVH build: mesh has a non-finite vertex position");
    BuildInput in;
    in.maxLeaf = kTriangleLeafSize;
    in.maxDepth = std::min(maxDepth, gpu::BVH_MAX_DEPTH);
    size_t n = mesh.triangles.size();
    in.boxes.resize(n);
    in.centroids.resize(n);
    in.order.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const glm::uvec3& tri = mesh.triangles[i];
        for (int k = 0; k < 3; ++k) {
            if (tri[k] >= mesh.positions.size())
                throw Error("BVH build: triangle " + std::to_string(i) + " indexes a missing vertex");
            in.boxes[i].expand(mesh.positions[tri[k]]);
        }
        in.centroids[i] = in.boxes[i].centre();
        in.order[i] = uint32_t(i);
    }
    BuildOutput out = build(in);
    return TriangleBvh{std::move(out.nodes), std::move(in.order), out.depth};
}

InstanceBvh buildInstanceBvh(const std::vector<Aabb>& boxes, uint32_t maxDepth) {
    checkSize(boxes.size(), "instances");
    BuildInput in;
    in.maxLeaf = kInstanceLeafSize;
    in.maxDepth = std::min(maxDepth, gpu::BVH_MAX_DEPTH);
    in.boxes = boxes;
    in.centroids.resize(boxes.size());
    for (size_t i = 0; i < boxes.size(); ++i) {
        if (boxes[i].empty()) continue;
        if (!finite(boxes[i].lo) || !finite(boxes[i].hi)) throw Error("BVH build: instance box is not finite");
        in.centroids[i] = boxes[i].centre();
        in.order.push_back(uint32_t(i));
    }
    BuildOutput out = build(in);
    return InstanceBvh{std::move(out.nodes), std::move(in.order), out.depth};
}

} // namespace meldrt
