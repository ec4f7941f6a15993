// glTF import: real models (Suzanne, the assimp glTF2 test corpus), one hand-made file per
// validation rule, and truncated / byte-flipped copies that must load or fail cleanly.
#include "core/error.h"
#include "scene/builtin_meshes.h"
#include "scene/gltf_import.h"

#include <catch2/catch_test_macros.hpp>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

using namespace meldrt;
namespace fs = std::filesystem;
using Json = nlohmann::json;
using Bytes = std::vector<unsigned char>;

namespace {

const fs::path kSuzanne = fs::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb";
const fs::path kAssimpGltf = "/usr/share/assimp/models/glTF2";

fs::path freshDir(const std::string& name) {
    const fs::path dir = fs::path(MELDRT_TEST_TMP) / "gltf" / name;
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

Bytes readBytes(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const fs::path& file, const Bytes& bytes) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

void writeText(const fs::path& file, const std::string& text) { writeBytes(file, Bytes(text.begin(), text.end())); }

bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Empty when the mesh is usable: triangles, one finite unit normal per finite vertex, indices in range.
std::string meshProblem(const Mesh& m) {
    if (m.triangles.empty()) return "no triangles";
    if (m.normals.size() != m.positions.size()) return "normal count differs from vertex count";
    for (size_t i = 0; i < m.positions.size(); ++i) {
        if (!finite(m.positions[i])) return "non-finite position";
        if (!finite(m.normals[i]) || std::abs(glm::length(m.normals[i]) - 1.0f) > 1e-4f) return "normal not unit length";
    }
    for (const glm::uvec3& t : m.triangles)
        if (t.x >= m.positions.size() || t.y >= m.positions.size() || t.z >= m.positions.size()) return "index out of range";
    return "";
}

// The contract for untrusted files: a usable mesh, or an InputError naming the file. Anything
// else (another exception type, a crash, a sanitizer report) fails the test run.
enum class Outcome { Loaded, Rejected };
Outcome loadOrReject(const fs::path& file, std::string* message = nullptr) {
    try {
        const Mesh m = loadGltfMesh(file);
        const std::string problem = meshProblem(m);
        INFO(file.string() << ": " << problem);
        REQUIRE(problem == "");
        return Outcome::Loaded;
    } catch (const InputError& e) {
        INFO(e.what());
        REQUIRE(std::string(e.what()).find(file.string()) != std::string::npos);
        if (message) *message = e.what();
        return Outcome::Rejected;
    }
}

double signedVolume(const Mesh& m) {
    double v = 0.0;
    for (const glm::uvec3& t : m.triangles)
        v += glm::dot(glm::dvec3(m.positions[t.x]), glm::cross(glm::dvec3(m.positions[t.y]), glm::dvec3(m.positions[t.z])));
    return v / 6.0;
}

// True when every vertex normal lies on the outer side of each face using it.
bool normalsAgreeWithFaces(const Mesh& m) {
    for (const glm::uvec3& t : m.triangles) {
        const glm::dvec3 a(m.positions[t.x]), b(m.positions[t.y]), c(m.positions[t.z]);
        const glm::dvec3 f = glm::cross(b - a, c - a);
        for (int k = 0; k < 3; ++k)
            if (glm::dot(glm::dvec3(m.normals[t[k]]), f) <= 0.0) return false;
    }
    return true;
}

// ---- hand-made models ----

std::string base64(const Bytes& data) {
    static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < data.size(); i += 3) {
        const uint32_t n = uint32_t(data[i]) << 16 | (i + 1 < data.size() ? uint32_t(data[i + 1]) << 8 : 0u) |
                           (i + 2 < data.size() ? uint32_t(data[i + 2]) : 0u);
        out += digits[(n >> 18) & 63];
        out += digits[(n >> 12) & 63];
        out += i + 1 < data.size() ? digits[(n >> 6) & 63] : '=';
        out += i + 2 < data.size() ? digits[n & 63] : '=';
    }
    return out;
}

template <typename T> void append(Bytes& bytes, const T& value) {
    const size_t at = bytes.size();
    bytes.resize(at + sizeof(T));
    std::memcpy(bytes.data() + at, &value, sizeof(T));
}

// The box mesh as glTF: indices (u16, 72 bytes) | positions (288) | normals (288), one buffer.
struct TestModel {
    Json json;
    Bytes bin;

