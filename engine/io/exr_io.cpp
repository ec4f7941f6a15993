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

#include <algorithm>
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

// ---- header pre-check, before OpenEXR parses the file ----
//
// OpenEXR 3.1 trusts size fields of the header when it allocates: an attribute's 4-byte size
// becomes one `new char[size]` (found by fuzzing: a 1 KB file asked for 1.8 GB), and the data
// window, tile size and compression fix the line-offset table, the line/tile buffers and our own
// pixel array. So the header is walked here first, and a file is refused unless every attribute
// lies inside the file, the offset table fits in what follows the header, the buffers OpenEXR
// will allocate stay bounded, and the file is large enough to plausibly decompress into its data
// window. Only single-part scanline or tiled images are accepted (what writeExr writes); the
// multi-part and deep flags are refused.

constexpr uint64_t kMaxHeaderBytes = uint64_t(64) << 20;   // previews/ICC profiles fit easily
constexpr int64_t kMaxExtent = int64_t(1) << 16;           // per axis; 8K frames are 7680 wide
constexpr int64_t kMaxCoordinate = int64_t(1) << 30;       // keeps OpenEXR's int maths in range
constexpr uint64_t kMaxBufferBytes = uint64_t(256) << 20;  // one line block or tile of all channels
constexpr size_t kMaxChannels = 1024;
// Bytes of decoded pixel data per byte of file: zlib tops out near 1032:1, RLE at 64:1; PIZ and
// DWA on constant images go further, so the bound is generous. NO_COMPRESSION stores raw data.
constexpr uint64_t kMaxCompressionRatio = 4096;

struct HeaderReader {
    const fs::path& file;
    const std::string& bytes; // the file's first min(size, kMaxHeaderBytes) bytes
    size_t pos = 0;

    // Fields name attributes and channels read from the file: non-printable bytes become '?'.
    [[noreturn]] void fail(std::string field, const std::string& message) const {
        for (char& c : field)
            if (c < 0x20 || c > 0x7e) c = '?';
        throwInput(file, field, message);
    }
    void need(size_t n, const std::string& what) const {
        if (bytes.size() - pos < n) fail("", what + " runs past the end of the file (truncated?)");
    }
    uint32_t u32(const std::string& what) {
        need(4, what);
        uint32_t v = uint32_t(uint8_t(bytes[pos])) | uint32_t(uint8_t(bytes[pos + 1])) << 8 |
                     uint32_t(uint8_t(bytes[pos + 2])) << 16 | uint32_t(uint8_t(bytes[pos + 3])) << 24;
        pos += 4;
        return v;
    }
    int32_t i32(const std::string& what) { return int32_t(u32(what)); }
    std::string cstring(size_t maxLength, const std::string& what) {
        const size_t end = bytes.find('\0', pos);
        if (end == std::string::npos) fail("", what + " runs past the end of the file (truncated?)");
        if (end - pos > maxLength) fail("", what + " is longer than " + std::to_string(maxLength) + " characters");
        std::string s = bytes.substr(pos, end - pos);
        pos = end + 1;
        return s;
    }
};

struct ExrLayout {
    bool haveWindow = false, haveChannels = false, haveCompression = false, haveTiles = false;
    int64_t xMin = 0, yMin = 0, xMax = -1, yMax = -1;
    int compression = -1;
    uint32_t tileX = 0, tileY = 0;
    int levelMode = 0;
    double bytesPerPixel = 0.0; // all channels, subsampling honoured
    size_t headerEnd = 0;
};

int linesPerChunk(int compression) {
    switch (compression) {
    case 0: case 1: case 2: return 1;    // NONE, RLE, ZIPS
    case 3: case 5: return 16;           // ZIP, PXR24
    case 4: case 6: case 7: case 8: return 32; // PIZ, B44, B44A, DWAA
    case 9: return 256;                  // DWAB
    default: return 0;
    }
}

