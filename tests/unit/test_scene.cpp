// Scene loader: a valid scene loads with the right values and defaults, every malformed input
// is an InputError naming the scene file and the exact field, and the instance transform follows
// the documented order (scale, rotate X then Y then Z, translate + animation).
#include "core/error.h"
#include "scene/scene.h"

#include <catch2/catch_approx.hpp>
#include <catch2/catch_test_macros.hpp>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

using namespace meldrt;
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;
using Catch::Approx;

namespace {

fs::path tmpDir() {
    fs::path dir = fs::path(MELDRT_TEST_TMP) / "scene";
    fs::create_directories(dir);
    return dir;
}

fs::path writeFile(const std::string& name, const std::string& text) {
    fs::path path = tmpDir() / name;
    std::ofstream(path, std::ios::binary) << text;
    return path;
}

fs::path writeScene(const std::string& name, const Json& scene) { return writeFile(name + ".json", scene.dump(2)); }

// Smallest valid scene without glTF models, mutated by the malformed-input cases.
Json baseScene() {
    return Json::parse(R"({
      "camera": {"position": [0, 2, 4], "target": [0, 0, 0]},
      "objects": {
        "ball":  {"type": "hybrid", "primitive": "sphere"},
        "floor": {"type": "triangle", "mesh": "builtin:plane"}
      },
      "instances": [
        {"object": "ball", "animation": {"type": "oscillate", "axis": [0, 1, 0], "amplitude": 0.1, "period_s": 2}},
        {"object": "floor", "position": [0, -0.4, 0], "scale": 8}
      ]
    })");
}

// Copies the repository's Suzanne next to the temporary scenes, as "assets/suzanne.glb".
void copySuzanne() {
    fs::create_directories(tmpDir() / "assets");
    fs::copy_file(fs::path(MELDRT_SOURCE_DIR) / "scenes/assets/suzanne.glb", tmpDir() / "assets/suzanne.glb",
                  fs::copy_options::overwrite_existing);
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

void requireInputError(const fs::path& file, const std::string& field, const std::string& messagePart) {
    try {
        (void)loadScene(file);
    } catch (const InputError& e) {
        const std::string what = e.what();
        INFO("what(): " << what);
        CHECK(e.file() == file.string());
        CHECK(e.field() == field);
        CHECK(contains(what, file.filename().string()));
        CHECK(contains(what, field));
        CHECK(contains(what, messagePart));
        return;
    }
    FAIL("no InputError for field '" << field << "'");
}

struct Case {
    const char* name;
    std::function<void(Json&)> mutate;
    const char* field;
    const char* message;
};

// Each case: the base scene, mutated, must fail on `field` with `message` in what().
void runCases(const std::string& prefix, const std::vector<Case>& cases) {
    for (const Case& c : cases) {
        INFO("case: " << c.name);
        Json scene = baseScene();
        c.mutate(scene);
        requireInputError(writeScene(prefix + "_" + c.name, scene), c.field, c.message);
    }
}

Json& instance0Animation(Json& s) { return s["instances"][0]["animation"]; }

} // namespace