    static constexpr size_t kPositions = 72, kNormals = 360;

    static TestModel box() {
        const Mesh box = makeBoxMesh(0.4f);
        TestModel t;
        for (const glm::uvec3& tri : box.triangles)
            for (int k = 0; k < 3; ++k) append(t.bin, uint16_t(tri[k]));
        for (const glm::vec3& p : box.positions) append(t.bin, p);
        for (const glm::vec3& n : box.normals) append(t.bin, n);
        t.json = Json::parse(R"({
          "asset": {"version": "2.0"},
          "scene": 0,
          "scenes": [{"nodes": [0]}],
          "nodes": [{"mesh": 0}],
          "meshes": [{"primitives": [{"attributes": {"POSITION": 1, "NORMAL": 2}, "indices": 0, "mode": 4}]}],
          "accessors": [
            {"bufferView": 0, "componentType": 5123, "count": 36, "type": "SCALAR"},
            {"bufferView": 1, "componentType": 5126, "count": 24, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 24, "type": "VEC3"}],
          "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 72},
            {"buffer": 0, "byteOffset": 72, "byteLength": 288},
            {"buffer": 0, "byteOffset": 360, "byteLength": 288}],
          "buffers": [{"byteLength": 648}]
        })");
        return t;
    }

    void setFloat(size_t offset, float value) { std::memcpy(bin.data() + offset, &value, sizeof value); }
    void setU16(size_t offset, uint16_t value) { std::memcpy(bin.data() + offset, &value, sizeof value); }

    // Writes NAME.gltf with the buffer embedded as a data: URI, or beside it as NAME.bin.
    fs::path write(const fs::path& dir, const std::string& name, bool embedded) const {
        Json j = json;
        if (j.contains("buffers") && j["buffers"].is_array() && !j["buffers"].empty() && !j["buffers"][0].contains("uri")) {
            if (embedded) {
                j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(bin);
            } else {
                writeBytes(dir / (name + ".bin"), bin);
                j["buffers"][0]["uri"] = name + ".bin";
            }
        }
        const fs::path file = dir / (name + ".gltf");
        writeText(file, j.dump(1));
        return file;
    }
};

// A flat unit quad in z = 0 given as a strip or fan (4 vertices, u8 indices).
TestModel quad(int mode, std::vector<uint8_t> indices) {
    TestModel t;
    for (glm::vec3 p : {glm::vec3(0, 0, 0), glm::vec3(1, 0, 0), glm::vec3(0, 1, 0), glm::vec3(1, 1, 0)}) append(t.bin, p);
    for (uint8_t i : indices) append(t.bin, i);
    while (t.bin.size() % 4) t.bin.push_back(0);
    t.json = Json::parse(R"({"asset": {"version": "2.0"}, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                    {"bufferView": 1, "componentType": 5121, "count": 4, "type": "SCALAR"}],
      "bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 4}]})");
    t.json["meshes"][0]["primitives"][0]["mode"] = mode;
    t.json["buffers"] = Json::array({Json{{"byteLength", t.bin.size()}}});
    return t;
}

struct BadCase {
    const char* name;
    std::function<void(TestModel&)> breakIt;
    const char* field;   // InputError::field() must start with this
    const char* message; // and what() must contain this
};

