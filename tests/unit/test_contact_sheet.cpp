// Contact sheet and bitmap font tests: layout, exact tile placement, captions that stay in their
// bar, clipped text drawing (run under ASan), glyph coverage, PNG round trip and error cases.
#include "core/error.h"
#include "io/bitmap_font.h"
#include "io/contact_sheet.h"
#include "io/png_io.h"

#include <catch2/catch_test_macros.hpp>
#include <catch2/matchers/catch_matchers_string.hpp>

#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <map>
#include <string>
#include <vector>

using namespace meldrt;
namespace fs = std::filesystem;
using Catch::Matchers::ContainsSubstring;

namespace {

using Rgb = std::array<uint8_t, 3>;

fs::path freshDir(const std::string& name) {
    fs::path dir = fs::path(MELDRT_TEST_TMP) / "contact_sheet" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

AovImage solidImage(uint32_t w, uint32_t h, float r, float g, float b) {
    AovImage image;
    image.width = w;
    image.height = h;
    image.pixels.resize(size_t(w) * h);
    for (gpu::PixelAov& p : image.pixels) p.color = {r, g, b, 1.0f};
    return image;
}

Rgb pixelAt(const std::vector<uint8_t>& rgb, uint32_t width, uint32_t x, uint32_t y) {
    const size_t i = (size_t(y) * width + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

Rgb rgbOf(const uint8_t c[3]) { return {c[0], c[1], c[2]}; }

// Number of pixels in [x0,x1) x [y0,y1) that have exactly `colour`.
size_t countColour(const std::vector<uint8_t>& rgb, uint32_t width, uint32_t x0, uint32_t y0, uint32_t x1,
                   uint32_t y1, Rgb colour) {
    size_t n = 0;
    for (uint32_t y = y0; y < y1; ++y)
        for (uint32_t x = x0; x < x1; ++x) n += pixelAt(rgb, width, x, y) == colour;
    return n;
}

// One glyph at scale 1 as a 5x7 ink mask.
std::vector<uint8_t> glyphMask(char c) {
    std::vector<uint8_t> rgb(size_t(kGlyphWidth) * kGlyphHeight * 3, 0);
    drawText(rgb, kGlyphWidth, kGlyphHeight, 0, 0, std::string(1, c), 1, 255, 255, 255);
    std::vector<uint8_t> mask;
    for (size_t i = 0; i < rgb.size(); i += 3) mask.push_back(rgb[i]);
    return mask;
}

const std::string kSupported = " ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.,:()/+%=^";

} // namespace

TEST_CASE("bitmap font: every supported glyph is distinct and not the placeholder", "[contact-sheet]") {
    const std::vector<uint8_t> placeholder = glyphMask('~');
    CHECK_FALSE(fontHasGlyph('~'));
    std::map<std::vector<uint8_t>, char> seen;
    for (char c : kSupported) {
        INFO("glyph '" << c << "'");
        CHECK(fontHasGlyph(c));
        const std::vector<uint8_t> mask = glyphMask(c);
        CHECK(mask != placeholder);
        const auto [previous, inserted] = seen.emplace(mask, c);
        INFO("same as '" << previous->second << "'");
        CHECK(inserted);
    }
    // Lower case (x included) is drawn with the upper-case glyphs, by design.
    for (char c = 'a'; c <= 'z'; ++c) {
        INFO("glyph '" << c << "'");
        CHECK(fontHasGlyph(c));
        CHECK(glyphMask(c) == glyphMask(char(c - 'a' + 'A')));
    }
    // Unknown bytes, including each byte of a UTF-8 sequence, show the box rather than nothing.
    for (char c : std::string("~@#\x01\xc3\xa9")) CHECK(glyphMask(c) == placeholder);
}

TEST_CASE("bitmap font: text width and fitting", "[contact-sheet]") {
    CHECK(textWidth("", 1) == 0);
    CHECK(textWidth("A", 1) == 5);
    CHECK(textWidth("AB", 1) == 11);
    CHECK(textWidth("AB", 2) == 22);
    CHECK_THROWS_AS(textWidth("A", 0), Error);
    CHECK(fitText("composite", 100, 1) == "composite");
    const std::string cut = fitText("a very long caption that does not fit", 60, 1);
    CHECK(cut == "a very...");
    CHECK(textWidth(cut, 1) <= 60);
    CHECK(textWidth(fitText("a very long caption that does not fit", 61, 2), 2) <= 61);
    CHECK(fitText("long label", 16, 1) == "");
    CHECK(fitText("long label", 17, 1) == "...");
}

TEST_CASE("bitmap font: text drawn partly off the image is clipped exactly", "[contact-sheet]") {
    // Reference: the same text drawn fully inside a large canvas, then cropped. Clipped drawing
    // into the small image must match the crop pixel for pixel (and ASan checks the writes).
    const uint32_t w = 23, h = 11, margin = 64;
    const std::string text = "CLIP 0123 ~";
    for (int scale : {1, 3}) {
        for (int y : {-20, -5, -1, 0, 4, 9, 30})
            for (int x : {-70, -13, -1, 0, 7, 20, 40}) {
                INFO("scale " << scale << " at " << x << "," << y);
                std::vector<uint8_t> small(size_t(w) * h * 3, 7);
                drawText(small, w, h, x, y, text, scale, 200, 100, 50);
                const uint32_t bw = w + 2 * margin * 2, bh = h + 2 * margin;
                std::vector<uint8_t> big(size_t(bw) * bh * 3, 7);
                drawText(big, bw, bh, x + int(2 * margin), y + int(margin), text, scale, 200, 100, 50);
                bool same = true;
                for (uint32_t yy = 0; yy < h; ++yy)
                    for (uint32_t xx = 0; xx < w; ++xx)
                        same = same && pixelAt(small, w, xx, yy) == pixelAt(big, bw, xx + 2 * margin, yy + margin);
                CHECK(same);
            }
    }
    // Extreme positions must neither overflow nor write anything.
    std::vector<uint8_t> rgb(size_t(w) * h * 3, 7);
    for (auto [x, y] : std::vector<std::pair<int, int>>{{INT_MIN, 0}, {INT_MAX, 0}, {0, INT_MIN}, {0, INT_MAX},
                                                       {INT_MIN, INT_MIN}, {INT_MAX - 3, INT_MAX - 3}})
        drawText(rgb, w, h, x, y, std::string(1000, 'W'), 1000, 1, 2, 3);
    CHECK(rgb == std::vector<uint8_t>(rgb.size(), 7));
    // A long string starting far left still appears where it reaches the image.
    drawText(rgb, w, h, -6 * 100, 0, std::string(200, 'H'), 1, 1, 2, 3);
    CHECK(rgb != std::vector<uint8_t>(rgb.size(), 7));
}

TEST_CASE("bitmap font: drawText rejects bad buffers and scales", "[contact-sheet]") {
    std::vector<uint8_t> rgb(10 * 10 * 3);
    CHECK_THROWS_AS(drawText(rgb, 10, 11, 0, 0, "A", 1, 0, 0, 0), Error);
    CHECK_THROWS_AS(drawText(rgb, 10, 10, 0, 0, "A", 0, 0, 0, 0), Error);
    std::vector<uint8_t> empty;
    CHECK_NOTHROW(drawText(empty, 0, 0, 0, 0, "A", 1, 0, 0, 0));
}

TEST_CASE("contact sheet: size for 1, 3 and 6 tiles in 3 columns", "[contact-sheet]") {
    const AovImage image = solidImage(40, 30, 1, 0, 0);
    const uint32_t bar = 11; // (7 + 2*2) * scale 1: tiles narrower than 200 px
    REQUIRE(captionBarHeight({{"a", &image}}) == bar);
    const uint32_t cellW = 40 + kSheetGutter, cellH = 30 + bar + kSheetGutter;
    for (auto [count, cols, rows] : std::vector<std::array<uint32_t, 3>>{{1, 1, 1}, {3, 3, 1}, {6, 3, 2}}) {
        INFO(count << " tiles");
        std::vector<SheetTile> tiles(count, SheetTile{"pass", &image});
        uint32_t w = 0, h = 0;
        const std::vector<uint8_t> rgb = composeContactSheet(tiles, 3, w, h);
        CHECK(w == kSheetGutter + cols * cellW);
        CHECK(h == kSheetGutter + rows * cellH);
        CHECK(rgb.size() == size_t(w) * h * 3);
    }
    // 4 tiles: a second row with one tile, the rest of it background.
    std::vector<SheetTile> four(4, SheetTile{"pass", &image});
    uint32_t w = 0, h = 0;
    const std::vector<uint8_t> rgb = composeContactSheet(four, 3, w, h);
    CHECK(w == 136);
    CHECK(h == 94);
    const uint32_t y1 = kSheetGutter + cellH;
    CHECK(countColour(rgb, w, kSheetGutter + cellW, y1, w, h, rgbOf(kSheetBackground)) ==
          size_t(w - kSheetGutter - cellW) * (h - y1));
}

TEST_CASE("contact sheet: each tile's pixels land at their offset, exactly", "[contact-sheet]") {
    // Linear 1 -> 255, 0 -> 0, 0.25 -> 137 under the sRGB transfer function.
    const std::vector<AovImage> images = {solidImage(40, 30, 1, 0, 0),    solidImage(40, 30, 0, 1, 0),
                                          solidImage(40, 30, 0, 0, 1),    solidImage(40, 30, 1, 1, 0),
                                          solidImage(40, 30, 0.25f, 0, 1), solidImage(40, 30, 0, 0.25f, 0.25f)};
    const std::vector<Rgb> expected = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {255, 255, 0}, {137, 0, 255}, {0, 137, 137}};
    std::vector<SheetTile> tiles;
    for (size_t i = 0; i < images.size(); ++i) tiles.push_back({"tile " + std::to_string(i), &images[i]});
    uint32_t w = 0, h = 0;
    const std::vector<uint8_t> rgb = composeContactSheet(tiles, 3, w, h);
    const uint32_t bar = captionBarHeight(tiles);
    size_t accounted = 0;
    for (size_t i = 0; i < tiles.size(); ++i) {
        INFO("tile " << i);
        const uint32_t x0 = kSheetGutter + uint32_t(i % 3) * (40 + kSheetGutter);
        const uint32_t y0 = kSheetGutter + uint32_t(i / 3) * (30 + bar + kSheetGutter);
        CHECK(countColour(rgb, w, x0, y0 + bar, x0 + 40, y0 + bar + 30, expected[i]) == 40 * 30);
        const size_t barBg = countColour(rgb, w, x0, y0, x0 + 40, y0 + bar, rgbOf(kCaptionBackground));
        const size_t ink = countColour(rgb, w, x0, y0, x0 + 40, y0 + bar, rgbOf(kCaptionText));
        CHECK(ink > 0);
        CHECK(barBg + ink == 40 * bar); // the bar holds nothing else
        accounted += 40 * 30 + 40 * bar;
    }
    // Everything outside tiles and bars is gutter background: no text spilled anywhere.
    CHECK(countColour(rgb, w, 0, 0, w, h, rgbOf(kSheetBackground)) == size_t(w) * h - accounted);
}

TEST_CASE("contact sheet: mixed tile sizes sit top-left in cells sized to the largest", "[contact-sheet]") {
    const AovImage big = solidImage(240, 100, 0, 0, 1);
    const AovImage small = solidImage(50, 20, 1, 0, 0);
    const AovImage tall = solidImage(30, 130, 0, 1, 0);
    const std::vector<SheetTile> tiles = {{"wide", &big}, {"small", &small}, {"tall", &tall}};
    const uint32_t bar = captionBarHeight(tiles);
    CHECK(bar == 22); // the 240 px tile uses scale 2
    uint32_t w = 0, h = 0;
    const std::vector<uint8_t> rgb = composeContactSheet(tiles, 2, w, h);
    const uint32_t cellW = 240, cellH = 130 + bar;
    CHECK(w == kSheetGutter + 2 * (cellW + kSheetGutter));
    CHECK(h == kSheetGutter + 2 * (cellH + kSheetGutter));
    const uint32_t x1 = kSheetGutter + cellW + kSheetGutter, y1 = kSheetGutter + cellH + kSheetGutter;
    CHECK(countColour(rgb, w, 4, 4 + bar, 4 + 240, 4 + bar + 100, {0, 0, 255}) == 240 * 100);
    CHECK(countColour(rgb, w, x1, 4 + bar, x1 + 50, 4 + bar + 20, {255, 0, 0}) == 50 * 20);
    CHECK(countColour(rgb, w, 4, y1 + bar, 4 + 30, y1 + bar + 130, {0, 255, 0}) == 30 * 130);
    // The small tile's cell beyond its bar and image is background.
    const Rgb bg = rgbOf(kSheetBackground);
    CHECK(countColour(rgb, w, x1 + 50, 4, x1 + cellW, 4 + cellH, bg) == size_t(cellW - 50) * cellH);
    CHECK(countColour(rgb, w, x1, 4 + bar + 20, x1 + 50, 4 + cellH, bg) == size_t(50) * (cellH - bar - 20));
    // Scale-2 text in the wide tile's bar: ink comes in 2x2 blocks, so at least 4x a scale-1 count.
    const size_t wideInk = countColour(rgb, w, 4, 4, 4 + 240, 4 + bar, rgbOf(kCaptionText));
    const size_t smallInk = countColour(rgb, w, x1, 4, x1 + 50, 4 + bar, rgbOf(kCaptionText));
    CHECK(smallInk > 0);
    CHECK(wideInk >= 4 * 10);
}

TEST_CASE("contact sheet: long labels are truncated inside their tile", "[contact-sheet]") {
    const AovImage image = solidImage(60, 20, 0, 0, 0);
    const std::vector<SheetTile> tiles = {{"an extremely long label for a narrow tile", &image}, {"ok", &image}};
    uint32_t w = 0, h = 0;
    const std::vector<uint8_t> rgb = composeContactSheet(tiles, 2, w, h);
    const uint32_t bar = captionBarHeight(tiles);
    const Rgb ink = rgbOf(kCaptionText);
    // Ink only between the padding columns of the first tile's bar; nothing in the gutter after it.
    const uint32_t pad = uint32_t(kCaptionPadding);
    CHECK(countColour(rgb, w, 4, 4, 4 + pad, 4 + bar, ink) == 0);
    CHECK(countColour(rgb, w, 4 + 60 - pad, 4, 4 + 60 + kSheetGutter, 4 + bar, ink) == 0);
    CHECK(countColour(rgb, w, 4 + pad, 4, 4 + 60 - pad, 4 + bar, ink) > 0);
    // 56 px of room at scale 1 holds 9 characters: six of the label, then "...".
    const std::string shown = fitText(tiles[0].label, 60 - 2 * pad, 1);
    CHECK(shown == "an ext...");
}

TEST_CASE("contact sheet: written PNG reads back with the same pixels", "[contact-sheet]") {
    const fs::path dir = freshDir("roundtrip");
    const AovImage a = solidImage(33, 17, 1, 0.25f, 0), b = solidImage(21, 25, 0, 0, 1);
    const std::vector<SheetTile> tiles = {{"A", &a}, {"b/c (2)", &b}, {"", &a}};
    uint32_t w = 0, h = 0;
    const std::vector<uint8_t> expected = composeContactSheet(tiles, 2, w, h);
    writeContactSheet(dir / "sheet.png", tiles, 2);
    uint32_t rw = 0, rh = 0;
    const std::vector<uint8_t> back = readPngRgb8(dir / "sheet.png", rw, rh);
    CHECK(rw == w);
    CHECK(rh == h);
    CHECK(back == expected);
    // No temporary file left next to it.
    size_t files = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
    CHECK(files == 1);
}

TEST_CASE("contact sheet: invalid input throws meldrt::Error", "[contact-sheet]") {
    const AovImage good = solidImage(8, 8, 1, 1, 1);
    AovImage mismatched = solidImage(8, 8, 1, 1, 1);
    mismatched.width = 9;
    const AovImage empty;
    uint32_t w = 0, h = 0;
    CHECK_THROWS_WITH(composeContactSheet({}, 3, w, h), ContainsSubstring("no tiles"));
    CHECK_THROWS_WITH(composeContactSheet({{"a", &good}}, 0, w, h), ContainsSubstring("columns"));
    CHECK_THROWS_WITH(composeContactSheet({{"a", &good}, {"sdf", nullptr}}, 2, w, h),
                      ContainsSubstring("tile 1 (\"sdf\"): no image"));
    CHECK_THROWS_WITH(composeContactSheet({{"bad", &mismatched}}, 1, w, h), ContainsSubstring("does not match 9x8"));
    CHECK_THROWS_WITH(composeContactSheet({{"e", &empty}}, 1, w, h), ContainsSubstring("empty image"));
    CHECK_NOTHROW(composeContactSheet({{"a", &good}}, 1, w, h));
    const fs::path dir = freshDir("errors");
    CHECK_THROWS_WITH(writeContactSheet(dir / "x.png", {}, 1), ContainsSubstring("x.png") && ContainsSubstring("no tiles"));
    CHECK_THROWS_AS(writeContactSheet(dir / "missing-dir" / "x.png", {{"a", &good}}, 1), Error);
    CHECK_FALSE(fs::exists(dir / "x.png"));
}

namespace {

// Stand-ins for the three passes of a hybrid frame: two spheres seen from the front, shaded by
// their normal's z; "sdf" blends them with a smooth minimum so the neck between them fills in.
AovImage syntheticPass(uint32_t w, uint32_t h, float blend, float sdfTint) {
    AovImage image = solidImage(w, h, 0, 0, 0);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            const float px = (float(x) - 0.5f * float(w)) / float(h), py = (float(y) - 0.5f * float(h)) / float(h);
            const float d1 = std::hypot(px + 0.22f, py) - 0.28f, d2 = std::hypot(px - 0.25f, py) - 0.22f;
            const float k = blend, hmix = std::clamp(0.5f + 0.5f * (d2 - d1) / std::max(k, 1e-6f), 0.0f, 1.0f);
            const float d = k > 0 ? d2 + (d1 - d2) * hmix - k * hmix * (1 - hmix) : std::min(d1, d2);
            gpu::PixelAov& p = image.at(x, y);
            if (d > 0) {
                p.color = {0.35f, 0.45f, 0.6f + 0.3f * float(y) / float(h), 0};
                continue;
            }
            const float shade = std::clamp(0.25f + 0.75f * std::sqrt(std::min(1.0f, -d * 6.0f)), 0.0f, 1.0f);
            p.color = {shade * (0.9f - 0.5f * sdfTint), shade * 0.55f, shade * (0.3f + 0.6f * sdfTint), 1};
        }
    return image;
}

} // namespace

TEST_CASE("contact sheet: example sheet for eyeballing", "[contact-sheet]") {
    fs::create_directories(MELDRT_TEST_TMP);
    const AovImage triangle = syntheticPass(256, 160, 0, 0), sdf = syntheticPass(256, 160, 0.15f, 1),
                   composite = syntheticPass(256, 160, 0.15f, 0.3f), small = syntheticPass(120, 75, 0.1f, 0.5f);
    const std::vector<SheetTile> tiles = {
        {"triangle-only", &triangle},
        {"Hybrid-A SDF", &sdf},
        {"composite", &composite},
        {"512x288 t=0.5 100%", &composite},
        {"(a+b)/2, c_d: ^-~", &small}, // '~' has no glyph: placeholder box
        {"a label far too long for this tile", &small},
    };
    const fs::path file = fs::path(MELDRT_TEST_TMP) / "example-sheet.png";
    writeContactSheet(file, tiles, 3);
    uint32_t w = 0, h = 0;
    readPngRgb8(file, w, h);
    CHECK(w == kSheetGutter + 3 * (256 + kSheetGutter));
    CHECK(h == kSheetGutter + 2 * (160 + 22 + kSheetGutter));
}
