// glTF 2.0 import. tinygltf does the JSON/URI/base64 work, but it silently ignores properties of
// the wrong type, drops invalid primitives and never checks data bounds, so the file passes
// through four gates before a single vertex is read:
//   1. the container: file readable, GLB chunks consistent, JSON nesting bounded;
//   2. a schema check on the raw JSON for every property that shapes geometry;
//   3. tinygltf itself (its errors become InputErrors);
//   4. semantic checks on the parsed model (indices, bounds, strides, node tree) as it is read.
#include "scene/gltf_import.h"
#include "scene/json_limits.h"

#include "core/error.h"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <string_view>

namespace meldrt {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

static_assert(std::endian::native == std::endian::little, "glTF data is little-endian; reads use memcpy");

constexpr uintmax_t kMaxFileBytes = uintmax_t(1) << 30;  // also keeps sizes within tinygltf's 32 bits
constexpr int kMaxJsonDepth = 128;                      // tinygltf recurses over extras
constexpr size_t kMaxTriangles = size_t(1) << 25;       // a tiny file may instance a mesh many times
constexpr size_t kMaxVertices = size_t(1) << 25;
constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A; // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;  // "BIN\0"

// Every failure names the file; callers supply the JSON-path-like field.
struct Source {
    std::string file;
    [[noreturn]] void fail(const std::string& field, const std::string& message) const {
        throw InputError(file, field, message);
    }
};

std::string item(const std::string& array, size_t index) { return array + "[" + std::to_string(index) + "]"; }
std::string member(const std::string& parent, const std::string& key) {
    return parent.empty() ? key : parent + "." + key;
}

// ---- 1. container ----

// Reads a regular file only: a URI naming /dev/zero or a FIFO must not hang the loader.
bool readRegularFile(const fs::path& path, std::vector<unsigned char>& out, std::string& why) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) { why = "not a regular file"; return false; }
    const uintmax_t size = fs::file_size(path, ec);
    if (ec) { why = "cannot read its size"; return false; }
    if (size > kMaxFileBytes) { why = "larger than 1 GiB"; return false; }
    std::ifstream in(path, std::ios::binary);
    if (!in) { why = "cannot open file"; return false; }
    out.assign(static_cast<size_t>(size), 0);
    if (size > 0) in.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(size));
    if (static_cast<uintmax_t>(in.gcount()) != size) { why = "read failed"; return false; }
    return true;
}

uint32_t readU32(const std::vector<unsigned char>& bytes, size_t at) {
    uint32_t v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
}

// Validates the GLB chunk layout completely, so that tinygltf's weaker checks (it lets the BIN
// chunk run 8 bytes past the end) can never be reached with inconsistent data. Returns the JSON.
std::string_view checkGlb(const Source& src, const std::vector<unsigned char>& bytes) {
    if (bytes.size() < 20 || readU32(bytes, 0) != kGlbMagic) src.fail("", "not a binary glTF (.glb) file");
    if (readU32(bytes, 4) != 2) src.fail("", "GLB version " + std::to_string(readU32(bytes, 4)) + " is not supported (need 2)");
    if (readU32(bytes, 8) != bytes.size())
        src.fail("", "GLB header says " + std::to_string(readU32(bytes, 8)) + " bytes but the file has " +
                         std::to_string(bytes.size()) + " (truncated or corrupt)");
    std::string_view json;
    size_t pos = 12;
    for (size_t chunk = 0; pos < bytes.size(); ++chunk) {
        const std::string name = "GLB chunk " + std::to_string(chunk);
        if (bytes.size() - pos < 8) src.fail("", name + " header is truncated");
        const uint32_t length = readU32(bytes, pos), type = readU32(bytes, pos + 4);
        if (length > bytes.size() - pos - 8) src.fail("", name + " runs past the end of the file");
        if (length % 4 != 0) src.fail("", name + " length is not a multiple of 4");
        if (chunk == 0 && (type != kChunkJson || length == 0)) src.fail("", "the first GLB chunk must be non-empty JSON");
        if (chunk == 1 && type != kChunkBin) src.fail("", "the second GLB chunk must be BIN");
        if (chunk == 0) json = std::string_view(reinterpret_cast<const char*>(bytes.data() + pos + 8), length);
        pos += 8 + size_t(length);
    }
    if (json.empty()) src.fail("", "GLB file has no JSON chunk");
    return json;
}

Json parseJson(const Source& src, std::string_view text) {
    checkJsonNesting(text, kMaxJsonDepth, src.file); // before any recursive JSON code runs
    try {
        return Json::parse(text.begin(), text.end());
    } catch (const Json::exception& e) {
        src.fail("", std::string("invalid JSON: ") + e.what());
    }
}

// ---- 2. schema of the geometry-relevant JSON ----

// Exporters write null for unset optional values, so null counts as absent.
const Json* find(const Json& object, const char* key) {
    auto it = object.find(key);
    return (it == object.end() || it->is_null()) ? nullptr : &*it;
}

class SchemaCheck {
public:
    SchemaCheck(const Source& src, bool binary) : src_(src), binary_(binary) {}

