// Sizing of Hybrid-B's brick pool (gpu_types.h), frame by frame: the policy alone, no Vulkan,
// so that it is unit-tested (tests/unit/test_brick_pool.cpp); the renderer owns the buffer and
// does what prepare() decides.
//
// The update pass allocates each refreshed slot's stored texel blocks in the pool. A frame that
// rewrites every slot in use (BrickPlan::allRefreshed) starts the pool afresh, so the pool may be
// replaced without a copy and follows the regions down as well as up. Other frames keep some
// slots' blocks and append; the blocks their refreshes replace stay behind until a frame
// compacts the pool (the renderer replans it with every slot refreshed when holds() is false).
// The words a frame takes are known only after it ran: a frame that ran out of pool is redone
// (finish() returns false), so the estimates err high.
#pragma once

#include "frame/brick_schedule.h"

#include <cstdint>
#include <string>

namespace meldrt {

class BrickPoolSizer {
public:
    // Appending frames a pool sized at a compaction has room for (see prepare).
    static constexpr double kAppendFrames = 2.0;

    // What prepare() decided for this frame.
    struct Frame {
        bool replace = false;   // allocate a new pool of `capacity` words (its old contents are not needed)
        bool writeHead = false; // write pool words 0 and 1 (words in use, size) = head
        uint32_t head[2] = {0, 0};
    };

    // The most words the pool may take (device budget, largest buffer) and what sets that, for
    // the message.
    void setLimit(uint64_t words, std::string name) {
        limit_ = words;
        limitName_ = std::move(name);
    }
    // Overrides the first guess of pool words per refreshed slot (tests squeeze the pool with it).
    void setEstimate(double wordsPerRefresh);

    // Pool words this frame's refreshes are expected to take: the last frame's average per slot,
    // plus an eighth and a margin.
    uint64_t estimate(const BrickPlan& plan) const;
    // Whether the plan's refreshes fit after the words in use (false: compact, i.e. replan with
    // every slot refreshed).
    bool holds(const BrickPlan& plan) const;
    // A plan that rewrites every slot: forcedByFullPool when the renderer replanned it because
    // the pool did not hold the frame (later compactions then leave room for appends), false when
    // the frame rewrote every slot anyway (its pools stay tight).
    void noteRewrite(bool forcedByFullPool) { appends_ = forcedByFullPool; }
    // Sizes the pool for the frame. Throws ResourceError (field "instances") past the limit.
    Frame prepare(const BrickPlan& plan);
    // After the frame: wordsInUse is pool word 0 as the update left it (not read when work is 0).
    // False when the update ran out of pool (the slots that did not fit hold no root): redo it.
    bool finish(uint32_t work, uint32_t wordsInUse);

    uint32_t capacity() const { return capacity_; } // words of the pool buffer in use now
    uint32_t used() const { return used_; }         // words in use after the last frame
    uint32_t start() const { return start_; }       // words in use before this frame's update
    bool rewritesAll() const { return rewritesAll_; } // this frame starts the pool afresh

private:
    uint32_t capacity_ = 0;
    uint32_t used_ = 0;
    uint32_t start_ = 0;
    double wordsPerWork_ = 80.0; // pool words a refreshed slot took, last frame that rewrote all (a guess before)
    // Frames that keep some slots: pool words a refresh appended, last such frame. Most rewrite
    // their blocks in place (gpu_types.h), so the guess before is small.
    double wordsPerAppend_ = 8.0;
    double lastAppendWords_ = 0.0; // words the last such frame appended
    uint32_t newSlots_ = 0;        // this frame's refreshes into new slots
    bool rewritesAll_ = false;
    // Frames append and the last compaction was forced by a full pool: pools are then sized
    // with room for kAppendFrames frames of the last appending frame's appends, at most half the
    // words in use, so compactions cost at most twice the refreshes between them.
    bool appends_ = false;
    uint64_t limit_ = UINT64_MAX;
    std::string limitName_ = "the pool limit";
};

} // namespace meldrt
