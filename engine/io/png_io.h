// 8-bit sRGB PNG output (previews, diff images, contact sheets) and read-back for tests.
#pragma once

#include "io/aov_image.h"

#include <cstdint>
#include <filesystem>
#include <vector>

namespace meldrt {

// Encodes one linear value: clamp to [0,1] (NaN -> 0), then the exact piecewise sRGB transfer
// function (IEC 61966-2-1), rounded to nearest. No exposure or tone curve is applied, so a
// preview shows exactly what the EXR holds, clipped.
uint8_t linearToSrgb8(float linear);

// Row-major RGB8 preview of the colour channels (alpha is ignored: the renderer already shades
// misses with the background colour).
std::vector<uint8_t> srgbPreviewRgb8(const AovImage& image);

// Writes srgbPreviewRgb8(image) as a PNG tagged sRGB. Temp file + rename, throws meldrt::Error.
void writePng(const std::filesystem::path& file, const AovImage& image);

// Writes row-major 8-bit RGB data (rgb.size() == width * height * 3, top row first) as an sRGB
// PNG. Temp file + rename like writeExr; throws meldrt::Error.
void writePngRgb8(const std::filesystem::path& file, uint32_t width, uint32_t height,
                  const std::vector<uint8_t>& rgb);

// Reads any PNG as 8-bit sRGB RGB (libpng converts bit depth and gamma; alpha is composited on
// black). Throws InputError(file, "", message) on a missing or damaged file.
std::vector<uint8_t> readPngRgb8(const std::filesystem::path& file, uint32_t& width, uint32_t& height);

} // namespace meldrt