    void run(const Json& root) {
        if (!root.is_object()) src_.fail("", "the top-level JSON value is not an object");
        checkAsset(root);
        const Json* accessors = optArray(root, "accessors", "");
        accessorCount_ = accessors ? accessors->size() : 0;
        index(root, "scene", "");
        forEach(root, "scenes", "", [&](const Json& s, const std::string& f, size_t) { indexArray(s, "nodes", f); });
        forEach(root, "nodes", "", [&](const Json& n, const std::string& f, size_t) { checkNode(n, f); });
        forEach(root, "meshes", "", [&](const Json& m, const std::string& f, size_t) { checkMesh(m, f); });
        forEach(root, "accessors", "", [&](const Json& a, const std::string& f, size_t) { checkAccessor(a, f); });
        forEach(root, "bufferViews", "", [&](const Json& v, const std::string& f, size_t) { checkBufferView(v, f); });
        forEach(root, "buffers", "", [&](const Json& b, const std::string& f, size_t i) { checkBuffer(b, f, i); });
        checkRequiredExtensions(root);
    }

private:
    template <typename Fn> void forEach(const Json& parent, const char* key, const std::string& field, Fn fn) {
        const Json* array = optArray(parent, key, field);
        if (!array) return;
        for (size_t i = 0; i < array->size(); ++i) {
            const std::string f = item(member(field, key), i);
            if (!(*array)[i].is_object()) src_.fail(f, "must be an object");
            fn((*array)[i], f, i);
        }
    }

    const Json* optArray(const Json& parent, const char* key, const std::string& field) {
        const Json* v = find(parent, key);
        if (v && !v->is_array()) src_.fail(member(field, key), "must be an array");
        return v;
    }

    const Json& required(const Json& parent, const char* key, const std::string& field) {
        const Json* v = find(parent, key);
        if (!v) src_.fail(member(field, key), "is required");
        return *v;
    }

    // Indices must fit tinygltf's int, or it would silently wrap them onto valid-looking ones.
    void checkIndexValue(const Json& v, const std::string& field) {
        if (!v.is_number_unsigned() || v.get<uint64_t>() > uint64_t(std::numeric_limits<int32_t>::max()))
            src_.fail(field, "must be a non-negative integer index");
    }
    void index(const Json& parent, const char* key, const std::string& field) {
        if (const Json* v = find(parent, key)) checkIndexValue(*v, member(field, key));
    }
    void indexArray(const Json& parent, const char* key, const std::string& field) {
        if (const Json* a = optArray(parent, key, field))
            for (size_t i = 0; i < a->size(); ++i) checkIndexValue((*a)[i], item(member(field, key), i));
    }
    void unsignedValue(const Json& parent, const char* key, const std::string& field, bool isRequired) {
        const Json* v = isRequired ? &required(parent, key, field) : find(parent, key);
        if (v && !v->is_number_unsigned()) src_.fail(member(field, key), "must be a non-negative integer");
    }
    void numbers(const Json& parent, const char* key, const std::string& field, size_t count) {
        const Json* a = optArray(parent, key, field);
        if (!a) return;
        bool ok = count == 0 || a->size() == count;
        for (const Json& x : *a) ok = ok && x.is_number();
        if (!ok) src_.fail(member(field, key), count ? "must be an array of " + std::to_string(count) + " numbers" : "must be an array of numbers");
    }

    void checkAsset(const Json& root) {
        const Json& asset = required(root, "asset", "");
        if (!asset.is_object()) src_.fail("asset", "must be an object");
        const Json& version = required(asset, "version", "asset");
        if (!version.is_string()) src_.fail("asset.version", "must be a string");
        const std::string v = version.get<std::string>();
        if (v.rfind("2.", 0) != 0) src_.fail("asset.version", "glTF version \"" + v + "\" is not supported (need 2.x)");
    }

    void checkNode(const Json& node, const std::string& f) {
        index(node, "mesh", f);
        indexArray(node, "children", f);
        numbers(node, "matrix", f, 16);
        numbers(node, "translation", f, 3);
        numbers(node, "rotation", f, 4);
        numbers(node, "scale", f, 3);
        numbers(node, "weights", f, 0);
        const bool trs = find(node, "translation") || find(node, "rotation") || find(node, "scale");
        if (find(node, "matrix") && trs) src_.fail(member(f, "matrix"), "matrix and translation/rotation/scale are exclusive");
    }

    void checkMesh(const Json& mesh, const std::string& f) {
        const Json& prims = required(mesh, "primitives", f);
        if (!prims.is_array() || prims.empty()) src_.fail(member(f, "primitives"), "must be a non-empty array");
        numbers(mesh, "weights", f, 0);
        forEach(mesh, "primitives", f, [&](const Json& p, const std::string& pf, size_t) { checkPrimitive(p, pf); });
    }

