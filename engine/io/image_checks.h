// Automated looks at rendered frames: dark specks on continuous surfaces (self-shadowing, seams)
// and which pixels a frame shadows. Used by the image tests and the bench's quality table.
#pragma once

#include "io/aov_image.h"

#include <cstdint>
#include <filesystem>
#include <vector>

namespace meldrt {

// Linear luminance of a pixel's colour (Rec. 709 weights).
float pixelLuminance(const gpu::PixelAov& px);

struct SpeckOptions {
    float depthRelative = 0.01f; // neighbours' Z within this fraction of the pixel's Z ...
    float normalDegrees = 20.0f; // ... and normals within this angle: a continuous surface
    float darkRatio = 0.6f;      // a speck is darker than this times its neighbours' median ...
    uint32_t maxDarkNeighbours = 2; // ... at most this many of its 8 neighbours are as dark, and
                                    // none of the 16 pixels two away: an isolated dot of up to 3
                                    // pixels. A shadow's edge, even the tip of a thin sliver or a
                                    // stair step, has dark pixels next to it or two away.
    float minMedian = 1e-3f;     // neighbourhoods darker than this are not judged (black areas)
};

// Per pixel (row-major): 0 not judged, 1 judged, 2 a dark speck. Judged: it and its 8 neighbours
// hit a continuous surface (options' Z and normal limits). A speck: its luminance is below
// darkRatio times the median of its neighbours', at most maxDarkNeighbours neighbours are below
// that level too, and no pixel two away is. Pixels within 2 of the border are not judged.
// Throws meldrt::Error on a malformed image.
std::vector<uint8_t> speckMask(const AovImage& image, const SpeckOptions& options = {});

struct SpeckReport {
    uint64_t surfacePixels = 0; // pixels with a continuous surface around them (the ones judged)
    uint64_t specks = 0;        // specks of the image that the baseline does not have
    std::vector<uint32_t> pixels; // their indices (y * width + x), in scan order
};

// The specks of `image` that none of `baselines` has at that pixel or next to it. For a hybrid
// composite the baselines are the frame's triangle pass and its SDF-only pass: a dot that
// neither surface has is one the composition added (a self-shadowed seam), while the stair-step
// tips of a shadow's edge that the blended surface casts in both are not. Throws meldrt::Error
// when a size differs.
SpeckReport findSpecks(const AovImage& image, const std::vector<const AovImage*>& baselines,
                       const SpeckOptions& options = {});

// The image's sRGB preview with every reported speck painted red. Throws meldrt::Error.
void writeSpeckPng(const std::filesystem::path& file, const AovImage& image, const SpeckReport& report);

// Whether the light reaches a lit-in-`lit` pixel in `image`: shadowed when its luminance is below
// `ratio` times the luminance of the same pixel in `lit` (a frame that lights it; with ambient
// 0.15 a shadowed surface keeps about 0.15 / (ambient + direct) of its lit value).
bool shadowedRelativeTo(const gpu::PixelAov& image, const gpu::PixelAov& lit, float ratio = 0.6f);

} // namespace meldrt