TEST_CASE("a full scene loads with the given values", "[scene]") {
    copySuzanne();
    fs::path file = writeFile("full.json", R"({
      "render":      {"width": 640, "height": 360, "background": [0.1, 0.2, 0.3]},
      "camera":      {"position": [0, 2.5, 4], "target": [0, 0.5, 0], "up": [0, 0, 1], "fov_y_deg": 60},
      "light":       {"direction": [-0.4, -1.0, -0.3], "ambient": 0.25, "shadows": false},
      "models":      {"suzanne": "assets/suzanne.glb"},
      "objects": {
        "monkey": {"type": "hybrid", "mesh": "suzanne", "sdf": {"resolution": 96}, "color": [0.9, 0.55, 0.3]},
        "ball":   {"type": "hybrid", "primitive": "sphere", "color": [0.3, 0.6, 0.9]},
        "crate":  {"type": "hybrid", "primitive": "box"},
        "floor":  {"type": "triangle", "mesh": "builtin:plane", "color": [0.8, 0.8, 0.8]}
      },
      "instances": [
        {"object": "monkey", "position": [0, 0, 0], "rotation_deg": [0, 30, 0], "scale": 1.0,
         "animation": {"type": "oscillate", "axis": [2, 0, 0], "amplitude": 0.3, "period_s": 4, "phase": 0.5}},
        {"object": "floor", "position": [0, -0.5, 0], "scale": 8}
      ],
      "blend":       {"operator": "lse", "radius": 0.2},
      "composition": {"lower": 0.01, "upper": 0.03},
      "pipeline":    "hybrid-b"
    })");
    Scene s = loadScene(file);
    CHECK(s.file.string() == file.string());
    CHECK(s.render.width == 640);
    CHECK(s.render.height == 360);
    CHECK(s.render.background == glm::vec3(0.1f, 0.2f, 0.3f));
    CHECK(s.camera.position == glm::vec3(0.0f, 2.5f, 4.0f));
    CHECK(s.camera.target == glm::vec3(0.0f, 0.5f, 0.0f));
    CHECK(s.camera.up == glm::vec3(0.0f, 0.0f, 1.0f));
    CHECK(s.camera.fovYDeg == 60.0f);
    CHECK(s.light.direction == glm::vec3(-0.4f, -1.0f, -0.3f));
    CHECK(s.light.ambient == 0.25f);
    CHECK_FALSE(s.light.shadows);

    // Objects keep the file's order; meshes are stored once each in order of first use.
    REQUIRE(s.objects.size() == 4);
    CHECK(s.objects[0].name == "monkey");
    CHECK(s.objects[1].name == "ball");
    CHECK(s.objects[2].name == "crate");
    CHECK(s.objects[3].name == "floor");
    CHECK(s.meshNames == std::vector<std::string>{"suzanne", "primitive:sphere", "primitive:box", "builtin:plane"});
    REQUIRE(s.meshes.size() == 4);
    for (size_t i = 0; i < 4; ++i) CHECK(s.objects[i].meshIndex == i);

    CHECK(s.objects[0].type == ObjectType::Hybrid);
    CHECK(s.objects[0].primitive == Primitive::None);
    CHECK(s.objects[0].sdf.resolution == 96);
    CHECK(s.objects[0].color == glm::vec3(0.9f, 0.55f, 0.3f));
    CHECK(s.objects[1].primitive == Primitive::Sphere);
    CHECK(s.objects[2].primitive == Primitive::Box);
    CHECK(s.objects[2].color == glm::vec3(0.8f));
    CHECK(s.objects[3].type == ObjectType::Triangle);

    // The model is normalised into the model cube [-0.4, 0.4]^3.
    Aabb b = s.meshes[0].bounds();
    CHECK(std::max({b.extent().x, b.extent().y, b.extent().z}) == Approx(0.8f).margin(1e-4));
    CHECK(glm::length(b.centre()) == Approx(0.0f).margin(1e-4));

    REQUIRE(s.instances.size() == 2);
    const Instance& monkey = s.instances[0];
    CHECK(monkey.objectIndex == 0);
    CHECK(monkey.rotationDeg == glm::vec3(0.0f, 30.0f, 0.0f));
    CHECK(monkey.animation.type == Animation::Type::Oscillate);
    CHECK(monkey.animation.axis == glm::vec3(1.0f, 0.0f, 0.0f)); // normalised
    CHECK(monkey.animation.amplitude == 0.3f);
    CHECK(monkey.animation.periodS == 4.0f);
    CHECK(monkey.animation.phase == 0.5f);
    CHECK(s.instances[1].objectIndex == 3);
    CHECK(s.instances[1].position == glm::vec3(0.0f, -0.5f, 0.0f));
    CHECK(s.instances[1].scale == 8.0f);

    CHECK(s.blend.op == BlendOperator::Lse);
    CHECK(s.blend.radius == 0.2f);
    REQUIRE(s.composition.lower);
    REQUIRE(s.composition.upper);
    CHECK(*s.composition.lower == 0.01f);
    CHECK(*s.composition.upper == 0.03f);
    CHECK(s.pipeline == PipelineKind::HybridB);
}

