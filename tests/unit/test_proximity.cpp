// The proximity BVH builder and the shared contributor query (shaders_glsl/shared/proximity.h):
// layout invariants, and the query against brute force on thousands of random scenes, including
// exactly which instances are kept past the contributor cap.
#include "accel/proximity_bvh.h"
#include "core/error.h"
#include "sdf/cpu_sdf_data.h"
#include "shared/proximity.h"

#include <catch2/catch_test_macros.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

using namespace meldrt;

namespace {

using Rng = std::mt19937;

float uniform(Rng& rng, float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }
uint32_t below(Rng& rng, uint32_t n) { return std::uniform_int_distribution<uint32_t>(0, n - 1)(rng); }
bool chance(Rng& rng, float p) { return uniform(rng, 0.0f, 1.0f) < p; }

glm::vec3 randomVec(Rng& rng, float lo, float hi) {
    return glm::vec3(uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi));
}

// Boxes in one of several styles, so that overlaps range from none to everything, ties in the
// ranking occur (identical and lattice boxes), boxes touch exactly, and some are empty or flat.
std::vector<Aabb> randomBoxes(Rng& rng, uint32_t n) {
    std::vector<Aabb> boxes;
    uint32_t style = below(rng, 4);
    float spread = uniform(rng, 0.5f, 20.0f);
    for (uint32_t i = 0; i < n; ++i) {
        Aabb b;
        if (chance(rng, 0.03f)) { // empty (an instance without geometry)
            boxes.push_back(b);
            continue;
        }
        if (style == 0) { // scattered, log-uniform sizes
            glm::vec3 c = randomVec(rng, -spread, spread);
            glm::vec3 h = glm::exp(randomVec(rng, std::log(0.05f), std::log(3.0f)));
            b = Aabb{c - h, c + h};
        } else if (style == 1) { // one dense cluster: nearly everything overlaps, the cap matters
            glm::vec3 c = randomVec(rng, -1.0f, 1.0f);
            glm::vec3 h = randomVec(rng, 0.2f, 1.5f);
            b = Aabb{c - h, c + h};
        } else if (style == 2) { // unit boxes on an integer lattice: exact touching and ties
            glm::vec3 c = glm::floor(randomVec(rng, 0.0f, 6.0f));
            b = Aabb{c, c + glm::vec3(1.0f)};
        } else { // copies of a few boxes, some flat
            Rng pick(below(rng, 5));
            glm::vec3 c = randomVec(pick, -1.0f, 1.0f);
            glm::vec3 h = randomVec(pick, 0.0f, 1.0f);
            if (chance(rng, 0.2f)) h.y = 0.0f;
            b = Aabb{c - h, c + h};
        }
        boxes.push_back(b);
    }
    return boxes;
}

// Ids put into the tree: all, or a random subset (e.g. only hybrid instances), in random order.
std::vector<uint32_t> randomIds(Rng& rng, uint32_t n) {
    std::vector<uint32_t> ids(n);
    std::iota(ids.begin(), ids.end(), 0u);
    std::shuffle(ids.begin(), ids.end(), rng);
    if (chance(rng, 0.3f)) ids.resize(below(rng, n + 1));
    return ids;
}

bool overlaps(const gpu::GpuBox& a, const gpu::GpuBox& b) {
    return gpu::proximityBoxesOverlap(a.lo, a.hi, b.lo, b.hi);
}

// The specification of gatherContributors, written directly.
gpu::ContributorList bruteForce(uint32_t query, const std::vector<gpu::GpuBox>& boxes, const std::vector<uint32_t>& ids) {
    struct Candidate { float d; uint32_t id; };
    std::vector<Candidate> others;
    for (uint32_t id : ids)
        if (id != query && overlaps(boxes[query], boxes[id]))
            others.push_back({gpu::proximityBoxDistance(boxes[query], boxes[id]), id});
    std::sort(others.begin(), others.end(), [](const Candidate& a, const Candidate& b) {
        return a.d < b.d || (a.d == b.d && a.id < b.id);
    });
    gpu::ContributorList list{};
    list.overflow = others.size() > gpu::PROXIMITY_MAX_OTHERS ? 1u : 0u;
    if (list.overflow) others.resize(gpu::PROXIMITY_MAX_OTHERS);
    std::sort(others.begin(), others.end(), [](const Candidate& a, const Candidate& b) { return a.id < b.id; });
    list.ids[0] = query;
    list.count = 1;
    for (const Candidate& c : others) list.ids[list.count++] = c.id;
    return list;
}