std::vector<BadCase> badCases() {
    const float inf = std::numeric_limits<float>::infinity();
    return {
        {"index_out_of_range", [](TestModel& t) { t.setU16(10, 24); }, "meshes[0].primitives[0].indices", "out of range"},
        {"index_count_not_multiple_of_3", [](TestModel& t) { t.json["accessors"][0]["count"] = 35; },
         "meshes[0].primitives[0].indices", "multiple of 3"},
        {"bufferview_past_buffer", [](TestModel& t) { t.json["bufferViews"][2]["byteLength"] = 289; }, "bufferViews[2].byteLength", "past the end"},
        {"bufferview_offset_past_buffer", [](TestModel& t) { t.json["bufferViews"][2]["byteOffset"] = 4000; }, "bufferViews[2].byteOffset", "past the end"},
        {"accessor_count_past_bufferview", [](TestModel& t) { t.json["accessors"][1]["count"] = 25; }, "accessors[1].count", "past the end"},
        {"accessor_offset_past_bufferview", [](TestModel& t) { t.json["accessors"][1]["byteOffset"] = 280; }, "accessors[1].byteOffset", "past the end"},
        {"huge_accessor_count", [](TestModel& t) { t.json["accessors"][1]["count"] = 1ull << 62; }, "accessors[1].count", "past the end"},
        {"stride_smaller_than_element", [](TestModel& t) { t.json["bufferViews"][1]["byteStride"] = 8; }, "bufferViews[1].byteStride", "smaller"},
        {"stride_not_multiple_of_4", [](TestModel& t) { t.json["bufferViews"][1]["byteStride"] = 13; }, "bufferViews[1].byteStride", "multiple of 4"},
        {"infinite_position", [inf](TestModel& t) { t.setFloat(TestModel::kPositions + 4 * 12 + 4, inf); },
         "meshes[0].primitives[0].attributes.POSITION", "not finite"},
        {"nan_position", [](TestModel& t) { t.setFloat(TestModel::kPositions, std::nanf("")); },
         "meshes[0].primitives[0].attributes.POSITION", "not finite"},
        {"position_overflows_after_transform", [](TestModel& t) { t.json["nodes"][0]["scale"] = {1e39, 1, 1}; },
         "meshes[0].primitives[0].attributes.POSITION", "after the node transform"},
        {"transform_overflows", [](TestModel& t) {
             t.json["nodes"] = Json::parse(R"([{"scale": [1e300, 1, 1], "children": [1]}, {"scale": [1e300, 1, 1], "mesh": 0}])");
         }, "nodes[1]", "not finite"},
        {"node_cycle", [](TestModel& t) { t.json["nodes"] = Json::parse(R"([{"children": [1]}, {"mesh": 0, "children": [0]}])"); },
         "nodes[1].children", "cycle"},
        {"self_child", [](TestModel& t) { t.json["nodes"][0]["children"] = {0}; }, "nodes[0].children", "its own child"},
        {"node_reached_twice", [](TestModel& t) { t.json["scenes"][0]["nodes"] = {0, 0}; }, "scenes[0].nodes[1]", "twice"},
        {"node_with_two_parents", [](TestModel& t) {
             t.json["nodes"] = Json::parse(R"([{"children": [2]}, {"children": [2]}, {"mesh": 0}])");
             t.json["scenes"][0]["nodes"] = {0, 1};
         }, "nodes[1].children", "twice"},
        {"scene_node_out_of_range", [](TestModel& t) { t.json["scenes"][0]["nodes"] = {5}; }, "scenes[0].nodes[0]", "out of range"},
        {"child_out_of_range", [](TestModel& t) { t.json["nodes"][0]["children"] = {7}; }, "nodes[0].children[0]", "out of range"},
        {"scene_index_without_scenes", [](TestModel& t) { t.json.erase("scenes"); }, "scene", "no scenes"},
        {"no_scenes", [](TestModel& t) { t.json.erase("scenes"); t.json.erase("scene"); }, "scenes", "no scenes"},
        {"scene_out_of_range", [](TestModel& t) { t.json["scene"] = 3; }, "scene", "out of range"},
        {"scene_wrong_type", [](TestModel& t) { t.json["scene"] = "0"; }, "scene", "integer"},
        {"no_triangles", [](TestModel& t) { t.json["meshes"][0]["primitives"][0]["mode"] = 1; }, "scenes[0]", "no triangles"},
        {"empty_scene", [](TestModel& t) { t.json["scenes"][0].erase("nodes"); }, "scenes[0]", "no triangles"},
        {"sparse_accessor", [](TestModel& t) {
             t.json["accessors"][1]["sparse"] = Json::parse(
                 R"({"count": 1, "indices": {"bufferView": 0, "componentType": 5123}, "values": {"bufferView": 1}})");
         }, "accessors[1].sparse", "not supported"},
        {"position_component_type", [](TestModel& t) { t.json["accessors"][1]["componentType"] = 5123; }, "accessors[1].componentType", "FLOAT"},
        {"position_type", [](TestModel& t) { t.json["accessors"][1]["type"] = "VEC2"; }, "accessors[1].type", "VEC3"},
        {"index_component_type", [](TestModel& t) { t.json["accessors"][0]["componentType"] = 5126; }, "accessors[0].componentType", "unsigned"},
        {"signed_index_component_type", [](TestModel& t) { t.json["accessors"][0]["componentType"] = 5122; }, "accessors[0].componentType", "unsigned"},
        {"index_type", [](TestModel& t) { t.json["accessors"][0]["type"] = "VEC3"; t.json["accessors"][0]["count"] = 12; }, "accessors[0].type", "SCALAR"},
        {"normal_component_type", [](TestModel& t) { t.json["accessors"][2]["componentType"] = 5122; }, "accessors[2].componentType", "FLOAT"},
        {"normal_count", [](TestModel& t) { t.json["accessors"][2]["count"] = 23; }, "meshes[0].primitives[0].attributes.NORMAL", "differs"},
        {"mesh_out_of_range", [](TestModel& t) { t.json["nodes"][0]["mesh"] = 4; }, "nodes[0].mesh", "out of range"},
        {"negative_mesh_index", [](TestModel& t) { t.json["nodes"][0]["mesh"] = -1; }, "nodes[0].mesh", "non-negative"},
        {"accessor_out_of_range", [](TestModel& t) { t.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9; },
         "meshes[0].primitives[0].attributes.POSITION", "out of range"},
        {"indices_accessor_out_of_range", [](TestModel& t) { t.json["meshes"][0]["primitives"][0]["indices"] = 3; },
         "meshes[0].primitives[0].indices", "out of range"},
        {"bufferview_out_of_range", [](TestModel& t) { t.json["accessors"][1]["bufferView"] = 9; }, "accessors[1].bufferView", "out of range"},
        {"accessor_without_bufferview", [](TestModel& t) { t.json["accessors"][1].erase("bufferView"); }, "accessors[1].bufferView", "required"},
        {"buffer_out_of_range", [](TestModel& t) { t.json["bufferViews"][1]["buffer"] = 2; }, "bufferViews[1].buffer", "out of range"},
        {"missing_position", [](TestModel& t) { t.json["meshes"][0]["primitives"][0]["attributes"].erase("POSITION"); },
         "meshes[0].primitives[0].attributes", "POSITION"},
        {"primitives_not_array", [](TestModel& t) { t.json["meshes"][0]["primitives"] = Json::object(); }, "meshes[0].primitives", "array"},
        {"matrix_and_trs", [](TestModel& t) {
             t.json["nodes"][0]["matrix"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
             t.json["nodes"][0]["translation"] = {1, 2, 3};
         }, "nodes[0].matrix", "exclusive"},
        {"short_matrix", [](TestModel& t) { t.json["nodes"][0]["matrix"] = {1, 0, 0, 0}; }, "nodes[0].matrix", "16"},
        {"zero_quaternion", [](TestModel& t) { t.json["nodes"][0]["rotation"] = {0, 0, 0, 0}; }, "nodes[0].rotation", "quaternion"},
        {"required_draco", [](TestModel& t) { t.json["extensionsRequired"] = {"KHR_draco_mesh_compression"}; }, "extensionsRequired[0]", "not supported"},
        {"glTF_1", [](TestModel& t) { t.json["asset"]["version"] = "1.0"; }, "asset.version", "not supported"},
        {"missing_bin", [](TestModel& t) { t.json["buffers"][0]["uri"] = "nonexistent.bin"; }, "", "nonexistent.bin"},
        {"bin_size_mismatch", [](TestModel& t) { t.json["buffers"][0]["uri"] = "short.bin"; }, "", "short.bin"},
        {"morph_weight_count", [](TestModel& t) {
             t.json["meshes"][0]["primitives"][0]["targets"] = Json::parse(R"([{"POSITION": 2}])");
             t.json["meshes"][0]["weights"] = {0.5, 0.5};
         }, "meshes[0].weights", "morph targets"},
        {"deep_json", [](TestModel& t) {
             Json deep = 1;
             for (int i = 0; i < 1000; ++i) deep = Json::array({deep});
             t.json["extras"] = deep;
         }, "", "nested deeper"},
    };
}

} // namespace

