// Mesh SDF cache (format and policy in sdf_cache.h). Every read is validated in full before a
// single value is trusted; every failure is a reason string, never an exception to the caller.
#include "sdf/sdf_cache.h"

#include "core/error.h"
#include "io/exr_io.h"
#include "sdf/mesh_sdf.h"

#include <openvdb/version.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <stdexcept>

namespace meldrt {
namespace fs = std::filesystem;
namespace {

constexpr char kMagic[8] = {'M', 'E', 'L', 'D', 'S', 'D', 'F', '\0'};
constexpr size_t kHeaderSize = 8 + 4 + 4 + 8 + 8 + 8;

struct Fnv1a {
    uint64_t state = 0xcbf29ce484222325ull;
    void bytes(const void* data, size_t size) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (size_t i = 0; i < size; ++i) state = (state ^ p[i]) * 0x100000001b3ull;
    }
    template <typename T>
    void value(const T& v) { bytes(&v, sizeof(v)); }
};

uint64_t checksum(const std::vector<float>& values) {
    Fnv1a h;
    h.bytes(values.data(), values.size() * sizeof(float));
    return h.state;
}

struct Header {
    uint32_t version = 0, resolution = 0;
    uint64_t key = 0, count = 0, checksum = 0;
};

std::array<unsigned char, kHeaderSize> encode(const Header& h) {
    std::array<unsigned char, kHeaderSize> out{};
    unsigned char* p = out.data();
    auto put = [&p](const void* v, size_t n) { std::memcpy(p, v, n); p += n; };
    put(kMagic, 8);
    put(&h.version, 4);
    put(&h.resolution, 4);
    put(&h.key, 8);
    put(&h.count, 8);
    put(&h.checksum, 8);
    return out;
}

// Empty when the magic matches; fills h either way.
std::string decode(const std::array<unsigned char, kHeaderSize>& in, Header& h) {
    const unsigned char* p = in.data();
    if (std::memcmp(p, kMagic, 8) != 0) return "bad magic";
    p += 8;
    auto get = [&p](void* v, size_t n) { std::memcpy(v, p, n); p += n; };
    get(&h.version, 4);
    get(&h.resolution, 4);
    get(&h.key, 8);
    get(&h.count, 8);
    get(&h.checksum, 8);
    return "";
}

std::string headerMismatch(const Header& h, uint64_t key, uint32_t resolution) {
    if (h.version != kSdfCacheFormatVersion) return "format version " + std::to_string(h.version);
    if (h.resolution != resolution) return "resolution " + std::to_string(h.resolution);
    if (h.key != key) return "key mismatch";
    if (h.count != uint64_t(resolution) * resolution * resolution) return "value count mismatch";
    return "";
}

std::string badValue(const std::vector<float>& values, float band) {
    for (float v : values)
        if (!(std::abs(v) <= band)) return "value outside the band";
    return "";
}

// The grid when `file` is a valid cache file for the request; else nullopt and the reason. The
// size check comes first so that a damaged header can never size an allocation.
std::optional<DenseGrid> readCacheFile(const fs::path& file, uint64_t key, uint32_t resolution, float band,
                                       std::string& reason) {
    const uint64_t count = uint64_t(resolution) * resolution * resolution;
    std::error_code ec;
    const uintmax_t size = fs::file_size(file, ec);
    if (ec) { reason = "no cache file"; return std::nullopt; }
    if (size != kHeaderSize + count * sizeof(float)) { reason = "wrong file size (truncated?)"; return std::nullopt; }
    std::ifstream in(file, std::ios::binary);
    std::array<unsigned char, kHeaderSize> raw{};
    in.read(reinterpret_cast<char*>(raw.data()), std::streamsize(raw.size()));
    Header h;
    if (!in) reason = "unreadable header";
    else if (reason = decode(raw, h); reason.empty()) reason = headerMismatch(h, key, resolution);
    if (!reason.empty()) return std::nullopt;
    DenseGrid grid;
    grid.resolution = resolution;
    grid.values.resize(count);
    in.read(reinterpret_cast<char*>(grid.values.data()), std::streamsize(count * sizeof(float)));
    if (!in) reason = "unreadable values";
    else if (checksum(grid.values) != h.checksum) reason = "checksum mismatch";
    else reason = badValue(grid.values, band);
    if (!reason.empty()) return std::nullopt;
    return grid;
}

void writeStream(const fs::path& temp, const Header& header, const DenseGrid& grid) {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open for writing");
    const auto raw = encode(header);
    out.write(reinterpret_cast<const char*>(raw.data()), std::streamsize(raw.size()));
    out.write(reinterpret_cast<const char*>(grid.values.data()), std::streamsize(grid.values.size() * sizeof(float)));
    out.close();
    if (!out) throw std::runtime_error("write failed");
}

// Empty on success, else why the file could not be stored.
std::string writeCacheFile(const fs::path& dir, const fs::path& file, uint64_t key, const DenseGrid& grid) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return "cannot create directory: " + ec.message();
    const Header header{kSdfCacheFormatVersion, grid.resolution, key, grid.values.size(), checksum(grid.values)};
    try {
        writeFileAtomically(file, [&](const fs::path& temp) { writeStream(temp, header, grid); });
    } catch (const std::exception& e) {
        return e.what();
    }
    return "";
}

