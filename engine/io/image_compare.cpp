// AOV comparison: every pixel is diffed once per channel group; the same per-pixel verdict
// drives both the statistics and the diff image, so the picture always matches the numbers.
#include "io/image_compare.h"

#include "core/error.h"
#include "io/png_io.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

namespace meldrt {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Never NaN, so a NaN in one image cannot slip through a `diff > tolerance` test.
float componentDiff(float a, float b) {
    if (a == b) return 0.0f; // includes equal infinities
    const bool nanA = std::isnan(a), nanB = std::isnan(b);
    if (nanA && nanB) return 0.0f;
    if (nanA || nanB) return kInf;
    return std::fabs(a - b); // inf if exactly one is infinite
}

struct PixelDiff {
    std::array<float, 4> color;
    float depth;         // absolute
    float depthRelative; // what the tolerance applies to
    std::array<float, 3> normal;
    float source;
};

PixelDiff diffPixel(const gpu::PixelAov& a, const gpu::PixelAov& b) {
    PixelDiff d;
    for (int c = 0; c < 4; ++c) d.color[c] = componentDiff(a.color[c], b.color[c]);
    d.depth = componentDiff(a.depth, b.depth);
    const float scale = std::max({1.0f, std::fabs(a.depth), std::fabs(b.depth)});
    d.depthRelative = (d.depth == 0.0f || std::isinf(d.depth)) ? d.depth : d.depth / scale;
    for (int c = 0; c < 3; ++c) d.normal[c] = componentDiff(a.normal[c], b.normal[c]);
    d.source = componentDiff(a.source, b.source);
    return d;
}

template <size_t N>
float maxOf(const std::array<float, N>& values) {
    return *std::max_element(values.begin(), values.end());
}

struct PixelFails {
    bool color, depth, normal, source;
    bool any() const { return color || depth || normal || source; }
};

PixelFails failures(const PixelDiff& d, const CompareTolerance& tol) {
    return {maxOf(d.color) > tol.color, d.depthRelative > tol.depth, maxOf(d.normal) > tol.normal,
            d.source > tol.source};
}

struct GroupAccumulator {
    float max = 0.0f;
    double sum = 0.0;
    uint64_t components = 0;
    uint64_t failing = 0;

    template <size_t N>
    void add(const std::array<float, N>& values, bool failed) {
        for (float v : values) {
            max = std::max(max, v);
            sum += v;
        }
        components += N;
        failing += failed ? 1 : 0;
    }

    ChannelStats finish(uint64_t pixels) const {
        ChannelStats s;
        s.maxAbsDiff = max;
        s.meanAbsDiff = components ? sum / double(components) : 0.0;
        s.failingPixels = failing;
        s.failingFraction = pixels ? double(failing) / double(pixels) : 0.0;
        return s;
    }
};

void requireConsistent(const AovImage& image, const char* which) {
    if (image.pixels.size() != size_t(image.width) * image.height)
        throw Error(std::string("compareAov: image ") + which + " has " + std::to_string(image.pixels.size()) +
                    " pixels, expected " + std::to_string(image.width) + "x" + std::to_string(image.height));
}

bool sameSize(const AovImage& a, const AovImage& b) { return a.width == b.width && a.height == b.height; }

std::string describeGroup(const char* name, const ChannelStats& s) {
    char line[160];
    std::snprintf(line, sizeof line, "%s: max %.4g, mean %.4g, failing %llu px (%.4g%%)", name,
                  double(s.maxAbsDiff), s.meanAbsDiff, static_cast<unsigned long long>(s.failingPixels),
                  s.failingFraction * 100.0);
    return line;
}

// ---- diff image ----

using Rgb = std::array<uint8_t, 3>;

struct Canvas {
    uint32_t width, height;
    std::vector<uint8_t> rgb;
    Canvas(uint32_t w, uint32_t h) : width(w), height(h), rgb(size_t(w) * h * 3, 0) {}
    void set(uint32_t x, uint32_t y, Rgb c) { std::copy(c.begin(), c.end(), &rgb[(size_t(y) * width + x) * 3]); }
};

Rgb previewPixel(const gpu::PixelAov& p) {
    return {linearToSrgb8(p.color.x), linearToSrgb8(p.color.y), linearToSrgb8(p.color.z)};
}

void drawPreview(Canvas& canvas, uint32_t x0, const AovImage& image) {
    for (uint32_t y = 0; y < image.height; ++y)
        for (uint32_t x = 0; x < image.width; ++x) canvas.set(x0 + x, y, previewPixel(image.at(x, y)));
}

// Scale for the grey ramp: the largest colour difference among pixels that pass.
float largestPassingColorDiff(const AovImage& a, const AovImage& b, const CompareTolerance& tol) {
    float largest = 0.0f;
    const uint32_t w = std::min(a.width, b.width), h = std::min(a.height, b.height);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            PixelDiff d = diffPixel(a.at(x, y), b.at(x, y));
            if (!failures(d, tol).any()) largest = std::max(largest, maxOf(d.color));
        }
    return largest;
}

