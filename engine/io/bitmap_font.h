// A tiny built-in 5x7 bitmap font for captions on PNG outputs (contact sheets, diff images), so
// that labelling an image needs no font files or font library.
//
// Coverage: space, A-Z, 0-9 and - _ . , : ( ) / + % = ^. Lower-case ASCII letters (including
// 'x', as in "512x288") are drawn with the upper-case glyphs: the font has no lower-case set,
// and caps stay legible at 5x7. Any other byte (including each byte of a UTF-8 sequence) draws
// a hollow placeholder box, so a missing glyph is visible instead of silently dropped.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace meldrt {

// Glyph box and cell, in font pixels (multiplied by `scale` on screen). A glyph occupies the
// top-left kGlyphWidth x kGlyphHeight of its kGlyphAdvance x kLineHeight cell.
inline constexpr int kGlyphWidth = 5;
inline constexpr int kGlyphHeight = 7;
inline constexpr int kGlyphAdvance = 6;
inline constexpr int kLineHeight = 9;

// True when `c` has its own glyph or maps to one (lower case); false means placeholder box.
bool fontHasGlyph(char c);

// Draws one line of text into a row-major RGB8 image with the top-left of the first glyph at
// (x, y); each font pixel becomes a scale x scale block. Only glyph pixels are written (the
// background is left alone). Clipped to the image: x/y may be negative or past the edge. Throws
// meldrt::Error when scale < 1 or rgb.size() != width * height * 3.
void drawText(std::vector<uint8_t>& rgb, uint32_t width, uint32_t height, int x, int y,
              const std::string& text, int scale, uint8_t r, uint8_t g, uint8_t b);

// Pixel width of drawText's output: kGlyphAdvance * scale per character, minus the blank column
// after the last one (0 for empty text). Saturates at UINT32_MAX. Throws when scale < 1.
uint32_t textWidth(const std::string& text, int scale);

// `text` unchanged when textWidth(text, scale) <= maxWidth, else its longest prefix followed by
// "..." that fits (trailing spaces of the prefix dropped); "" when not even "..." fits.
std::string fitText(const std::string& text, uint32_t maxWidth, int scale);

} // namespace meldrt