TEST_CASE("omitted optional fields take the documented defaults", "[scene]") {
    Scene s = loadScene(writeScene("defaults", baseScene()));
    const Scene defaults;
    CHECK(s.render.width == 512);
    CHECK(s.render.height == 288);
    CHECK(s.render.background == defaults.render.background);
    CHECK(s.camera.up == glm::vec3(0.0f, 1.0f, 0.0f));
    CHECK(s.camera.fovYDeg == 45.0f);
    CHECK(s.light.direction == defaults.light.direction);
    CHECK(s.light.ambient == defaults.light.ambient);
    CHECK(s.light.shadows);
    CHECK(s.blend.op == BlendOperator::Quadratic);
    CHECK(s.blend.radius == 0.1f);
    CHECK_FALSE(s.composition.lower);
    CHECK_FALSE(s.composition.upper);
    CHECK(s.pipeline == PipelineKind::Triangle);
    REQUIRE(s.objects.size() == 2);
    CHECK(s.objects[0].sdf.resolution == 64);
    CHECK(s.objects[0].sdf.sign == SdfSign::Winding);
    CHECK(s.objects[0].color == glm::vec3(0.8f));
    CHECK(s.instances[0].position == glm::vec3(0.0f));
    CHECK(s.instances[0].rotationDeg == glm::vec3(0.0f));
    CHECK(s.instances[0].scale == 1.0f);
    CHECK(s.instances[0].animation.phase == 0.0f);
    CHECK(s.instances[1].animation.type == Animation::Type::None);
}

TEST_CASE("meshes are shared between objects and only used models are loaded", "[scene]") {
    copySuzanne();
    writeFile("broken.glb", "this is not a glTF file");
    Json scene = baseScene();
    scene["models"] = {{"suzanne", "assets/suzanne.glb"}, {"unused", "broken.glb"}};
    scene["objects"]["m1"] = {{"type", "hybrid"}, {"mesh", "suzanne"}};
    scene["objects"]["m2"] = {{"type", "triangle"}, {"mesh", "suzanne"}};
    scene["objects"]["ball2"] = {{"type", "hybrid"}, {"primitive", "sphere"}};
    scene["objects"]["mesh_ball"] = {{"type", "hybrid"}, {"mesh", "builtin:sphere"}};
    Scene s = loadScene(writeScene("shared_meshes", scene));
    CHECK(s.meshNames ==
          std::vector<std::string>{"primitive:sphere", "builtin:plane", "suzanne", "builtin:sphere"});
    REQUIRE(s.objects.size() == 6);
    CHECK(s.objects[2].meshIndex == s.objects[3].meshIndex);
    CHECK(s.objects[0].meshIndex == s.objects[4].meshIndex);
    CHECK(s.objects[5].meshIndex == 3);
}

TEST_CASE("glTF errors propagate naming the glTF file", "[scene]") {
    writeFile("broken2.glb", "this is not a glTF file");
    Json scene = baseScene();
    scene["models"] = {{"broken", "broken2.glb"}};
    scene["objects"]["b"] = {{"type", "triangle"}, {"mesh", "broken"}};
    try {
        (void)loadScene(writeScene("broken_model", scene));
        FAIL("no error for a broken glTF file");
    } catch (const InputError& e) {
        INFO(e.what());
        CHECK(contains(e.file(), "broken2.glb"));
    }
}

TEST_CASE("missing fields are named", "[scene]") {
    runCases("missing", {
        {"camera", [](Json& s) { s.erase("camera"); }, "camera", "missing required field"},
        {"position", [](Json& s) { s["camera"].erase("position"); }, "camera.position", "missing required field"},
        {"target", [](Json& s) { s["camera"].erase("target"); }, "camera.target", "missing required field"},
        {"objects", [](Json& s) { s.erase("objects"); }, "objects", "missing required field"},
        {"instances", [](Json& s) { s.erase("instances"); }, "instances", "missing required field"},
        {"type", [](Json& s) { s["objects"]["ball"].erase("type"); }, "objects.ball.type", "missing required field"},
        {"mesh", [](Json& s) { s["objects"]["floor"].erase("mesh"); }, "objects.floor.mesh", "missing required field"},
        {"mesh_or_primitive", [](Json& s) { s["objects"]["ball"].erase("primitive"); }, "objects.ball", "either mesh or primitive"},
        {"instance_object", [](Json& s) { s["instances"][1].erase("object"); }, "instances[1].object", "missing required field"},
        {"anim_type", [](Json& s) { instance0Animation(s).erase("type"); }, "instances[0].animation.type", "missing required field"},
        {"anim_period", [](Json& s) { instance0Animation(s).erase("period_s"); }, "instances[0].animation.period_s", "missing required field"},
        {"objects_empty", [](Json& s) { s["objects"] = Json::object(); }, "objects", "at least one object"},
        {"instances_empty", [](Json& s) { s["instances"] = Json::array(); }, "instances", "at least one instance"},
    });
}