TEST_CASE("Suzanne loads and normalises into the model cube", "[gltf]") {
    Mesh m = loadGltfMesh(kSuzanne);
    CHECK(m.triangles.size() > 900);
    REQUIRE(meshProblem(m) == "");
    normaliseToModelCube(m, kSuzanne.string());
    REQUIRE(meshProblem(m) == "");
    const Aabb b = m.bounds();
    for (int a = 0; a < 3; ++a) {
        CHECK(b.lo[a] >= -0.4f);
        CHECK(b.hi[a] <= 0.4f);
    }
    const glm::vec3 e = b.extent();
    CHECK(std::abs(std::max({e.x, e.y, e.z}) - 0.8f) <= 1e-5f);
    CHECK(std::abs(b.centre()[b.longestAxis()]) <= 1e-5f);
}

TEST_CASE("normaliseToModelCube rejects meshes without extent", "[gltf]") {
    Mesh empty;
    CHECK_THROWS_AS(normaliseToModelCube(empty, "x.glb"), InputError);
    Mesh point;
    point.positions.assign(3, glm::vec3(1.0f, 2.0f, 3.0f));
    point.normals.assign(3, glm::vec3(0.0f, 1.0f, 0.0f));
    point.triangles = {{0, 1, 2}};
    try {
        normaliseToModelCube(point, "x.glb");
        FAIL("a mesh collapsed to a point must be rejected");
    } catch (const InputError& e) {
        CHECK(e.file() == "x.glb");
        CHECK(e.field() == "mesh");
    }
    Mesh flat = makePlaneMesh(); // flat in one axis is fine
    normaliseToModelCube(flat, "plane");
    CHECK(std::abs(flat.bounds().extent().x - 0.8f) <= 1e-6f);
}

