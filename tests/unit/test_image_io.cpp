// Image output tests: EXR round-trip and robustness, atomic replacement, PNG sRGB encoding,
// AOV comparison and diff images. CPU only, so they also run under ASan/UBSan.
#include "core/error.h"
#include "io/exr_io.h"
#include "io/image_compare.h"
#include "io/png_io.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>

#include <catch2/catch_test_macros.hpp>
#include <catch2/matchers/catch_matchers_string.hpp>

#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <vector>

using namespace meldrt;
namespace fs = std::filesystem;
using Catch::Matchers::ContainsSubstring;

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// A fresh directory per test case: ctest may run the cases as parallel processes.
fs::path freshDir(const std::string& name) {
    fs::path dir = fs::path(MELDRT_TEST_TMP) / "image_io" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

// Every channel distinct per pixel, with misses (+inf depth, zero normal), negative normals,
// -0.0 and values outside [0,1] so a round trip has something to get wrong.
AovImage makeTestImage(uint32_t w, uint32_t h) {
    AovImage image;
    image.width = w;
    image.height = h;
    image.pixels.resize(size_t(w) * h);
    for (uint32_t y = 0; y < h; ++y)
        for (uint32_t x = 0; x < w; ++x) {
            gpu::PixelAov& p = image.at(x, y);
            const bool miss = (x + y) % 5 == 0;
            const float fx = float(x) / float(w), fy = float(y) / float(h);
            p.color = {fx, fy, 1.7f * fx * fy, miss ? 0.0f : 1.0f};
            p.depth = miss ? kInf : 0.25f + 3.1f * fx + 100.0f * fy;
            p.normal = miss ? glm::vec3(0.0f) : glm::normalize(glm::vec3(fx - 0.5f, -1.0f, -0.0f - fy));
            p.source = float(x % 3) / 2.0f;
        }
    image.at(0, 0).normal = {-0.0f, -1.0f, 0.0f};
    return image;
}

uint32_t bits(float f) { return std::bit_cast<uint32_t>(f); }

void requireBitwiseEqual(const AovImage& a, const AovImage& b) {
    REQUIRE(a.width == b.width);
    REQUIRE(a.height == b.height);
    REQUIRE(a.pixels.size() == b.pixels.size());
    for (size_t i = 0; i < a.pixels.size(); ++i) {
        const gpu::PixelAov &p = a.pixels[i], &q = b.pixels[i];
        INFO("pixel " << i);
        for (int c = 0; c < 4; ++c) REQUIRE(bits(p.color[c]) == bits(q.color[c]));
        REQUIRE(bits(p.depth) == bits(q.depth));
        for (int c = 0; c < 3; ++c) REQUIRE(bits(p.normal[c]) == bits(q.normal[c]));
        REQUIRE(bits(p.source) == bits(q.source));
    }
}

std::string readBytes(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void writeBytes(const fs::path& file, const std::string& bytes) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), std::streamsize(bytes.size()));
}

std::set<std::string> entries(const fs::path& dir) {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
    return names;
}

void requireInputErrorNaming(const fs::path& file) {
    try {
        (void)readExr(file);
        FAIL("readExr accepted " << file);
    } catch (const InputError& e) {
        CHECK(e.file() == file.string());
        CHECK_THAT(e.what(), ContainsSubstring(file.string()));
    }
}

// Writes only the listed channels, leaving the pixels unwritten when data is null.
void writeRawExr(const fs::path& file, int w, int h, const std::vector<std::string>& channels,
                 Imf::Compression compression, const std::vector<float>* data) {
    Imf::Header header(w, h);
    header.compression() = compression;
    for (const auto& c : channels) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile out(file.c_str(), header);
    if (!data) return;
    Imf::FrameBuffer fb;
    for (const auto& c : channels)
        fb.insert(c, Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(data->data())), sizeof(float), sizeof(float) * size_t(w)));
    out.setFrameBuffer(fb);
    out.writePixels(h);
}

gpu::PixelAov hitPixel() {
    gpu::PixelAov p{};
    p.color = {0.2f, 0.4f, 0.6f, 1.0f};
    p.depth = 5.0f;
    p.normal = {0.0f, 1.0f, 0.0f};
    p.source = 0.0f;
    return p;
}

AovImage uniformImage(uint32_t w, uint32_t h, const gpu::PixelAov& p) {
    AovImage image;
    image.width = w;
    image.height = h;
    image.pixels.assign(size_t(w) * h, p);
    return image;
}

std::array<uint8_t, 3> pngPixel(const std::vector<uint8_t>& rgb, uint32_t w, uint32_t x, uint32_t y) {
    size_t i = (size_t(y) * w + x) * 3;
    return {rgb[i], rgb[i + 1], rgb[i + 2]};
}

} // namespace

