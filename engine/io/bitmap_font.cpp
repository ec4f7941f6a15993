// Glyphs are written as 7 rows of 5 characters ('#' = ink) so the font can be read and edited
// in the source; they are turned into row bitmasks once, on first use.
#include "io/bitmap_font.h"

#include "core/error.h"

#include <algorithm>
#include <array>
#include <limits>

namespace meldrt {
namespace {

struct GlyphSource {
    char c;
    const char* rows[kGlyphHeight];
};

// Our own design: plain 5x7 capitals; 0 carries a slash so it never reads as O.
constexpr GlyphSource kGlyphs[] = {
    {' ', {".....", ".....", ".....", ".....", ".....", ".....", "....."}},
    {'A', {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'B', {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."}},
    {'C', {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."}},
    {'D', {"####.", "#...#", "#...#", "#...#", "#...#", "#...#", "####."}},
    {'E', {"#####", "#....", "#....", "####.", "#....", "#....", "#####"}},
    {'F', {"#####", "#....", "#....", "####.", "#....", "#....", "#...."}},
    {'G', {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"}},
    {'H', {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'I', {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'J', {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."}},
    {'K', {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"}},
    {'L', {"#....", "#....", "#....", "#....", "#....", "#....", "#####"}},
    {'M', {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"}},
    {'N', {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"}},
    {'O', {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'P', {"####.", "#...#", "#...#", "####.", "#....", "#....", "#...."}},
    {'Q', {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"}},
    {'R', {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"}},
    {'S', {".####", "#....", "#....", ".###.", "....#", "....#", "####."}},
    {'T', {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
    {'U', {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'V', {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
    {'W', {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."}},
    {'X', {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"}},
    {'Y', {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."}},
    {'Z', {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"}},
    {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
    {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
    {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
    {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
    {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
    {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
    {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
    {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
    {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
    {'-', {".....", ".....", ".....", "#####", ".....", ".....", "....."}},
    {'_', {".....", ".....", ".....", ".....", ".....", ".....", "#####"}},
    {'.', {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
    {',', {".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."}},
    {':', {".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."}},
    {'(', {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."}},
    {')', {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."}},
    {'/', {".....", "....#", "...#.", "..#..", ".#...", "#....", "....."}},
    {'+', {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
    {'%', {"##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"}},
    {'=', {".....", ".....", "#####", ".....", "#####", ".....", "....."}},
    {'^', {"..#..", ".#.#.", "#...#", ".....", ".....", ".....", "....."}},
};

// Hollow box: unlike every real glyph it has all four corners set.
constexpr GlyphSource kPlaceholder = {
    '\0', {"#####", "#...#", "#...#", "#...#", "#...#", "#...#", "#####"}};

// Row bitmasks, bit (kGlyphWidth - 1 - col) = column col.
using GlyphBits = std::array<uint8_t, kGlyphHeight>;

GlyphBits toBits(const GlyphSource& source) {
    GlyphBits bits{};
    for (int row = 0; row < kGlyphHeight; ++row)
        for (int col = 0; col < kGlyphWidth; ++col)
            if (source.rows[row][col] == '#') bits[row] |= uint8_t(1u << (kGlyphWidth - 1 - col));
    return bits;
}

struct FontTable {
    std::array<GlyphBits, 256> bits;
    std::array<bool, 256> known{};
};

const FontTable& fontTable() {
    static const FontTable table = [] {
        FontTable t;
        t.bits.fill(toBits(kPlaceholder));
        for (const GlyphSource& g : kGlyphs) {
            const auto upper = uint8_t(g.c);
            t.bits[upper] = toBits(g);
            t.known[upper] = true;
            // ASCII only (not the locale's toupper): captions must not depend on the locale.
            if (g.c >= 'A' && g.c <= 'Z') {
                t.bits[upper + ('a' - 'A')] = t.bits[upper];
                t.known[upper + ('a' - 'A')] = true;
            }
        }
        return t;
    }();
    return table;
}

void checkScale(int scale) {
    if (scale < 1) throw Error("bitmap font: scale must be at least 1, got " + std::to_string(scale));
}

// Fills the part of the square [x0, x0+size) x [y0, y0+size) that lies inside the image.
void fillClipped(std::vector<uint8_t>& rgb, uint32_t width, uint32_t height, int64_t x0, int64_t y0,
                 int64_t size, const uint8_t colour[3]) {
    const int64_t xa = std::max<int64_t>(x0, 0), xb = std::min<int64_t>(x0 + size, width);
    const int64_t ya = std::max<int64_t>(y0, 0), yb = std::min<int64_t>(y0 + size, height);
    for (int64_t y = ya; y < yb; ++y)
        for (int64_t x = xa; x < xb; ++x) {
            uint8_t* p = &rgb[(size_t(y) * width + size_t(x)) * 3];
            p[0] = colour[0];
            p[1] = colour[1];
            p[2] = colour[2];
        }
}

void drawGlyph(std::vector<uint8_t>& rgb, uint32_t width, uint32_t height, int64_t x, int64_t y,
               const GlyphBits& bits, int scale, const uint8_t colour[3]) {
    for (int row = 0; row < kGlyphHeight; ++row)
        for (int col = 0; col < kGlyphWidth; ++col)
            if (bits[row] & (1u << (kGlyphWidth - 1 - col)))
                fillClipped(rgb, width, height, x + int64_t(col) * scale, y + int64_t(row) * scale, scale, colour);
}

} // namespace

bool fontHasGlyph(char c) { return fontTable().known[uint8_t(c)]; }

void drawText(std::vector<uint8_t>& rgb, uint32_t width, uint32_t height, int x, int y,
              const std::string& text, int scale, uint8_t r, uint8_t g, uint8_t b) {
    checkScale(scale);
    if (rgb.size() != size_t(width) * height * 3)
        throw Error("drawText: RGB buffer size does not match " + std::to_string(width) + "x" +
                    std::to_string(height));
    const uint8_t colour[3] = {r, g, b};
    const FontTable& font = fontTable();
    const int64_t advance = int64_t(kGlyphAdvance) * scale;
    // 64-bit positions: a long string at a large scale must not wrap around into view.
    int64_t gx = x;
    for (char c : text) {
        if (gx >= int64_t(width)) break; // everything further right is clipped anyway
        if (gx + advance > 0 && int64_t(y) + int64_t(kGlyphHeight) * scale > 0 && int64_t(y) < int64_t(height))
            drawGlyph(rgb, width, height, gx, y, font.bits[uint8_t(c)], scale, colour);
        gx += advance;
    }
}

uint32_t textWidth(const std::string& text, int scale) {
    checkScale(scale);
    if (text.empty()) return 0;
    const uint64_t w = uint64_t(text.size()) * kGlyphAdvance * uint64_t(scale) - uint64_t(scale);
    return w > std::numeric_limits<uint32_t>::max() ? std::numeric_limits<uint32_t>::max() : uint32_t(w);
}

std::string fitText(const std::string& text, uint32_t maxWidth, int scale) {
    if (textWidth(text, scale) <= maxWidth) return text;
    const std::string ellipsis = "...";
    if (textWidth(ellipsis, scale) > maxWidth) return "";
    // Every character has the same advance, so the fitting length follows directly.
    const uint64_t advance = uint64_t(kGlyphAdvance) * uint64_t(scale);
    const size_t maxChars = size_t((uint64_t(maxWidth) + uint64_t(scale)) / advance);
    size_t keep = std::min(text.size(), maxChars - ellipsis.size());
    // "a very..." reads better than "a very ...".
    while (keep > 0 && text[keep - 1] == ' ') --keep;
    return text.substr(0, keep) + ellipsis;
}

} // namespace meldrt