// Value sizes of OpenEXR 3.1's fixed-size attribute types; -1 for the others (chlist, preview,
// string, stringvector, floatvector, and unknown types, which OpenEXR keeps as opaque bytes).
int32_t fixedAttributeSize(const std::string& type) {
    static const std::pair<const char*, int32_t> kSizes[] = {
        {"box2i", 16}, {"box2f", 16}, {"chromaticities", 32}, {"compression", 1}, {"deepImageState", 1},
        {"double", 8}, {"envmap", 1}, {"float", 4}, {"int", 4}, {"keycode", 28}, {"lineOrder", 1},
        {"m33f", 36}, {"m33d", 72}, {"m44f", 64}, {"m44d", 128}, {"rational", 8}, {"tiledesc", 9},
        {"timecode", 8}, {"v2i", 8}, {"v2f", 8}, {"v2d", 16}, {"v3i", 12}, {"v3f", 12}, {"v3d", 24}};
    for (const auto& [name, size] : kSizes)
        if (type == name) return size;
    return -1;
}

// Channel names may be 255 characters in any file (OpenEXR's Name::SIZE - 1).
void readChannelList(HeaderReader& r, size_t end, const std::string& attribute, ExrLayout& layout) {
    size_t count = 0;
    while (true) {
        if (r.pos >= end) r.fail(attribute, "channel list is not terminated");
        const std::string name = r.cstring(255, "channel name");
        if (name.empty()) break;
        const std::string f = "channel " + name;
        const int32_t type = r.i32("channel list");
        r.need(4, "channel list");
        r.pos += 4; // pLinear + reserved
        const int32_t xs = r.i32("channel list"), ys = r.i32("channel list");
        if (type < 0 || type > 2) r.fail(f, "unknown pixel type " + std::to_string(type));
        if (xs < 1 || ys < 1) r.fail(f, "invalid sampling " + std::to_string(xs) + "x" + std::to_string(ys));
        if (++count > kMaxChannels) r.fail(attribute, "more than " + std::to_string(kMaxChannels) + " channels");
        layout.bytesPerPixel += (type == 1 ? 2.0 : 4.0) / (double(xs) * double(ys));
    }
    if (r.pos != end) r.fail(attribute, "channel list size does not match its contents");
}

ExrLayout readLayout(const fs::path& file, const std::string& bytes) {
    HeaderReader r{file, bytes};
    if (bytes.size() < 8 || bytes.compare(0, 4, "\x76\x2f\x31\x01", 4) != 0) r.fail("", "not an EXR file (bad magic number)");
    r.pos = 4;
    const uint32_t version = r.u32("version");
    if ((version & 0xff) != 2) r.fail("", "EXR version " + std::to_string(version & 0xff) + " is not supported (need 2)");
    const uint32_t flags = version & ~uint32_t(0xff);
    if (flags & (0x800u | 0x1000u)) r.fail("", "deep and multi-part EXR files are not supported");
    if (flags & ~uint32_t(0x200 | 0x400)) r.fail("", "unknown EXR version flags");
    const size_t nameLimit = (flags & 0x400) ? 255 : 31;
    ExrLayout layout;
    while (true) {
        const std::string name = r.cstring(nameLimit, "attribute name");
        if (name.empty()) break;
        const std::string type = r.cstring(nameLimit, "type of attribute " + name);
        const int32_t size = r.i32("size of attribute " + name);
        if (size < 0 || size_t(size) > bytes.size() - r.pos)
            r.fail(name, "attribute size " + std::to_string(size) + " runs past the end of the file (truncated or damaged)");
        const size_t valueEnd = r.pos + size_t(size);
        // OpenEXR reads a value of a known type by its type, not by the size field, and goes on
        // from wherever that stopped: a size that disagrees would make it parse a different
        // header from the one checked here, so both must agree.
        if (const int32_t fixed = fixedAttributeSize(type); fixed >= 0 && size != fixed)
            r.fail(name, "a " + type + " attribute is " + std::to_string(fixed) + " bytes, its size says " + std::to_string(size));
        if (type == "chlist") {
            ExrLayout ignored;
            readChannelList(r, valueEnd, name, name == "channels" ? layout : ignored);
            r.pos = valueEnd - size_t(size);
        } else if (type == "preview") {
            if (size < 8) r.fail(name, "preview attribute is too short");
            const uint64_t pw = r.u32(name), ph = r.u32(name);
            if (pw * ph * 4 != uint64_t(size) - 8) r.fail(name, "preview size does not match its pixel data");
            r.pos = valueEnd - size_t(size);
        }
        auto expect = [&](const char* wantType) {
            if (type != wantType) r.fail(name, std::string("must be a ") + wantType + " attribute");
        };
        if (name == "dataWindow") {
            expect("box2i");
            layout.xMin = r.i32(name); layout.yMin = r.i32(name); layout.xMax = r.i32(name); layout.yMax = r.i32(name);
            layout.haveWindow = true;
        } else if (name == "compression") {
            expect("compression");
            layout.compression = uint8_t(bytes[r.pos]);
            layout.haveCompression = true;
        } else if (name == "tiles") {
            expect("tiledesc");
            layout.tileX = r.u32(name);
            layout.tileY = r.u32(name);
            layout.levelMode = uint8_t(bytes[r.pos]) & 0x0f;
            layout.haveTiles = true;
        } else if (name == "channels") {
            expect("chlist");
            layout.haveChannels = true;
        }
        r.pos = valueEnd;
    }
    layout.headerEnd = r.pos;
    if (!layout.haveWindow) r.fail("dataWindow", "missing");
    if (!layout.haveChannels) r.fail("channels", "missing");
    if (!layout.haveCompression) r.fail("compression", "missing");
    if ((flags & 0x200) && !layout.haveTiles) r.fail("tiles", "missing in a tiled file");
    if (!(flags & 0x200)) layout.haveTiles = false; // a stray tiles attribute in a scanline file is ignored
    return layout;
}

