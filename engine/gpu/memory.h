// Memory accounting by category: every GPU allocation is tagged, so the benchmark can report
// the thesis's memory table from real allocations.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace meldrt {

enum class MemoryCategory {
    SdfInitial, SdfRecalculated, AccelStructures, ProximityBvh, VertexIndex, BrickData, Images, Other, Count
};

const char* toString(MemoryCategory category);

struct MemoryStats {
    std::array<uint64_t, std::size_t(MemoryCategory::Count)> bytes{};      // live bytes
    std::array<uint64_t, std::size_t(MemoryCategory::Count)> peakBytes{};  // high-water mark

    void add(MemoryCategory c, uint64_t n) {
        bytes[std::size_t(c)] += n;
        if (bytes[std::size_t(c)] > peakBytes[std::size_t(c)]) peakBytes[std::size_t(c)] = bytes[std::size_t(c)];
    }
    void remove(MemoryCategory c, uint64_t n) { bytes[std::size_t(c)] -= n; }
};

} // namespace meldrt