TEST_CASE("wrong types are named", "[scene]") {
    runCases("type", {
        {"top_array", [](Json& s) { s = Json::array({1}); }, "", "top level must be a JSON object"},
        {"camera_array", [](Json& s) { s["camera"] = Json::array({1}); }, "camera", "must be an object"},
        {"vec3_string", [](Json& s) { s["camera"]["position"] = "0,0,0"; }, "camera.position", "array of 3 numbers"},
        {"vec3_short", [](Json& s) { s["camera"]["position"] = {0, 1}; }, "camera.position", "array of 3 numbers"},
        {"vec3_long", [](Json& s) { s["instances"][0]["position"] = {0, 1, 2, 3}; }, "instances[0].position", "array of 3 numbers"},
        {"vec3_element", [](Json& s) { s["camera"]["position"][1] = "x"; }, "camera.position[1]", "must be a number"},
        {"vec3_null", [](Json& s) { s["camera"]["target"][2] = nullptr; }, "camera.target[2]", "must be a number"},
        {"width_fraction", [](Json& s) { s["render"]["width"] = 512.5; }, "render.width", "must be an integer"},
        {"width_float", [](Json& s) { s["render"]["width"] = 512.0; }, "render.width", "must be an integer"},
        {"width_string", [](Json& s) { s["render"]["width"] = "512"; }, "render.width", "must be an integer"},
        {"shadows_number", [](Json& s) { s["light"]["shadows"] = 1; }, "light.shadows", "must be a boolean"},
        {"pipeline_number", [](Json& s) { s["pipeline"] = 3; }, "pipeline", "must be a string"},
        {"objects_array", [](Json& s) { s["objects"] = Json::array(); }, "objects", "must be an object"},
        {"instances_object", [](Json& s) { s["instances"] = Json::object(); }, "instances", "must be an array"},
        {"instance_string", [](Json& s) { s["instances"][0] = "ball"; }, "instances[0]", "must be an object"},
        {"model_number", [](Json& s) { s["models"] = {{"m", 3}}; }, "models.m", "must be a string"},
        {"fov_bool", [](Json& s) { s["camera"]["fov_y_deg"] = true; }, "camera.fov_y_deg", "must be a number"},
        {"scale_array", [](Json& s) { s["instances"][1]["scale"] = {8, 8, 8}; }, "instances[1].scale",
         "scale must be a single number: only uniform scale is supported"},
        {"scale_string", [](Json& s) { s["instances"][1]["scale"] = "8"; }, "instances[1].scale", "must be a number"},
        {"object_ref_number", [](Json& s) { s["instances"][0]["object"] = 0; }, "instances[0].object", "must be a string"},
    });
}