void precheckExr(const fs::path& file) {
    std::error_code ec;
    const uintmax_t fileSize = fs::file_size(file, ec);
    if (ec) throwInput(file, "", "cannot read its size");
    std::string bytes(size_t(std::min<uint64_t>(fileSize, kMaxHeaderBytes)), '\0');
    std::ifstream in(file, std::ios::binary);
    if (!in || !in.read(bytes.data(), std::streamsize(bytes.size()))) throwInput(file, "", "cannot read file");
    const ExrLayout layout = readLayout(file, bytes);
    HeaderReader r{file, bytes};

    for (int64_t c : {layout.xMin, layout.yMin, layout.xMax, layout.yMax})
        if (c < -kMaxCoordinate || c > kMaxCoordinate) r.fail("dataWindow", "coordinate " + std::to_string(c) + " is out of range");
    const int64_t w = layout.xMax - layout.xMin + 1, h = layout.yMax - layout.yMin + 1;
    if (w <= 0 || h <= 0) r.fail("dataWindow", "empty data window");
    if (w > kMaxExtent || h > kMaxExtent || uint64_t(w) * uint64_t(h) > kMaxReadPixels)
        r.fail("dataWindow", "image too large: " + std::to_string(w) + "x" + std::to_string(h));
    const int lines = linesPerChunk(layout.compression);
    if (lines == 0) r.fail("compression", "unknown compression " + std::to_string(layout.compression));

    uint64_t chunks = 0; // at least this many line-offset table entries follow the header
    double blockBytes = 0.0;
    if (layout.haveTiles) {
        if (layout.tileX < 1 || layout.tileY < 1 || layout.tileX > kMaxExtent || layout.tileY > kMaxExtent)
            r.fail("tiles", "invalid tile size " + std::to_string(layout.tileX) + "x" + std::to_string(layout.tileY));
        if (layout.levelMode > 2) r.fail("tiles", "unknown level mode " + std::to_string(layout.levelMode));
        chunks = uint64_t((w + layout.tileX - 1) / layout.tileX) * uint64_t((h + layout.tileY - 1) / layout.tileY);
        // Reading a tiled file line by line caches a full row of tiles.
        blockBytes = std::max(double(layout.tileX), double(w)) * double(layout.tileY) * layout.bytesPerPixel;
    } else {
        chunks = uint64_t((h + lines - 1) / lines);
        blockBytes = double(w) * double(lines) * layout.bytesPerPixel;
    }
    if (blockBytes > double(kMaxBufferBytes))
        r.fail(layout.haveTiles ? "tiles" : "dataWindow", "a line block or tile row would need more than " +
                                                              std::to_string(kMaxBufferBytes >> 20) + " MiB");
    if (chunks * 8 > fileSize - layout.headerEnd)
        r.fail("", "the line-offset table runs past the end of the file (truncated?)");
    const double rawBytes = double(w) * double(h) * layout.bytesPerPixel;
    const uint64_t ratio = layout.compression == 0 ? 1 : kMaxCompressionRatio;
    if (rawBytes > double(fileSize) * double(ratio))
        r.fail("", "the file is too small to hold its " + std::to_string(w) + "x" + std::to_string(h) + " pixels (truncated?)");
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
    precheckExr(file);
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
