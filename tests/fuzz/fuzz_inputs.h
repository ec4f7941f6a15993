// Shared by the libFuzzer targets (tests/fuzz/fuzz_*.cpp) and the regression replay test
// (tests/unit/test_fuzz_regressions.cpp): each loader reads a file, so every input is written
// into a private scratch directory first and then handed to the public API.
//
// The contract checked is the one the loaders document: any input either loads or throws
// meldrt::Error (InputError for bad input). Every other exception escapes the replay functions
// (libFuzzer reports it as a crash; the unit test fails), and memory errors, UB, leaks, hangs and
// huge allocations are caught by the sanitizers and libFuzzer's limits.
#pragma once

#include "core/error.h"
#include "io/exr_io.h"
#include "io/png_io.h"
#include "scene/gltf_import.h"
#include "scene/scene.h"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <unistd.h>
#include <vector>

namespace meldrt::fuzz {

namespace detail {

inline void writeBytes(const std::filesystem::path& path, const void* data, size_t size) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (size > 0) out.write(static_cast<const char*>(data), std::streamsize(size));
    out.close();
    if (!out) throw std::runtime_error("fuzz harness: cannot write " + path.string());
}

inline void putU32(std::vector<uint8_t>& out, uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(uint8_t(v >> (8 * i)));
}

// The one model the harnesses provide: a single triangle (3 float positions, 3 uint16 indices).
inline std::vector<uint8_t> triangleBuffer() {
    const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint16_t indices[3] = {0, 1, 2};
    std::vector<uint8_t> bin(sizeof positions + sizeof indices);
    std::memcpy(bin.data(), positions, sizeof positions);
    std::memcpy(bin.data() + sizeof positions, indices, sizeof indices);
    return bin; // 42 bytes
}

inline std::string triangleJson(const char* bufferUri) {
    std::string buffer = bufferUri ? std::string("{\"byteLength\":42,\"uri\":\"") + bufferUri + "\"}"
                                   : std::string("{\"byteLength\":42}");
    return "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
           "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}],"
           "\"buffers\":[" + buffer + "],"
           "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}],"
           "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]},"
           "{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}]}";
}

inline std::vector<uint8_t> triangleGlb() {
    std::string json = triangleJson(nullptr);
    while (json.size() % 4 != 0) json += ' ';
    std::vector<uint8_t> bin = triangleBuffer();
    while (bin.size() % 4 != 0) bin.push_back(0);
    std::vector<uint8_t> out;
    putU32(out, 0x46546C67); // "glTF"
    putU32(out, 2);
    putU32(out, uint32_t(12 + 8 + json.size() + 8 + bin.size()));
    putU32(out, uint32_t(json.size()));
    putU32(out, 0x4E4F534A); // "JSON"
    out.insert(out.end(), json.begin(), json.end());
    putU32(out, uint32_t(bin.size()));
    putU32(out, 0x004E4942); // "BIN\0"
    out.insert(out.end(), bin.begin(), bin.end());
    return out;
}

struct Scratch {
    std::filesystem::path dir;
    Scratch() {
        const char* tmp = std::getenv("TMPDIR");
        std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/meldrt-fuzz-XXXXXX";
        std::vector<char> buf(pattern.begin(), pattern.end());
        buf.push_back('\0');
        if (!mkdtemp(buf.data())) throw std::runtime_error("fuzz harness: mkdtemp failed for " + pattern);
        dir = buf.data();
        // The models a scene input may name (paths are relative to the scene file): model.glb,
        // model.gltf (buffer in tri.bin), and tri.bin itself for glTF inputs with an external buffer.
        const std::vector<uint8_t> bin = triangleBuffer();
        const std::vector<uint8_t> glb = triangleGlb();
        const std::string gltf = triangleJson("tri.bin");
        writeBytes(dir / "tri.bin", bin.data(), bin.size());
        writeBytes(dir / "model.glb", glb.data(), glb.size());
        writeBytes(dir / "model.gltf", gltf.data(), gltf.size());
    }
    ~Scratch() {
        std::error_code ignored;
        std::filesystem::remove_all(dir, ignored);
    }
};

inline const std::filesystem::path& scratchDir() {
    static Scratch scratch;
    return scratch.dir;
}

inline std::filesystem::path writeInput(const char* name, const uint8_t* data, size_t size) {
    std::filesystem::path path = scratchDir() / name;
    writeBytes(path, data, size);
    return path;
}

// Runs one load; meldrt::Error (the documented failure) counts as handled, its what() goes to
// *error when given.
template <typename Fn> bool handled(Fn fn, std::string* error) {
    try {
        fn();
        return true;
    } catch (const meldrt::Error& e) {
        if (error) *error = e.what();
        return false;
    }
}

} // namespace detail

// Each returns true when the input loaded, false when it was rejected with meldrt::Error (whose
// message goes to *error when given).
inline bool replayScene(const uint8_t* data, size_t size, std::string* error = nullptr) {
    const auto path = detail::writeInput("scene.json", data, size);
    return detail::handled([&] { (void)loadScene(path); }, error);
}

// Inputs starting with the GLB magic are written as .glb, everything else as .gltf.
inline bool replayGltf(const uint8_t* data, size_t size, std::string* error = nullptr) {
    const bool glb = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    const auto path = detail::writeInput(glb ? "input.glb" : "input.gltf", data, size);
    return detail::handled([&] {
        Mesh mesh = loadGltfMesh(path);
        normaliseToModelCube(mesh, path.string());
    }, error);
}

inline bool replayExr(const uint8_t* data, size_t size, std::string* error = nullptr) {
    const auto path = detail::writeInput("input.exr", data, size);
    return detail::handled([&] { (void)readExr(path); }, error);
}

inline bool replayPng(const uint8_t* data, size_t size, std::string* error = nullptr) {
    const auto path = detail::writeInput("input.png", data, size);
    return detail::handled([&] {
        uint32_t w = 0, h = 0;
        (void)readPngRgb8(path, w, h);
    }, error);
}

} // namespace meldrt::fuzz