TEST_CASE("out-of-range values are named", "[scene]") {
    runCases("range", {
        {"width_zero", [](Json& s) { s["render"]["width"] = 0; }, "render.width", "[1, 16384]"},
        {"width_negative", [](Json& s) { s["render"]["width"] = -4; }, "render.width", "[1, 16384]"},
        {"height_huge", [](Json& s) { s["render"]["height"] = 16385; }, "render.height", "[1, 16384]"},
        {"background_negative", [](Json& s) { s["render"]["background"] = {0, -0.1, 0}; }, "render.background", ">= 0"},
        {"fov_zero", [](Json& s) { s["camera"]["fov_y_deg"] = 0; }, "camera.fov_y_deg", "(0, 180)"},
        {"fov_180", [](Json& s) { s["camera"]["fov_y_deg"] = 180; }, "camera.fov_y_deg", "(0, 180)"},
        {"up_zero", [](Json& s) { s["camera"]["up"] = {0, 0, 0}; }, "camera.up", "non-zero"},
        {"up_parallel", [](Json& s) { s["camera"]["up"] = {0, -2, -4}; }, "camera.up", "parallel to the view direction"},
        {"default_up_parallel", [](Json& s) { s["camera"]["position"] = {0, 5, 0}; }, "camera.up", "parallel to the view direction"},
        {"target_is_position", [](Json& s) { s["camera"]["target"] = {0, 2, 4}; }, "camera.target", "must differ from camera.position"},
        {"light_zero", [](Json& s) { s["light"]["direction"] = {0, 0, 0}; }, "light.direction", "non-zero"},
        {"ambient_high", [](Json& s) { s["light"]["ambient"] = 1.5; }, "light.ambient", "[0, 1]"},
        {"ambient_negative", [](Json& s) { s["light"]["ambient"] = -0.1; }, "light.ambient", "[0, 1]"},
        {"color_negative", [](Json& s) { s["objects"]["ball"]["color"] = {1, -1, 0}; }, "objects.ball.color", ">= 0"},
        {"resolution_low", [](Json& s) { s["objects"]["ball"]["sdf"] = {{"resolution", 7}}; }, "objects.ball.sdf.resolution", "[8, 512]"},
        {"resolution_high", [](Json& s) { s["objects"]["ball"]["sdf"] = {{"resolution", 513}}; }, "objects.ball.sdf.resolution", "[8, 512]"},
        {"resolution_float", [](Json& s) { s["objects"]["ball"]["sdf"] = {{"resolution", 64.5}}; }, "objects.ball.sdf.resolution", "must be an integer"},
        {"sign_unknown", [](Json& s) { s["objects"]["ball"]["sdf"] = {{"sign", "parity"}}; }, "objects.ball.sdf.sign", "must be one of \"winding\", \"flood\""},
        {"sign_number", [](Json& s) { s["objects"]["ball"]["sdf"] = {{"sign", 1}}; }, "objects.ball.sdf.sign", "must be a string"},
        {"radius_negative", [](Json& s) { s["blend"] = {{"radius", -0.1}}; }, "blend.radius", "must be > 0"},
        {"radius_zero", [](Json& s) { s["blend"] = {{"radius", 0}}; }, "blend.radius", "must be > 0"},
        {"upper_below_lower", [](Json& s) { s["composition"] = {{"lower", 0.03}, {"upper", 0.01}}; }, "composition.upper", ">= composition.lower"},
        {"lower_negative", [](Json& s) { s["composition"] = {{"lower", -0.01}}; }, "composition.lower", ">= 0"},
        {"scale_zero", [](Json& s) { s["instances"][1]["scale"] = 0; }, "instances[1].scale", "must be > 0"},
        {"scale_negative", [](Json& s) { s["instances"][1]["scale"] = -2; }, "instances[1].scale", "must be > 0"},
        {"amplitude_negative", [](Json& s) { instance0Animation(s)["amplitude"] = -1; }, "instances[0].animation.amplitude", ">= 0"},
        {"period_zero", [](Json& s) { instance0Animation(s)["period_s"] = 0; }, "instances[0].animation.period_s", "must be > 0"},
        {"axis_zero", [](Json& s) { instance0Animation(s)["axis"] = {0, 0, 0}; }, "instances[0].animation.axis", "non-zero"},
        {"float_overflow", [](Json& s) { s["instances"][1]["scale"] = 1e300; }, "instances[1].scale", "out of range"},
        {"scale_tiny", [](Json& s) { s["instances"][1]["scale"] = 1e-7; }, "instances[1].scale", "must be within [0.0001, 10000]"},
        {"scale_huge", [](Json& s) { s["instances"][1]["scale"] = 2e4; }, "instances[1].scale", "must be within [0.0001, 10000]"},
        {"position_far", [](Json& s) { s["instances"][0]["position"] = {0, -2e6, 0}; }, "instances[0].position", "within +-1e+06"},
    });
}

TEST_CASE("scale and position limits are inclusive", "[scene]") {
    Json scene = baseScene();
    scene["instances"][0]["scale"] = 1e-4;
    scene["instances"][1]["scale"] = 1e4;
    scene["instances"][1]["position"] = {1e6, -1e6, 0};
    Scene s = loadScene(writeScene("limits_inclusive", scene));
    CHECK(s.instances[0].scale == Approx(1e-4f));
    CHECK(s.instances[1].scale == Approx(1e4f));
}