    void checkPrimitive(const Json& prim, const std::string& f) {
        const Json& attributes = required(prim, "attributes", f);
        checkIndexMap(attributes, member(f, "attributes"));
        index(prim, "indices", f);
        // tinygltf checks this one itself, but without saying where.
        if (const Json* indices = find(prim, "indices"); indices && indices->get<uint64_t>() >= accessorCount_)
            src_.fail(member(f, "indices"), "accessor " + std::to_string(indices->get<uint64_t>()) + " is out of range (the file has " +
                                                std::to_string(accessorCount_) + " accessors)");
        unsignedValue(prim, "mode", f, false);
        if (const Json* mode = find(prim, "mode"); mode && mode->get<uint64_t>() > 6) src_.fail(member(f, "mode"), "must be 0..6");
        forEach(prim, "targets", f, [&](const Json& t, const std::string& tf, size_t) { checkIndexMap(t, tf); });
    }

    void checkIndexMap(const Json& map, const std::string& f) {
        if (!map.is_object()) src_.fail(f, "must be an object");
        for (auto it = map.begin(); it != map.end(); ++it) checkIndexValue(it.value(), member(f, it.key()));
    }

    void checkAccessor(const Json& a, const std::string& f) {
        index(a, "bufferView", f);
        unsignedValue(a, "byteOffset", f, false);
        unsignedValue(a, "componentType", f, true);
        unsignedValue(a, "count", f, true);
        if (!required(a, "type", f).is_string()) src_.fail(member(f, "type"), "must be a string");
        if (const Json* n = find(a, "normalized"); n && !n->is_boolean()) src_.fail(member(f, "normalized"), "must be a boolean");
    }

    void checkBufferView(const Json& v, const std::string& f) {
        checkIndexValue(required(v, "buffer", f), member(f, "buffer"));
        unsignedValue(v, "byteOffset", f, false);
        unsignedValue(v, "byteLength", f, true);
        unsignedValue(v, "byteStride", f, false);
        if (const Json* stride = find(v, "byteStride")) {
            const uint64_t s = stride->get<uint64_t>();
            if (s < 4 || s > 252 || s % 4 != 0) src_.fail(member(f, "byteStride"), "must be a multiple of 4 in [4, 252]");
        }
    }

    void checkBuffer(const Json& b, const std::string& f, size_t i) {
        unsignedValue(b, "byteLength", f, true);
        const Json* uri = find(b, "uri");
        if (uri && !uri->is_string()) src_.fail(member(f, "uri"), "must be a string");
        // Only buffer 0 of a .glb may live in the BIN chunk; tinygltf would hand it to any buffer.
        if (!uri && !(binary_ && i == 0)) src_.fail(member(f, "uri"), "is required (only the first buffer of a .glb may omit it)");
    }

    // Extensions that only touch materials/textures/lights cannot change the triangles we read.
    static bool geometryNeutral(const std::string& ext) {
        for (const char* prefix : {"KHR_materials_", "KHR_texture_", "EXT_texture_", "MSFT_texture_"})
            if (ext.rfind(prefix, 0) == 0) return true;
        // KHR_technique_webgl is the pre-ratification spelling still written by old converters.
        return ext == "KHR_lights_punctual" || ext == "KHR_techniques_webgl" || ext == "KHR_technique_webgl";
    }

    void checkRequiredExtensions(const Json& root) {
        const Json* required = optArray(root, "extensionsRequired", "");
        if (!required) return;
        for (size_t i = 0; i < required->size(); ++i) {
            const std::string f = item("extensionsRequired", i);
            if (!(*required)[i].is_string()) src_.fail(f, "must be a string");
            const std::string ext = (*required)[i].get<std::string>();
            if (!geometryNeutral(ext)) src_.fail(f, "required extension " + ext + " is not supported");
        }
    }

    const Source& src_;
    bool binary_;
    size_t accessorCount_ = 0;
};

// ---- 3. tinygltf ----

bool fsFileExists(const std::string& path, void* dirPrefix) {
    // Only paths joined onto the model's own directory: tinygltf would also search the working directory.
    const std::string& prefix = *static_cast<const std::string*>(dirPrefix);
    std::error_code ec;
    return path.compare(0, prefix.size(), prefix) == 0 && fs::is_regular_file(path, ec);
}
std::string fsExpandPath(const std::string& path, void*) { return path; } // no shell-style expansion
bool fsReadFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void*) {
    std::string why;
    if (readRegularFile(path, *out, why)) return true;
    if (err) *err = why;
    return false;
}
bool fsWriteFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
    if (err) *err = "writing is disabled";
    return false;
}
// Images are irrelevant to geometry; not decoding them keeps broken textures from failing a model.
bool skipImage(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int, void*) {
    return true;
}

std::string trimmed(std::string s) {
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
    std::replace(s.begin(), s.end(), '\n', ';');
    return s;
}

tinygltf::Model runTinyGltf(const Source& src, const std::vector<unsigned char>& bytes, bool binary,
                            std::string_view json, const fs::path& file) {
    std::error_code ec;
    const std::string baseDir = fs::absolute(file, ec).parent_path().string();
    std::string dirPrefix = baseDir.empty() || baseDir.back() == '/' ? baseDir : baseDir + "/";
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&skipImage, nullptr);
    loader.SetFsCallbacks({&fsFileExists, &fsExpandPath, &fsReadFile, &fsWriteFile, &dirPrefix});
    tinygltf::Model model;
    std::string err, warn;
    bool ok = false;
    try {
        ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(), unsigned(bytes.size()), baseDir)
                    : loader.LoadASCIIFromString(&model, &err, &warn, json.data(), unsigned(json.size()), baseDir);
    } catch (const std::exception& e) {
        src.fail("", std::string("glTF parser failed: ") + e.what());
    }
    // tinygltf sometimes reports an error yet returns true; either way the file is broken.
    if (!ok || !err.empty()) src.fail("", "glTF parser: " + (err.empty() ? std::string("failed") : trimmed(err)));
    return model;
}