TEST_CASE("missing or unreadable files are InputErrors", "[gltf]") {
    const fs::path dir = freshDir("missing");
    for (const fs::path& file : {dir / "nope.glb", dir / "nope.gltf", dir /* a directory */ / "sub.gltf"}) {
        if (file.filename() == "sub.gltf") fs::create_directories(file);
        try {
            loadGltfMesh(file);
            FAIL("expected an InputError");
        } catch (const InputError& e) {
            CHECK(e.file() == file.string());
            CHECK(e.message() == "cannot open file");
        }
    }
    writeText(dir / "model.obj", "v 0 0 0\n");
    CHECK_THROWS_AS(loadGltfMesh(dir / "model.obj"), InputError);
    writeText(dir / "empty.gltf", "");
    CHECK_THROWS_AS(loadGltfMesh(dir / "empty.gltf"), InputError);
    writeText(dir / "empty.glb", "");
    CHECK_THROWS_AS(loadGltfMesh(dir / "empty.glb"), InputError);
}

TEST_CASE("hand-made glTF loads with data URI and with a separate .bin", "[gltf]") {
    const fs::path dir = freshDir("valid");
    const Mesh box = makeBoxMesh(0.4f);
    for (bool embedded : {true, false}) {
        const Mesh m = loadGltfMesh(TestModel::box().write(dir, embedded ? "embedded" : "separate", embedded));
        REQUIRE(meshProblem(m) == "");
        CHECK(m.triangles.size() == 12);
        CHECK(m.positions == box.positions);
        CHECK(m.normals == box.normals);
        CHECK(std::abs(signedVolume(m) - 0.512) < 1e-6);
    }
}