TEST_CASE("scene files are bounded before parsing: nesting depth and size", "[scene]") {
    // 64 levels parse (and fail later on the unknown key); 65 are refused before any parser runs.
    std::string ok = "{\"x\": " + std::string(63, '[') + std::string(63, ']') + "}";
    requireInputError(writeFile("depth64.json", ok), "x", "unknown key");
    std::string deep = "{\"x\": " + std::string(64, '[') + std::string(64, ']') + "}";
    requireInputError(writeFile("depth65.json", deep), "", "nested deeper than 64 levels");
    // Brackets inside strings are text, not nesting.
    requireInputError(writeFile("depth_string.json", "{\"x\": \"" + std::string(1000, '[') + "\"}"), "x", "unknown key");
    // A deep document is refused in linear time and memory (it once took 24 GB).
    requireInputError(writeFile("depth_huge.json", std::string(200000, '[')), "", "nested deeper");
    std::string big = baseScene().dump();
    big.insert(1, size_t(64) << 20, ' ');
    requireInputError(writeFile("big.json", big), "", "larger than the limit of 67108864 bytes");
    std::error_code ec;
    fs::remove(tmpDir() / "big.json", ec);
}

TEST_CASE("a scene path that is not a regular file is refused without reading", "[scene]") {
    fs::path fifo = tmpDir() / "fifo.json";
    fs::remove(fifo);
    std::string cmd = "mkfifo '" + fifo.string() + "'";
    REQUIRE(std::system(cmd.c_str()) == 0);
    requireInputError(fifo, "", "not a regular file"); // would block forever if it were opened
    fs::remove(fifo);
}

TEST_CASE("many instances load in linear time", "[scene]") {
    // The DOM parser's callback rescanned the instance array at each object's end (quadratic).
    Json scene = baseScene();
    Json instances = Json::array();
    for (int i = 0; i < 100000; ++i) instances.push_back({{"object", "ball"}, {"position", {i % 450, 0, i / 450}}});
    scene["instances"] = instances;
    Scene s = loadScene(writeScene("many_instances", scene));
    CHECK(s.instances.size() == 100000);
    CHECK(s.instances[99999].position.z == Approx(99999 / 450));
}

TEST_CASE("bad enum values and references are named", "[scene]") {
    runCases("enum", {
        {"pipeline", [](Json& s) { s["pipeline"] = "raster"; }, "pipeline", "must be one of \"triangle\", \"sdf-only\""},
        {"object_type", [](Json& s) { s["objects"]["ball"]["type"] = "sdf"; }, "objects.ball.type", "must be one of"},
        {"primitive", [](Json& s) { s["objects"]["ball"]["primitive"] = "cone"; }, "objects.ball.primitive", "must be one of"},
        {"operator", [](Json& s) { s["blend"] = {{"operator", "max"}}; }, "blend.operator", "must be one of"},
        {"animation_type", [](Json& s) { instance0Animation(s)["type"] = "spin"; }, "instances[0].animation.type", "must be one of"},
        {"builtin", [](Json& s) { s["objects"]["floor"]["mesh"] = "builtin:cone"; }, "objects.floor.mesh", "unknown builtin mesh"},
        {"unknown_mesh", [](Json& s) { s["objects"]["floor"]["mesh"] = "teapot"; }, "objects.floor.mesh", "unknown mesh \"teapot\""},
        {"unknown_object", [](Json& s) { s["instances"][1]["object"] = "ghost"; }, "instances[1].object", "unknown object \"ghost\""},
        {"missing_model_file", [](Json& s) { s["models"] = {{"m", "no_such_model.glb"}}; }, "models.m", "file not found: "},
        {"model_name_colon", [](Json& s) { s["models"] = {{"builtin:x", "no_such_model.glb"}}; }, "models.builtin:x", "must not contain ':'"},
        {"mesh_and_primitive", [](Json& s) { s["objects"]["ball"]["mesh"] = "builtin:sphere"; }, "objects.ball", "not both"},
        {"primitive_on_triangle", [](Json& s) { s["objects"]["floor"]["primitive"] = "box"; }, "objects.floor.primitive", "only hybrid objects"},
        {"sdf_on_triangle", [](Json& s) { s["objects"]["floor"]["sdf"] = {{"resolution", 64}}; }, "objects.floor.sdf", "only allowed on hybrid objects"},
    });
}