// tinygltf drops entries it cannot parse, which would shift every index after them.
void checkParsedCounts(const Source& src, const Json& root, const tinygltf::Model& model) {
    auto count = [&](const char* key) { const Json* a = find(root, key); return a ? a->size() : size_t(0); };
    const bool same = count("scenes") == model.scenes.size() && count("nodes") == model.nodes.size() &&
                      count("meshes") == model.meshes.size() && count("accessors") == model.accessors.size() &&
                      count("bufferViews") == model.bufferViews.size() && count("buffers") == model.buffers.size();
    if (!same) src.fail("", "glTF parser dropped invalid entries");
    for (size_t m = 0; m < model.meshes.size(); ++m)
        if (root.at("meshes").at(m).at("primitives").size() != model.meshes[m].primitives.size())
            src.fail(item("meshes", m) + ".primitives", "glTF parser dropped invalid primitives");
}

// ---- 4. semantic checks and assembly ----

bool finite(const glm::dmat4& m) {
    for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
            if (!std::isfinite(m[c][r])) return false;
    return true;
}
bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// offset + stride * (count - 1) + element <= limit, without overflow.
bool fits(size_t offset, size_t stride, size_t count, size_t element, size_t limit) {
    if (offset > limit || element > limit - offset) return false;
    return count == 0 || (count - 1) <= (limit - offset - element) / stride;
}

// A validated accessor: every element lies inside its buffer's data.
struct View {
    const unsigned char* data = nullptr;
    size_t stride = 0;
    size_t count = 0;
    int componentType = 0;
};

enum class Expect { Vec3Float, Index };

glm::dvec3 readVec3(const View& v, size_t i) {
    float f[3];
    std::memcpy(f, v.data + i * v.stride, sizeof f);
    return {f[0], f[1], f[2]};
}

uint32_t readIndex(const View& v, size_t i) {
    const unsigned char* p = v.data + i * v.stride;
    if (v.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) return *p;
    if (v.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
        uint16_t s;
        std::memcpy(&s, p, 2);
        return s;
    }
    uint32_t u;
    std::memcpy(&u, p, 4);
    return u;
}

// Normal transform: the cofactor matrix (inverse transpose times |det|), pre-scaled so huge
// transforms do not overflow, with the sign of det so mirrored normals still point outwards.
glm::dmat3 normalMatrix(const glm::dmat4& world) {
    glm::dmat3 m(world);
    double scale = 0.0;
    for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) scale = std::max(scale, std::abs(m[c][r]));
    if (scale > 0.0) m /= scale;
    glm::dmat3 cof(glm::cross(m[1], m[2]), glm::cross(m[2], m[0]), glm::cross(m[0], m[1]));
    return glm::determinant(m) < 0.0 ? -cof : cof;
}

// One mesh instance reached from the scene: node, mesh and accumulated transform.
struct Draw {
    size_t node;
    size_t mesh;
    glm::dmat4 world;
};

class Builder {
public:
    Builder(const Source& src, const tinygltf::Model& model) : src_(src), model_(model) {}

    Mesh build() {
        const size_t scene = defaultScene();
        for (const Draw& d : collectDraws(scene))
            for (size_t p = 0; p < model_.meshes[d.mesh].primitives.size(); ++p) addPrimitive(d, p);
        if (out_.triangles.empty())
            src_.fail(item("scenes", scene), "the scene contains no triangles (only points, lines or nothing)");
        return std::move(out_);
    }

private:
    size_t defaultScene() const {
        const int s = model_.defaultScene;
        if (model_.scenes.empty())
            src_.fail(s >= 0 ? "scene" : "scenes", "the file has no scenes, so it has no geometry to show");
        if (s >= 0 && size_t(s) >= model_.scenes.size())
            src_.fail("scene", "scene " + std::to_string(s) + " is out of range (the file has " +
                                   std::to_string(model_.scenes.size()) + " scenes)");
        return s >= 0 ? size_t(s) : 0;
    }

    // State of the depth-first node walk: an explicit stack instead of recursion, so a deep or
    // cyclic hierarchy can neither overflow the call stack nor loop.
    enum NodeState : uint8_t { kUnseen, kOnStack, kDone };
    struct Frame {
        size_t node;
        glm::dmat4 world;
        size_t nextChild;
    };
    struct Walk {
        std::vector<uint8_t> state;
        std::vector<Frame> stack;
        std::vector<Draw> draws;
    };