TEST_CASE("node transforms are applied and mirroring keeps triangles outward", "[gltf]") {
    const fs::path dir = freshDir("transforms");
    auto load = [&](const std::string& name, const Json& node) {
        TestModel t = TestModel::box();
        t.json["nodes"] = Json::array({Json{{"children", {1}}}, node});
        t.json["nodes"][1]["mesh"] = 0;
        const Mesh m = loadGltfMesh(t.write(dir, name, true));
        REQUIRE(meshProblem(m) == "");
        return m;
    };
    const Mesh moved = load("translate", Json{{"translation", {1, 2, 3}}});
    CHECK(glm::length(moved.bounds().centre() - glm::vec3(1, 2, 3)) < 1e-6f);

    const Mesh scaled = load("scale", Json{{"scale", {2, 1, 0.5}}});
    CHECK(glm::length(scaled.bounds().extent() - glm::vec3(1.6f, 0.8f, 0.4f)) < 1e-6f);

    // 90 degrees about Y: +X goes to -Z.
    const Mesh turned = load("rotate", Json{{"rotation", {0, std::sqrt(0.5), 0, std::sqrt(0.5)}}, {"translation", {5, 0, 0}}});
    CHECK(glm::length(turned.bounds().centre() - glm::vec3(5, 0, 0)) < 1e-5f);
    CHECK(normalsAgreeWithFaces(turned));

    for (const auto& [name, node] : {std::pair{"mirror_trs", Json{{"scale", {-1, 1, 1}}}},
                                     std::pair{"mirror_matrix", Json{{"matrix", {1, 0, 0, 0, 0, 0, 2, 0, 0, 1, 0, 0, 0, 0, 0, 1}}}}}) {
        const Mesh m = load(name, node);
        CHECK(signedVolume(m) > 0.0);
        CHECK(normalsAgreeWithFaces(m));
    }
}

TEST_CASE("unusable or missing normals are recomputed", "[gltf]") {
    const fs::path dir = freshDir("normals");
    TestModel zero = TestModel::box();
    for (size_t i = 0; i < 72; ++i) zero.setFloat(TestModel::kNormals + 4 * i, 0.0f);
    TestModel nan = TestModel::box();
    nan.setFloat(TestModel::kNormals + 8, std::nanf(""));
    TestModel none = TestModel::box();
    none.json["meshes"][0]["primitives"][0]["attributes"].erase("NORMAL");
    const Mesh box = makeBoxMesh(0.4f);
    for (auto& [name, model] : {std::pair{"zero", &zero}, std::pair{"nan", &nan}, std::pair{"none", &none}}) {
        const Mesh m = loadGltfMesh(model->write(dir, name, true));
        REQUIRE(meshProblem(m) == "");
        CHECK(normalsAgreeWithFaces(m));
        for (size_t i = 0; i < m.normals.size(); ++i) CHECK(glm::length(m.normals[i] - box.normals[i]) < 1e-6f);
    }
}

TEST_CASE("strips and fans are converted, points and lines skipped", "[gltf]") {
    const fs::path dir = freshDir("modes");
    for (const auto& [name, model] : {std::pair{"strip", quad(5, {0, 1, 2, 3})}, std::pair{"fan", quad(6, {0, 1, 3, 2})}}) {
        const Mesh m = loadGltfMesh(model.write(dir, name, true));
        REQUIRE(meshProblem(m) == "");
        REQUIRE(m.triangles.size() == 2);
        for (const glm::vec3& n : m.normals) CHECK(n.z > 0.999f); // both triangles kept one orientation
    }
    TestModel mixed = TestModel::box();
    Json points = mixed.json["meshes"][0]["primitives"][0];
    points["mode"] = 0;
    Json lines = points;
    lines["mode"] = 1;
    mixed.json["meshes"][0]["primitives"] = {points, mixed.json["meshes"][0]["primitives"][0], lines};
    const Mesh m = loadGltfMesh(mixed.write(dir, "mixed", true));
    CHECK(m.triangles.size() == 12);
}