// ---- EXR ----

TEST_CASE("EXR round trip is exact for all nine channels", "[io]") {
    fs::path file = freshDir("roundtrip") / "frame.exr";
    AovImage image = makeTestImage(37, 23); // odd sizes: partial ZIP blocks
    writeExr(file, image);
    AovImage back = readExr(file);
    requireBitwiseEqual(image, back);

    const gpu::PixelAov& miss = back.at(0, 0);
    CHECK((std::isinf(miss.depth) && miss.depth > 0.0f));
    CHECK(std::signbit(miss.normal.x));
    CHECK(back.at(1, 1).normal.y < 0.0f);
}

TEST_CASE("EXR holds exactly the expected FLOAT channels, ZIP, scanline", "[io]") {
    fs::path file = freshDir("channels") / "frame.exr";
    writeExr(file, makeTestImage(8, 4));

    Imf::InputFile in(file.c_str());
    const Imf::Header& header = in.header();
    std::set<std::string> names;
    for (auto it = header.channels().begin(); it != header.channels().end(); ++it) {
        names.insert(it.name());
        CHECK(it.channel().type == Imf::FLOAT);
    }
    CHECK(names == std::set<std::string>{"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "source"});
    CHECK(header.compression() == Imf::ZIP_COMPRESSION);
    CHECK_FALSE(header.hasTileDescription());
    CHECK(header.dataWindow().max.x == 7);
    CHECK(header.dataWindow().max.y == 3);

    // Cross-check with the command-line tool when it is installed.
    if (std::system("command -v exrheader >/dev/null 2>&1") == 0) {
        fs::path report = file.parent_path() / "exrheader.txt";
        std::string cmd = "exrheader '" + file.string() + "' > '" + report.string() + "' 2>&1";
        REQUIRE(std::system(cmd.c_str()) == 0);
        std::string text = readBytes(report);
        CHECK_THAT(text, ContainsSubstring("zip"));
        for (const char* name : kExrChannels) CHECK_THAT(text, ContainsSubstring(std::string(name) + ", 32-bit floating-point"));
    }
}

TEST_CASE("writeExr into a missing directory throws and leaves no file", "[io]") {
    fs::path dir = freshDir("missing_dir");
    fs::path file = dir / "nope" / "frame.exr";
    try {
        writeExr(file, makeTestImage(4, 4));
        FAIL("no exception");
    } catch (const Error& e) {
        CHECK_THAT(e.what(), ContainsSubstring(file.string()));
    }
    CHECK_FALSE(fs::exists(dir / "nope"));
    CHECK(entries(dir).empty());
}

TEST_CASE("writeExr replaces an existing file by rename and leaves no temp file", "[io]") {
    fs::path dir = freshDir("replace");
    fs::path file = dir / "frame.exr", old = dir / "old-link.exr";
    AovImage first = makeTestImage(6, 5), second = makeTestImage(9, 3);
    writeExr(file, first);
    fs::create_hard_link(file, old);

    writeExr(file, second);
    requireBitwiseEqual(readExr(file), second);
    // An in-place rewrite would have changed the hard link's content too.
    requireBitwiseEqual(readExr(old), first);
    CHECK(entries(dir) == std::set<std::string>{"frame.exr", "old-link.exr"});
}

TEST_CASE("a failed write throws Error and removes its temporary file", "[io]") {
    fs::path dir = freshDir("failed_write");
    fs::path target = dir / "frame.exr";
    fs::create_directory(target); // rename onto a directory fails after the data is written
    CHECK_THROWS_AS(writeExr(target, makeTestImage(4, 4)), Error);
    CHECK(entries(dir) == std::set<std::string>{"frame.exr"});
    CHECK(fs::is_empty(target));

    AovImage broken = makeTestImage(4, 4);
    broken.pixels.pop_back();
    CHECK_THROWS_AS(writeExr(dir / "broken.exr", broken), Error);
    CHECK_THROWS_AS(writeExr(dir / "empty.exr", AovImage{}), Error);
    CHECK(entries(dir) == std::set<std::string>{"frame.exr"});
}

TEST_CASE("readExr rejects missing, garbage and truncated files with InputError", "[io]") {
    fs::path dir = freshDir("damaged");
    fs::path good = dir / "good.exr";
    writeExr(good, makeTestImage(64, 48));
    const std::string bytes = readBytes(good);
    REQUIRE(bytes.size() > 400);

    SECTION("missing file") { requireInputErrorNaming(dir / "absent.exr"); }
    SECTION("empty file") {
        writeBytes(dir / "empty.exr", "");
        requireInputErrorNaming(dir / "empty.exr");
    }
    SECTION("text") {
        writeBytes(dir / "text.exr", "this is not an image\n");
        requireInputErrorNaming(dir / "text.exr");
    }
    SECTION("garbage bytes") {
        std::string junk(4096, '\0');
        for (size_t i = 0; i < junk.size(); ++i) junk[i] = char((i * 2654435761u) >> 13);
        writeBytes(dir / "junk.exr", junk);
        requireInputErrorNaming(dir / "junk.exr");
    }
    SECTION("EXR magic followed by garbage") {
        std::string junk = bytes.substr(0, 8) + std::string(512, '\x7f');
        writeBytes(dir / "magic.exr", junk);
        requireInputErrorNaming(dir / "magic.exr");
    }
    SECTION("a PNG") {
        writePng(dir / "image.png", makeTestImage(4, 4));
        requireInputErrorNaming(dir / "image.png");
    }
    SECTION("truncated") {
        for (size_t length : {size_t(4), size_t(40), size_t(200), bytes.size() / 2, bytes.size() - 1}) {
            INFO("truncated to " << length << " of " << bytes.size());
            fs::path file = dir / ("cut-" + std::to_string(length) + ".exr");
            writeBytes(file, bytes.substr(0, length));
            requireInputErrorNaming(file);
        }
    }
    SECTION("corrupted data bytes: error or garbage pixels, never a crash") {
        for (size_t step : {size_t(7), size_t(61)}) {
            std::string damaged = bytes;
            for (size_t i = bytes.size() / 3; i < bytes.size(); i += step) damaged[i] = char(damaged[i] ^ 0x5a);
            fs::path file = dir / ("flipped-" + std::to_string(step) + ".exr");
            writeBytes(file, damaged);
            try {
                AovImage image = readExr(file);
                CHECK(image.pixels.size() == size_t(image.width) * image.height);
            } catch (const InputError& e) {
                CHECK(e.file() == file.string());
            }
        }
    }
}

TEST_CASE("readExr names a missing channel", "[io]") {
    fs::path file = freshDir("missing_channel") / "rgba.exr";
    std::vector<float> data(4 * 3, 0.5f);
    writeRawExr(file, 4, 3, {"R", "G", "B", "A"}, Imf::ZIP_COMPRESSION, &data);
    try {
        (void)readExr(file);
        FAIL("no exception");
    } catch (const InputError& e) {
        CHECK(e.field() == "channel Z");
        CHECK(e.file() == file.string());
    }
}

TEST_CASE("readExr refuses an absurd data window before allocating", "[io]") {
    fs::path file = freshDir("huge") / "huge.exr";
    std::vector<std::string> all(std::begin(kExrChannels), std::end(kExrChannels));
    // No pixels are written: the file holds a header and an empty line-offset table only.
    writeRawExr(file, 1 << 17, 1 << 10, all, Imf::NO_COMPRESSION, nullptr);
    try {
        (void)readExr(file);
        FAIL("no exception");
    } catch (const InputError& e) {
        CHECK(e.field() == "dataWindow");
    }
}

TEST_CASE("readExr rejects a file whose pixels were never written", "[io]") {
    fs::path file = freshDir("unwritten") / "unwritten.exr";
    std::vector<std::string> all(std::begin(kExrChannels), std::end(kExrChannels));
    writeRawExr(file, 16, 40, all, Imf::ZIP_COMPRESSION, nullptr);
    requireInputErrorNaming(file);
}

// ---- PNG ----

TEST_CASE("linearToSrgb8 is the exact sRGB curve after clamping", "[io]") {
    CHECK(linearToSrgb8(0.0f) == 0);
    CHECK(linearToSrgb8(1.0f) == 255);
    CHECK(std::abs(int(linearToSrgb8(0.5f)) - 188) <= 1);
    CHECK(linearToSrgb8(-3.0f) == 0);
    CHECK(linearToSrgb8(7.0f) == 255);
    CHECK(linearToSrgb8(kInf) == 255);
    CHECK(linearToSrgb8(std::numeric_limits<float>::quiet_NaN()) == 0);
    CHECK(linearToSrgb8(0.0031308f * 0.5f) == uint8_t(std::lround(12.92 * 0.0031308 * 0.5 * 255.0)));
    // Decoding every code with the inverse curve and encoding again must give the code back.
    for (int code = 0; code < 256; ++code) {
        double s = code / 255.0;
        double linear = s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4);
        INFO("code " << code);
        CHECK(int(linearToSrgb8(float(linear))) == code);
    }
}

TEST_CASE("writePng stores the sRGB preview at the right size", "[io]") {
    fs::path dir = freshDir("png");
    AovImage image = uniformImage(5, 3, hitPixel());
    image.at(0, 0).color = {0.0f, 1.0f, 0.5f, 1.0f};
    image.at(4, 2).color = {-1.0f, 2.0f, kInf, 0.0f};
    image.at(2, 1).color = {0.5f, 0.0f, 1.0f, 1.0f};
    writePng(dir / "preview.png", image);

    uint32_t w = 0, h = 0;
    std::vector<uint8_t> rgb = readPngRgb8(dir / "preview.png", w, h);
    REQUIRE(w == 5);
    REQUIRE(h == 3);
    REQUIRE(rgb.size() == 5 * 3 * 3);
    auto p = pngPixel(rgb, w, 0, 0);
    CHECK(p[0] == 0);
    CHECK(p[1] == 255);
    CHECK(std::abs(int(p[2]) - 188) <= 1);
    CHECK(pngPixel(rgb, w, 4, 2) == std::array<uint8_t, 3>{0, 255, 255});
    p = pngPixel(rgb, w, 2, 1);
    CHECK((std::abs(int(p[0]) - 188) <= 1 && p[1] == 0 && p[2] == 255));
    CHECK(rgb == srgbPreviewRgb8(image));
    CHECK(entries(dir) == std::set<std::string>{"preview.png"});
}

TEST_CASE("PNG errors: bad buffers, missing directory, damaged files", "[io]") {
    fs::path dir = freshDir("png_errors");
    CHECK_THROWS_AS(writePngRgb8(dir / "a.png", 2, 2, std::vector<uint8_t>(11)), Error);
    CHECK_THROWS_AS(writePngRgb8(dir / "b.png", 0, 2, {}), Error);
    CHECK_THROWS_AS(writePngRgb8(dir / "no" / "c.png", 1, 1, {1, 2, 3}), Error);
    CHECK(entries(dir).empty());

    writeBytes(dir / "junk.png", "\x89PNG\r\n\x1a\n garbage garbage");
    uint32_t w = 0, h = 0;
    CHECK_THROWS_AS(readPngRgb8(dir / "junk.png", w, h), InputError);
    CHECK_THROWS_AS(readPngRgb8(dir / "absent.png", w, h), InputError);

    writePngRgb8(dir / "ok.png", 2, 1, {1, 2, 3, 250, 251, 252});
    std::string bytes = readBytes(dir / "ok.png");
    writeBytes(dir / "cut.png", bytes.substr(0, bytes.size() - 20));
    CHECK_THROWS_AS(readPngRgb8(dir / "cut.png", w, h), InputError);
    CHECK(readPngRgb8(dir / "ok.png", w, h) == std::vector<uint8_t>{1, 2, 3, 250, 251, 252});
}

// ---- comparison ----

TEST_CASE("compareAov: identical images pass", "[io]") {
    AovImage a = makeTestImage(16, 9);
    ImageDiff diff = compareAov(a, a, {});
    CHECK(passes(diff));
    CHECK_FALSE(diff.sizeMismatch);
    for (const ChannelStats* s : {&diff.color, &diff.depth, &diff.normal, &diff.source}) {
        CHECK(s->failingPixels == 0);
        CHECK(s->maxAbsDiff == 0.0f);
        CHECK(s->meanAbsDiff == 0.0);
    }
    CHECK_THAT(describe(diff), ContainsSubstring("color"));
}

TEST_CASE("compareAov: one changed pixel is counted with the right fraction", "[io]") {
    AovImage a = uniformImage(10, 10, hitPixel()), b = a;
    b.at(3, 7).color.y += 0.25f;
    ImageDiff diff = compareAov(a, b, {});
    CHECK(diff.color.failingPixels == 1);
    CHECK(diff.color.failingFraction == 0.01);
    CHECK(std::abs(diff.color.maxAbsDiff - 0.25f) < 1e-6f);
    CHECK(std::abs(diff.color.meanAbsDiff - 0.25 / 400.0) < 1e-9);
    CHECK(diff.depth.failingPixels == 0);
    CHECK(diff.normal.failingPixels == 0);
    CHECK_FALSE(passes(diff, {}));
    CompareTolerance lenient;
    lenient.maxFailingFraction = 0.01;
    CHECK(passes(diff, lenient));
    CHECK_THAT(describe(diff), ContainsSubstring("failing 1 px"));

    b = a;
    b.at(0, 0).color.w = a.at(0, 0).color.w - 0.0009f; // within tolerance
    b.at(1, 0).normal.y = -1.0f;                       // component-wise failure
    b.at(2, 0).source = 1.0f;
    diff = compareAov(a, b, {});
    CHECK(diff.color.failingPixels == 0);
    CHECK(diff.normal.failingPixels == 1);
    CHECK(diff.normal.maxAbsDiff == 2.0f);
    CHECK(diff.source.failingPixels == 1);
}

TEST_CASE("compareAov: depth infinities and relative tolerance", "[io]") {
    AovImage a = uniformImage(4, 1, hitPixel()), b = a;
    a.at(0, 0).depth = b.at(0, 0).depth = kInf;   // both misses: equal
    a.at(1, 0).depth = 1000.0f, b.at(1, 0).depth = 1000.5f; // 5e-4 relative: passes
    a.at(2, 0).depth = 0.5f, b.at(2, 0).depth = 0.5015f;    // 1.5e-3 against max(1, z): fails
    ImageDiff diff = compareAov(a, b, {});
    CHECK(diff.depth.failingPixels == 1);
    CHECK(std::abs(diff.depth.maxAbsDiff - 0.5f) < 1e-4f);

    b.at(2, 0).depth = 0.5f;
    b.at(3, 0).depth = kInf; // miss against hit
    diff = compareAov(a, b, {});
    CHECK(diff.depth.failingPixels == 1);
    CHECK(std::isinf(diff.depth.maxAbsDiff));

    b.at(3, 0).depth = a.at(3, 0).depth;
    b.at(0, 0).depth = -kInf;
    CHECK(compareAov(a, b, {}).depth.failingPixels == 1);

    b.at(0, 0).depth = kInf;
    b.at(1, 0).color.x = std::numeric_limits<float>::quiet_NaN(); // NaN never passes silently
    diff = compareAov(a, b, {});
    CHECK(diff.color.failingPixels == 1);
    CHECK(diff.depth.failingPixels == 0);
}

TEST_CASE("compareAov: size mismatch is reported", "[io]") {
    AovImage a = uniformImage(4, 4, hitPixel()), b = uniformImage(4, 5, hitPixel());
    ImageDiff diff = compareAov(a, b, {});
    CHECK(diff.sizeMismatch);
    CHECK_FALSE(passes(diff));
    CHECK_THAT(describe(diff), ContainsSubstring("size mismatch: 4x4 vs 4x5"));

    AovImage broken = a;
    broken.pixels.pop_back();
    CHECK_THROWS_AS(compareAov(a, broken, {}), Error);
}

TEST_CASE("writeDiffPng shows a, b and the failing pixels", "[io]") {
    fs::path dir = freshDir("diff_png");
    AovImage a = uniformImage(6, 4, hitPixel()), b = a;
    b.at(2, 1).color = {1.0f, 1.0f, 1.0f, 1.0f};
    b.at(4, 3).color.x += 0.0005f; // below tolerance: the brightest grey
    writeDiffPng(dir / "diff.png", a, b, {});

    uint32_t w = 0, h = 0;
    std::vector<uint8_t> rgb = readPngRgb8(dir / "diff.png", w, h);
    REQUIRE(w == 18);
    REQUIRE(h == 4);
    const auto preview = srgbPreviewRgb8(a);
    CHECK(pngPixel(rgb, w, 0, 0) == pngPixel(preview, 6, 0, 0));
    CHECK(pngPixel(rgb, w, 6 + 2, 1) == std::array<uint8_t, 3>{255, 255, 255});
    CHECK(pngPixel(rgb, w, 12 + 2, 1) == std::array<uint8_t, 3>{255, 0, 0});
    CHECK(pngPixel(rgb, w, 12 + 4, 3) == std::array<uint8_t, 3>{255, 255, 255});
    CHECK(pngPixel(rgb, w, 12 + 0, 0) == std::array<uint8_t, 3>{0, 0, 0});

    writeDiffPng(dir / "sizes.png", a, uniformImage(3, 5, hitPixel()), {});
    rgb = readPngRgb8(dir / "sizes.png", w, h);
    REQUIRE(w == 18);
    REQUIRE(h == 5);
    CHECK(pngPixel(rgb, w, 12 + 5, 0) == std::array<uint8_t, 3>{255, 0, 0}); // only in a
    CHECK(pngPixel(rgb, w, 12 + 1, 4) == std::array<uint8_t, 3>{255, 0, 0}); // only in b
    CHECK(pngPixel(rgb, w, 12 + 5, 4) == std::array<uint8_t, 3>{0, 0, 0});   // in neither
    CHECK(pngPixel(rgb, w, 12 + 1, 1) == std::array<uint8_t, 3>{0, 0, 0});   // equal
}