CpuSdfData dataOf(const std::vector<Aabb>& boxes, const std::vector<uint32_t>& ids) {
    CpuSdfData data;
    data.proximity = buildProximityBvh(boxes, ids);
    data.instanceBounds = toGpuBoxes(boxes);
    return data;
}

uint32_t ceilLog2(uint32_t n) {
    uint32_t d = 0;
    while ((1u << d) < n) ++d;
    return d;
}

struct Walk {
    std::vector<uint32_t> visits; // per node
    std::vector<uint32_t> leafIds;
    uint32_t depth = 0;
};

// Checks the node invariants below `index` and returns its number of leaves.
uint32_t checkNode(const ProximityBvh& bvh, const std::vector<Aabb>& boxes, uint32_t index, uint32_t level, Walk& walk) {
    REQUIRE(index < bvh.nodes.size());
    ++walk.visits[index];
    walk.depth = std::max(walk.depth, level);
    const gpu::BvhNode& node = bvh.nodes[index];
    if (node.count > 0) {
        REQUIRE(node.count == 1); // one instance per leaf
        REQUIRE(node.first < bvh.indices.size());
        uint32_t id = bvh.indices[node.first];
        walk.leafIds.push_back(id);
        CHECK(node.lo == boxes[id].lo);
        CHECK(node.hi == boxes[id].hi);
        return 1;
    }
    REQUIRE(node.first > index); // children after their parent, siblings adjacent
    REQUIRE(node.first + 1 < bvh.nodes.size());
    const gpu::BvhNode& l = bvh.nodes[node.first];
    const gpu::BvhNode& r = bvh.nodes[node.first + 1];
    CHECK(node.lo == glm::min(l.lo, r.lo));
    CHECK(node.hi == glm::max(l.hi, r.hi));
    size_t leafStart = walk.leafIds.size();
    uint32_t nl = checkNode(bvh, boxes, node.first, level + 1, walk);
    size_t rightStart = walk.leafIds.size();
    uint32_t nr = checkNode(bvh, boxes, node.first + 1, level + 1, walk);
    CHECK(nl == (nl + nr) / 2); // median split: the left half is floor(n / 2)
    // Split on the longest axis of the node's bounds, by centroid (ties by id).
    Aabb bounds{node.lo, node.hi};
    int axis = bounds.longestAxis();
    auto key = [&](uint32_t id) { return 0.5f * boxes[id].lo[axis] + 0.5f * boxes[id].hi[axis]; };
    float leftMax = -std::numeric_limits<float>::infinity(), rightMin = std::numeric_limits<float>::infinity();
    for (size_t k = leafStart; k < rightStart; ++k) leftMax = std::max(leftMax, key(walk.leafIds[k]));
    for (size_t k = rightStart; k < walk.leafIds.size(); ++k) rightMin = std::min(rightMin, key(walk.leafIds[k]));
    CHECK(leftMax <= rightMin);
    return nl + nr;
}

} // namespace