    std::vector<Draw> collectDraws(size_t scene) const {
        Walk walk{std::vector<uint8_t>(model_.nodes.size(), kUnseen), {}, {}};
        const auto& roots = model_.scenes[scene].nodes;
        for (size_t k = 0; k < roots.size(); ++k) {
            enterNode(walk, roots[k], glm::dmat4(1.0), item(item("scenes", scene) + ".nodes", k), std::nullopt);
            while (!walk.stack.empty()) {
                Frame& top = walk.stack.back();
                const auto& children = model_.nodes[top.node].children;
                if (top.nextChild == children.size()) {
                    walk.state[top.node] = kDone;
                    walk.stack.pop_back();
                    continue;
                }
                const size_t parent = top.node, c = top.nextChild++;
                const glm::dmat4 world = top.world; // copied: enterNode() may reallocate the stack
                enterNode(walk, children[c], world, item(item("nodes", parent) + ".children", c), parent);
            }
        }
        return std::move(walk.draws);
    }

    // Visits one node: every node may be reached once, from a scene or from a single parent.
    void enterNode(Walk& walk, int node, const glm::dmat4& parentWorld, const std::string& field,
                   std::optional<size_t> parent) const {
        if (node < 0 || size_t(node) >= model_.nodes.size())
            src_.fail(field, "node " + std::to_string(node) + " is out of range (the file has " +
                                 std::to_string(model_.nodes.size()) + " nodes)");
        const size_t n = size_t(node);
        if (parent == n) src_.fail(field, "node " + std::to_string(n) + " is its own child");
        if (walk.state[n] == kOnStack) src_.fail(field, "node " + std::to_string(n) + " is its own ancestor (cycle)");
        if (walk.state[n] == kDone) src_.fail(field, "node " + std::to_string(n) + " is reached twice (nodes must form a tree)");
        walk.state[n] = kOnStack;
        const glm::dmat4 world = parentWorld * localTransform(n);
        if (!finite(world)) src_.fail(item("nodes", n), "the accumulated node transform is not finite");
        if (const int mesh = model_.nodes[n].mesh; mesh >= 0) {
            if (size_t(mesh) >= model_.meshes.size())
                src_.fail(item("nodes", n) + ".mesh", "mesh " + std::to_string(mesh) + " is out of range (the file has " +
                                                          std::to_string(model_.meshes.size()) + " meshes)");
            walk.draws.push_back({n, size_t(mesh), world});
        }
        walk.stack.push_back({n, world, 0});
    }

