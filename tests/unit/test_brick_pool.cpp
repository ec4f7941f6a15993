// Hybrid-B brick-pool sizing (frame/brick_pool.h), frame by frame, against a model of the update
// pass: each refresh takes some pool words after the words in use.
#include "core/error.h"
#include "frame/brick_pool.h"

#include <catch2/catch_test_macros.hpp>

#include <cmath>
#include <string>

using namespace meldrt;

namespace {

BrickPlan planOf(uint32_t refreshes, bool allRefreshed, uint32_t newSlots = 0) {
    BrickPlan p;
    p.work.resize(refreshes);
    p.allRefreshed = allRefreshed;
    p.newSlots = newSlots;
    return p;
}

// One frame as the renderer runs it: prepare, then the update appends `words` after the start.
struct Run {
    BrickPoolSizer::Frame frame;
    bool fits = false;
};
Run runFrame(BrickPoolSizer& s, const BrickPlan& plan, uint32_t words) {
    Run r;
    r.frame = s.prepare(plan);
    r.fits = s.finish(uint32_t(plan.work.size()), s.start() + words);
    return r;
}

} // namespace

TEST_CASE("brick pool: a frame that rewrites every slot starts the pool afresh, sized from the last such frame",
          "[bricks][brick-pool]") {
    BrickPoolSizer s;
    BrickPlan all = planOf(100, true);
    // First frame: the guess of 80 words a refresh, an eighth and 1024 words more.
    uint64_t first = uint64_t(std::ceil(100 * 80.0 * 1.125)) + 1024;
    CHECK(s.estimate(all) == first);
    Run r = runFrame(s, all, 100 * 40);
    CHECK(r.frame.replace);
    CHECK(r.frame.writeHead);
    CHECK(r.frame.head[0] == gpu::BRICK_POOL_FIRST_WORD);
    CHECK(r.frame.head[1] == s.capacity());
    CHECK(s.capacity() == gpu::BRICK_POOL_FIRST_WORD + first);
    CHECK(r.fits);
    CHECK(s.used() == gpu::BRICK_POOL_FIRST_WORD + 4000);
    // The next estimate follows the 40 words a refresh measured.
    CHECK(s.estimate(all) == uint64_t(std::ceil(100 * 40.0 * 1.125)) + 1024);
    // A rewrite much smaller than the pool shrinks it; one close to it keeps it.
    uint32_t before = s.capacity();
    r = runFrame(s, planOf(90, true), 90 * 40);
    CHECK_FALSE(r.frame.replace);
    CHECK(s.capacity() == before);
    r = runFrame(s, planOf(2000, true), 2000 * 40);
    CHECK(r.frame.replace); // grows
    uint32_t big = s.capacity();
    r = runFrame(s, planOf(10, true), 10 * 40);
    CHECK(r.frame.replace); // shrinks
    CHECK(s.capacity() < big / 10);
}

TEST_CASE("brick pool: appending frames keep the pool until it no longer holds them; a frame that ran out is redone",
          "[bricks][brick-pool]") {
    BrickPoolSizer s;
    runFrame(s, planOf(1000, true), 1000 * 80);
    uint32_t capacity = s.capacity();
    uint32_t used = s.used();
    // An appending frame: its words follow the words in use, the pool and its head stay.
    BrickPlan append = planOf(10, false);
    REQUIRE(s.holds(append));
    Run r = runFrame(s, append, 10 * 5);
    CHECK_FALSE(r.frame.replace);
    CHECK_FALSE(r.frame.writeHead);
    CHECK(r.frame.head[0] == used);
    CHECK(r.fits);
    CHECK(s.used() == used + 50);
    CHECK(s.capacity() == capacity);
    // Appends that fill it: holds() says compact (the renderer replans every slot refreshed).
    BrickPlan huge = planOf(100000, false);
    CHECK_FALSE(s.holds(huge));
    // An update that ran past the capacity after all: not fitted, the words in use stay at the
    // start for the redo.
    BrickPlan small = planOf(1, false);
    REQUIRE(s.holds(small));
    r = runFrame(s, small, s.capacity()); // far more than the pool has left
    CHECK_FALSE(r.fits);
    CHECK(s.used() == s.start());
    // Replacing a pool under slots that keep their blocks would lose them: never silently.
    CHECK_THROWS_AS(s.prepare(huge), Error);
}

TEST_CASE("brick pool: after a compaction forced by a full pool, the rewrite leaves room for appends",
          "[bricks][brick-pool]") {
    BrickPoolSizer tight, roomy;
    for (BrickPoolSizer* s : {&tight, &roomy}) {
        runFrame(*s, planOf(1000, true), 1000 * 80);
        runFrame(*s, planOf(500, false), 500 * 20); // appends 10000 words
    }
    tight.noteRewrite(false);
    roomy.noteRewrite(true);
    BrickPlan all = planOf(1000, true);
    runFrame(tight, all, 1000 * 80);
    runFrame(roomy, all, 1000 * 80);
    // Room for kAppendFrames of the last frame's appends (at most half the rewrite's estimate).
    uint64_t estimate = uint64_t(std::ceil(1000 * 80.0 * 1.125)) + 1024;
    CHECK(tight.capacity() == gpu::BRICK_POOL_FIRST_WORD + estimate);
    CHECK(roomy.capacity() ==
          gpu::BRICK_POOL_FIRST_WORD + estimate + std::min<uint64_t>(estimate / 2, uint64_t(BrickPoolSizer::kAppendFrames * 10000)));
}

TEST_CASE("brick pool: a pool past the limit is a ResourceError naming the instances and the limit",
          "[bricks][brick-pool]") {
    BrickPoolSizer s;
    s.setLimit(100000, "the device-memory budget (400 KiB)");
    runFrame(s, planOf(10, true), 10 * 80);
    try {
        s.prepare(planOf(100000, true));
        FAIL("no ResourceError");
    } catch (const ResourceError& e) {
        CHECK(e.field() == "instances");
        CHECK(std::string(e.what()).find("the device-memory budget (400 KiB)") != std::string::npos);
    }
}