TEST_CASE("unknown keys are errors at every level", "[scene]") {
    runCases("unknown", {
        {"top", [](Json& s) { s["extra"] = 1; }, "extra", "unknown key"},
        {"render", [](Json& s) { s["render"] = {{"depth", 8}}; }, "render.depth", "unknown key"},
        {"camera", [](Json& s) { s["camera"]["fov"] = 45; }, "camera.fov", "unknown key"},
        {"light", [](Json& s) { s["light"] = {{"colour", {1, 1, 1}}}; }, "light.colour", "unknown key"},
        {"object", [](Json& s) { s["objects"]["ball"]["colour"] = {1, 0, 0}; }, "objects.ball.colour", "unknown key"},
        {"sdf", [](Json& s) { s["objects"]["ball"]["sdf"] = {{"res", 64}}; }, "objects.ball.sdf.res", "unknown key"},
        {"instance", [](Json& s) { s["instances"][1]["rotation"] = {0, 0, 0}; }, "instances[1].rotation", "unknown key"},
        {"animation", [](Json& s) { instance0Animation(s)["speed"] = 2; }, "instances[0].animation.speed", "unknown key"},
        {"blend", [](Json& s) { s["blend"] = {{"k", 2}}; }, "blend.k", "unknown key"},
        {"composition", [](Json& s) { s["composition"] = {{"middle", 0.02}}; }, "composition.middle", "unknown key"},
    });
}

TEST_CASE("syntax errors report line and column", "[scene]") {
    const std::string head = "{\n  \"camera\": {\"position\": [0, 2, 4], \"target\": [0, 0, 0]";
    const std::string tail = ",\n  \"objects\": {\"b\": {\"type\": \"hybrid\", \"primitive\": \"box\"}},\n"
                             "  \"instances\": [{\"object\": \"b\"}]\n}\n";
    SECTION("NaN is not JSON") {
        fs::path f = writeFile("nan.json", "{\n  \"camera\": {\"position\": [0, 2, 4],\n    \"target\": [0, NaN, 0]}" + tail);
        requireInputError(f, "", "invalid JSON at line 3, column ");
    }
    SECTION("double comma") {
        requireInputError(writeFile("comma.json", head + "}," + tail), "", "invalid JSON at line 2, column ");
    }
    SECTION("truncated file") {
        requireInputError(writeFile("truncated.json", head), "", "invalid JSON at line 2, column ");
    }
    SECTION("comments are not JSON") {
        requireInputError(writeFile("comment.json", "// scene\n" + head + "}" + tail), "", "invalid JSON at line 1, column ");
    }
    SECTION("empty file") {
        requireInputError(writeFile("empty.json", ""), "", "invalid JSON at line 1, column ");
    }
}

TEST_CASE("overflowing numbers and duplicate keys name their field", "[scene]") {
    const std::string tail = ",\n  \"objects\": {\"b\": {\"type\": \"hybrid\", \"primitive\": \"box\"}},\n"
                             "  \"instances\": [{\"object\": \"b\", \"scale\": SCALE}]\n}\n";
    auto scene = [&](const std::string& camera, const std::string& scale) {
        std::string t = tail;
        t.replace(t.find("SCALE"), 5, scale);
        return "{\n  \"camera\": {" + camera + "}" + t;
    };
    const std::string camera = "\"position\": [0, 2, 4], \"target\": [0, 0, 0]";
    requireInputError(writeFile("inf_fov.json", scene(camera + ", \"fov_y_deg\": 1e999", "1")), "camera.fov_y_deg", "overflow");
    requireInputError(writeFile("inf_vec.json", scene("\"position\": [0, -1e999, 4], \"target\": [0, 0, 0]", "1")),
                      "camera.position[1]", "overflow");
    requireInputError(writeFile("inf_scale.json", scene(camera, "1e999")), "instances[0].scale", "overflow");
    requireInputError(writeFile("dup.json", scene(camera + ", \"position\": [1, 2, 3]", "1")), "camera.position", "duplicate key");
}

TEST_CASE("a missing scene file is reported", "[scene]") {
    fs::path missing = tmpDir() / "does_not_exist.json";
    requireInputError(missing, "", "cannot open file");
    requireInputError(tmpDir(), "", "cannot open file");
}