void warnCacheDisabledOnce(const fs::path& dir, const std::string& reason) {
    static std::once_flag once;
    std::call_once(once, [&] {
        std::cerr << "meldrt: warning: SDF cache disabled: " << dir.string() << ": " << reason << "\n";
    });
}

std::string environment(const char* name) {
    const char* value = std::getenv(name);
    return value ? std::string(value) : std::string();
}

} // namespace

uint64_t meshSdfCacheKey(const Mesh& mesh, uint32_t resolution, float bandObject, SdfSign sign) {
    Fnv1a h;
    h.bytes("meldrt mesh sdf", 15);
    h.value(kSdfCacheFormatVersion);
    h.value(uint32_t(OPENVDB_LIBRARY_VERSION_NUMBER)); // a new OpenVDB may produce other values
    h.value(resolution);
    h.value(bandObject);
    h.value(uint32_t(sign));
    h.value(uint64_t(mesh.positions.size()));
    for (const glm::vec3& p : mesh.positions) {
        h.value(p.x);
        h.value(p.y);
        h.value(p.z);
    }
    h.value(uint64_t(mesh.triangles.size()));
    for (const glm::uvec3& t : mesh.triangles) {
        h.value(t.x);
        h.value(t.y);
        h.value(t.z);
    }
    return h.state;
}

fs::path meshSdfCacheFile(const fs::path& cacheDir, uint64_t key) {
    char name[40];
    std::snprintf(name, sizeof(name), "mesh-sdf-%016llx.bin", static_cast<unsigned long long>(key));
    return cacheDir / name;
}

DenseGrid loadOrBuildMeshSdf(const Mesh& mesh, uint32_t resolution, float bandObject, const fs::path& cacheDir,
                             SdfCacheReport* report, SdfSign sign) {
    validateMeshSdfInputs(mesh, resolution, bandObject);
    SdfCacheReport local;
    SdfCacheReport& r = report ? *report : local;
    r = SdfCacheReport{};
    if (cacheDir.empty()) return buildMeshSdf(mesh, resolution, bandObject, sign);

    const uint64_t key = meshSdfCacheKey(mesh, resolution, bandObject, sign);
    r.file = meshSdfCacheFile(cacheDir, key);
    std::string rejected;
    std::optional<DenseGrid> cached =
        readCacheFile(r.file, key, resolution, effectiveSdfBand(resolution, bandObject), rejected);
    if (cached) {
        r.outcome = SdfCacheOutcome::Hit;
        return std::move(*cached);
    }

    DenseGrid grid = buildMeshSdf(mesh, resolution, bandObject, sign);
    const std::string writeProblem = writeCacheFile(cacheDir, r.file, key, grid);
    if (writeProblem.empty()) {
        r.outcome = SdfCacheOutcome::Built;
        r.reason = rejected == "no cache file" ? std::string() : rejected;
    } else {
        r.outcome = SdfCacheOutcome::BuiltUncached;
        r.reason = writeProblem;
        warnCacheDisabledOnce(cacheDir, writeProblem);
    }
    return grid;
}

fs::path defaultSdfCacheDir() {
    if (std::string dir = environment("MELDRT_CACHE_DIR"); !dir.empty()) return dir;
    if (std::string xdg = environment("XDG_CACHE_HOME"); !xdg.empty() && fs::path(xdg).is_absolute())
        return fs::path(xdg) / "meldrt";
    if (std::string home = environment("HOME"); !home.empty()) return fs::path(home) / ".cache" / "meldrt";
    std::error_code ec;
    fs::path temp = fs::temp_directory_path(ec);
    if (ec || temp.empty()) temp = "/tmp";
    return temp / "meldrt-cache";
}

} // namespace meldrt