TEST_CASE("proximity BVH: flat layout, one instance per leaf, median splits, log2 depth", "[proximity]") {
    Rng rng(11);
    for (int trial = 0; trial < 1500; ++trial) {
        uint32_t n = below(rng, 201);
        std::vector<Aabb> boxes = randomBoxes(rng, n);
        std::vector<uint32_t> ids = randomIds(rng, n);
        ProximityBvh bvh = buildProximityBvh(boxes, ids);
        std::vector<uint32_t> expected;
        for (uint32_t id : ids)
            if (!boxes[id].empty()) expected.push_back(id);
        std::sort(expected.begin(), expected.end());
        INFO("trial " << trial << " n " << n << " in tree " << expected.size());
        if (expected.empty()) {
            REQUIRE(bvh.nodes.size() == 1);
            CHECK(bvh.nodes[0].count == 0);
            CHECK(bvh.nodes[0].first == 0);
            CHECK(bvh.indices.empty());
            continue;
        }
        REQUIRE(bvh.nodes.size() == 2 * expected.size() - 1);
        Walk walk;
        walk.visits.assign(bvh.nodes.size(), 0);
        checkNode(bvh, boxes, 0, 0, walk);
        CHECK(std::all_of(walk.visits.begin(), walk.visits.end(), [](uint32_t v) { return v == 1; }));
        std::vector<uint32_t> sorted = bvh.indices;
        std::sort(sorted.begin(), sorted.end());
        CHECK(sorted == expected);
        CHECK(walk.depth == bvh.depth);
        CHECK(bvh.depth == ceilLog2(uint32_t(expected.size())));
    }
}

TEST_CASE("proximity BVH rejects bad ids and non-finite boxes", "[proximity]") {
    std::vector<Aabb> boxes = {Aabb{glm::vec3(0), glm::vec3(1)}, Aabb{glm::vec3(2), glm::vec3(3)}};
    CHECK_THROWS_AS(buildProximityBvh(boxes, {0, 2}), Error);
    CHECK_THROWS_AS(buildProximityBvh(boxes, {1, 1}), Error);
    boxes[1].hi.x = std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS(buildProximityBvh(boxes, {0, 1}), Error);
    boxes[1].hi.x = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_AS(buildProximityBvh(boxes, {0, 1}), Error);
    CHECK_NOTHROW(buildProximityBvh(boxes, {0}));
    ProximityBvh single = buildProximityBvh(boxes, {0});
    REQUIRE(single.nodes.size() == 1);
    CHECK(single.nodes[0].count == 1);
    CHECK(single.depth == 0);
}

TEST_CASE("box distance: the gap when apart, minus the penetration depth when overlapping", "[proximity]") {
    auto box = [](glm::vec3 lo, glm::vec3 hi) { return toGpuBox(Aabb{lo, hi}); };
    gpu::GpuBox a = box(glm::vec3(0), glm::vec3(1));
    CHECK(gpu::proximityBoxDistance(a, box(glm::vec3(3, 0, 0), glm::vec3(4, 1, 1))) == 2.0f);
    CHECK(gpu::proximityBoxDistance(a, box(glm::vec3(4, 5, 0), glm::vec3(5, 6, 1))) == 5.0f); // gap (3, 4, 0)
    CHECK(gpu::proximityBoxDistance(a, box(glm::vec3(1, 0, 0), glm::vec3(2, 1, 1))) == 0.0f); // touching
    CHECK(gpu::proximityBoxDistance(a, box(glm::vec3(0.75f, 0, 0), glm::vec3(2, 1, 1))) == -0.25f);
    CHECK(gpu::proximityBoxDistance(a, a) == -1.0f);
    // A small box deep inside: pushing it out takes its distance to the nearest face plus its size.
    CHECK(std::fabs(gpu::proximityBoxDistance(a, box(glm::vec3(0.3f), glm::vec3(0.4f))) + 0.4f) < 1e-6f);
    Rng rng(12);
    for (int i = 0; i < 1000; ++i) {
        glm::vec3 c1 = randomVec(rng, -2, 2), c2 = randomVec(rng, -2, 2), h1 = randomVec(rng, 0, 1), h2 = randomVec(rng, 0, 1);
        gpu::GpuBox p = box(c1 - h1, c1 + h1), q = box(c2 - h2, c2 + h2);
        float d = gpu::proximityBoxDistance(p, q);
        CHECK(std::fabs(d - gpu::proximityBoxDistance(q, p)) < 1e-6f);
        CHECK((d <= 0.0f) == overlaps(p, q));
    }
}

