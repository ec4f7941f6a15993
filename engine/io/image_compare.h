// Per-AOV comparison of two rendered frames (image regression tests, backend cross-checks) and
// a diff PNG to look at when a comparison fails.
#pragma once

#include "io/aov_image.h"

#include <cstdint>
#include <filesystem>
#include <string>

namespace meldrt {

// Statistics of one channel group. Diffs are absolute (depth too: its tolerance is relative, but
// the reported numbers are plain distances). A value compared against NaN or an infinity it does
// not equal differs by +inf, so maxAbsDiff/meanAbsDiff can be inf. NaN equals NaN.
struct ChannelStats {
    float maxAbsDiff = 0.0f;     // largest component difference
    double meanAbsDiff = 0.0;    // mean over all pixels and components of the group
    double failingFraction = 0.0; // failingPixels / pixel count
    uint64_t failingPixels = 0;  // pixels where any component exceeds the tolerance
};

struct ImageDiff {
    ChannelStats color, depth, normal, source;
    bool sizeMismatch = false; // then the stats are all zero and passes() is false
    uint32_t widthA = 0, heightA = 0, widthB = 0, heightB = 0;
};

struct CompareTolerance {
    float color = 1e-3f;  // absolute, per R, G, B, A
    float depth = 1e-3f;  // relative: |za - zb| / max(1, |za|, |zb|)
    float normal = 1e-3f; // absolute, per component
    float source = 1e-3f; // absolute
    double maxFailingFraction = 1e-3; // per group
};

// Throws meldrt::Error if either image's pixel count does not match its size.
ImageDiff compareAov(const AovImage& a, const AovImage& b, const CompareTolerance& tol = {});

// Same size and no group has more than tol.maxFailingFraction failing pixels.
bool passes(const ImageDiff& diff, const CompareTolerance& tol = {});

// One line per group ("color: max ..., mean ..., failing N px (F%)"), or the size mismatch.
std::string describe(const ImageDiff& diff);

// PNG of three panels side by side: a, b (sRGB previews) and a heatmap where red marks pixels
// failing in any group and grey is the colour difference scaled so the largest non-failing one
// is white. With differing sizes the panels are padded with black and the heatmap is red
// wherever only one image has a pixel. Throws meldrt::Error.
void writeDiffPng(const std::filesystem::path& file, const AovImage& a, const AovImage& b,
                  const CompareTolerance& tol = {});

} // namespace meldrt
