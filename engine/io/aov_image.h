// A rendered frame with all its AOVs, as read back from either backend.
#pragma once

#include "shared/gpu_types.h"

#include <cstdint>
#include <vector>

namespace meldrt {

struct AovImage {
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<gpu::PixelAov> pixels; // row-major, row 0 at the top

    gpu::PixelAov& at(uint32_t x, uint32_t y) { return pixels[size_t(y) * width + x]; }
    const gpu::PixelAov& at(uint32_t x, uint32_t y) const { return pixels[size_t(y) * width + x]; }
};

} // namespace meldrt
