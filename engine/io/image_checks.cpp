#include "io/image_checks.h"

#include "core/error.h"
#include "io/png_io.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace meldrt {

namespace {

void requireWellFormed(const AovImage& image, const char* what) {
    if (image.pixels.size() != size_t(image.width) * image.height)
        throw Error(std::string(what) + ": pixel count does not match its size");
}

bool hits(const gpu::PixelAov& px) { return std::isfinite(px.depth) && px.depth > 0.0f; }

} // namespace

float pixelLuminance(const gpu::PixelAov& px) {
    return 0.2126f * px.color.x + 0.7152f * px.color.y + 0.0722f * px.color.z;
}

std::vector<uint8_t> speckMask(const AovImage& image, const SpeckOptions& options) {
    requireWellFormed(image, "speckMask");
    std::vector<uint8_t> mask(image.pixels.size(), 0);
    if (image.width < 5 || image.height < 5) return mask;
    float cosLimit = std::cos(options.normalDegrees * 3.14159265f / 180.0f);
    for (uint32_t y = 2; y + 2 < image.height; ++y) {
        for (uint32_t x = 2; x + 2 < image.width; ++x) {
            const gpu::PixelAov& c = image.at(x, y);
            if (!hits(c)) continue;
            std::array<float, 8> lum{};
            size_t n = 0;
            bool continuous = true;
            for (int dy = -1; dy <= 1 && continuous; ++dy) {
                for (int dx = -1; dx <= 1; ++dx) {
                    if (dx == 0 && dy == 0) continue;
                    const gpu::PixelAov& q = image.at(x + dx, y + dy);
                    if (!hits(q) || std::abs(q.depth - c.depth) > options.depthRelative * c.depth ||
                        glm::dot(q.normal, c.normal) < cosLimit) {
                        continuous = false;
                        break;
                    }
                    lum[n++] = pixelLuminance(q);
                }
            }
            if (!continuous) continue;
            mask[size_t(y) * image.width + x] = 1; // judged; 2 below marks a speck
            std::array<float, 8> sorted = lum;
            std::sort(sorted.begin(), sorted.end());
            float median = 0.5f * (sorted[3] + sorted[4]);
            if (!(median > options.minMedian)) continue;
            float level = options.darkRatio * median;
            if (!(pixelLuminance(c) < level)) continue;
            uint32_t dark = uint32_t(std::count_if(lum.begin(), lum.end(), [&](float l) { return l < level; }));
            if (dark > options.maxDarkNeighbours) continue;
            bool ringLit = true;
            for (int dy = -2; dy <= 2 && ringLit; ++dy)
                for (int dx = -2; dx <= 2 && ringLit; ++dx)
                    if (std::max(std::abs(dx), std::abs(dy)) == 2)
                        ringLit = !(pixelLuminance(image.at(x + dx, y + dy)) < level);
            if (ringLit) mask[size_t(y) * image.width + x] = 2;
        }
    }
    return mask;
}

SpeckReport findSpecks(const AovImage& image, const std::vector<const AovImage*>& baselines,
                       const SpeckOptions& options) {
    std::vector<uint8_t> mask = speckMask(image, options);
    std::vector<std::vector<uint8_t>> base;
    for (const AovImage* b : baselines) {
        if (!b || b->width != image.width || b->height != image.height)
            throw Error("findSpecks: a baseline is missing or its size differs from the image's");
        base.push_back(speckMask(*b, options));
    }
    SpeckReport report;
    for (uint32_t y = 0; y < image.height; ++y) {
        for (uint32_t x = 0; x < image.width; ++x) {
            uint8_t m = mask[size_t(y) * image.width + x];
            if (m == 0) continue;
            report.surfacePixels += 1;
            if (m != 2) continue;
            bool inBaseline = false;
            for (const std::vector<uint8_t>& b : base)
                for (int dy = -1; dy <= 1 && !inBaseline; ++dy)
                    for (int dx = -1; dx <= 1 && !inBaseline; ++dx) {
                        int64_t bx = int64_t(x) + dx, by = int64_t(y) + dy;
                        if (bx < 0 || by < 0 || bx >= image.width || by >= image.height) continue;
                        inBaseline = b[size_t(by) * image.width + size_t(bx)] == 2;
                    }
            if (inBaseline) continue;
            report.specks += 1;
            report.pixels.push_back(y * image.width + x);
        }
    }
    return report;
}

void writeSpeckPng(const std::filesystem::path& file, const AovImage& image, const SpeckReport& report) {
    requireWellFormed(image, "writeSpeckPng");
    std::vector<uint8_t> rgb = srgbPreviewRgb8(image);
    for (uint32_t i : report.pixels) {
        if (size_t(i) >= image.pixels.size()) throw Error("writeSpeckPng: speck index outside the image");
        rgb[3 * size_t(i)] = 255;
        rgb[3 * size_t(i) + 1] = 0;
        rgb[3 * size_t(i) + 2] = 0;
    }
    writePngRgb8(file, image.width, image.height, rgb);
}

bool shadowedRelativeTo(const gpu::PixelAov& image, const gpu::PixelAov& lit, float ratio) {
    return pixelLuminance(image) < ratio * pixelLuminance(lit);
}

} // namespace meldrt