    glm::dmat4 localTransform(size_t n) const {
        const tinygltf::Node& node = model_.nodes[n];
        const std::string f = item("nodes", n);
        auto checkFinite = [&](const std::vector<double>& values, size_t size, const char* key) {
            if (!values.empty() && values.size() != size) src_.fail(f + "." + key, "must have " + std::to_string(size) + " numbers");
            for (double v : values)
                if (!std::isfinite(v)) src_.fail(f + "." + key, "is not finite");
        };
        checkFinite(node.matrix, 16, "matrix");
        checkFinite(node.translation, 3, "translation");
        checkFinite(node.rotation, 4, "rotation");
        checkFinite(node.scale, 3, "scale");
        if (!node.matrix.empty()) {
            glm::dmat4 m;
            for (int i = 0; i < 16; ++i) m[i / 4][i % 4] = node.matrix[size_t(i)]; // column-major, as glTF
            return m;
        }
        glm::dmat4 t(1.0), r(1.0), s(1.0);
        if (!node.translation.empty()) t[3] = glm::dvec4(node.translation[0], node.translation[1], node.translation[2], 1.0);
        if (!node.rotation.empty()) {
            glm::dquat q(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
            const double len = glm::length(q);
            if (!(len > 1e-12) || !std::isfinite(len)) src_.fail(f + ".rotation", "is not a unit quaternion");
            r = glm::mat4_cast(q / len);
        }
        if (!node.scale.empty()) s = glm::scale(glm::dmat4(1.0), glm::dvec3(node.scale[0], node.scale[1], node.scale[2]));
        return t * r * s;
    }

    // Bounds of a bufferView inside its buffer's actual data; returns its first byte.
    const unsigned char* bufferViewData(int index, const std::string& useField, size_t& length, size_t& stride) const {
        if (index < 0 || size_t(index) >= model_.bufferViews.size())
            src_.fail(useField, "bufferView " + std::to_string(index) + " is out of range (the file has " +
                                    std::to_string(model_.bufferViews.size()) + " bufferViews)");
        const tinygltf::BufferView& bv = model_.bufferViews[size_t(index)];
        const std::string f = item("bufferViews", size_t(index));
        if (bv.buffer < 0 || size_t(bv.buffer) >= model_.buffers.size())
            src_.fail(f + ".buffer", "buffer " + std::to_string(bv.buffer) + " is out of range (the file has " +
                                         std::to_string(model_.buffers.size()) + " buffers)");
        const size_t size = model_.buffers[size_t(bv.buffer)].data.size();
        if (bv.byteLength == 0) src_.fail(f + ".byteLength", "must be at least 1");
        if (bv.byteOffset > size) src_.fail(f + ".byteOffset", "starts past the end of buffers[" + std::to_string(bv.buffer) + "]");
        if (bv.byteLength > size - bv.byteOffset)
            src_.fail(f + ".byteLength", "byteOffset " + std::to_string(bv.byteOffset) + " + byteLength " + std::to_string(bv.byteLength) +
                                            " runs past the end of buffers[" + std::to_string(bv.buffer) + "] (" + std::to_string(size) + " bytes)");
        if (bv.byteStride != 0 && (bv.byteStride < 4 || bv.byteStride > 252 || bv.byteStride % 4 != 0))
            src_.fail(f + ".byteStride", "must be a multiple of 4 in [4, 252]");
        length = bv.byteLength;
        stride = bv.byteStride;
        return model_.buffers[size_t(bv.buffer)].data.data() + bv.byteOffset;
    }

    void checkAccessorType(const tinygltf::Accessor& acc, const std::string& f, Expect expect, const std::string& use) const {
        const int ct = acc.componentType;
        if (expect == Expect::Vec3Float) {
            if (ct != TINYGLTF_COMPONENT_TYPE_FLOAT)
                src_.fail(f + ".componentType", use + " needs componentType 5126 (FLOAT), got " + std::to_string(ct));
            if (acc.type != TINYGLTF_TYPE_VEC3) src_.fail(f + ".type", use + " needs type VEC3");
            return;
        }
        if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            src_.fail(f + ".componentType", use + " needs componentType 5121, 5123 or 5125 (unsigned), got " + std::to_string(ct));
        if (acc.type != TINYGLTF_TYPE_SCALAR) src_.fail(f + ".type", use + " needs type SCALAR");
    }

    View accessorView(int index, const std::string& useField, Expect expect) const {
        if (index < 0 || size_t(index) >= model_.accessors.size())
            src_.fail(useField, "accessor " + std::to_string(index) + " is out of range (the file has " +
                                    std::to_string(model_.accessors.size()) + " accessors)");
        const tinygltf::Accessor& acc = model_.accessors[size_t(index)];
        const std::string f = item("accessors", size_t(index));
        if (acc.sparse.isSparse) src_.fail(f + ".sparse", "sparse accessors are not supported");
        checkAccessorType(acc, f, expect, useField);
        if (acc.count == 0) src_.fail(f + ".count", "must be at least 1");
        if (acc.bufferView < 0) src_.fail(f + ".bufferView", "is required (accessors without data are not supported)");
        size_t length = 0, viewStride = 0;
        const unsigned char* base = bufferViewData(acc.bufferView, f + ".bufferView", length, viewStride);
        const size_t component = size_t(tinygltf::GetComponentSizeInBytes(uint32_t(acc.componentType)));
        const size_t element = component * size_t(tinygltf::GetNumComponentsInType(uint32_t(acc.type)));
        const std::string bvField = item("bufferViews", size_t(acc.bufferView));
        if (viewStride != 0 && viewStride < element)
            src_.fail(bvField + ".byteStride", "stride " + std::to_string(viewStride) + " is smaller than the " +
                                                   std::to_string(element) + "-byte elements of " + f);
        const size_t stride = viewStride ? viewStride : element;
        if (!fits(acc.byteOffset, stride, acc.count, element, length))
            src_.fail(f + (fits(acc.byteOffset, stride, 1, element, length) ? ".count" : ".byteOffset"),
                      "byteOffset + stride * (count - 1) + element size runs past the end of " + bvField + " (" +
                          std::to_string(length) + " bytes)");
        return {base + acc.byteOffset, stride, acc.count, acc.componentType};
    }

    // Morph target weights: the node's override the mesh's defaults.
    const std::vector<double>& weights(const Draw& d) const {
        const auto& nodeWeights = model_.nodes[d.node].weights;
        return nodeWeights.empty() ? model_.meshes[d.mesh].weights : nodeWeights;
    }

    // Rest-pose positions with non-zero default morph weights applied, in model space.
    std::vector<glm::vec3> readPositions(const Draw& d, const tinygltf::Primitive& prim, const std::string& pf, size_t& count) const {
        const std::string field = pf + ".attributes.POSITION";
        const View view = accessorView(prim.attributes.at("POSITION"), field, Expect::Vec3Float);
        count = view.count;
        if (out_.positions.size() + count > kMaxVertices) src_.fail(field, "the model has more than " + std::to_string(kMaxVertices) + " vertices");
        std::vector<glm::dvec3> local(count);
        for (size_t i = 0; i < count; ++i) {
            local[i] = readVec3(view, i);
            if (!finite(local[i])) src_.fail(field, "vertex " + std::to_string(i) + " is not finite");
        }
        applyMorphTargets(d, prim, pf, local);
        std::vector<glm::vec3> world(count);
        for (size_t i = 0; i < count; ++i) {
            world[i] = glm::vec3(glm::dvec3(d.world * glm::dvec4(local[i], 1.0)));
            if (!finite(world[i])) src_.fail(field, "vertex " + std::to_string(i) + " is not finite after the node transform");
        }
        return world;
    }

    bool morphed(const Draw& d, const tinygltf::Primitive& prim) const {
        const auto& w = weights(d);
        return !prim.targets.empty() && std::any_of(w.begin(), w.end(), [](double x) { return x != 0.0; });
    }

    void applyMorphTargets(const Draw& d, const tinygltf::Primitive& prim, const std::string& pf, std::vector<glm::dvec3>& local) const {
        if (!morphed(d, prim)) return;
        const auto& w = weights(d);
        if (w.size() != prim.targets.size())
            src_.fail(item("meshes", d.mesh) + ".weights", std::to_string(w.size()) + " weights for " +
                                                              std::to_string(prim.targets.size()) + " morph targets");
        for (size_t t = 0; t < prim.targets.size(); ++t) {
            auto it = prim.targets[t].find("POSITION");
            if (it == prim.targets[t].end() || w[t] == 0.0) continue;
            const std::string field = item(pf + ".targets", t) + ".POSITION";
            const View delta = accessorView(it->second, field, Expect::Vec3Float);
            if (delta.count != local.size()) src_.fail(field, "count differs from the POSITION count");
            for (size_t i = 0; i < local.size(); ++i) {
                local[i] += w[t] * readVec3(delta, i);
                if (!finite(local[i])) src_.fail(field, "morphed vertex " + std::to_string(i) + " is not finite");
            }
        }
    }

    std::vector<uint32_t> readIndices(const tinygltf::Primitive& prim, const std::string& pf, size_t vertexCount) const {
        std::vector<uint32_t> indices;
        if (prim.indices < 0) {
            indices.resize(vertexCount);
            for (size_t i = 0; i < vertexCount; ++i) indices[i] = uint32_t(i);
            return indices;
        }
        const std::string field = pf + ".indices";
        const View view = accessorView(prim.indices, field, Expect::Index);
        if (view.count > 3 * kMaxTriangles) src_.fail(field, "the model has more than " + std::to_string(kMaxTriangles) + " triangles");
        indices.resize(view.count);
        for (size_t i = 0; i < view.count; ++i) {
            indices[i] = readIndex(view, i);
            if (indices[i] >= vertexCount)
                src_.fail(field, "index " + std::to_string(indices[i]) + " at position " + std::to_string(i) +
                                     " is out of range (POSITION has " + std::to_string(vertexCount) + " vertices)");
        }
        return indices;
    }

    // Triangle lists as they are; strips and fans converted keeping their orientation.
    std::vector<glm::uvec3> assemble(int mode, const std::vector<uint32_t>& idx, const std::string& countField) const {
        std::vector<glm::uvec3> tris;
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (idx.size() % 3 != 0) src_.fail(countField, "count " + std::to_string(idx.size()) + " is not a multiple of 3");
            for (size_t i = 0; i + 2 < idx.size(); i += 3) tris.emplace_back(idx[i], idx[i + 1], idx[i + 2]);
            return tris;
        }
        if (idx.size() < 3) src_.fail(countField, "a triangle strip or fan needs at least 3 vertices");
        for (size_t i = 0; i + 2 < idx.size(); ++i) {
            if (mode == TINYGLTF_MODE_TRIANGLE_FAN) tris.emplace_back(idx[0], idx[i + 1], idx[i + 2]);
            else if (i % 2 == 0) tris.emplace_back(idx[i], idx[i + 1], idx[i + 2]);
            else tris.emplace_back(idx[i + 1], idx[i], idx[i + 2]);
        }
        return tris;
    }

