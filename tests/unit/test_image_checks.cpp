// The speck check (engine/io/image_checks.h) on synthetic frames: what it must find (dark dots
// of 1 to 3 pixels on a continuous surface) and what it must not (shadow edges, depth and normal
// discontinuities, dots the baseline already has).
#include "io/image_checks.h"

#include <catch2/catch_test_macros.hpp>

#include <cmath>
#include <limits>

using namespace meldrt;

namespace {

// A lit plane facing the camera at depth 2, luminance 0.8.
AovImage litPlane(uint32_t w, uint32_t h) {
    AovImage img;
    img.width = w;
    img.height = h;
    gpu::PixelAov px{};
    px.color = glm::vec4(0.8f, 0.8f, 0.8f, 1.0f);
    px.depth = 2.0f;
    px.normal = glm::vec3(0.0f, 0.0f, 1.0f);
    img.pixels.assign(size_t(w) * h, px);
    return img;
}

void darken(AovImage& img, uint32_t x, uint32_t y) { img.at(x, y).color = glm::vec4(0.12f, 0.12f, 0.12f, 1.0f); }

} // namespace

TEST_CASE("speck check: dots of 1 to 3 dark pixels on a continuous surface are found", "[image-checks]") {
    AovImage img = litPlane(24, 16);
    darken(img, 5, 5);                                           // a single dot
    darken(img, 12, 8), darken(img, 13, 8), darken(img, 13, 9); // an L of three
    SpeckReport r = findSpecks(img, {});
    CHECK(r.specks == 4);
    CHECK(r.surfacePixels == 20u * 12u);
    REQUIRE(r.pixels.size() == 4);
    CHECK(r.pixels[0] == 5u * 24u + 5u);
    // A 2x2 block is no longer a dot (each pixel has 3 dark neighbours).
    AovImage block = litPlane(24, 16);
    darken(block, 5, 5), darken(block, 6, 5), darken(block, 5, 6), darken(block, 6, 6);
    CHECK(findSpecks(block, {}).specks == 0);
    // Nor is the tip of a thin dark sliver (its body lies two pixels away).
    AovImage sliver = litPlane(24, 16);
    for (uint32_t y = 6; y < 16; ++y) darken(sliver, 10, y);
    CHECK(findSpecks(sliver, {}).specks == 0);
}

TEST_CASE("speck check: shadow edges, straight or stepped, are not specks", "[image-checks]") {
    AovImage img = litPlane(40, 40);
    for (uint32_t y = 0; y < 40; ++y)
        for (uint32_t x = 0; x < 40; ++x)
            if (x < 12 || x + y / 3 < 20) darken(img, x, y); // a vertical edge and a shallow staircase
    CHECK(findSpecks(img, {}).specks == 0);
}

TEST_CASE("speck check: only continuous surfaces are judged", "[image-checks]") {
    AovImage img = litPlane(24, 16);
    darken(img, 5, 5);
    img.at(6, 5).depth = 2.1f; // a depth step beside the dot (more than 1 %)
    darken(img, 15, 8);
    img.at(15, 9).normal = glm::vec3(0.0f, std::sin(0.5f), std::cos(0.5f)); // 28.6 degrees off
    darken(img, 19, 4);
    img.at(19, 5).depth = std::numeric_limits<float>::infinity(); // a miss beside it
    CHECK(findSpecks(img, {}).specks == 0);
    // Within the limits the same dots count.
    AovImage soft = litPlane(24, 16);
    darken(soft, 5, 5);
    soft.at(6, 5).depth = 2.015f;
    darken(soft, 15, 8);
    soft.at(15, 9).normal = glm::vec3(0.0f, std::sin(0.3f), std::cos(0.3f)); // 17.2 degrees
    CHECK(findSpecks(soft, {}).specks == 2);
}

TEST_CASE("speck check: dots the baseline has at or next to the pixel do not count", "[image-checks]") {
    AovImage img = litPlane(24, 16);
    darken(img, 5, 5);
    darken(img, 15, 8);
    AovImage base = litPlane(24, 16);
    darken(base, 6, 5); // next to the first dot
    SpeckReport r = findSpecks(img, {&base});
    CHECK(r.specks == 1);
    REQUIRE(r.pixels.size() == 1);
    CHECK(r.pixels[0] == 8u * 24u + 15u);
    // A second baseline with the other dot (exactly there) removes it too.
    AovImage other = litPlane(24, 16);
    darken(other, 15, 8);
    CHECK(findSpecks(img, {&base, &other}).specks == 0);
    // Two away is not "next to".
    AovImage far = litPlane(24, 16);
    darken(far, 17, 8);
    CHECK(findSpecks(img, {&base, &far}).specks == 1);
    AovImage small = litPlane(23, 16);
    CHECK_THROWS(findSpecks(img, {&small}));
    CHECK_THROWS(findSpecks(img, {nullptr}));
}

TEST_CASE("shadowedRelativeTo compares with the lit frame's pixel", "[image-checks]") {
    gpu::PixelAov lit{}, dark{};
    lit.color = glm::vec4(0.8f, 0.8f, 0.8f, 1.0f);
    dark.color = glm::vec4(0.12f, 0.12f, 0.12f, 1.0f);
    CHECK(shadowedRelativeTo(dark, lit));
    CHECK_FALSE(shadowedRelativeTo(lit, lit));
    CHECK(std::abs(pixelLuminance(lit) - 0.8f) < 1e-6f);
}