TEST_CASE("instance transform: scale, rotate X then Y then Z, translate", "[scene]") {
    Scene s;
    Instance inst;
    inst.position = {1.0f, 0.0f, 0.0f};
    inst.rotationDeg = {90.0f, 90.0f, 90.0f};
    inst.scale = 2.0f;
    s.instances.push_back(inst);
    // By hand: (1,2,3) -Rx90-> (1,-3,2) -Ry90-> (2,-3,-1) -Rz90-> (3,2,-1); scaled by 2, moved by +x.
    glm::vec4 p = s.worldFromObject(0, 0.0f) * glm::vec4(1.0f, 2.0f, 3.0f, 1.0f);
    CHECK(p.x == Approx(7.0f).margin(1e-5));
    CHECK(p.y == Approx(4.0f).margin(1e-5));
    CHECK(p.z == Approx(-2.0f).margin(1e-5));
    // Directions (w = 0) are not translated.
    glm::vec4 d = s.worldFromObject(0, 0.0f) * glm::vec4(1.0f, 2.0f, 3.0f, 0.0f);
    CHECK(d.x == Approx(6.0f).margin(1e-5));
    CHECK(d.y == Approx(4.0f).margin(1e-5));
    CHECK(d.z == Approx(-2.0f).margin(1e-5));
    CHECK_THROWS_AS(s.worldFromObject(1, 0.0f), Error);
}

TEST_CASE("oscillate animation offsets the position along its axis", "[scene]") {
    Json scene = baseScene();
    scene["instances"][0]["position"] = {0, 1, 0};
    scene["instances"][0]["animation"] = {{"type", "oscillate"}, {"axis", {0, 0, 3}}, {"amplitude", 0.5},
                                          {"period_s", 4}, {"phase", 0.25}};
    scene["instances"][1]["animation"] = {{"type", "none"}, {"axis", {1, 0, 0}}, {"amplitude", 2}, {"period_s", 1}};
    Scene s = loadScene(writeScene("animated", scene));
    CHECK(s.instances[0].animation.axis == glm::vec3(0.0f, 0.0f, 1.0f));
    // offset = 0.5 * sin(2 pi (t / 4 + 0.25)) along +z
    auto translation = [&](size_t i, float t) { return glm::vec3(s.worldFromObject(i, t)[3]); };
    const float expectedZ[][2] = {{0.0f, 0.5f}, {1.0f, 0.0f}, {2.0f, -0.5f}, {4.0f, 0.5f}, {0.5f, 0.5f * 0.70710678f}};
    for (const auto& [t, z] : expectedZ) {
        INFO("t = " << t);
        glm::vec3 tr = translation(0, t);
        CHECK(tr.x == Approx(0.0f).margin(1e-6));
        CHECK(tr.y == Approx(1.0f).margin(1e-6));
        CHECK(tr.z == Approx(z).margin(1e-5));
    }
    // "none" keeps the instance still whatever its parameters.
    CHECK(translation(1, 0.3f) == glm::vec3(0.0f, -0.4f, 0.0f));
}

TEST_CASE("pipeline names round-trip", "[scene]") {
    CHECK(std::string(toString(PipelineKind::Triangle)) == "triangle");
    CHECK(std::string(toString(PipelineKind::SdfOnly)) == "sdf-only");
    CHECK(std::string(toString(PipelineKind::HybridA)) == "hybrid-a");
    CHECK(std::string(toString(PipelineKind::HybridB)) == "hybrid-b");
    for (const char* name : {"triangle", "sdf-only", "hybrid-a", "hybrid-b"}) {
        Json scene = baseScene();
        scene["pipeline"] = name;
        CHECK(std::string(toString(loadScene(writeScene(std::string("pipeline_") + name, scene)).pipeline)) == name);
    }
}

TEST_CASE("the repository's default scene loads", "[scene]") {
    Scene s = loadScene(fs::path(MELDRT_SOURCE_DIR) / "scenes/default.json");
    CHECK(s.render.width == 512);
    CHECK(s.render.height == 288);
    CHECK(s.pipeline == PipelineKind::HybridA); // the first image a user sees shows a blend
    CHECK(s.blend.op == BlendOperator::Quadratic);
    CHECK(s.blend.radius == 0.18f);
    CHECK(s.objects.size() >= 4);
    bool animated = false;
    for (const Instance& i : s.instances) animated = animated || i.animation.type == Animation::Type::Oscillate;
    CHECK(animated);
}