void drawHeatmap(Canvas& canvas, uint32_t x0, const AovImage& a, const AovImage& b, const CompareTolerance& tol) {
    constexpr Rgb kRed = {255, 0, 0};
    const float scale = largestPassingColorDiff(a, b, tol);
    for (uint32_t y = 0; y < canvas.height; ++y)
        for (uint32_t x = 0; x < canvas.width / 3; ++x) {
            const bool inA = x < a.width && y < a.height, inB = x < b.width && y < b.height;
            if (inA != inB) canvas.set(x0 + x, y, kRed);
            if (!inA || !inB) continue;
            PixelDiff d = diffPixel(a.at(x, y), b.at(x, y));
            if (failures(d, tol).any()) {
                canvas.set(x0 + x, y, kRed);
            } else if (scale > 0.0f) {
                auto grey = uint8_t(std::lround(255.0f * std::min(1.0f, maxOf(d.color) / scale)));
                canvas.set(x0 + x, y, {grey, grey, grey});
            }
        }
}

} // namespace

ImageDiff compareAov(const AovImage& a, const AovImage& b, const CompareTolerance& tol) {
    requireConsistent(a, "a");
    requireConsistent(b, "b");
    ImageDiff diff;
    diff.widthA = a.width, diff.heightA = a.height, diff.widthB = b.width, diff.heightB = b.height;
    if (!sameSize(a, b)) {
        diff.sizeMismatch = true;
        return diff;
    }
    GroupAccumulator color, depth, normal, source;
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        const PixelDiff d = diffPixel(a.pixels[i], b.pixels[i]);
        const PixelFails f = failures(d, tol);
        color.add(d.color, f.color);
        depth.add(std::array<float, 1>{d.depth}, f.depth);
        normal.add(d.normal, f.normal);
        source.add(std::array<float, 1>{d.source}, f.source);
    }
    const uint64_t n = a.pixels.size();
    diff.color = color.finish(n);
    diff.depth = depth.finish(n);
    diff.normal = normal.finish(n);
    diff.source = source.finish(n);
    return diff;
}

bool passes(const ImageDiff& diff, const CompareTolerance& tol) {
    if (diff.sizeMismatch) return false;
    for (const ChannelStats* s : {&diff.color, &diff.depth, &diff.normal, &diff.source})
        if (s->failingFraction > tol.maxFailingFraction) return false;
    return true;
}

std::string describe(const ImageDiff& diff) {
    if (diff.sizeMismatch)
        return "size mismatch: " + std::to_string(diff.widthA) + "x" + std::to_string(diff.heightA) + " vs " +
               std::to_string(diff.widthB) + "x" + std::to_string(diff.heightB);
    return describeGroup("color", diff.color) + "\n" + describeGroup("depth", diff.depth) + "\n" +
           describeGroup("normal", diff.normal) + "\n" + describeGroup("source", diff.source);
}

void writeDiffPng(const std::filesystem::path& file, const AovImage& a, const AovImage& b,
                  const CompareTolerance& tol) {
    requireConsistent(a, "a");
    requireConsistent(b, "b");
    const uint32_t w = std::max(a.width, b.width), h = std::max(a.height, b.height);
    if (w == 0 || h == 0) throw Error(file.string() + ": both images are empty, no diff image");
    if (w > 0x7fffffffu / 9) throw Error(file.string() + ": images too wide for a diff image");
    Canvas canvas(3 * w, h);
    drawPreview(canvas, 0, a);
    drawPreview(canvas, w, b);
    drawHeatmap(canvas, 2 * w, a, b, tol);
    writePngRgb8(file, canvas.width, canvas.height, canvas.rgb);
}

} // namespace meldrt
