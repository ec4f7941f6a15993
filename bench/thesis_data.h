// The thesis's own figures, for side-by-side comparison. Copied by hand from the appendix
// "8.1 Complete Test Results" of /work/shared/reference/hybrid-sdf-thesis.txt (tables "Frame
// Times" and "Memory Consumption"; RTX 5080 Laptop GPU, 500 frames after a 10 s warm-up;
// memory in KB). The thesis has no triangle-only row and one Hybrid-B scheme (every brick
// updated every frame), which we compare with our Hybrid-B full update.
#pragma once

#include <cstdint>

namespace meldrt::bench::thesis {

enum class ThesisMethod { SdfOnly, HybridA, HybridB };

struct FrameRow {
    uint32_t count;
    ThesisMethod method;
    double avgMs, minMs, maxMs, fps;
};

inline constexpr FrameRow kFrameTimes[] = {
    {2, ThesisMethod::SdfOnly, 0.7, 0.29, 1.61, 1436.33},  {2, ThesisMethod::HybridA, 0.7, 0.44, 1.76, 1428.64},
    {2, ThesisMethod::HybridB, 0.55, 0.29, 1.32, 1832.27}, {4, ThesisMethod::SdfOnly, 1.39, 0.94, 1.39, 719.69},
    {4, ThesisMethod::HybridA, 1.04, 0.66, 1.04, 958.18},  {4, ThesisMethod::HybridB, 0.69, 0.29, 0.69, 1441.09},
    {8, ThesisMethod::SdfOnly, 2.33, 2.0, 2.64, 428.63},   {8, ThesisMethod::HybridA, 1.66, 1.23, 2.03, 603.07},
    {8, ThesisMethod::HybridB, 0.91, 0.64, 1.58, 1100.34}, {16, ThesisMethod::SdfOnly, 3.16, 2.55, 3.53, 316.31},
    {16, ThesisMethod::HybridA, 2.62, 2.08, 3.13, 381.03}, {16, ThesisMethod::HybridB, 1.39, 1.0, 2.34, 720.36},
    {32, ThesisMethod::SdfOnly, 3.65, 2.91, 4.1, 273.9},   {32, ThesisMethod::HybridA, 3.02, 2.41, 3.35, 331.62},
    {32, ThesisMethod::HybridB, 1.94, 1.62, 2.27, 515.43}, {64, ThesisMethod::SdfOnly, 4.86, 4.26, 5.84, 205.66},
    {64, ThesisMethod::HybridA, 3.88, 3.24, 4.37, 257.78}, {64, ThesisMethod::HybridB, 3.49, 3.21, 3.75, 286.89},
};

// KB per category, in the thesis's column order.
struct MemoryRow {
    uint32_t count;
    ThesisMethod method;
    double sdfInitial, sdfRecalculated, blasTlas, proximityBvh, vertexIndex, brickData;
};

inline constexpr MemoryRow kMemory[] = {
    {2, ThesisMethod::SdfOnly, 67100, 0, 3.45, 0.352, 0, 0},
    {2, ThesisMethod::HybridA, 1050, 0, 981.58, 0.352, 385, 0},
    {2, ThesisMethod::HybridB, 1050, 3.2, 986.32, 0.352, 385, 4.276},
    {4, ThesisMethod::SdfOnly, 67100, 0, 3.58, 0.8, 0, 0},
    {4, ThesisMethod::HybridA, 1050, 0, 981.84, 0.8, 385, 0},
    {4, ThesisMethod::HybridB, 1050, 6.4, 986.58, 0.8, 385, 8.56},
    {8, ThesisMethod::SdfOnly, 67100, 0, 3.84, 1.696, 0, 0},
    {8, ThesisMethod::HybridA, 1050, 0, 983.89, 1.696, 385, 0},
    {8, ThesisMethod::HybridB, 1050, 12.8, 988.63, 1.696, 385, 17.12},
    {16, ThesisMethod::SdfOnly, 67100, 0, 5.89, 3.492, 0, 0},
    {16, ThesisMethod::HybridA, 1050, 0, 986.96, 3.492, 385, 0},
    {16, ThesisMethod::HybridB, 1050, 25.6, 991.7, 3.492, 385, 34.25},
    {32, ThesisMethod::SdfOnly, 67100, 0, 8.96, 7.07, 0, 0},
    {32, ThesisMethod::HybridA, 1050, 0, 992.95, 7.07, 385, 0},
    {32, ThesisMethod::HybridB, 1050, 51.2, 997.69, 7.07, 385, 68.5},
    {64, ThesisMethod::SdfOnly, 67100, 0, 14.95, 14.25, 0, 0},
    {64, ThesisMethod::HybridA, 1050, 0, 1004.85, 14.25, 385, 0},
    {64, ThesisMethod::HybridB, 1050, 102.4, 1009.59, 14.25, 385, 137.4},
};

inline const FrameRow* findFrame(uint32_t count, ThesisMethod m) {
    for (const FrameRow& r : kFrameTimes)
        if (r.count == count && r.method == m) return &r;
    return nullptr;
}

inline const MemoryRow* findMemory(uint32_t count, ThesisMethod m) {
    for (const MemoryRow& r : kMemory)
        if (r.count == count && r.method == m) return &r;
    return nullptr;
}

inline double total(const MemoryRow& r) {
    return r.sdfInitial + r.sdfRecalculated + r.blasTlas + r.proximityBvh + r.vertexIndex + r.brickData;
}

} // namespace meldrt::bench::thesis
