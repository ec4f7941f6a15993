// Contact sheet composition: validate every tile first (so a bad tile fails before any work),
// then paint background, caption bars, text and previews into one RGB8 buffer.
#include "io/contact_sheet.h"

#include "core/error.h"
#include "io/bitmap_font.h"
#include "io/exr_io.h"
#include "io/png_io.h"

#include <algorithm>

namespace meldrt {
namespace {

std::string tileName(const std::vector<SheetTile>& tiles, size_t i) {
    return "contact sheet: tile " + std::to_string(i) + " (\"" + tiles[i].label + "\")";
}

void validateTiles(const std::vector<SheetTile>& tiles, uint32_t columns) {
    if (tiles.empty()) throw Error("contact sheet: no tiles");
    if (columns == 0) throw Error("contact sheet: columns must be at least 1");
    for (size_t i = 0; i < tiles.size(); ++i) {
        const AovImage* image = tiles[i].image;
        if (!image) throw Error(tileName(tiles, i) + ": no image");
        if (image->width == 0 || image->height == 0) throw Error(tileName(tiles, i) + ": empty image");
        if (image->pixels.size() != size_t(image->width) * image->height)
            throw Error(tileName(tiles, i) + ": pixel count " + std::to_string(image->pixels.size()) +
                        " does not match " + std::to_string(image->width) + "x" + std::to_string(image->height));
    }
}

struct Layout {
    uint32_t columns, rows;
    uint32_t cellWidth, cellHeight, barHeight;
    uint32_t width, height;

    uint32_t cellX(size_t i) const { return kSheetGutter + uint32_t(i % columns) * (cellWidth + kSheetGutter); }
    uint32_t cellY(size_t i) const { return kSheetGutter + uint32_t(i / columns) * (cellHeight + kSheetGutter); }
};

Layout computeLayout(const std::vector<SheetTile>& tiles, uint32_t columns) {
    Layout l{};
    l.columns = uint32_t(std::min<size_t>(columns, tiles.size()));
    l.rows = uint32_t((tiles.size() + l.columns - 1) / l.columns);
    uint32_t maxHeight = 0;
    for (const SheetTile& t : tiles) {
        l.cellWidth = std::max(l.cellWidth, t.image->width);
        maxHeight = std::max(maxHeight, t.image->height);
    }
    l.barHeight = captionBarHeight(tiles);
    // 64-bit first: huge tiles or many of them must fail cleanly, not wrap.
    const uint64_t cellHeight = uint64_t(maxHeight) + l.barHeight;
    const uint64_t w = kSheetGutter + uint64_t(l.columns) * (uint64_t(l.cellWidth) + kSheetGutter);
    const uint64_t h = kSheetGutter + uint64_t(l.rows) * (cellHeight + kSheetGutter);
    if (w * h > kMaxReadPixels)
        throw Error("contact sheet: " + std::to_string(w) + "x" + std::to_string(h) + " sheet is too large");
    l.cellHeight = uint32_t(cellHeight);
    l.width = uint32_t(w);
    l.height = uint32_t(h);
    return l;
}

void fillRect(std::vector<uint8_t>& rgb, uint32_t sheetWidth, uint32_t x0, uint32_t y0, uint32_t w, uint32_t h,
              const uint8_t colour[3]) {
    for (uint32_t y = y0; y < y0 + h; ++y)
        for (uint32_t x = x0; x < x0 + w; ++x)
            std::copy(colour, colour + 3, rgb.begin() + (size_t(y) * sheetWidth + x) * 3);
}

void blitPreview(std::vector<uint8_t>& rgb, uint32_t sheetWidth, uint32_t x0, uint32_t y0, const AovImage& image) {
    const std::vector<uint8_t> preview = srgbPreviewRgb8(image);
    const size_t rowBytes = size_t(image.width) * 3;
    for (uint32_t y = 0; y < image.height; ++y)
        std::copy_n(preview.begin() + y * rowBytes, rowBytes, rgb.begin() + (size_t(y0 + y) * sheetWidth + x0) * 3);
}

void drawCaption(std::vector<uint8_t>& rgb, const Layout& l, uint32_t x0, uint32_t y0, const SheetTile& tile) {
    const uint32_t tileWidth = tile.image->width;
    fillRect(rgb, l.width, x0, y0, tileWidth, l.barHeight, kCaptionBackground);
    const int scale = captionScale(tileWidth);
    const uint32_t pad = uint32_t(kCaptionPadding * scale);
    const uint32_t room = tileWidth > 2 * pad ? tileWidth - 2 * pad : 0;
    const std::string text = fitText(tile.label, room, scale);
    // Centred vertically, so scale-1 text in a bar sized for scale 2 does not hug the top.
    const uint32_t textY = y0 + (l.barHeight - uint32_t(kGlyphHeight * scale)) / 2;
    drawText(rgb, l.width, l.height, int(x0 + pad), int(textY), text, scale, kCaptionText[0], kCaptionText[1],
             kCaptionText[2]);
}

} // namespace

int captionScale(uint32_t tileWidth) { return tileWidth >= kCaptionWideTile ? 2 : 1; }

uint32_t captionBarHeight(const std::vector<SheetTile>& tiles) {
    int scale = 1;
    for (const SheetTile& t : tiles)
        if (t.image) scale = std::max(scale, captionScale(t.image->width));
    return uint32_t((kGlyphHeight + 2 * kCaptionPadding) * scale);
}

std::vector<uint8_t> composeContactSheet(const std::vector<SheetTile>& tiles, uint32_t columns, uint32_t& width,
                                         uint32_t& height) {
    validateTiles(tiles, columns);
    const Layout l = computeLayout(tiles, columns);
    std::vector<uint8_t> rgb(size_t(l.width) * l.height * 3);
    fillRect(rgb, l.width, 0, 0, l.width, l.height, kSheetBackground);
    for (size_t i = 0; i < tiles.size(); ++i) {
        drawCaption(rgb, l, l.cellX(i), l.cellY(i), tiles[i]);
        blitPreview(rgb, l.width, l.cellX(i), l.cellY(i) + l.barHeight, *tiles[i].image);
    }
    width = l.width;
    height = l.height;
    return rgb;
}

void writeContactSheet(const std::filesystem::path& file, const std::vector<SheetTile>& tiles, uint32_t columns) {
    uint32_t width = 0, height = 0;
    std::vector<uint8_t> rgb;
    try {
        rgb = composeContactSheet(tiles, columns, width, height);
    } catch (const Error& e) {
        throw Error(file.string() + ": " + e.what());
    }
    writePngRgb8(file, width, height, rgb);
}

} // namespace meldrt
