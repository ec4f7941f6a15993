// A strided parallel loop over independent items, for per-frame CPU work (blend-region tests).
#pragma once

#include <algorithm>
#include <cstdint>
#include <exception>
#include <thread>
#include <vector>

namespace meldrt {

// Threads parallelFor uses: the hardware threads, at most 8.
inline unsigned parallelWorkers() { return std::max(1u, std::min(8u, std::thread::hardware_concurrency())); }

// Calls f(worker, i) for every i in [begin, end): worker w < parallelWorkers() takes
// begin + w, begin + w + workers, ... on its own thread (worker 0 on the caller's). Rethrows
// the first failed worker's exception after all have finished.
template <class F> void parallelFor(uint32_t begin, uint32_t end, F&& f) {
    const unsigned workers = parallelWorkers();
    std::vector<std::exception_ptr> errors(workers);
    auto work = [&](unsigned w) {
        try {
            for (uint64_t i = uint64_t(begin) + w; i < end; i += workers) f(w, uint32_t(i));
        } catch (...) {
            errors[w] = std::current_exception();
        }
    };
    std::vector<std::thread> threads;
    for (unsigned w = 1; w < workers; ++w) threads.emplace_back(work, w);
    work(0);
    for (auto& t : threads) t.join();
    for (auto& err : errors)
        if (err) std::rethrow_exception(err);
}

} // namespace meldrt
