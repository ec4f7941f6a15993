// PNG I/O through libpng's simplified API (png_image): it reports errors via return codes and
// image.message instead of longjmp, which would skip C++ destructors.
#include "io/png_io.h"

#include "core/error.h"
#include "io/exr_io.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace meldrt {
namespace fs = std::filesystem;

uint8_t linearToSrgb8(float linear) {
    // !(x > 0) also catches NaN.
    double c = !(linear > 0.0f) ? 0.0 : (linear >= 1.0f ? 1.0 : double(linear));
    double encoded = c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
    return uint8_t(std::lround(encoded * 255.0));
}

std::vector<uint8_t> srgbPreviewRgb8(const AovImage& image) {
    std::vector<uint8_t> rgb;
    rgb.reserve(image.pixels.size() * 3);
    for (const gpu::PixelAov& p : image.pixels) {
        rgb.push_back(linearToSrgb8(p.color.x));
        rgb.push_back(linearToSrgb8(p.color.y));
        rgb.push_back(linearToSrgb8(p.color.z));
    }
    return rgb;
}

void writePng(const fs::path& file, const AovImage& image) {
    if (image.pixels.size() != size_t(image.width) * image.height)
        throw Error(file.string() + ": pixel count does not match " + std::to_string(image.width) + "x" +
                    std::to_string(image.height));
    writePngRgb8(file, image.width, image.height, srgbPreviewRgb8(image));
}

void writePngRgb8(const fs::path& file, uint32_t width, uint32_t height, const std::vector<uint8_t>& rgb) {
    if (width == 0 || height == 0) throw Error(file.string() + ": cannot write an empty image");
    if (width > 0x7fffffffu / 3 || height > 0x7fffffffu)
        throw Error(file.string() + ": image too large for PNG");
    if (rgb.size() != size_t(width) * height * 3)
        throw Error(file.string() + ": RGB buffer size does not match " + std::to_string(width) + "x" +
                    std::to_string(height));
    writeFileAtomically(file, [&](const fs::path& temp) {
        png_image image{};
        image.version = PNG_IMAGE_VERSION;
        image.width = width;
        image.height = height;
        image.format = PNG_FORMAT_RGB; // 8-bit non-linear: libpng tags the file sRGB
        int ok = png_image_write_to_file(&image, temp.c_str(), 0, rgb.data(), 0, nullptr);
        std::string message = image.message;
        png_image_free(&image);
        if (!ok) throw std::runtime_error("libpng: " + message);
    });
}

namespace {

// libpng allocates each ancillary chunk's claimed length before reading it (Debian builds it
// without a chunk-size limit), so an 80-byte file whose tEXt claims 1.7 GB costs 1.7 GB. Walk the
// chunk table first: every chunk must fit in what is left of the file.
void checkPngChunks(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError(file.string(), "", "cannot open the file");
    std::error_code ec;
    const uint64_t size = uint64_t(fs::file_size(file, ec));
    if (ec) return; // not a regular file: libpng says why
    unsigned char head[8];
    if (!in.read(reinterpret_cast<char*>(head), 8)) return; // too short: libpng says why
    uint64_t pos = 8;
    while (pos + 8 <= size) {
        if (!in.read(reinterpret_cast<char*>(head), 8)) return;
        const uint32_t length = uint32_t(head[0]) << 24 | uint32_t(head[1]) << 16 | uint32_t(head[2]) << 8 | head[3];
        const std::string type(reinterpret_cast<const char*>(head + 4), 4);
        const std::string printable = std::all_of(type.begin(), type.end(), [](char c) {
            return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z');
        }) ? type : std::string("?");
        // length, type, data, CRC
        if (uint64_t(length) + 12 > size - pos)
            throw InputError(file.string(), "", "chunk '" + printable + "' at byte " + std::to_string(pos) + " claims " +
                                                    std::to_string(length) + " bytes, more than the file holds (truncated?)");
        if (type == "IEND") return;
        pos += uint64_t(length) + 12;
        in.seekg(std::streamoff(pos));
    }
}

} // namespace

std::vector<uint8_t> readPngRgb8(const fs::path& file, uint32_t& width, uint32_t& height) {
    checkPngChunks(file);
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&image, file.c_str())) {
        std::string message = image.message;
        png_image_free(&image);
        throw InputError(file.string(), "", "not a readable PNG file: " + message);
    }
    if (uint64_t(image.width) * image.height > kMaxReadPixels) {
        png_image_free(&image);
        throw InputError(file.string(), "", "image too large");
    }
    // Deflate expands at most 1032:1 and a pixel takes at least 1 bit (8 per byte), so a file
    // claiming more pixels than this cannot hold them: refuse it before allocating and clearing
    // the output (a 70-byte header could otherwise claim 8192x8192 and cost 200 MB).
    std::error_code ec;
    const uintmax_t fileSize = fs::file_size(file, ec);
    if (!ec && uint64_t(image.width) * image.height > uint64_t(fileSize) * 8 * 1032) {
        png_image_free(&image);
        throw InputError(file.string(), "", "file is too small to hold its " + std::to_string(image.width) + "x" +
                                                std::to_string(image.height) + " pixels (truncated?)");
    }
    image.format = PNG_FORMAT_RGB;
    std::vector<uint8_t> rgb(PNG_IMAGE_SIZE(image), 0); // zero: alpha composites onto black
    if (!png_image_finish_read(&image, nullptr, rgb.data(), 0, nullptr)) {
        std::string message = image.message;
        png_image_free(&image);
        throw InputError(file.string(), "", "not a readable PNG file: " + message);
    }
    width = image.width;
    height = image.height;
    return rgb;
}

} // namespace meldrt