TEST_CASE("gatherContributors equals brute force on thousands of random scenes", "[proximity]") {
    Rng rng(13);
    uint64_t queries = 0, overflowed = 0, full = 0;
    for (int scene = 0; scene < 2000; ++scene) {
        uint32_t n = below(rng, 201);
        std::vector<Aabb> boxes = randomBoxes(rng, n);
        std::vector<uint32_t> ids = randomIds(rng, n);
        CpuSdfData data = dataOf(boxes, ids);
        CpuSdfData::Bind bind(data);
        for (uint32_t q = 0; q < n; ++q) {
            gpu::ContributorList got = gpu::gatherContributors(q);
            gpu::ContributorList want = bruteForce(q, data.instanceBounds, ids);
            INFO("scene " << scene << " n " << n << " query " << q);
            REQUIRE(got.count == want.count);
            REQUIRE(got.overflow == want.overflow);
            for (uint32_t k = 0; k < want.count; ++k) REQUIRE(got.ids[k] == want.ids[k]);
            ++queries;
            overflowed += got.overflow;
            full += got.count == gpu::MAX_BLEND_CONTRIBUTORS;
        }
    }
    INFO(queries << " queries, " << overflowed << " past the cap, " << full << " full lists");
    CHECK(overflowed > 5000);
    CHECK(queries - overflowed > 5000);
}

TEST_CASE("past the cap the nearest boxes are kept, ties by lower index, listed by index", "[proximity]") {
    // Query 5 is the unit cube; instance j is the unit cube shifted by offset[j] along x, so its
    // distance is |offset| - 1 (deeper overlap = smaller). Instances 0 and 13 are out of reach.
    const float offset[14] = {3.0f, 0.5f, 0.1f, 0.5f, 0.9f, 0.0f, 0.2f, -0.1f, 0.7f, -0.5f, 0.3f, 0.95f, 0.05f, -2.0f};
    std::vector<Aabb> boxes;
    for (float dx : offset) boxes.push_back(Aabb{glm::vec3(dx, 0, 0), glm::vec3(dx + 1, 1, 1)});
    std::vector<uint32_t> ids(14);
    std::iota(ids.begin(), ids.end(), 0u);
    CpuSdfData data = dataOf(boxes, ids);
    CpuSdfData::Bind bind(data);
    gpu::ContributorList list = gpu::gatherContributors(5);
    // Overlapping others by |offset|: 12 (0.05), 2 and 7 (0.1), 6 (0.2), 10 (0.3), then 1, 3 and 9
    // tie at 0.5: 1 and 3 win on index, 9 is dropped along with 8, 4 and 11.
    const uint32_t expected[] = {5, 1, 2, 3, 6, 7, 10, 12};
    REQUIRE(list.count == 8);
    CHECK(list.overflow == 1);
    for (uint32_t k = 0; k < 8; ++k) CHECK(list.ids[k] == expected[k]);
    gpu::ContributorList far = gpu::gatherContributors(0); // touches nothing
    CHECK(far.count == 1);
    CHECK(far.overflow == 0);
    CHECK(far.ids[0] == 0);
}

TEST_CASE("the querying instance comes first even outside the tree or with an empty box", "[proximity]") {
    std::vector<Aabb> boxes = {Aabb{glm::vec3(0), glm::vec3(1)}, Aabb{glm::vec3(0.5f), glm::vec3(2)}, Aabb{},
                               Aabb{glm::vec3(0.9f), glm::vec3(1.5f)}};
    CpuSdfData data = dataOf(boxes, {1, 2, 3}); // instance 0 is not in the tree
    CpuSdfData::Bind bind(data);
    gpu::ContributorList list = gpu::gatherContributors(0);
    REQUIRE(list.count == 3);
    CHECK(list.ids[0] == 0);
    CHECK(list.ids[1] == 1);
    CHECK(list.ids[2] == 3);
    gpu::ContributorList empty = gpu::gatherContributors(2);
    CHECK(empty.count == 1);
    CHECK(empty.ids[0] == 2);
    CpuSdfData none = dataOf(boxes, {});
    CpuSdfData::Bind bindNone(none);
    gpu::ContributorList alone = gpu::gatherContributors(1);
    CHECK(alone.count == 1);
    CHECK(alone.ids[0] == 1);
}