TEST_CASE("default morph weights are applied to positions", "[gltf]") {
    const fs::path dir = freshDir("morph");
    TestModel t = TestModel::box();
    t.json["meshes"][0]["primitives"][0]["targets"] = Json::parse(R"([{"POSITION": 2}])"); // move along the normals
    t.json["meshes"][0]["weights"] = {0.5};
    const Mesh m = loadGltfMesh(t.write(dir, "morph", true));
    REQUIRE(meshProblem(m) == "");
    CHECK(glm::length(m.bounds().hi - glm::vec3(0.9f)) < 1e-6f);
    t.json["nodes"][0]["weights"] = {0.0}; // the node's weights override the mesh's
    CHECK(glm::length(loadGltfMesh(t.write(dir, "override", true)).bounds().hi - glm::vec3(0.4f)) < 1e-6f);
}

TEST_CASE("each validation rule rejects its hand-made file with the right field", "[gltf]") {
    const fs::path dir = freshDir("invalid");
    writeBytes(dir / "short.bin", Bytes(100, 0));
    for (const BadCase& c : badCases()) {
        TestModel t = TestModel::box();
        c.breakIt(t);
        const fs::path file = t.write(dir, c.name, true);
        INFO(c.name);
        try {
            loadGltfMesh(file);
            FAIL("loaded although broken");
        } catch (const InputError& e) {
            INFO(e.what());
            CHECK(e.file() == file.string());
            CHECK(e.field().rfind(c.field, 0) == 0);
            CHECK(std::string(e.what()).find(c.message) != std::string::npos);
        }
    }
}

TEST_CASE("assimp glTF2 corpus loads or fails with InputError", "[gltf]") {
    if (!fs::is_directory(kAssimpGltf))
        FAIL(kAssimpGltf.string() << " is missing: run scripts/setup.sh to install assimp-testmodels");
    std::map<std::string, Outcome> outcomes;
    std::map<std::string, std::string> messages;
    for (const auto& entry : fs::recursive_directory_iterator(kAssimpGltf)) {
        const std::string ext = entry.path().extension().string();
        if (!entry.is_regular_file() || (ext != ".gltf" && ext != ".glb")) continue;
        INFO(entry.path().string());
        const std::string rel = fs::relative(entry.path(), kAssimpGltf).generic_string();
        outcomes[rel] = loadOrReject(entry.path(), &messages[rel]);
    }
    CHECK(outcomes.size() >= 40);
    // Broken in ways that change or hide the triangles: must be rejected.
    const std::set<std::string> broken = {
        "IndexOutOfRange/IndexOutOfRange.gltf",      // indices up to 255 for 24 vertices
        "IndexOutOfRange/AllIndicesOutOfRange.gltf", // every index out of range
        "RecursiveNodes/RecursiveNodes.gltf",        // nodes 0 and 1 are each other's child
        "MissingBin/BoxTextured.gltf",               // the .bin with all geometry is absent
        "BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", // infinite positions
        "TestNoRootNode/NoScene.gltf",               // no scenes at all
        "TestNoRootNode/SceneWithoutNodes.gltf",     // the scene is empty: no triangles
        "IncorrectVertexArrays/Cube.gltf",           // 35 vertices/indices for triangle lists
        "wrongTypes/badArray.gltf",                  // meshes[0].primitives is an object
        "SchemaFailures/sceneWrongType.gltf",        // "scene": "hello" cannot select a scene
        "draco/2CylinderEngine.gltf",                // requires Draco-compressed geometry
    };
    // Broken only outside geometry (material/texture/name fields), so they may load:
    // wrongTypes/badExtension (texture extension), badObject (pbrMetallicRoughness),
    // badString (scene name), badUint (texture index -1). wrongTypes/badNumber also only breaks a
    // material (normalTexture without index), but tinygltf itself reports that as an error, and
    // tinygltf errors are never ignored, so it is rejected; either outcome would be acceptable.
    for (const std::string& name : broken) {
        INFO(name);
        REQUIRE(outcomes.count(name) == 1);
        CHECK(outcomes[name] == Outcome::Rejected);
    }
    for (const char* name : {"BoxTextured-glTF/BoxTextured.gltf", "BoxTextured-glTF-Binary/BoxTextured.glb",
                             "BoxTextured-glTF-Embedded/BoxTextured.gltf", "2CylinderEngine-glTF-Binary/2CylinderEngine.glb",
                             "BoxTextured-glTF-techniqueWebGL/BoxTextured.gltf", "simple_skin/simple_skin.gltf",
                             "glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
                             "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_04.gltf", // strip
                             "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_05.gltf", // fan
                             "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_13.gltf"}) {
        INFO(name << ": " << messages[name]);
        CHECK(outcomes[name] == Outcome::Loaded);
    }
    // Zero normals there must be replaced by computed ones.
    CHECK(normalsAgreeWithFaces(loadGltfMesh(kAssimpGltf / "BoxBadNormals-glTF-Binary/BoxBadNormals.glb")));
    for (const auto& [name, outcome] : outcomes)
        UNSCOPED_INFO(name << ": " << (outcome == Outcome::Loaded ? "loaded" : messages[name]));
    SUCCEED();
}