    // Given normals, transformed; nullopt when absent or when any is unusable (zero, non-finite,
    // or stale because morph targets moved the vertices).
    std::optional<std::vector<glm::vec3>> readNormals(const Draw& d, const tinygltf::Primitive& prim, const std::string& pf,
                                                      size_t vertexCount) const {
        auto it = prim.attributes.find("NORMAL");
        if (it == prim.attributes.end()) return std::nullopt;
        const std::string field = pf + ".attributes.NORMAL";
        const View view = accessorView(it->second, field, Expect::Vec3Float);
        if (view.count != vertexCount)
            src_.fail(field, "count " + std::to_string(view.count) + " differs from the POSITION count " + std::to_string(vertexCount));
        if (morphed(d, prim)) return std::nullopt;
        const glm::dmat3 nm = normalMatrix(d.world);
        std::vector<glm::vec3> normals(vertexCount);
        for (size_t i = 0; i < vertexCount; ++i) {
            const glm::dvec3 n = nm * readVec3(view, i);
            const double len = glm::length(n);
            if (!std::isfinite(len) || !(len > 0.0)) return std::nullopt;
            normals[i] = glm::vec3(n / len);
            if (!finite(normals[i]) || normals[i] == glm::vec3(0.0f)) return std::nullopt;
        }
        return normals;
    }

