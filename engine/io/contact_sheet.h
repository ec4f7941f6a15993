// Labelled PNG contact sheets: several rendered passes (triangle-only, SDF, composite, ...) side
// by side with captions, like a figure in a paper, for comparing pipelines at a glance.
#pragma once

#include "io/aov_image.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace meldrt {

struct SheetTile {
    std::string label;
    const AovImage* image; // not owned; must outlive the call
};

// Layout, in sheet pixels. Every cell is as large as the largest tile plus its caption bar; a
// tile sits at the top-left of its cell, its caption bar directly above it, as wide as the tile.
inline constexpr uint32_t kSheetGutter = 4;           // around and between cells
inline constexpr uint32_t kCaptionWideTile = 200;     // tiles at least this wide get scale-2 text
inline constexpr int kCaptionPadding = 2;             // font pixels around the text in the bar
inline constexpr uint8_t kSheetBackground[3] = {96, 96, 96};
inline constexpr uint8_t kCaptionBackground[3] = {24, 24, 24};
inline constexpr uint8_t kCaptionText[3] = {235, 235, 235};

// Caption text scale for a tile of this width (1 or 2).
int captionScale(uint32_t tileWidth);

// Caption bar height for the sheet: sized for the largest text scale any tile uses, so that all
// images in a row start at the same height.
uint32_t captionBarHeight(const std::vector<SheetTile>& tiles);

// Composes the sheet as row-major RGB8 (top row first) and returns its size in width/height.
// Tiles fill rows left to right, min(columns, tiles.size()) columns wide, so a sheet of fewer
// tiles than columns has no empty cells. Images are their srgbPreviewRgb8 previews; labels too
// wide for the tile end in "...". Throws meldrt::Error on no tiles, columns == 0, a null image,
// an empty image, a pixel count that does not match width x height, or a sheet too large.
std::vector<uint8_t> composeContactSheet(const std::vector<SheetTile>& tiles, uint32_t columns,
                                         uint32_t& width, uint32_t& height);

// composeContactSheet written as an sRGB PNG (temp file + rename, the directory must exist).
void writeContactSheet(const std::filesystem::path& file, const std::vector<SheetTile>& tiles,
                       uint32_t columns);

} // namespace meldrt