TEST_CASE("truncated and byte-flipped Suzanne loads or fails cleanly", "[gltf]") {
    const fs::path dir = freshDir("fuzz_glb");
    const Bytes original = readBytes(kSuzanne);
    REQUIRE(original.size() > 1000);
    std::vector<size_t> cuts;
    for (size_t i = 0; i < 64; ++i) cuts.push_back(i);
    for (size_t i = 1; i < 200; ++i) cuts.push_back(original.size() * i / 200);
    for (size_t i = 1; i <= 16; ++i) cuts.push_back(original.size() - i);
    size_t variant = 0, loaded = 0;
    for (size_t cut : cuts)
        for (bool patchLength : {false, true}) {
            Bytes b(original.begin(), original.begin() + std::ptrdiff_t(cut));
            if (patchLength && b.size() >= 12) { // consistent header: reach the chunk and JSON checks
                const uint32_t n = uint32_t(b.size());
                std::memcpy(b.data() + 8, &n, 4);
            }
            const fs::path file = dir / ("cut" + std::to_string(variant++) + ".glb");
            writeBytes(file, b);
            loaded += loadOrReject(file) == Outcome::Loaded;
        }
    uint32_t jsonLength = 0;
    std::memcpy(&jsonLength, original.data() + 12, 4);
    REQUIRE(jsonLength + 20 < original.size());
    std::mt19937 rng(20240611u);
    for (int v = 0; v < 400; ++v) {
        Bytes b = original;
        const int flips = 1 + int(rng() % 8);
        for (int f = 0; f < flips; ++f) {
            // Half the flips hit the JSON chunk, where a changed digit is most interesting.
            const size_t at = (v % 2 == 0) ? 20 + rng() % jsonLength : rng() % b.size();
            b[at] ^= uint8_t(1u + rng() % 255u);
        }
        const fs::path file = dir / ("flip" + std::to_string(v) + ".glb");
        writeBytes(file, b);
        loaded += loadOrReject(file) == Outcome::Loaded;
    }
    CHECK(loaded > 0); // flips in vertex data usually still give a valid mesh
}

TEST_CASE("truncated and byte-flipped .gltf + .bin pair loads or fails cleanly", "[gltf]") {
    const fs::path dir = freshDir("fuzz_pair");
    const TestModel model = TestModel::box();
    const fs::path gltf = model.write(dir, "box", false);
    const Bytes text = readBytes(gltf), bin = model.bin;
    REQUIRE(loadOrReject(gltf) == Outcome::Loaded);
    auto check = [&](const Bytes& t, const Bytes& b) {
        writeBytes(gltf, t);
        writeBytes(dir / "box.bin", b);
        loadOrReject(gltf);
    };
    for (size_t i = 0; i < text.size(); i += 7) check(Bytes(text.begin(), text.begin() + std::ptrdiff_t(i)), bin);
    for (size_t i = 0; i < bin.size(); i += 5) check(text, Bytes(bin.begin(), bin.begin() + std::ptrdiff_t(i)));
    std::mt19937 rng(7u);
    for (int v = 0; v < 300; ++v) {
        Bytes t = text, b = bin;
        Bytes& target = v % 2 == 0 ? t : b;
        const int flips = 1 + int(rng() % 4);
        for (int f = 0; f < flips; ++f) target[rng() % target.size()] ^= uint8_t(1u + rng() % 255u);
        check(t, b);
    }
}