    void addPrimitive(const Draw& d, size_t p) {
        const tinygltf::Primitive& prim = model_.meshes[d.mesh].primitives[p];
        const std::string pf = item(item("meshes", d.mesh) + ".primitives", p);
        const int mode = prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
            return; // points and lines have no surface
        if (!prim.attributes.count("POSITION")) src_.fail(pf + ".attributes", "a triangle primitive needs a POSITION attribute");
        size_t vertexCount = 0;
        std::vector<glm::vec3> positions = readPositions(d, prim, pf, vertexCount);
        const std::vector<uint32_t> indices = readIndices(prim, pf, vertexCount);
        const size_t triangleCount = mode == TINYGLTF_MODE_TRIANGLES ? indices.size() / 3 : indices.size();
        if (out_.triangles.size() + triangleCount > kMaxTriangles) // before assemble() allocates them
            src_.fail(pf, "the model has more than " + std::to_string(kMaxTriangles) + " triangles");
        std::vector<glm::uvec3> tris = assemble(mode, indices, pf + (prim.indices >= 0 ? ".indices" : ".attributes.POSITION"));
        // A mirroring transform turns counter-clockwise into clockwise; swap to stay outward-facing.
        if (glm::determinant(glm::dmat3(d.world)) < 0.0)
            for (glm::uvec3& t : tris) std::swap(t.y, t.z);
        append(positions, readNormals(d, prim, pf, vertexCount), tris);
    }

    static glm::dvec3 faceCross(const std::vector<glm::vec3>& pos, const glm::uvec3& t) {
        const glm::dvec3 a(pos[t.x]), b(pos[t.y]), c(pos[t.z]);
        return glm::cross(b - a, c - a);
    }

    // Appends kept (non-zero-area) triangles and only the vertices they use, so unused vertices
    // cannot stretch the bounds used for normalisation.
    void append(const std::vector<glm::vec3>& pos, const std::optional<std::vector<glm::vec3>>& normals,
                const std::vector<glm::uvec3>& tris) {
        constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
        std::vector<uint32_t> remap(pos.size(), kNone);
        std::vector<glm::dvec3> accum;
        std::vector<glm::vec3> fallback;
        const size_t base = out_.positions.size();
        for (const glm::uvec3& t : tris) {
            const glm::dvec3 n = faceCross(pos, t);
            if (!(glm::length(n) > 0.0)) continue; // zero area: no surface, no usable normal
            glm::uvec3 mapped;
            for (int k = 0; k < 3; ++k) {
                uint32_t& r = remap[t[k]];
                if (r == kNone) {
                    r = uint32_t(out_.positions.size());
                    out_.positions.push_back(pos[t[k]]);
                    out_.normals.push_back(normals ? (*normals)[t[k]] : glm::vec3(0.0f));
                    accum.emplace_back(0.0);
                    fallback.emplace_back(glm::normalize(n));
                }
                mapped[k] = r;
                accum[r - base] += n; // |n| is twice the area: area-weighted
            }
            out_.triangles.push_back(mapped);
        }
        if (normals) return;
        for (size_t i = 0; i < accum.size(); ++i) {
            const double len = glm::length(accum[i]);
            out_.normals[base + i] = len > 0.0 ? glm::vec3(accum[i] / len) : fallback[i];
        }
    }

    const Source& src_;
    const tinygltf::Model& model_;
    Mesh out_;
};

std::string lowerExtension(const fs::path& file) {
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

} // namespace

Mesh loadGltfMesh(const std::filesystem::path& file) {
    const Source src{file.string()};
    const std::string ext = lowerExtension(file);
    if (ext != ".gltf" && ext != ".glb") src.fail("", "unsupported model format \"" + ext + "\" (expected .gltf or .glb)");
    std::vector<unsigned char> bytes;
    std::string why;
    if (!readRegularFile(file, bytes, why)) src.fail("", why == "larger than 1 GiB" ? "file is larger than 1 GiB" : "cannot open file");
    const bool binary = ext == ".glb";
    const std::string_view jsonText =
        binary ? checkGlb(src, bytes) : std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    const Json root = parseJson(src, jsonText);
    SchemaCheck(src, binary).run(root);
    const tinygltf::Model model = runTinyGltf(src, bytes, binary, jsonText, file);
    checkParsedCounts(src, root, model);
    return Builder(src, model).build();
}

void normaliseToModelCube(Mesh& mesh, const std::string& file) {
    if (mesh.positions.empty()) throw InputError(file, "mesh", "the mesh has no vertices");
    for (const glm::vec3& p : mesh.positions)
        if (!finite(p)) throw InputError(file, "mesh", "the mesh has non-finite vertices");
    const Aabb box = mesh.bounds();
    const glm::dvec3 lo(box.lo), hi(box.hi);
    const glm::dvec3 centre = 0.5 * (lo + hi);
    const double longest = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
    const double scale = 0.8 / longest;
    if (!(longest > 0.0) || !std::isfinite(scale))
        throw InputError(file, "mesh", "the mesh has zero extent (all vertices coincide)");
    for (glm::vec3& p : mesh.positions)
        p = glm::clamp(glm::vec3((glm::dvec3(p) - centre) * scale), glm::vec3(-0.4f), glm::vec3(0.4f));
    // Uniform scaling keeps directions; renormalising only removes drift from earlier stages.
    for (glm::vec3& n : mesh.normals) {
        const float len = glm::length(n);
        n = len > 0.0f && std::isfinite(len) ? n / len : glm::vec3(0.0f, 1.0f, 0.0f);
    }
}

} // namespace meldrt
