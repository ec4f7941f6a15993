#include "frame/brick_pool.h"

#include "core/error.h"
#include "frame/resource_budget.h"

#include <algorithm>
#include <cmath>

namespace meldrt {

void BrickPoolSizer::setEstimate(double wordsPerRefresh) {
    wordsPerWork_ = std::max(1.0, wordsPerRefresh);
    wordsPerAppend_ = std::max(1.0, wordsPerRefresh);
}

uint64_t BrickPoolSizer::estimate(const BrickPlan& plan) const {
    if (plan.work.empty()) return 0;
    if (plan.allRefreshed) return uint64_t(std::ceil(double(plan.work.size()) * wordsPerWork_ * 1.125)) + 1024;
    // A slot allocated this frame appends all its blocks; the others only when they outgrow
    // theirs, which scatters more from frame to frame: a wider margin.
    uint32_t fresh = std::min<uint32_t>(plan.newSlots, uint32_t(plan.work.size()));
    return uint64_t(std::ceil(double(fresh) * wordsPerWork_ * 1.125 +
                              double(plan.work.size() - fresh) * wordsPerAppend_ * 1.5)) + 1024;
}

bool BrickPoolSizer::holds(const BrickPlan& plan) const {
    return plan.allRefreshed || used_ + estimate(plan) <= capacity_;
}

BrickPoolSizer::Frame BrickPoolSizer::prepare(const BrickPlan& plan) {
    rewritesAll_ = plan.allRefreshed;
    newSlots_ = std::min<uint32_t>(plan.newSlots, uint32_t(plan.work.size()));
    start_ = plan.allRefreshed ? gpu::BRICK_POOL_FIRST_WORD : std::max(used_, gpu::BRICK_POOL_FIRST_WORD);
    uint64_t est = estimate(plan);
    uint64_t need = uint64_t(start_) + est;
    // Room for the appends of the next frames, from the last appending frame's (at most half
    // the rewrite: compactions then cost at most twice the refreshes between them).
    if (plan.allRefreshed && appends_) need += std::min<uint64_t>(est / 2, uint64_t(kAppendFrames * lastAppendWords_));
    bool grow = need > capacity_;
    bool shrink = plan.allRefreshed && capacity_ > 2 * need + 65536;
    Frame f;
    f.replace = grow || shrink || capacity_ == 0;
    if (f.replace) {
        if (need > limit_)
            throw ResourceError("", "instances",
                                "Hybrid-B needs a brick pool of " + formatBytes(need * sizeof(uint32_t)) + ", more than " +
                                    limitName_ + " holds");
        // Only a frame that rewrites every slot replaces a pool in use: an appending frame is
        // uploaded only when it holds (holds()), so its need is within the capacity. Replacing
        // a pool under slots that keep their blocks would lose them.
        if (!plan.allRefreshed && capacity_ > 0 && start_ > gpu::BRICK_POOL_FIRST_WORD)
            throw Error("Hybrid-B: an appending frame would replace the brick pool (internal error)");
        capacity_ = uint32_t(need);
    }
    // An appending frame's pool already holds its words in use and size (finish).
    f.writeHead = f.replace || plan.allRefreshed;
    f.head[0] = start_;
    f.head[1] = capacity_;
    return f;
}

bool BrickPoolSizer::finish(uint32_t work, uint32_t wordsInUse) {
    if (work == 0) { // nothing allocated: the words in use are the start
        used_ = start_;
        return true;
    }
    if (wordsInUse >= start_) {
        double perWork = std::max(1.0, double(wordsInUse - start_) / double(work));
        if (!rewritesAll_) {
            // Per refresh of a slot that had blocks: the new slots' share taken out.
            double others = double(wordsInUse - start_) - double(newSlots_) * wordsPerWork_;
            perWork = std::max(1.0, others / std::max(1.0, double(work - std::min(work, newSlots_))));
            // Appends scatter from frame to frame (1-9 words a refresh on the animated bench
            // grid): the estimate follows a rise at once and a fall slowly, since a frame that
            // outgrows its pool is redone, which costs more than compacting.
            wordsPerAppend_ = std::max(perWork, 0.9 * wordsPerAppend_);
            lastAppendWords_ = double(wordsInUse - start_);
        } else {
            wordsPerWork_ = perWork;
        }
    }
    bool fits = wordsInUse <= capacity_;
    used_ = fits ? wordsInUse : start_;
    return fits;
}

} // namespace meldrt
