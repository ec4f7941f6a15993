// EXR writer/reader for AovImage (OpenEXR 3.1 C++ API) and the atomic file replacement helper.
// OpenEXR reports errors with Iex exceptions (std::exception subclasses); they are converted to
// meldrt::Error / InputError here so callers never see library types.
#include "io/exr_io.h"

#include "core/error.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStdIO.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstddef>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>

#include "core/platform.h"

namespace meldrt {
namespace fs = std::filesystem;

namespace {

// Unique per process and call, so concurrent writers (threads or processes) never share a temp.
fs::path temporaryPathFor(const fs::path& file) {
    static std::atomic<uint64_t> counter{0};
    std::string name = "." + file.filename().string() + ".tmp-" + std::to_string(currentProcessId()) + "-" +
                       std::to_string(counter.fetch_add(1));
    return file.parent_path() / name;
}

void requireOutputDirectory(const fs::path& file) {
    if (file.filename().empty()) throw Error(file.string() + ": output path has no file name");
    fs::path dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
        throw Error(file.string() + ": output directory does not exist: " + dir.string());
}

void validateImage(const fs::path& file, const AovImage& image) {
    if (image.width == 0 || image.height == 0)
        throw Error(file.string() + ": cannot write an empty image");
    if (image.width > uint32_t(INT_MAX) || image.height > uint32_t(INT_MAX))
        throw Error(file.string() + ": image too large for EXR");
    if (image.pixels.size() != size_t(image.width) * image.height)
        throw Error(file.string() + ": pixel count does not match " + std::to_string(image.width) + "x" +
                    std::to_string(image.height));
}

// Addresses of each channel's first value, in kExrChannels order; all share PixelAov's stride.
std::array<const float*, 9> channelPointers(const gpu::PixelAov& p) {
    return {&p.color.x, &p.color.y, &p.color.z, &p.color.w, &p.depth,
            &p.normal.x, &p.normal.y, &p.normal.z, &p.source};
}

Imf::Header makeHeader(const AovImage& image) {
    Imf::Header header(int(image.width), int(image.height));
    header.compression() = Imf::ZIP_COMPRESSION;
    header.lineOrder() = Imf::INCREASING_Y;
    for (const char* name : kExrChannels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    return header;
}

// The writer only reads through these pointers; OpenEXR's Slice just takes a non-const char*.
Imf::FrameBuffer writeFrameBuffer(const AovImage& image) {
    const size_t xStride = sizeof(gpu::PixelAov);
    const size_t yStride = xStride * image.width;
    Imf::FrameBuffer fb;
    auto pointers = channelPointers(image.pixels[0]);
    for (size_t c = 0; c < pointers.size(); ++c) {
        char* base = const_cast<char*>(reinterpret_cast<const char*>(pointers[c]));
        fb.insert(kExrChannels[c], Imf::Slice(Imf::FLOAT, base, xStride, yStride));
    }
    return fb;
}

void writeExrStream(const fs::path& temp, const AovImage& image) {
    std::ofstream os(temp, std::ios::binary | std::ios::trunc);
    if (!os) throw std::system_error(errno, std::generic_category(), "cannot create " + temp.string());
    {
        Imf::StdOFStream stream(os, temp.c_str());
        Imf::OutputFile out(stream, makeHeader(image));
        out.setFrameBuffer(writeFrameBuffer(image));
        out.writePixels(int(image.height));
    } // ~OutputFile writes the line-offset table and swallows errors: check the stream instead.
    os.close();
    if (os.fail()) throw std::runtime_error("write error (disk full?)");
}

[[noreturn]] void throwInput(const fs::path& file, const std::string& field, const std::string& message) {
    throw InputError(file.string(), field, message);
}

// Checks the data window and channel list before anything is allocated.
void checkReadableHeader(const fs::path& file, const Imf::Header& header) {
    const Imath::Box2i dw = header.dataWindow();
    const int64_t w = int64_t(dw.max.x) - dw.min.x + 1;
    const int64_t h = int64_t(dw.max.y) - dw.min.y + 1;
    if (w <= 0 || h <= 0) throwInput(file, "dataWindow", "empty data window");
    if (uint64_t(w) * uint64_t(h) > kMaxReadPixels)
        throwInput(file, "dataWindow", "image too large: " + std::to_string(w) + "x" + std::to_string(h));
    for (const char* name : kExrChannels) {
        const Imf::Channel* channel = header.channels().findChannel(name);
        if (!channel) throwInput(file, std::string("channel ") + name, "missing");
        if (channel->xSampling != 1 || channel->ySampling != 1)
            throwInput(file, std::string("channel ") + name, "subsampled channels are not supported");
    }
}

AovImage readExrUnchecked(const fs::path& file) {
    Imf::InputFile in(file.c_str());
    checkReadableHeader(file, in.header());
    if (!in.isComplete()) throwInput(file, "", "file is incomplete (truncated?)");

    const Imath::Box2i dw = in.header().dataWindow();
    AovImage image;
    image.width = uint32_t(dw.max.x - dw.min.x + 1);
    image.height = uint32_t(dw.max.y - dw.min.y + 1);
    image.pixels.assign(size_t(image.width) * image.height, gpu::PixelAov{});

    // Slice::Make offsets the base by the data-window origin without out-of-range pointer maths.
    const size_t xStride = sizeof(gpu::PixelAov);
    const size_t yStride = xStride * image.width;
    Imf::FrameBuffer fb;
    auto pointers = channelPointers(image.pixels[0]);
    for (size_t c = 0; c < pointers.size(); ++c)
        fb.insert(kExrChannels[c], Imf::Slice::Make(Imf::FLOAT, pointers[c], dw, xStride, yStride));
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
    return image;
}

} // namespace

void writeFileAtomically(const fs::path& file, const std::function<void(const fs::path&)>& write) {
    requireOutputDirectory(file);
    const fs::path temp = temporaryPathFor(file);
    TemporaryFileRegistration removedOnInterrupt(temp);
    try {
        write(temp);
        syncFileToDisk(temp);
        fs::rename(temp, file);
    } catch (const std::exception& e) {
        std::error_code ignored;
        fs::remove(temp, ignored);
        throw Error(file.string() + ": cannot write: " + e.what());
    }
}

void writeExr(const fs::path& file, const AovImage& image) {
    validateImage(file, image);
    writeFileAtomically(file, [&](const fs::path& temp) { writeExrStream(temp, image); });
}

AovImage readExr(const fs::path& file) {
    std::error_code ec;
    if (!fs::exists(file, ec)) throwInput(file, "", "no such file");
    if (!fs::is_regular_file(file, ec)) throwInput(file, "", "not a regular file");
    try {
        return readExrUnchecked(file);
    } catch (const InputError&) {
        throw;
    } catch (const std::exception& e) {
        throwInput(file, "", std::string("not a readable EXR file: ") + e.what());
    }
}

} // namespace meldrt
